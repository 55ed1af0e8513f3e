#include "config/rovdepth_config.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cassert>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <iomanip>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <type_traits>
#include <variant>

#include "base/log.h"
#include "camera/model_conversion.h"
#include "geometry/camera_chain.h"

namespace rovdepth::config {

// shared/config.schema.json, embedded by CMake (config_schema_text.cpp.in).
const char* ConfigSchemaText();

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr double kRadPerDeg = std::numbers::pi / 180;
// Degrees written back are rounded to 1e-9 deg, so that 90 deg -> rad -> deg prints as 90
// (dividing by the exactly representable 1e9 gives the nearest double to the rounded value).
constexpr double kDegreeSteps = 1e9;

double Radians(double degrees) { return degrees * kRadPerDeg; }
double Degrees(double radians) {
  return std::round(radians / kRadPerDeg * kDegreeSteps) / kDegreeSteps;
}

// ---------------------------------------------------------------------------------------------
// The one place where JSON keys meet struct fields. Each table lists every field of its struct;
// a compile-time count makes a field added to a header (and not bound here) fail the build.

// A JointVector field is radians inside and written as degrees (its key ends in "_deg").
template <class Options>
using Member = std::variant<double Options::*, int Options::*, uint32_t Options::*, bool Options::*,
                            std::string Options::*, geometry::JointVector Options::*>;

template <class Options>
struct Field {
  const char* key;
  Member<Options> member;
};

// Converts to anything; only ever used unevaluated, to count an aggregate's fields. Defined (never
// called) because clang counts a use inside std::optional's constructor as one that needs a body.
struct AnyMember {
  template <class T>
  [[noreturn]] operator T() const {  // NOLINT: implicit on purpose
    std::terminate();
  }
};

template <class Aggregate, class... Members>
consteval size_t FieldCount() {
  if constexpr (requires { Aggregate{Members{}..., AnyMember{}}; }) {
    return FieldCount<Aggregate, Members..., AnyMember>();
  } else {
    return sizeof...(Members);
  }
}

template <class Options, size_t N>
consteval bool BindsEveryField(const std::array<Field<Options>, N>&) {
  return N == FieldCount<Options>();
}

using sources::SimulatedArmOptions;
using sources::SyntheticDiveOptions;
using stereo::ElasParams;
using stereo::SgbmParams;
using Intrinsics = camera::CameraIntrinsics;
using depth::NearestSurfaceOptions;
using depth::OverlayOptions;
using pipeline::StalenessOptions;

constexpr std::array<Field<SyntheticDiveOptions>, 11> kSyntheticDiveFields = {{
    {"fps", &SyntheticDiveOptions::fps},
    {"seed", &SyntheticDiveOptions::seed},
    {"noise_sigma_dn", &SyntheticDiveOptions::noise_sigma_dn},
    {"haze", &SyntheticDiveOptions::haze},
    {"marine_snow", &SyntheticDiveOptions::marine_snow},
    {"approach_clearance_mm", &SyntheticDiveOptions::approach_clearance_mm},
    {"max_range_mm", &SyntheticDiveOptions::max_range_mm},
    {"texture_samples_per_axis", &SyntheticDiveOptions::texture_samples_per_axis},
    {"render_threads", &SyntheticDiveOptions::render_threads},
    {"marine_snow_specks", &SyntheticDiveOptions::marine_snow_specks},
    {"vignetting", &SyntheticDiveOptions::vignetting},
}};
static_assert(
    BindsEveryField(kSyntheticDiveFields),
    "SyntheticDiveOptions changed: bind every field here and in shared/config.schema.json");

// source.type gige; "trigger" (an enum) is read and written beside the table.
using sources::GigeOptions;
constexpr std::array<Field<GigeOptions>, 14> kGigeFields = {{
    {"left_camera", &GigeOptions::left_camera},
    {"right_camera", &GigeOptions::right_camera},
    {"pixel_format", &GigeOptions::pixel_format},
    {"width_px", &GigeOptions::width_px},
    {"height_px", &GigeOptions::height_px},
    {"offset_x_px", &GigeOptions::offset_x_px},
    {"offset_y_px", &GigeOptions::offset_y_px},
    {"exposure_us", &GigeOptions::exposure_us},
    {"gain", &GigeOptions::gain},
    {"fps", &GigeOptions::fps},
    {"trigger_line", &GigeOptions::trigger_line},
    {"pairing_tolerance_ms", &GigeOptions::pairing_tolerance_ms},
    {"frame_timeout_ms", &GigeOptions::frame_timeout_ms},
    {"reconnect_interval_ms", &GigeOptions::reconnect_interval_ms},
}};
static_assert(kGigeFields.size() + 1 == FieldCount<GigeOptions>(),
              "GigeOptions changed: bind every field here and in shared/config.schema.json");

constexpr std::array<Field<SimulatedArmOptions>, 7> kSimulatedArmFields = {{
    {"rate_hz", &SimulatedArmOptions::rate_hz},
    {"encoder_bits", &SimulatedArmOptions::encoder_bits},
    {"period_s", &SimulatedArmOptions::period_s},
    {"approach_q_deg", &SimulatedArmOptions::approach_q_rad},
    {"retracted_q_deg", &SimulatedArmOptions::retracted_q_rad},
    {"sway_amplitude_deg", &SimulatedArmOptions::sway_amplitude_rad},
    {"sway_cycles_per_period", &SimulatedArmOptions::sway_cycles_per_period},
}};
static_assert(
    BindsEveryField(kSimulatedArmFields),
    "SimulatedArmOptions changed: bind every field here and in shared/config.schema.json");

constexpr std::array<Field<SgbmParams>, 10> kSgbmFields = {{
    {"disp_min", &SgbmParams::disp_min},
    {"disp_max", &SgbmParams::disp_max},
    {"block_size", &SgbmParams::block_size},
    {"three_way", &SgbmParams::three_way},
    {"uniqueness_ratio", &SgbmParams::uniqueness_ratio},
    {"speckle_window_size", &SgbmParams::speckle_window_size},
    {"speckle_range", &SgbmParams::speckle_range},
    {"disp12_max_diff", &SgbmParams::disp12_max_diff},
    {"subpixel", &SgbmParams::subpixel},
    {"threads", &SgbmParams::threads},
}};
static_assert(BindsEveryField(kSgbmFields),
              "SgbmParams changed: bind every field here and in shared/config.schema.json");

constexpr std::array<Field<ElasParams>, 25> kElasFields = {{
    {"disp_min", &ElasParams::disp_min},
    {"disp_max", &ElasParams::disp_max},
    {"support_threshold", &ElasParams::support_threshold},
    {"support_texture", &ElasParams::support_texture},
    {"candidate_stepsize", &ElasParams::candidate_stepsize},
    {"incon_window_size", &ElasParams::incon_window_size},
    {"incon_threshold", &ElasParams::incon_threshold},
    {"incon_min_support", &ElasParams::incon_min_support},
    {"add_corners", &ElasParams::add_corners},
    {"grid_size", &ElasParams::grid_size},
    {"beta", &ElasParams::beta},
    {"gamma", &ElasParams::gamma},
    {"sigma", &ElasParams::sigma},
    {"sradius", &ElasParams::sradius},
    {"match_texture", &ElasParams::match_texture},
    {"lr_threshold", &ElasParams::lr_threshold},
    {"speckle_sim_threshold", &ElasParams::speckle_sim_threshold},
    {"speckle_size", &ElasParams::speckle_size},
    {"ipol_gap_width", &ElasParams::ipol_gap_width},
    {"filter_median", &ElasParams::filter_median},
    {"filter_adaptive_mean", &ElasParams::filter_adaptive_mean},
    {"postprocess_only_left", &ElasParams::postprocess_only_left},
    {"subsampling", &ElasParams::subsampling},
    {"subpixel", &ElasParams::subpixel},
    {"threads", &ElasParams::threads},
}};
static_assert(BindsEveryField(kElasFields),
              "ElasParams changed: bind every field here and in shared/config.schema.json");

// colormap, an enum, is bound by name beside the table.
constexpr std::array<Field<OverlayOptions>, 3> kOverlayFields = {{
    {"min_distance_mm", &OverlayOptions::min_distance_mm},
    {"max_distance_mm", &OverlayOptions::max_distance_mm},
    {"alpha", &OverlayOptions::alpha},
}};
static_assert(kOverlayFields.size() + 1 == FieldCount<OverlayOptions>(),
              "OverlayOptions changed: bind every field here and in shared/config.schema.json");

constexpr std::array<Field<camera::RectificationOptions>, 1> kRectificationFields = {{
    {"alpha", &camera::RectificationOptions::alpha},
}};
static_assert(BindsEveryField(kRectificationFields),
              "RectificationOptions changed: bind every field here and in "
              "shared/config.schema.json");

constexpr std::array<Field<pipeline::VideoStreamOptions>, 2> kVideoStreamFields = {{
    {"jpeg_quality", &pipeline::VideoStreamOptions::jpeg_quality},
    {"max_fps", &pipeline::VideoStreamOptions::max_fps},
}};
static_assert(BindsEveryField(kVideoStreamFields),
              "VideoStreamOptions changed: bind every field here and in shared/config.schema.json");

// The four videos are bound by name beside the table (VideoStreams below).
constexpr std::array<Field<pipeline::StreamOptions>, 2> kStreamRateFields = {{
    {"cloud_max_fps", &pipeline::StreamOptions::cloud_max_fps},
    {"telemetry_max_hz", &pipeline::StreamOptions::telemetry_max_hz},
}};
static_assert(kStreamRateFields.size() + 4 == FieldCount<pipeline::StreamOptions>(),
              "StreamOptions changed: bind every field here and in shared/config.schema.json");

std::array<std::pair<const char*, pipeline::VideoStreamOptions*>, 4> VideoStreams(
    pipeline::StreamOptions& streams) {
  return {{{"overlay", &streams.overlay},
           {"left", &streams.left},
           {"right", &streams.right},
           {"distance", &streams.distance}}};
}

constexpr std::array<Field<NearestSurfaceOptions>, 3> kNearestSurfaceFields = {{
    {"closest_pixels", &NearestSurfaceOptions::closest_pixels},
    {"min_points", &NearestSurfaceOptions::min_points},
    {"alarm_distance_mm", &NearestSurfaceOptions::alarm_distance_mm},
}};
static_assert(BindsEveryField(kNearestSurfaceFields),
              "NearestSurfaceOptions changed: bind every field here and in "
              "shared/config.schema.json");

constexpr std::array<Field<StalenessOptions>, 2> kStalenessFields = {{
    {"stereo_limit_ms", &StalenessOptions::stereo_limit_ms},
    {"arm_limit_ms", &StalenessOptions::arm_limit_ms},
}};
static_assert(BindsEveryField(kStalenessFields),
              "StalenessOptions changed: bind every field here and in shared/config.schema.json");

constexpr std::array<Field<Intrinsics>, 10> kIntrinsicsFields = {{
    {"fx_px", &Intrinsics::fx_px},
    {"fy_px", &Intrinsics::fy_px},
    {"cx_px", &Intrinsics::cx_px},
    {"cy_px", &Intrinsics::cy_px},
    {"skew", &Intrinsics::skew},
    {"k1", &Intrinsics::k1},
    {"k2", &Intrinsics::k2},
    {"p1", &Intrinsics::p1},
    {"p2", &Intrinsics::p2},
    {"k3", &Intrinsics::k3},
}};
// `photogrammetric`, the model in force when a camera is given as "model": "photogrammetric",
// is bound beside the table (ReadCamera, WriteCamera).
static_assert(kIntrinsicsFields.size() + 1 == FieldCount<Intrinsics>(),
              "CameraIntrinsics changed: bind every field here and in shared/config.schema.json");

using camera::PhotogrammetricModel;
constexpr std::array<Field<PhotogrammetricModel>, 10> kPhotogrammetricFields = {{
    {"principal_distance_px", &PhotogrammetricModel::principal_distance_px},
    {"x0_px", &PhotogrammetricModel::x0_px},
    {"y0_px", &PhotogrammetricModel::y0_px},
    {"k1", &PhotogrammetricModel::k1},
    {"k2", &PhotogrammetricModel::k2},
    {"k3", &PhotogrammetricModel::k3},
    {"p1", &PhotogrammetricModel::p1},
    {"p2", &PhotogrammetricModel::p2},
    {"b1", &PhotogrammetricModel::b1},
    {"b2", &PhotogrammetricModel::b2},
}};
static_assert(BindsEveryField(kPhotogrammetricFields),
              "PhotogrammetricModel changed: bind every field here and in "
              "shared/config.schema.json");

// Copies the fields present in `section` into `options` (absent ones keep their defaults).
// `extra_keys` are the section's keys that are not fields ("type", "preset", "status").
// Precondition: `section` passed the schema, so types and ranges are right.
template <class Options, size_t N>
void ReadFields(const json& section, const std::array<Field<Options>, N>& fields,
                std::initializer_list<std::string_view> extra_keys, Options& options) {
  for (auto entry = section.begin(); entry != section.end(); ++entry) {
    const std::string& key = entry.key();
    bool known = false;
    for (std::string_view extra : extra_keys) known = known || key == extra;
    for (const Field<Options>& field : fields) {
      if (key != field.key) continue;
      known = true;
      std::visit(
          [&](auto member) {
            using T = std::remove_cvref_t<decltype(options.*member)>;
            if constexpr (std::is_same_v<T, geometry::JointVector>) {
              for (size_t i = 0; i < (options.*member).size(); ++i) {
                (options.*member)[i] = Radians(entry->at(i).template get<double>());
              }
            } else {
              options.*member = entry->template get<T>();
            }
          },
          field.member);
    }
    // The schema allowed a key that no table binds: the schema and this file disagree.
    assert(known && "a schema property is not bound in rovdepth_config.cpp");
    (void)known;
  }
}

template <class Options, size_t N>
json WriteFields(const std::array<Field<Options>, N>& fields, const Options& options) {
  json section = json::object();
  for (const Field<Options>& field : fields) {
    std::visit(
        [&](auto member) {
          using T = std::remove_cvref_t<decltype(options.*member)>;
          if constexpr (std::is_same_v<T, geometry::JointVector>) {
            json degrees = json::array();
            for (double radians : options.*member) degrees.push_back(Degrees(radians));
            section[field.key] = degrees;
          } else {
            section[field.key] = options.*member;
          }
        },
        field.member);
  }
  return section;
}

// ---------------------------------------------------------------------------------------------
// Reading files.

// Thrown inside this file only, caught by ConfigFromJson/LoadConfig: the one message to return.
struct Refusal {
  std::string message;
};

std::string PathText(const fs::path& path) { return path.string(); }

std::optional<std::string> ReadText(const fs::path& file, std::string& text) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::strerror(errno);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return "read error";
  text = buffer.str();
  return std::nullopt;
}

