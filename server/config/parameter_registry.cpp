#include "config/parameter_registry.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "camera/rectifier.h"
#include "config/rovdepth_config.h"
#include "depth/depth_options.h"
#include "pipeline/pipeline_options.h"
#include "sources/synthetic_dive_options.h"
#include "stereo/elas_params.h"
#include "stereo/sgbm_matcher.h"

namespace rovdepth::config {
namespace {

using depth::NearestSurfaceOptions;
using depth::OverlayOptions;
using nlohmann::json;
using pipeline::StalenessOptions;
using pipeline::StreamOptions;
using sources::SyntheticDiveOptions;
using stereo::ElasParams;
using stereo::SgbmParams;

// Defaults come from the options structs (the one place each default is written); the ELAS ones
// from the default preset, robotics. Ranges and descriptions are the schema's (held equal by
// config/parameter_registry_test). Restart: the server's socket and the image size are set up
// once; rebuild: the matcher and the rectification maps are rebuilt off the frame loop.
std::vector<Parameter> MakeParameters() {
  return {
      {"/source/fps",
       ParameterType::kNumber,
       "Hz",
       Bound{0, true},
       Bound{120, false},
       {},
       json(SyntheticDiveOptions{}.fps),
       "Frame rate of the synthetic dive [frames/s, Hz].",
       Effect::kLive,
       "synthetic"},
      {"/source/noise_sigma_dn",
       ParameterType::kNumber,
       "DN",
       Bound{0, false},
       Bound{64, false},
       {},
       json(SyntheticDiveOptions{}.noise_sigma_dn),
       "Standard deviation of the Gaussian sensor noise per frame [8-bit digital numbers].",
       Effect::kLive,
       "synthetic"},
      {"/source/haze",
       ParameterType::kNumber,
       "",
       Bound{0, false},
       Bound{1, false},
       {},
       json(SyntheticDiveOptions{}.haze),
       "Turbidity of the water [0 = clear .. 1 = very turbid, unitless].",
       Effect::kLive,
       "synthetic"},
      {"/source/marine_snow",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(SyntheticDiveOptions{}.marine_snow),
       "Bright specks drifting in the water column [on/off].",
       Effect::kLive,
       "synthetic"},
      {"/source/exposure_us",
       ParameterType::kNumber,
       "us",
       Bound{1, false},
       Bound{10000000, false},
       {},
       json(sources::GigeOptions{}.exposure_us),
       "Exposure time of both cameras [us].",
       Effect::kLive,
       "gige"},
      {"/source/gain",
       ParameterType::kNumber,
       "",
       Bound{0, false},
       Bound{1000, false},
       {},
       json(sources::GigeOptions{}.gain),
       "Analog gain of both cameras in the camera's unit: dB where it has the feature Gain (DFK "
       "23G445), raw counts where it has only GainRaw (the fake camera, 0-10) [camera unit].",
       Effect::kLive,
       "gige"},
      {"/source/fps",
       ParameterType::kNumber,
       "Hz",
       Bound{0, true},
       Bound{200, false},
       {},
       json(sources::GigeOptions{}.fps),
       "Frame rate: the cameras' own in free run, the trigger rate in software trigger; unused "
       "with a line trigger [frames/s, Hz].",
       Effect::kLive,
       "gige"},
      {"/rig/image_width_px",
       ParameterType::kInteger,
       "px",
       Bound{16, false},
       Bound{16384, false},
       {},
       json(),
       "Image width of both cameras [px].",
       Effect::kRestart},
      {"/rig/image_height_px",
       ParameterType::kInteger,
       "px",
       Bound{16, false},
       Bound{16384, false},
       {},
       json(),
       "Image height of both cameras [px].",
       Effect::kRestart},
      {"/rectification/alpha",
       ParameterType::kNumber,
       "",
       Bound{0, false},
       Bound{1, false},
       {},
       json(camera::RectificationOptions{}.alpha),
       "Free scaling: 0 = zoomed so that only valid pixels remain (the crop), 1 = every source "
       "pixel kept (black borders), proportionally in between [0 .. 1, unitless].",
       Effect::kRebuild},
      {"/matcher/type",
       ParameterType::kEnum,
       "",
       std::nullopt,
       std::nullopt,
       {"sgbm", "elas"},
       json(),
       "sgbm: OpenCV semi-global block matching; elas: ELAS (Geiger, Roser, Urtasun, ACCV 2010).",
       Effect::kRebuild},
      {"/matcher/sgbm/disp_min",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{1022, false},
       {},
       json(SgbmParams{}.disp_min),
       "Smallest disparity searched [px], below disp_max.",
       Effect::kRebuild},
      {"/matcher/sgbm/disp_max",
       ParameterType::kInteger,
       "px",
       Bound{1, false},
       Bound{1023, false},
       {},
       json(SgbmParams{}.disp_max),
       "Largest disparity searched [px], above disp_min; the searched range is rounded up to a "
       "multiple of 16.",
       Effect::kRebuild},
      {"/matcher/sgbm/block_size",
       ParameterType::kInteger,
       "px",
       Bound{1, false},
       Bound{31, false},
       {},
       json(SgbmParams{}.block_size),
       "Matched block size, odd [px].",
       Effect::kRebuild},
      {"/matcher/sgbm/three_way",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(SgbmParams{}.three_way),
       "Use MODE_SGBM_3WAY (parallel) instead of MODE_SGBM [on/off].",
       Effect::kRebuild},
      {"/matcher/sgbm/uniqueness_ratio",
       ParameterType::kInteger,
       "%",
       Bound{0, false},
       Bound{100, false},
       {},
       json(SgbmParams{}.uniqueness_ratio),
       "Margin by which the best cost must beat the second best [%].",
       Effect::kRebuild},
      {"/matcher/sgbm/speckle_window_size",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{100000, false},
       {},
       json(SgbmParams{}.speckle_window_size),
       "Largest connected speckle removed; 0 disables [px].",
       Effect::kRebuild},
      {"/matcher/sgbm/speckle_range",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{1023, false},
       {},
       json(SgbmParams{}.speckle_range),
       "Disparity variation within a connected component [px].",
       Effect::kRebuild},
      {"/matcher/sgbm/disp12_max_diff",
       ParameterType::kInteger,
       "px",
       Bound{-1, false},
       Bound{1023, false},
       {},
       json(SgbmParams{}.disp12_max_diff),
       "Left-right check tolerance; -1 disables the check [px].",
       Effect::kRebuild},
      {"/matcher/sgbm/subpixel",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(SgbmParams{}.subpixel),
       "Keep OpenCV's 1/16 px disparities (else rounded to whole pixels) [on/off].",
       Effect::kRebuild},
      {"/matcher/sgbm/threads",
       ParameterType::kInteger,
       "threads",
       Bound{1, false},
       Bound{64, false},
       {},
       json(SgbmParams{}.threads),
       "OpenCV threads while matching [threads].",
       Effect::kRebuild},
      {"/matcher/elas/preset",
       ParameterType::kEnum,
       "",
       std::nullopt,
       std::nullopt,
       {"robotics", "middlebury"},
       json("robotics"),
       "Starting values: robotics (default) or middlebury.",
       Effect::kRebuild},
      {"/matcher/elas/disp_min",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{1022, false},
       {},
       json(ElasParams::Robotics().disp_min),
       "Smallest disparity searched [px], below disp_max.",
       Effect::kRebuild},
      {"/matcher/elas/disp_max",
       ParameterType::kInteger,
       "px",
       Bound{1, false},
       Bound{1023, false},
       {},
       json(ElasParams::Robotics().disp_max),
       "Largest disparity searched [px], above disp_min.",
       Effect::kRebuild},
      {"/matcher/elas/support_threshold",
       ParameterType::kNumber,
       "",
       Bound{0.01, false},
       Bound{1, false},
       {},
       json(ElasParams::Robotics().support_threshold),
       "A support point is accepted when best < threshold · second best cost [ratio].",
       Effect::kRebuild},
      {"/matcher/elas/support_texture",
       ParameterType::kInteger,
       "grey levels",
       Bound{0, false},
       Bound{255, false},
       {},
       json(ElasParams::Robotics().support_texture),
       "Least descriptor texture of a support point [grey levels].",
       Effect::kRebuild},
      {"/matcher/elas/candidate_stepsize",
       ParameterType::kInteger,
       "px",
       Bound{1, false},
       Bound{64, false},
       {},
       json(ElasParams::Robotics().candidate_stepsize),
       "Step of the support-point lattice [px].",
       Effect::kRebuild},
      {"/matcher/elas/incon_window_size",
       ParameterType::kInteger,
       "lattice cells",
       Bound{1, false},
       Bound{64, false},
       {},
       json(ElasParams::Robotics().incon_window_size),
       "Neighbourhood of the support-point consistency check [lattice cells].",
       Effect::kRebuild},
      {"/matcher/elas/incon_threshold",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{255, false},
       {},
       json(ElasParams::Robotics().incon_threshold),
       "Disparity difference counted as agreeing in the consistency check [px].",
       Effect::kRebuild},
      {"/matcher/elas/incon_min_support",
       ParameterType::kInteger,
       "points",
       Bound{0, false},
       Bound{10000, false},
       {},
       json(ElasParams::Robotics().incon_min_support),
       "Agreeing neighbours needed to keep a support point [points].",
       Effect::kRebuild},
      {"/matcher/elas/add_corners",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(ElasParams::Robotics().add_corners),
       "Add the image corners as support points [on/off].",
       Effect::kRebuild},
      {"/matcher/elas/grid_size",
       ParameterType::kInteger,
       "px",
       Bound{1, false},
       Bound{1024, false},
       {},
       json(ElasParams::Robotics().grid_size),
       "Cell size of the disparity-candidate grid [px].",
       Effect::kRebuild},
      {"/matcher/elas/beta",
       ParameterType::kNumber,
       "",
       Bound{1e-06, false},
       Bound{10, false},
       {},
       json(ElasParams::Robotics().beta),
       "Weight of the prior: scale of the image likelihood [unitless].",
       Effect::kRebuild},
      {"/matcher/elas/gamma",
       ParameterType::kNumber,
       "",
       Bound{1e-06, false},
       Bound{1000, false},
       {},
       json(ElasParams::Robotics().gamma),
       "Prior: mixture of uniform and plane [unitless].",
       Effect::kRebuild},
      {"/matcher/elas/sigma",
       ParameterType::kNumber,
       "px",
       Bound{0.01, false},
       Bound{100, false},
       {},
       json(ElasParams::Robotics().sigma),
       "Prior: standard deviation around the support plane [px].",
       Effect::kRebuild},
      {"/matcher/elas/sradius",
       ParameterType::kNumber,
       "sigmas",
       Bound{0, false},
       Bound{100, false},
       {},
       json(ElasParams::Robotics().sradius),
       "Search radius around the support plane [sigmas].",
       Effect::kRebuild},
      {"/matcher/elas/match_texture",
       ParameterType::kInteger,
       "grey levels",
       Bound{0, false},
       Bound{255, false},
       {},
       json(ElasParams::Robotics().match_texture),
       "Least descriptor texture for dense matching [grey levels].",
       Effect::kRebuild},
      {"/matcher/elas/lr_threshold",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{255, false},
       {},
       json(ElasParams::Robotics().lr_threshold),
       "Left-right consistency tolerance [px].",
       Effect::kRebuild},
      {"/matcher/elas/speckle_sim_threshold",
       ParameterType::kNumber,
       "px",
       Bound{0, false},
       Bound{255, false},
       {},
       json(ElasParams::Robotics().speckle_sim_threshold),
       "Disparity difference within one speckle segment [px].",
       Effect::kRebuild},
      {"/matcher/elas/speckle_size",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{100000000, false},
       {},
       json(ElasParams::Robotics().speckle_size),
       "Segments smaller than this are removed [px].",
       Effect::kRebuild},
      {"/matcher/elas/ipol_gap_width",
       ParameterType::kInteger,
       "px",
       Bound{0, false},
       Bound{100000, false},
       {},
       json(ElasParams::Robotics().ipol_gap_width),
       "Gaps up to this width are interpolated [px].",
       Effect::kRebuild},
      {"/matcher/elas/filter_median",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(ElasParams::Robotics().filter_median),
       "7-tap separable median filter [on/off].",
       Effect::kRebuild},
      {"/matcher/elas/filter_adaptive_mean",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(ElasParams::Robotics().filter_adaptive_mean),
       "8-tap adaptive mean filter, weights max(0, 4 − |Δd|) [on/off].",
       Effect::kRebuild},
      {"/matcher/elas/postprocess_only_left",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(ElasParams::Robotics().postprocess_only_left),
       "Skip post-processing of the right disparity map [on/off].",
       Effect::kRebuild},
      {"/matcher/elas/subsampling",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(ElasParams::Robotics().subsampling),
       "Match every second row and column only, half-size output, each value shown over its 2x2 "
       "pixels [on/off].",
       Effect::kRebuild},
      {"/matcher/elas/subpixel",
       ParameterType::kBoolean,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(ElasParams::Robotics().subpixel),
       "Parabola refinement of each winning disparity [on/off].",
       Effect::kRebuild},
      {"/matcher/elas/threads",
       ParameterType::kInteger,
       "threads",
       Bound{1, false},
       Bound{64, false},
       {},
       json(ElasParams::Robotics().threads),
       "Worker threads; 1 is single-threaded [threads].",
       Effect::kRebuild},
      {"/overlay/min_distance_mm",
       ParameterType::kNumber,
       "mm",
       Bound{0, false},
       Bound{100000, true},
       {},
       json(OverlayOptions{}.min_distance_mm),
       "Distance shown red, and everything nearer [mm].",
       Effect::kLive},
      {"/overlay/max_distance_mm",
       ParameterType::kNumber,
       "mm",
       Bound{0, true},
       Bound{100000, false},
       {},
       json(OverlayOptions{}.max_distance_mm),
       "Distance shown blue, and everything farther [mm]; above min_distance_mm.",
       Effect::kLive},
      {"/overlay/alpha",
       ParameterType::kNumber,
       "",
       Bound{0, false},
       Bound{1, false},
       {},
       json(OverlayOptions{}.alpha),
       "Weight of the colour over the image [0 .. 1, unitless].",
       Effect::kLive},
      {"/overlay/colormap",
       ParameterType::kEnum,
       "",
       std::nullopt,
       std::nullopt,
       {"rainbow", "colour-blind-safe"},
       json("rainbow"),
       "Colour map, near to far: rainbow (red, yellow, green, cyan, blue) or colour-blind-safe "
       "(bright yellow near to dark blue far, lightness falling monotonically with distance: "
       "readable with any colour-vision deficiency and in grey); stops in shared/colormap.json.",
       Effect::kLive},
      {"/nearest_surface/closest_pixels",
       ParameterType::kInteger,
       "px",
       Bound{1, false},
       Bound{1000000, false},
       {},
       json(NearestSurfaceOptions{}.closest_pixels),
       "How many pixels a surface must cover to count [px]; the reading is the closest_pixels-th "
       "smallest distance.",
       Effect::kLive},
      {"/nearest_surface/min_points",
       ParameterType::kInteger,
       "points",
       Bound{1, false},
       Bound{10000000, false},
       {},
       json(NearestSurfaceOptions{}.min_points),
       "Fewest valid points for a reading; with fewer there is none [points].",
       Effect::kLive},
      {"/nearest_surface/alarm_distance_mm",
       ParameterType::kNumber,
       "mm",
       Bound{0, false},
       Bound{5000, false},
       {},
       json(NearestSurfaceOptions{}.alarm_distance_mm),
       "Proximity alarm threshold: the dashboard alarms while the nearest surface is closer than "
       "this [mm]; 0 = no alarm.",
       Effect::kLive},
      {"/staleness/stereo_limit_ms",
       ParameterType::kNumber,
       "ms",
       Bound{10, false},
       Bound{60000, false},
       {},
       json(StalenessOptions{}.stereo_limit_ms),
       "A stereo frame older than this is stale [ms].",
       Effect::kLive},
      {"/staleness/arm_limit_ms",
       ParameterType::kNumber,
       "ms",
       Bound{1, false},
       Bound{60000, false},
       {},
       json(StalenessOptions{}.arm_limit_ms),
       "The joint sample nearest a frame must be at most this far from it in time [ms].",
       Effect::kLive},
      {"/streams/overlay/jpeg_quality",
       ParameterType::kInteger,
       "",
       Bound{1, false},
       Bound{100, false},
       {},
       json(StreamOptions{}.overlay.jpeg_quality),
       "JPEG quality [1 .. 100].",
       Effect::kLive},
      {"/streams/overlay/max_fps",
       ParameterType::kNumber,
       "Hz",
       Bound{0.1, false},
       Bound{60, false},
       {},
       json(StreamOptions{}.overlay.max_fps),
       "Frames per second, at most [Hz].",
       Effect::kLive},
      {"/streams/left/jpeg_quality",
       ParameterType::kInteger,
       "",
       Bound{1, false},
       Bound{100, false},
       {},
       json(StreamOptions{}.left.jpeg_quality),
       "JPEG quality [1 .. 100].",
       Effect::kLive},
      {"/streams/left/max_fps",
       ParameterType::kNumber,
       "Hz",
       Bound{0.1, false},
       Bound{60, false},
       {},
       json(StreamOptions{}.left.max_fps),
       "Frames per second, at most [Hz].",
       Effect::kLive},
      {"/streams/right/jpeg_quality",
       ParameterType::kInteger,
       "",
       Bound{1, false},
       Bound{100, false},
       {},
       json(StreamOptions{}.right.jpeg_quality),
       "JPEG quality [1 .. 100].",
       Effect::kLive},
      {"/streams/right/max_fps",
       ParameterType::kNumber,
       "Hz",
       Bound{0.1, false},
       Bound{60, false},
       {},
       json(StreamOptions{}.right.max_fps),
       "Frames per second, at most [Hz].",
       Effect::kLive},
      {"/streams/distance/jpeg_quality",
       ParameterType::kInteger,
       "",
       Bound{1, false},
       Bound{100, false},
       {},
       json(StreamOptions{}.distance.jpeg_quality),
       "JPEG quality [1 .. 100].",
       Effect::kLive},
      {"/streams/distance/max_fps",
       ParameterType::kNumber,
       "Hz",
       Bound{0.1, false},
       Bound{60, false},
       {},
       json(StreamOptions{}.distance.max_fps),
       "Frames per second, at most [Hz].",
       Effect::kLive},
      {"/streams/cloud_max_fps",
       ParameterType::kNumber,
       "Hz",
       Bound{0.1, false},
       Bound{30, false},
       {},
       json(StreamOptions{}.cloud_max_fps),
       "Full-density point-cloud messages per second, at most [Hz].",
       Effect::kLive},
      {"/streams/telemetry_max_hz",
       ParameterType::kNumber,
       "Hz",
       Bound{0.1, false},
       Bound{100, false},
       {},
       json(StreamOptions{}.telemetry_max_hz),
       "Telemetry frame messages per second, at most [Hz].",
       Effect::kLive},
      {"/server/bind",
       ParameterType::kString,
       "",
       std::nullopt,
       std::nullopt,
       {},
       json(ServerEndpoint{}.bind),
       "Address to listen on, e.g. 0.0.0.0 (all interfaces) or 127.0.0.1 [IPv4/IPv6 address or "
       "host name].",
       Effect::kRestart},
      {"/server/port",
       ParameterType::kInteger,
       "",
       Bound{0, false},
       Bound{65535, false},
       {},
       json(ServerEndpoint{}.port),
       "TCP port; 0 picks a free one (tests) [port number].",
       Effect::kRestart},

  };
}

constexpr OrderRule kOrderRules[] = {
    {"/overlay/min_distance_mm", "/overlay/max_distance_mm"},
    {"/matcher/sgbm/disp_min", "/matcher/sgbm/disp_max"},
    {"/matcher/elas/disp_min", "/matcher/elas/disp_max"},
};

constexpr OddRule kOddRules[] = {
    {"/matcher/sgbm/block_size"},
};

bool Touched(const std::vector<std::string>& touched, std::string_view path) {
  return std::find(touched.begin(), touched.end(), path) != touched.end();
}

std::string NumberText(const json& value) { return value.dump(); }

// Replaces a {"$ref": ...} node by the schema it names, its sibling keywords kept (a sibling
// description wins over the referenced one).
void InlineReference(json& node, const json& document) {
  while (node.is_object() && node.contains("$ref")) {
    const std::string reference = node.at("$ref").get<std::string>();  // "#/$defs/..."
    json resolved = document.at(json::json_pointer(reference.substr(1)));
    for (auto keyword = node.begin(); keyword != node.end(); ++keyword) {
      if (keyword.key() != "$ref") resolved[keyword.key()] = keyword.value();
    }
    node = std::move(resolved);
  }
}

bool HoldsParameters(const std::string& pointer, const json& document) {
  const std::string prefix = pointer + "/";
  for (const Parameter* parameter : ParametersOf(document)) {
    if (parameter->path.substr(0, prefix.size()) == prefix) return true;
  }
  return false;
}

// Writes a discriminated union ("oneOf" + "discriminator") out as the one branch that `value`'s
// tag selects: that branch's schema, $ref followed, with the union's other keywords beside it
// (its description wins, as a sibling of a $ref does). The browser's widget generator then
// sees a plain object schema. A value without a tag the union knows leaves nothing to choose:
// the union becomes a read-only object without properties.
void SelectBranch(json& node, const json* value, const json& schema_document) {
  if (!node.is_object() || !node.contains("discriminator")) return;
  const std::string tag_name = node.at("discriminator").at("propertyName").get<std::string>();
  const json* tag = value != nullptr && value->is_object() && value->contains(tag_name)
                        ? &value->at(tag_name)
                        : nullptr;
  json selected = {{"type", "object"}, {"readOnly", true}};
  for (const json& branch : node.at("oneOf")) {
    json candidate = branch;
    InlineReference(candidate, schema_document);
    if (tag != nullptr && candidate.at("properties").at(tag_name).at("const") == *tag) {
      selected = std::move(candidate);
      break;
    }
  }
  for (auto keyword = node.begin(); keyword != node.end(); ++keyword) {
    if (keyword.key() != "oneOf" && keyword.key() != "discriminator") {
      selected[keyword.key()] = keyword.value();
    }
  }
  node = std::move(selected);
}

// `value`: what `running_document` holds at `pointer` (nullptr when nothing).
void Annotate(json& node, const std::string& pointer, const json* value, const json& document,
              const json& running_document) {
  InlineReference(node, document);
  if (!node.contains("properties")) return;
  for (auto property = node["properties"].begin(); property != node["properties"].end();
       ++property) {
    const std::string child_pointer = JsonPointerAppend(pointer, property.key());
    json& child = property.value();
    const json* child_value =
        value != nullptr && value->is_object() && value->contains(property.key())
            ? &value->at(property.key())
            : nullptr;
    SelectBranch(child, child_value, document);
    if (const Parameter* parameter = FindParameter(child_pointer, running_document)) {
      child["x-effect"] = Name(parameter->effect);
      if (!parameter->unit.empty()) child["x-unit"] = parameter->unit;
    } else if (HoldsParameters(child_pointer, running_document) &&
               !child.value("readOnly", false)) {
      Annotate(child, child_pointer, child_value, document, running_document);
    } else {
      child["readOnly"] = true;
    }
  }
}

}  // namespace

std::string_view Name(Effect effect) {
  switch (effect) {
    case Effect::kLive:
      return "live";
    case Effect::kRebuild:
      return "rebuild";
    case Effect::kRestart:
      return "restart";
  }
  std::abort();
}

std::string_view SchemaTypeName(ParameterType type) {
  switch (type) {
    case ParameterType::kNumber:
      return "number";
    case ParameterType::kInteger:
      return "integer";
    case ParameterType::kBoolean:
      return "boolean";
    case ParameterType::kString:
    case ParameterType::kEnum:
      return "string";
  }
  std::abort();
}

std::span<const Parameter> Parameters() {
  static const std::vector<Parameter> parameters = MakeParameters();
  return parameters;
}

bool AppliesTo(const Parameter& parameter, const json& document) {
  if (parameter.branch.empty()) return true;
  // The union is the path's first member: "/source/fps" -> /source/type.
  const size_t end = parameter.path.find('/', 1);
  const json::json_pointer tag{std::string(parameter.path.substr(0, end)) + "/type"};
  return document.contains(tag) && document.at(tag).is_string() &&
         document.at(tag).get<std::string>() == parameter.branch;
}

std::vector<const Parameter*> ParametersOf(const json& document) {
  std::vector<const Parameter*> parameters;
  for (const Parameter& parameter : Parameters()) {
    if (AppliesTo(parameter, document)) parameters.push_back(&parameter);
  }
  return parameters;
}

const Parameter* FindParameter(std::string_view path, const json& document) {
  for (const Parameter& parameter : Parameters()) {
    if (parameter.path == path && AppliesTo(parameter, document)) return &parameter;
  }
  return nullptr;
}

std::span<const OrderRule> OrderRules() { return kOrderRules; }
std::span<const OddRule> OddRules() { return kOddRules; }

std::vector<RuleViolation> CheckRules(const json& document,
                                      const std::vector<std::string>& touched) {
  std::vector<RuleViolation> violations;
  const auto number_at = [&](std::string_view path) -> const json* {
    const json::json_pointer pointer{std::string(path)};
    if (!document.contains(pointer)) return nullptr;
    const json& value = document.at(pointer);
    return value.is_number() ? &value : nullptr;
  };
  for (const OrderRule& rule : kOrderRules) {
    const json* lower = number_at(rule.lower_path);
    const json* upper = number_at(rule.upper_path);
    if (lower == nullptr || upper == nullptr) continue;
    if (lower->get<double>() < upper->get<double>()) continue;
    if (Touched(touched, rule.lower_path) && !Touched(touched, rule.upper_path)) {
      violations.push_back({std::string(rule.lower_path),
                            "below " + std::string(rule.upper_path) + " = " + NumberText(*upper)});
    } else {
      violations.push_back({std::string(rule.upper_path),
                            "above " + std::string(rule.lower_path) + " = " + NumberText(*lower)});
    }
  }
  for (const OddRule& rule : kOddRules) {
    const json* value = number_at(rule.path);
    if (value == nullptr) continue;
    const double number = value->get<double>();
    if (std::fmod(std::abs(number), 2.0) != 1.0) {
      violations.push_back({std::string(rule.path), "an odd number"});
    }
  }
  return violations;
}

json ParamsSchema(const json& running_document) {
  const json& config_schema = ConfigSchema().document();
  json schema = config_schema;
  schema["$id"] = "urn:rovdepth:params.schema.json";
  schema["title"] = "rovdepth parameters";
  schema["description"] =
      "GET /api/v1/params: the effective configuration, shaped like the config file "
      "(shared/config.schema.json), the arm written inline. PATCH changes the parameters that "
      "carry x-effect (live: from the next frame; rebuild: once the component is rebuilt, at a "
      "frame boundary; restart: saved, used from the next start); readOnly parts cannot be "
      "changed here. x-unit: the unit of a value. source and joints are written as the kind "
      "the running configuration uses (its \"type\").";
  Annotate(schema, "", &running_document, config_schema, running_document);
  return schema;
}

}  // namespace rovdepth::config