// Parses JSON, refusing what nlohmann would silently accept: a key given twice in one object
// (the last one would win, and an edit to the first would seem to do nothing).
json ParseJson(const std::string& text, const fs::path& file) {
  struct Container {
    bool is_array = false;
    std::set<std::string> keys;
    std::string current_key;
    size_t element_count = 0;
  };
  std::vector<Container> open;
  std::optional<std::string> duplicate_path;
  const auto container_path = [&] {
    std::string path;
    for (size_t i = 0; i + 1 < open.size(); ++i) {
      path = open[i].is_array ? path + "/" + std::to_string(open[i].element_count - 1)
                              : JsonPointerAppend(path, open[i].current_key);
    }
    return path;
  };
  const json::parser_callback_t track = [&](int, json::parse_event_t event, json& parsed) {
    using Event = json::parse_event_t;
    const bool starts_element =
        event == Event::object_start || event == Event::array_start || event == Event::value;
    if (starts_element && !open.empty() && open.back().is_array) ++open.back().element_count;
    if (event == Event::object_start || event == Event::array_start) {
      open.push_back(Container{event == Event::array_start, {}, {}, 0});
    } else if (event == Event::object_end || event == Event::array_end) {
      open.pop_back();
    } else if (event == Event::key) {
      const std::string key = parsed.get<std::string>();
      if (!open.back().keys.insert(key).second && !duplicate_path) {
        duplicate_path = JsonPointerAppend(container_path(), key);
      }
      open.back().current_key = key;
    }
    return true;
  };
  // what() is "[json.exception.parse_error.101] parse error at line L, column C: ...".
  const auto without_id = [](const json::exception& error) {
    std::string message = error.what();
    if (const size_t end_of_id = message.find("] "); end_of_id != std::string::npos) {
      message = message.substr(end_of_id + 2);
    }
    return message;
  };
  json document;
  try {
    document = json::parse(text, track);
  } catch (const json::parse_error& error) {
    throw Refusal{PathText(file) + ": malformed JSON (byte " + std::to_string(error.byte) +
                  "): " + without_id(error)};
  } catch (const json::out_of_range& error) {
    // A number beyond double's range (1e400) is out_of_range.406, not a parse error.
    throw Refusal{PathText(file) + ": malformed JSON: " + without_id(error)};
  }
  if (duplicate_path) {
    throw Refusal{PathText(file) + ": " + *duplicate_path +
                  " is given twice: expected each key once per object"};
  }
  return document;
}

// `where` prefixes every message: the file (and for an arm file, whose arm it is).
void Validate(const json& document, const char* schema_pointer, const std::string& where) {
  const std::vector<SchemaViolation> violations = ConfigSchema().Validate(document, schema_pointer);
  if (!violations.empty()) throw Refusal{where + ": " + violations.front().ToString()};
}

void CollectStatuses(const json& node, const std::string& pointer,
                     std::map<std::string, std::string>& statuses) {
  if (node.is_object()) {
    if (const auto status = node.find("status"); status != node.end() && status->is_string()) {
      statuses[pointer] = status->get<std::string>();
    }
    for (auto child = node.begin(); child != node.end(); ++child) {
      CollectStatuses(*child, JsonPointerAppend(pointer, child.key()), statuses);
    }
  } else if (node.is_array()) {
    for (size_t i = 0; i < node.size(); ++i) {
      CollectStatuses(node[i], pointer + "/" + std::to_string(i), statuses);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Binding the validated documents.

std::string FormatNumber(double value, int significant_digits = 6) {
  std::ostringstream text;
  text << std::setprecision(significant_digits) << value;
  return text.str();
}

// A transform object {"rotation", "translation_mm"}, checked as rigid. `name` is its JSON path
// in its file, `where` the file, both used in messages.
geometry::RigidTransform ReadTransform(const json& node, const std::string& name,
                                       const std::string& where, std::vector<std::string>& notes) {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  for (int row = 0; row < 3; ++row) {
    for (int column = 0; column < 3; ++column) {
      matrix(row, column) = node.at("rotation").at(row).at(column).get<double>();
    }
    matrix(row, 3) = node.at("translation_mm").at(row).get<double>();
  }
  const geometry::MeasuredTransform measured = geometry::AcceptMeasuredTransform(name, matrix);
  if (!measured.error.empty()) throw Refusal{where + ": " + measured.error};
  if (measured.reorthonormalized) {
    const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
    const double orthogonality =
        (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    notes.push_back("re-orthonormalised " + name + " of " + where + " (det " +
                    FormatNumber(rotation.determinant()) + ", max |RᵀR−I| " +
                    FormatNumber(orthogonality, 2) + ", largest entry change " +
                    FormatNumber(measured.max_rotation_change, 2) +
                    "): rigid only to its printed decimals");
  }
  return *measured.transform;
}

json WriteTransform(const geometry::RigidTransform& transform) {
  json rotation = json::array();
  for (int row = 0; row < 3; ++row) {
    rotation.push_back(
        {transform.rotation()(row, 0), transform.rotation()(row, 1), transform.rotation()(row, 2)});
  }
  const Eigen::Vector3d& t = transform.translation_mm();
  return {{"rotation", rotation}, {"translation_mm", {t.x(), t.y(), t.z()}}};
}

// `arm_document` passed the arm schema. `prefix` is its JSON path in its file ("" for an arm
// file, "/arm" inline) and `where` the file, for messages.
ArmConfig ReadArm(const json& arm_document, const std::string& prefix, const std::string& where,
                  std::vector<std::string>& notes) {
  ArmConfig arm;
  arm.name = arm_document.at("name").get<std::string>();
  geometry::ArmParameters& p = arm.parameters;
  const json& dh = arm_document.at("dh");
  for (size_t i = 0; i < p.dh.size(); ++i) {
    p.dh[i].theta_offset_rad = Radians(dh[i].at("theta_offset_deg").get<double>());
    p.dh[i].d_mm = dh[i].at("d_mm").get<double>();
    p.dh[i].a_mm = dh[i].at("a_mm").get<double>();
    p.dh[i].alpha_rad = Radians(dh[i].at("alpha_deg").get<double>());
  }
  const json& limits = arm_document.at("joint_limits");
  for (size_t i = 0; i < p.limits.size(); ++i) {
    const double min_deg = limits[i].at("min_deg").get<double>();
    const double max_deg = limits[i].at("max_deg").get<double>();
    if (!(min_deg <= max_deg)) {
      throw Refusal{where + ": " + prefix + "/joint_limits/" + std::to_string(i) +
                    "/min_deg = " + FormatNumber(min_deg) +
                    ": expected at most max_deg = " + FormatNumber(max_deg)};
    }
    p.limits[i] = {Radians(min_deg), Radians(max_deg)};
  }
  const json& four_bar = arm_document.at("four_bar");
  p.four_bar.b_mm = four_bar.at("b_mm").get<double>();
  p.four_bar.delta_rad = Radians(four_bar.at("delta_deg").get<double>());
  p.four_bar.c_mm = four_bar.at("c_mm").get<double>();
  p.four_bar.phi_rad = Radians(four_bar.at("phi_deg").get<double>());
  p.tool.d_e_mm = arm_document.at("tool").at("d_e_mm").get<double>();
  p.tool.a_e_mm = arm_document.at("tool").at("a_e_mm").get<double>();
  if (auto why = p.Check()) throw Refusal{where + ": " + prefix + ": arm parameters: " + *why};
  arm.base_from_housing = ReadTransform(arm_document.at("base_from_housing"),
                                        prefix + "/base_from_housing", where, notes);
  return arm;
}

json WriteArm(const ArmConfig& arm) {
  const geometry::ArmParameters& p = arm.parameters;
  json dh = json::array();
  for (const geometry::DhLink& link : p.dh) {
    dh.push_back({{"theta_offset_deg", Degrees(link.theta_offset_rad)},
                  {"d_mm", link.d_mm},
                  {"a_mm", link.a_mm},
                  {"alpha_deg", Degrees(link.alpha_rad)}});
  }
  json limits = json::array();
  for (const geometry::JointLimit& limit : p.limits) {
    limits.push_back({{"min_deg", Degrees(limit.min_rad)}, {"max_deg", Degrees(limit.max_rad)}});
  }
  return {{"name", arm.name},
          {"dh", dh},
          {"joint_limits", limits},
          {"four_bar",
           {{"b_mm", p.four_bar.b_mm},
            {"delta_deg", Degrees(p.four_bar.delta_rad)},
            {"c_mm", p.four_bar.c_mm},
            {"phi_deg", Degrees(p.four_bar.phi_rad)}}},
          {"tool", {{"d_e_mm", p.tool.d_e_mm}, {"a_e_mm", p.tool.a_e_mm}}},
          {"base_from_housing", WriteTransform(arm.base_from_housing)}};
}

// Image sides the rig accepts [px] (shared/config.schema.json says the same).
constexpr int kMinImageSidePx = 16;
constexpr int kMaxImageSidePx = 16384;

// A principal point must lie inside the image (the schema bounds it by the largest image only).
void RequirePrincipalPointInside(double u_px, double v_px, const std::string& path,
                                 const char* u_key, const char* v_key, cv::Size image,
                                 const std::string& where) {
  for (const auto& [key, value, side] :
       {std::tuple{u_key, u_px, image.width}, std::tuple{v_key, v_px, image.height}}) {
    if (!(value < side)) {
      throw Refusal{where + ": " + path + "/" + key + " = " + FormatNumber(value) +
                    ": expected a principal point inside the image, 0 .. " + std::to_string(side) +
                    " px"};
    }
  }
}

// Below this share of the image inside a photogrammetric model's image circle, the model folds
// over within the image: not a lens anyone calibrated (a K's sign or unit mistaken, most likely).
constexpr double kMinInsideCircleFraction = 0.9;

// One camera of the rig in either model ($defs/intrinsics). A photogrammetric camera keeps its
// model in force and gets its nearest OpenCV equivalent in the OpenCV fields.
camera::CameraIntrinsics ReadCamera(const json& camera_json, const std::string& path,
                                    cv::Size image, const std::string& where,
                                    std::vector<std::string>& notes) {
  camera::CameraIntrinsics camera;
  if (camera_json.value("model", std::string("opencv")) != "photogrammetric") {
    ReadFields(camera_json, kIntrinsicsFields, {"model"}, camera);
    RequirePrincipalPointInside(camera.cx_px, camera.cy_px, path, "cx_px", "cy_px", image, where);
    return camera;
  }
  PhotogrammetricModel model;
  ReadFields(camera_json, kPhotogrammetricFields, {"model"}, model);
  if (auto why = model.Check()) throw Refusal{where + ": " + path + ": " + *why};
  RequirePrincipalPointInside(model.x0_px, model.y0_px, path, "x0_px", "y0_px", image, where);
  camera::ConversionReport report;
  camera = camera::OpenCvFromPhotogrammetric(model, image, &report);
  camera.photogrammetric = model;
  if (!(report.inside_circle_fraction >= kMinInsideCircleFraction)) {
    throw Refusal{where + ": " + path + ": the photogrammetric model folds over inside the " +
                  "image: only " + FormatNumber(100 * report.inside_circle_fraction, 3) +
                  " % of it is inside the lens's image circle, expected at least " +
                  FormatNumber(100 * kMinInsideCircleFraction, 3) +
                  " % (K1..K3 are for coordinates divided by the principal distance, and "
                  "correct measured to ideal: a lens with barrel distortion has K1 > 0)"};
  }
  notes.push_back(path + ": photogrammetric model; its nearest OpenCV equivalent, used only to " +
                  "choose the rectified cameras, differs by " + FormatNumber(report.max_px, 3) +
                  " px at most, " + FormatNumber(report.rms_px, 3) + " px RMS (" + report.lost +
                  ")");
  return camera;
}

json WriteCamera(const camera::CameraIntrinsics& camera) {
  if (!camera.photogrammetric) return WriteFields(kIntrinsicsFields, camera);
  json section = WriteFields(kPhotogrammetricFields, *camera.photogrammetric);
  section["model"] = "photogrammetric";
  return section;
}

camera::StereoRig ReadRig(const json& rig_json, const std::string& where,
                          std::vector<std::string>& notes) {
  camera::StereoRig rig;
  rig.image_size =
      cv::Size(rig_json.at("image_width_px").get<int>(), rig_json.at("image_height_px").get<int>());
  for (const auto& [key, pixels] : {std::pair{"image_width_px", rig.image_size.width},
                                    {"image_height_px", rig.image_size.height}}) {
    if (pixels < kMinImageSidePx || pixels > kMaxImageSidePx) {
      throw Refusal{where + ": /rig/" + key + " = " + std::to_string(pixels) + ": expected " +
                    std::to_string(kMinImageSidePx) + " .. " + std::to_string(kMaxImageSidePx) +
                    " px"};
    }
  }
  for (const char* side : {"left", "right"}) {
    camera::CameraIntrinsics& camera = std::string_view(side) == "left" ? rig.left : rig.right;
    camera =
        ReadCamera(rig_json.at(side), std::string("/rig/") + side, rig.image_size, where, notes);
  }
  rig.right_from_left =
      ReadTransform(rig_json.at("right_from_left"), "/rig/right_from_left", where, notes);
  // Without a baseline there is no disparity, hence no depth (1 mm: far below any real rig).
  constexpr double kMinBaselineMm = 1;
  if (!(rig.baseline_mm() >= kMinBaselineMm)) {
    throw Refusal{where + ": /rig/right_from_left/translation_mm = " +
                  rig_json.at("right_from_left").at("translation_mm").dump() +
                  ": expected the cameras apart (baseline " + FormatNumber(rig.baseline_mm()) +
                  " mm, at least " + FormatNumber(kMinBaselineMm) + " mm)"};
  }
  return rig;
}

json WriteRig(const camera::StereoRig& rig) {
  return {{"image_width_px", rig.image_size.width},
          {"image_height_px", rig.image_size.height},
          {"left", WriteCamera(rig.left)},
          {"right", WriteCamera(rig.right)},
          {"right_from_left", WriteTransform(rig.right_from_left)}};
}

// Reports a failed Check() with the file and the section's JSON path.
void Require(const std::optional<std::string>& why, const std::string& where, const char* section) {
  if (why) throw Refusal{where + ": " + section + ": " + *why};
}

template <class Enum, size_t N>
Enum EnumFromName(const std::string& name, const std::array<Enum, N>& values) {
  for (Enum value : values) {
    if (Name(value) == name) return value;
  }
  assert(false && "the schema's enum lists a name that this file does not know");
  return values[0];
}

// One joint's CANopen mapping (shared/config.schema.json $defs/canopen_joint); omitted fields take
// the schema's defaults.
sources::CanopenJointMapping ReadCanopenJoint(const json& entry) {
  sources::CanopenJointMapping joint;
  joint.node_id = entry.at("node_id").get<int>();
  joint.cob_id = entry.value("cob_id", 0u);
  joint.byte_offset = entry.value("byte_offset", 0);
  joint.width_bytes = entry.value("width_bytes", 4);
  joint.big_endian = entry.value("byte_order", std::string("little")) == "big";
  joint.is_signed = entry.value("signed", false);
  if (entry.contains("counts_per_revolution"))
    joint.counts_per_revolution = entry.at("counts_per_revolution").get<uint32_t>();
  if (entry.contains("revolutions")) joint.revolutions = entry.at("revolutions").get<uint32_t>();
  joint.zero_offset_counts = entry.value("zero_offset_counts", int64_t{0});
  joint.direction = entry.value("direction", 1);
  joint.gear_ratio = entry.value("gear_ratio", 1.0);
  joint.read_resolution_by_sdo = entry.value("read_resolution_by_sdo", true);
  return joint;
}

json WriteCanopenJoint(const sources::CanopenJointMapping& joint) {
  json entry = {{"node_id", joint.node_id},
                {"cob_id", joint.position_cob_id()},
                {"byte_offset", joint.byte_offset},
                {"width_bytes", joint.width_bytes},
                {"byte_order", joint.big_endian ? "big" : "little"},
                {"signed", joint.is_signed},
                {"zero_offset_counts", joint.zero_offset_counts},
                {"direction", joint.direction},
                {"gear_ratio", joint.gear_ratio},
                {"read_resolution_by_sdo", joint.read_resolution_by_sdo}};
  if (joint.counts_per_revolution) entry["counts_per_revolution"] = *joint.counts_per_revolution;
  if (joint.revolutions) entry["revolutions"] = *joint.revolutions;
  return entry;
}

// The bus settings and joint mappings of joints.type canopen and candump.
sources::CanopenOptions ReadCanopen(const json& joints) {
  sources::CanopenOptions options;
  options.interface = joints.value("interface", std::string());
  options.nmt_start = joints.value("nmt_start", false);
  options.heartbeat_timeout_ms = joints.value("heartbeat_timeout_ms", options.heartbeat_timeout_ms);
  options.position_timeout_ms = joints.value("position_timeout_ms", options.position_timeout_ms);
  options.sdo_timeout_ms = joints.value("sdo_timeout_ms", options.sdo_timeout_ms);
  const json& entries = joints.at("joints");
  for (size_t i = 0; i < options.joints.size() && i < entries.size(); ++i)
    options.joints[i] = ReadCanopenJoint(entries.at(i));
  return options;
}

json WriteCanopenJoints(const sources::CanopenOptions& options) {
  json entries = json::array();
  for (const auto& joint : options.joints) entries.push_back(WriteCanopenJoint(joint));
  return entries;
}

// A path from the file, made absolute against the file's folder.
fs::path BesideFile(const fs::path& file, const std::string& written) {
  const fs::path path(written);
  return path.is_absolute() ? path : (file.parent_path() / path).lexically_normal();
}

RovdepthConfig Bind(const json& document, const fs::path& file, Validation validation) {
  const std::string where = PathText(file);
  if (validation == Validation::kSchemaAndChecks) Validate(document, kConfigFileSchema, where);

  RovdepthConfig config;
  config.name = document.at("name").get<std::string>();
  config.file = file;

  const json& arm_entry = document.at("arm");
  if (arm_entry.is_string()) {
    config.arm_reference = arm_entry.get<std::string>();
    const fs::path reference(config.arm_reference);
    const fs::path arm_file = reference.is_absolute() ? reference : file.parent_path() / reference;
    const std::string arm_where = PathText(arm_file) + " (the arm of " + where + ")";
    std::string text;
    if (auto why = ReadText(arm_file, text)) {
      throw Refusal{where + ": /arm = " + arm_entry.dump() + ": cannot read the arm file " +
                    PathText(arm_file) + ": " + *why};
    }
    json arm_document;
    try {
      arm_document = ParseJson(text, arm_file);
    } catch (const Refusal& refusal) {
      throw Refusal{refusal.message + " (the arm of " + where + ")"};
    }
    Validate(arm_document, kArmFileSchema, arm_where);
    config.arm = ReadArm(arm_document, "", arm_where, config.notes);
    config.arm.file = arm_file;
    CollectStatuses(arm_document, "/arm", config.statuses);
    config.notes.push_back("arm \"" + config.arm.name + "\" from " + PathText(arm_file));
  } else {
    config.arm = ReadArm(arm_entry, "/arm", where, config.notes);
  }
  CollectStatuses(document, "", config.statuses);

  config.housing_from_camera = ReadTransform(document.at("housing_from_camera"),
                                             "/housing_from_camera", where, config.notes);
  config.rig = ReadRig(document.at("rig"), where, config.notes);

  // source and joints are discriminated unions in the schema: "type" picks the branch whose
  // fields follow.
  const json& source = document.at("source");
  config.source_type =
      EnumFromName(source.at("type").get<std::string>(),
                   std::array{SourceType::kSynthetic, SourceType::kGige, SourceType::kFiles,
                              SourceType::kV4l2, SourceType::kRecording});
  switch (config.source_type) {
    case SourceType::kSynthetic:
      ReadFields(source, kSyntheticDiveFields, {"type"}, config.synthetic_dive);
      Require(config.synthetic_dive.Check(), where, "/source");
      break;
    case SourceType::kGige: {
      ReadFields(source, kGigeFields, {"type", "trigger"}, config.gige);
      if (const auto trigger = source.find("trigger"); trigger != source.end()) {
        const auto named = sources::GigeTriggerFromName(trigger->get<std::string>());
        if (!named)
          throw Refusal{where + ": /source/trigger = " + trigger->dump() +
                        ": expected \"free_run\", \"software\" or \"line\""};
        config.gige.trigger = *named;
      }
      Require(config.gige.Check(), where, "/source");
      // The cameras deliver what the rig is calibrated for (the pipeline refuses other sizes).
      for (const auto& [key, pixels, rig_key, rig_pixels] :
           {std::tuple{"width_px", config.gige.width_px, "image_width_px",
                       config.rig.image_size.width},
            std::tuple{"height_px", config.gige.height_px, "image_height_px",
                       config.rig.image_size.height}}) {
        if (pixels != rig_pixels)
          throw Refusal{where + ": /source/" + key + " = " + std::to_string(pixels) +
                        ": expected the rig's " + rig_key + " = " + std::to_string(rig_pixels) +
                        " (the cameras must deliver the calibrated image size)"};
      }
      break;
    }
    case SourceType::kFiles: {
      FilesSourceConfig& files = config.files;
      const auto path = [&](const char* key, std::string& reference) {
        reference = source.value(key, "");
        return reference.empty() ? std::filesystem::path() : BesideFile(file, reference);
      };
      files.options.left = path("left", files.left_reference);
      files.options.right = path("right", files.right_reference);
      files.options.side_by_side = path("side_by_side", files.side_by_side_reference);
      files.options.fps = source.value("fps", files.options.fps);
      files.options.loop = source.value("loop", files.options.loop);
      Require(files.options.Check(), where, "/source");
      break;
    }
    case SourceType::kV4l2:
      config.v4l2.device = source.value("device", config.v4l2.device);
      config.v4l2.fps = source.value("fps", config.v4l2.fps);
      Require(config.v4l2.Check(), where, "/source");
      break;
    case SourceType::kRecording:
      config.recording.folder_reference = source.at("folder").get<std::string>();
      config.recording.folder = BesideFile(file, config.recording.folder_reference);
      config.recording.replay.speed = source.value("speed", config.recording.replay.speed);
      config.recording.replay.loop = source.value("loop", config.recording.replay.loop);
      Require(config.recording.replay.Check(), where, "/source");
      break;
  }

  const json& joints = document.at("joints");
  config.joints_type =
      EnumFromName(joints.at("type").get<std::string>(),
                   std::array{JointsType::kSimulated, JointsType::kCanopen, JointsType::kCandump,
                              JointsType::kFixed, JointsType::kRecording});
  switch (config.joints_type) {
    case JointsType::kSimulated:
      ReadFields(joints, kSimulatedArmFields, {"type"}, config.simulated_arm);
      Require(config.simulated_arm.Check(), where, "/joints");
      break;
    case JointsType::kCanopen:
      config.canopen = ReadCanopen(joints);
      Require(config.canopen.Check(), where, "/joints");
      break;
    case JointsType::kCandump: {
      config.canopen = ReadCanopen(joints);
      Require(config.canopen.Check(), where, "/joints");
      config.candump.file_reference = joints.at("file").get<std::string>();
      config.candump.file = BesideFile(file, config.candump.file_reference);
      config.candump.speed = joints.value("speed", config.candump.speed);
      config.candump.loop = joints.value("loop", config.candump.loop);
      for (size_t i = 0; i < config.canopen.joints.size(); ++i) {
        if (!config.canopen.joints[i].counts_per_revolution)
          throw Refusal{where + ": /joints/joints/" + std::to_string(i) +
                        "/counts_per_revolution is missing: a candump log cannot answer the SDO "
                        "read of the resolution (0x6501), so the config must give it"};
      }
      break;
    }
    case JointsType::kRecording:
      if (config.source_type != SourceType::kRecording)
        throw Refusal{where +
                      ": /joints/type = \"recording\": expected source.type \"recording\" "
                      "as well (the joint samples come from the recording the source replays)"};
      break;
    case JointsType::kFixed:
      for (size_t i = 0; i < config.fixed_joints.q_rad.size(); ++i)
        config.fixed_joints.q_rad[i] = Radians(joints.at("q_deg").at(i).get<double>());
      config.fixed_joints.rate_hz = joints.value("rate_hz", config.fixed_joints.rate_hz);
      break;
  }
  // The scripted dive (and the scene the synthetic camera places at its approach pose) must
  // stay inside this arm's joint limits.
  Require(config.simulated_arm.CheckAgainst(config.arm.parameters), where, "/joints");

  const json& matcher = document.at("matcher");
  config.matcher_type = EnumFromName(matcher.at("type").get<std::string>(),
                                     std::array{MatcherType::kSgbm, MatcherType::kElas});
  if (const auto sgbm = matcher.find("sgbm"); sgbm != matcher.end()) {
    ReadFields(*sgbm, kSgbmFields, {}, config.sgbm);
  }
  Require(config.sgbm.Check(), where, "/matcher/sgbm");
  config.elas = ElasParams::Robotics();
  if (const auto elas = matcher.find("elas"); elas != matcher.end()) {
    config.elas_preset = EnumFromName(elas->at("preset").get<std::string>(),
                                      std::array{ElasPreset::kRobotics, ElasPreset::kMiddlebury});
    config.elas = config.elas_preset == ElasPreset::kMiddlebury ? ElasParams::Middlebury()
                                                                : ElasParams::Robotics();
    ReadFields(*elas, kElasFields, {"preset"}, config.elas);
  }
  Require(config.elas.Check(), where, "/matcher/elas");

  if (const auto rectification = document.find("rectification"); rectification != document.end()) {
    ReadFields(*rectification, kRectificationFields, {}, config.rectification);
  }
  Require(config.rectification.Check(), where, "/rectification");

  if (const auto overlay = document.find("overlay"); overlay != document.end()) {
    ReadFields(*overlay, kOverlayFields, {"colormap"}, config.overlay);
    if (const auto colormap = overlay->find("colormap"); colormap != overlay->end()) {
      // The schema admits only the names.
      config.overlay.colormap = depth::ColormapKindFromName(colormap->get<std::string>())
                                    .value_or(config.overlay.colormap);
    }
  }
  if (const auto rectification = document.find("rectification"); rectification != document.end()) {
    ReadFields(*rectification, kRectificationFields, {}, config.rectification);
  }
  Require(config.rectification.Check(), where, "/rectification");
  Require(config.overlay.Check(), where, "/overlay");
  if (const auto nearest = document.find("nearest_surface"); nearest != document.end()) {
    ReadFields(*nearest, kNearestSurfaceFields, {}, config.nearest_surface);
  }
  Require(config.nearest_surface.Check(), where, "/nearest_surface");
  if (const auto staleness = document.find("staleness"); staleness != document.end()) {
    ReadFields(*staleness, kStalenessFields, {}, config.staleness);
  }
  Require(config.staleness.Check(), where, "/staleness");
  if (const auto streams = document.find("streams"); streams != document.end()) {
    ReadFields(*streams, kStreamRateFields, {"overlay", "left", "right", "distance"},
               config.streams);
    for (const auto& [name, video] : VideoStreams(config.streams)) {
      if (const auto section = streams->find(name); section != streams->end()) {
        ReadFields(*section, kVideoStreamFields, {}, *video);
      }
    }
  }
  Require(config.streams.Check(), where, "/streams");

  if (const auto server = document.find("server"); server != document.end()) {
    config.server.bind = server->value("bind", config.server.bind);
    config.server.port = server->value("port", config.server.port);
  }
  Require(config.server.Check(), where, "/server");

  if (const auto state = document.find("state"); state != document.end()) {
    if (const auto directory = state->find("directory"); directory != state->end()) {
      config.state.directory = BesideFile(file, directory->get<std::string>());
    }
  }
  if (const auto access = document.find("access"); access != document.end()) {
    if (const auto pilot = access->find("pilot_token_file"); pilot != access->end()) {
      config.access.pilot_token_file = BesideFile(file, pilot->get<std::string>());
    }
    if (const auto observer = access->find("observer_token_file"); observer != access->end()) {
      config.access.observer_token_file = BesideFile(file, observer->get<std::string>());
    }
    if (const auto open_reads = access->find("open_reads"); open_reads != access->end()) {
      config.access.open_reads =
          EnumFromName(open_reads->get<std::string>(),
                       std::array{OpenReads::kLoopback, OpenReads::kAlways, OpenReads::kNever});
    }
  }

  for (const auto& [pointer, status] : config.statuses) {
    config.notes.push_back(pointer + ": " + status);
  }
  return config;
}

}  // namespace

std::string_view Name(SourceType type) {
  switch (type) {
    case SourceType::kSynthetic:
      return "synthetic";
    case SourceType::kGige:
      return "gige";
    case SourceType::kFiles:
      return "files";
    case SourceType::kV4l2:
      return "v4l2";
    case SourceType::kRecording:
      return "recording";
  }
  std::abort();
}

std::string_view Name(JointsType type) {
  switch (type) {
    case JointsType::kSimulated:
      return "simulated";
    case JointsType::kCanopen:
      return "canopen";
    case JointsType::kCandump:
      return "candump";
    case JointsType::kFixed:
      return "fixed";
    case JointsType::kRecording:
      return "recording";
  }
  std::abort();
}

std::string_view Name(MatcherType type) {
  switch (type) {
    case MatcherType::kSgbm:
      return "sgbm";
    case MatcherType::kElas:
      return "elas";
  }
  std::abort();
}

std::string_view Name(ElasPreset preset) {
  switch (preset) {
    case ElasPreset::kRobotics:
      return "robotics";
    case ElasPreset::kMiddlebury:
      return "middlebury";
  }
  std::abort();
}

std::string_view Name(OpenReads open_reads) {
  switch (open_reads) {
    case OpenReads::kLoopback:
      return "loopback";
    case OpenReads::kAlways:
      return "always";
    case OpenReads::kNever:
      return "never";
  }
  std::abort();
}

std::optional<std::string> ServerEndpoint::Check() const {
  if (bind.empty()) return "server.bind is empty: expected an address";
  if (port < 0 || port > 65535) {
    return "server.port = " + std::to_string(port) + " is outside 0 .. 65535";
  }
  return std::nullopt;
}

std::optional<MatcherType> MatcherTypeFromName(std::string_view name) {
  for (MatcherType type : {MatcherType::kSgbm, MatcherType::kElas}) {
    if (Name(type) == name) return type;
  }
  return std::nullopt;
}

const JsonSchema& ConfigSchema() {
  static const JsonSchema schema = [] {
    std::variant<JsonSchema, std::string> compiled = std::string("not parsed");
    try {
      compiled = JsonSchema::Compile(json::parse(ConfigSchemaText()));
    } catch (const json::exception& error) {
      compiled = std::string("shared/config.schema.json is not valid JSON: ") + error.what();
    }
    if (const auto* why = std::get_if<std::string>(&compiled)) {
      log::Error("config", "the embedded config schema is unusable: ", *why);
      std::abort();
    }
    return std::get<JsonSchema>(std::move(compiled));
  }();
  return schema;
}

LoadResult ConfigFromJson(const json& document, const fs::path& file) {
  return ConfigFromJson(document, file, Validation::kSchemaAndChecks);
}

LoadResult ConfigFromJson(const json& document, const fs::path& file, Validation validation) {
  try {
    return LoadResult{Bind(document, file, validation), {}};
  } catch (const Refusal& refusal) {
    return LoadResult{std::nullopt, refusal.message};
  }
}

LoadResult ConfigFromText(const std::string& text, const fs::path& file) {
  try {
    return LoadResult{Bind(ParseJson(text, file), file, Validation::kSchemaAndChecks), {}};
  } catch (const Refusal& refusal) {
    return LoadResult{std::nullopt, refusal.message};
  }
}

LoadResult LoadConfig(const fs::path& file) {
  std::string text;
  if (auto why = ReadText(file, text)) {
    return LoadResult{std::nullopt, PathText(file) + ": cannot read: " + *why};
  }
  return ConfigFromText(text, file);
}

json ToJson(const RovdepthConfig& config, ArmInJson arm) {
  const bool arm_by_reference = arm == ArmInJson::kReference && !config.arm_reference.empty();
  json sgbm = WriteFields(kSgbmFields, config.sgbm);
  json elas = WriteFields(kElasFields, config.elas);
  elas["preset"] = Name(config.elas_preset);
  json source;
  switch (config.source_type) {
    case SourceType::kSynthetic:
      source = WriteFields(kSyntheticDiveFields, config.synthetic_dive);
      break;
    case SourceType::kGige:
      source = WriteFields(kGigeFields, config.gige);
      source["trigger"] = sources::Name(config.gige.trigger);
      break;
    case SourceType::kFiles: {
      const FilesSourceConfig& files = config.files;
      if (!files.left_reference.empty()) source["left"] = files.left_reference;
      if (!files.right_reference.empty()) source["right"] = files.right_reference;
      if (!files.side_by_side_reference.empty())
        source["side_by_side"] = files.side_by_side_reference;
      source["fps"] = files.options.fps;
      source["loop"] = files.options.loop;
      break;
    }
    case SourceType::kV4l2:
      source = {{"device", config.v4l2.device}, {"fps", config.v4l2.fps}};
      break;
    case SourceType::kRecording:
      source = {{"folder", config.recording.folder_reference},
                {"speed", config.recording.replay.speed},
                {"loop", config.recording.replay.loop}};
      break;
  }
  source["type"] = Name(config.source_type);
  json joints;
  switch (config.joints_type) {
    case JointsType::kSimulated:
      joints = WriteFields(kSimulatedArmFields, config.simulated_arm);
      break;
    case JointsType::kCanopen:
      joints = {{"interface", config.canopen.interface},
                {"nmt_start", config.canopen.nmt_start},
                {"heartbeat_timeout_ms", config.canopen.heartbeat_timeout_ms},
                {"position_timeout_ms", config.canopen.position_timeout_ms},
                {"sdo_timeout_ms", config.canopen.sdo_timeout_ms},
                {"joints", WriteCanopenJoints(config.canopen)}};
      break;
    case JointsType::kCandump:
      joints = {{"file", config.candump.file_reference},
                {"speed", config.candump.speed},
                {"loop", config.candump.loop},
                {"heartbeat_timeout_ms", config.canopen.heartbeat_timeout_ms},
                {"position_timeout_ms", config.canopen.position_timeout_ms},
                {"joints", WriteCanopenJoints(config.canopen)}};
      break;
    case JointsType::kRecording:
      joints = json::object();
      break;
    case JointsType::kFixed: {
      json q = json::array();
      for (double value : config.fixed_joints.q_rad) q.push_back(Degrees(value));
      joints = {{"q_deg", q}, {"rate_hz", config.fixed_joints.rate_hz}};
      break;
    }
  }
  joints["type"] = Name(config.joints_type);
  json overlay = WriteFields(kOverlayFields, config.overlay);
  overlay["colormap"] = depth::Name(config.overlay.colormap);
  json streams = WriteFields(kStreamRateFields, config.streams);
  pipeline::StreamOptions stream_options = config.streams;
  for (const auto& [name, video] : VideoStreams(stream_options)) {
    streams[name] = WriteFields(kVideoStreamFields, *video);
  }
  json access = {{"open_reads", Name(config.access.open_reads)}};
  if (!config.access.pilot_token_file.empty()) {
    access["pilot_token_file"] = config.access.pilot_token_file.string();
  }
  if (!config.access.observer_token_file.empty()) {
    access["observer_token_file"] = config.access.observer_token_file.string();
  }

  json document = {
      {"name", config.name},
      {"arm", arm_by_reference ? json(config.arm_reference) : WriteArm(config.arm)},
      {"housing_from_camera", WriteTransform(config.housing_from_camera)},
      {"rig", WriteRig(config.rig)},
      {"source", source},
      {"joints", joints},
      {"matcher", {{"type", Name(config.matcher_type)}, {"sgbm", sgbm}, {"elas", elas}}},
      {"rectification", WriteFields(kRectificationFields, config.rectification)},
      {"overlay", overlay},
      {"nearest_surface", WriteFields(kNearestSurfaceFields, config.nearest_surface)},
      {"staleness", WriteFields(kStalenessFields, config.staleness)},
      {"streams", streams},
      {"server", {{"bind", config.server.bind}, {"port", config.server.port}}},
      {"access", access},
  };
  if (!config.state.directory.empty()) {
    document["state"] = {{"directory", config.state.directory.string()}};
  }
  for (const auto& [pointer, status] : config.statuses) {
    if (arm_by_reference && pointer.rfind("/arm", 0) == 0) continue;
    const json::json_pointer place(pointer);
    if (document.contains(place) && document.at(place).is_object()) {
      document.at(place)["status"] = status;
    }
  }
  return document;
}

std::optional<std::string> SaveConfigAtomically(const fs::path& file, const json& document) {
  const fs::path folder = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::string temp_name = (folder / ("." + file.filename().string() + ".tmp-XXXXXX")).string();
  const int fd = ::mkstemp(temp_name.data());
  if (fd < 0) {
    return "cannot create a temporary file in " + folder.string() + ": " + std::strerror(errno);
  }
  const auto fail = [&](const std::string& what) -> std::optional<std::string> {
    const std::string why = what + ": " + std::strerror(errno);
    ::unlink(temp_name.c_str());
    return why;
  };
  const std::string text = document.dump(2) + "\n";
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      return fail("cannot write " + temp_name);
    }
    written += static_cast<size_t>(n);
  }
  // mkstemp makes the file 0600; a config is not a secret and others may read it.
  if (::fchmod(fd, 0644) != 0 || ::fsync(fd) != 0) {
    ::close(fd);
    return fail("cannot flush " + temp_name);
  }
  if (::close(fd) != 0) return fail("cannot close " + temp_name);
  if (::rename(temp_name.c_str(), file.c_str()) != 0) {
    return fail("cannot rename " + temp_name + " to " + file.string());
  }
  // The rename itself is durable only once the folder is flushed.
  const int folder_fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (folder_fd < 0) return "saved, but cannot open " + folder.string() + " to flush it";
  const bool flushed = ::fsync(folder_fd) == 0;
  ::close(folder_fd);
  if (!flushed) return "saved, but cannot flush " + folder.string() + ": " + std::strerror(errno);
  return std::nullopt;
}

StateEnvironment StateEnvironment::FromProcess() {
  const auto variable = [](const char* name) -> std::optional<std::string> {
    const char* value = std::getenv(name);
    if (value == nullptr || *value == '\0') return std::nullopt;
    return std::string(value);
  };
  return {variable("XDG_STATE_HOME"), variable("HOME")};
}

std::string NameSlug(const std::string& name) {
  std::string slug;
  for (const char c : name) {
    const unsigned char byte = static_cast<unsigned char>(c);
    if (std::isalnum(byte) && byte < 0x80) {
      slug += static_cast<char>(std::tolower(byte));
    } else if (!slug.empty() && slug.back() != '-') {
      slug += '-';
    }
  }
  while (!slug.empty() && slug.back() == '-') slug.pop_back();
  return slug.empty() ? "rovdepth" : slug;
}

void ResolveStatePaths(RovdepthConfig& config, const fs::path& state_dir_flag,
                       const StateEnvironment& environment) {
  if (!state_dir_flag.empty()) {
    config.state.directory = fs::absolute(state_dir_flag).lexically_normal();
  } else if (config.state.directory.empty()) {
    const std::string slug = NameSlug(config.name);
    // XDG Base Directory Specification: $XDG_STATE_HOME, default $HOME/.local/state.
    if (environment.xdg_state_home && fs::path(*environment.xdg_state_home).is_absolute()) {
      config.state.directory = fs::path(*environment.xdg_state_home) / "rovdepth" / slug;
    } else if (environment.home) {
      config.state.directory = fs::path(*environment.home) / ".local" / "state" / "rovdepth" / slug;
    } else {
      config.state.directory = fs::absolute(fs::path(".rovdepth-state") / slug);
    }
  }
  if (config.access.pilot_token_file.empty()) {
    config.access.pilot_token_file = config.state.directory / "pilot.token";
  }
  if (config.access.observer_token_file.empty()) {
    config.access.observer_token_file = config.state.directory / "observer.token";
  }
}

// ---------------------------------------------------------------------------------------------
// The rig alone, for the calibration tools (rovdepth-calibrate writes it, tests and the
// renderer read it back).

nlohmann::json RigToJson(const camera::StereoRig& rig) { return WriteRig(rig); }

camera::StereoRig RigFromJson(const nlohmann::json& rig_json, const std::string& where) {
  try {
    Validate(rig_json, kRigSchema, where);
    std::vector<std::string> notes;
    return ReadRig(rig_json, where, notes);
  } catch (const Refusal& refusal) {
    throw std::invalid_argument(refusal.message);
  }
}

}  // namespace rovdepth::config
