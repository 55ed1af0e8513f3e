#pragma once
// The configuration of one rig, read from JSON files that follow shared/config.schema.json, and
// bound here (and only here) to the modules' options structs.
//
// A config file names its arm file ("arm": "comas-arm.json", relative to the config file) or
// writes the arm inline. Degrees in the files become radians here, once. Every transform is
// checked as rigid (geometry::kPrintedMatrixTolerance = 1e-3): one rigid only to its printed
// decimals, like the paper's ⁰T_C′ (det 1.00006), is re-orthonormalised and a note says so; one
// that is not rigid, like the paper's printed ᶜ′T_C (det ≈ −1.03), is refused.

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "camera/rectifier.h"
#include "camera/stereo_rig.h"
#include "config/json_schema.h"
#include "depth/depth_options.h"
#include "geometry/arm_model.h"
#include "geometry/rigid_transform.h"
#include "pipeline/pipeline_options.h"
#include "sources/canopen.h"
#include "sources/file_stereo.h"
#include "sources/gige_stereo.h"
#include "sources/recording.h"
#include "sources/synthetic_dive_options.h"
#include "stereo/elas_params.h"
#include "stereo/sgbm_matcher.h"

namespace rovdepth::config {

enum class SourceType { kSynthetic, kGige, kFiles, kV4l2, kRecording };
enum class JointsType { kSimulated, kCanopen, kCandump, kFixed, kRecording };
enum class MatcherType { kSgbm, kElas };
enum class ElasPreset { kRobotics, kMiddlebury };

// The names used in the files ("synthetic", "gige", "files", "v4l2", "recording"; "simulated",
// "canopen", "candump", "fixed", "recording";
// "sgbm"/"elas"; "robotics"/"middlebury").
std::string_view Name(SourceType type);
std::string_view Name(JointsType type);
std::string_view Name(MatcherType type);
std::string_view Name(ElasPreset preset);
std::optional<MatcherType> MatcherTypeFromName(std::string_view name);

struct ArmConfig {
  std::string name;
  std::filesystem::path file;  // the arm file it was read from; empty when written inline
  geometry::ArmParameters parameters;
  geometry::RigidTransform base_from_housing;  // paper ⁰T_C′ (§5.1)
};

struct ServerEndpoint {
  std::string bind = "0.0.0.0";
  int port = 8080;  // 0 = any free port
  std::optional<std::string> Check() const;
};

// Where the server keeps what it learns while running (params.json, presets.json,
// history.json). Empty until ResolveStatePaths fills it.
struct StateConfig {
  std::filesystem::path directory;
};

// When reads need no token: only while bound to a loopback address (the default), always, never.
enum class OpenReads { kLoopback, kAlways, kNever };
std::string_view Name(OpenReads open_reads);  // "loopback", "always", "never"

// Who may read and write (net/ builds its access options from this). Token files: empty until
// ResolveStatePaths puts them in the state directory.
struct AccessConfig {
  std::filesystem::path pilot_token_file;
  std::filesystem::path observer_token_file;
  OpenReads open_reads = OpenReads::kLoopback;
};

// joints.type "candump": a can-utils log replayed through the CANopen decoding.
struct CandumpConfig {
  std::string file_reference;  // as written in the config ("dive.log")
  std::filesystem::path file;  // made absolute against the config file's folder
  double speed = 1;            // times real time
  bool loop = true;
};

// source.type "files": paths as written, and made absolute against the config file's folder.
struct FilesSourceConfig {
  std::string left_reference, right_reference, side_by_side_reference;
  sources::FileStereoOptions options;
};

// source.type "recording": a folder RecordingWriter wrote, replayed in sync; joints.type
// "recording" takes that recording's joint samples.
struct RecordingSourceConfig {
  std::string folder_reference;
  std::filesystem::path folder;
  sources::RecordingReplayOptions replay;
};

// joints.type "fixed": one pose, always current.
struct FixedJointsConfig {
  geometry::JointVector q_rad{};
  double rate_hz = 50;
};

struct RovdepthConfig {
  std::string name;
  std::filesystem::path file;  // the config file it was read from
  std::string arm_reference;   // "arm" as written in the file ("comas-arm.json"); empty if inline
  ArmConfig arm;
  geometry::RigidTransform housing_from_camera;  // paper ᶜ′T_C
  camera::StereoRig rig;
  SourceType source_type = SourceType::kSynthetic;
  // Of the synthetic dive; with another source.type, the defaults.
  sources::SyntheticDiveOptions synthetic_dive;
  sources::GigeOptions gige;  // source.type gige; its width/height equal the rig's image size
  FilesSourceConfig files;
  sources::V4l2StereoOptions v4l2;
  RecordingSourceConfig recording;
  JointsType joints_type = JointsType::kSimulated;
  // Of the simulated arm; with another joints.type, the defaults, which still place the
  // synthetic dive's scene (its amphora sits at the simulated approach pose).
  sources::SimulatedArmOptions simulated_arm;
  sources::CanopenOptions canopen;  // joints.type canopen and candump (interface: canopen only)
  CandumpConfig candump;
  FixedJointsConfig fixed_joints;
  MatcherType matcher_type = MatcherType::kSgbm;
  stereo::SgbmParams sgbm;
  ElasPreset elas_preset = ElasPreset::kRobotics;
  stereo::ElasParams elas;  // the preset with the file's overrides applied
  camera::RectificationOptions rectification;
  depth::OverlayOptions overlay;
  depth::NearestSurfaceOptions nearest_surface;
  pipeline::StalenessOptions staleness;
  pipeline::StreamOptions streams;
  ServerEndpoint server;
  StateConfig state;    // paths as written in the file, made absolute against its folder
  AccessConfig access;  // likewise
  // Free-text "status" annotations found in the files, by JSON pointer of the annotated object
  // in the effective document (arm ones under "/arm"), e.g. "/arm/four_bar" -> "to be measured".
  std::map<std::string, std::string> statuses;
  // Lines for the startup log: re-orthonormalised transforms, where the arm came from, statuses.
  std::vector<std::string> notes;

  // Paper eq. (5).
  geometry::RigidTransform base_from_camera() const {
    return arm.base_from_housing * housing_from_camera;
  }
};

struct LoadResult {
  std::optional<RovdepthConfig> config;  // set on success
  // On failure, ONE message naming the file, the JSON path, the value and what was expected.
  std::string error;
  bool ok() const { return config.has_value(); }
};

// Reads, validates and binds a config file (and the arm file it names).
LoadResult LoadConfig(const std::filesystem::path& file);

// The same from the file's text (what LoadConfig does once it has read `file`); `file` is used in
// messages and to resolve a relative arm path.
LoadResult ConfigFromText(const std::string& text, const std::filesystem::path& file);

// The same from an already parsed document; `file` is used in messages and to resolve a relative
// arm path (for REST updates: ToJson, change, ConfigFromJson).
LoadResult ConfigFromJson(const nlohmann::json& document, const std::filesystem::path& file);

// What binding checks. kChecksOnly skips the schema and leaves only the modules' Check()s and
// the binding's own rules: config/parameter_registry_test uses it to hold every Check() equal
// to the declared ranges. Precondition for kChecksOnly: every value has its schema type.
enum class Validation { kSchemaAndChecks, kChecksOnly };
LoadResult ConfigFromJson(const nlohmann::json& document, const std::filesystem::path& file,
                          Validation validation);

// The process environment that decides the default state directory.
struct StateEnvironment {
  std::optional<std::string> xdg_state_home, home;  // $XDG_STATE_HOME, $HOME (unset or empty: none)
  static StateEnvironment FromProcess();
};

// "synthetic dive" -> "synthetic-dive": lower case letters and digits, runs of anything else one
// dash, none at either end; "rovdepth" if nothing is left.
std::string NameSlug(const std::string& name);

// Fills config.state.directory and the token files where the file left them out:
// `state_dir_flag` (rovdepth --state-dir) if not empty, else the file's state.directory, else
// $XDG_STATE_HOME/rovdepth/SLUG, else $HOME/.local/state/rovdepth/SLUG, else
// ./.rovdepth-state/SLUG; token files default to pilot.token and observer.token in it. Creates
// nothing.
void ResolveStatePaths(RovdepthConfig& config, const std::filesystem::path& state_dir_flag,
                       const StateEnvironment& environment);

enum class ArmInJson {
  kInline,     // the effective arm, written out (the result loads on its own)
  kReference,  // "arm": the reference as written in the file (falls back to inline if none)
};

// The effective configuration in the file format; it validates against the schema, and
// ConfigFromJson of it gives back the same configuration. For the startup log, /status and
// persistence.
nlohmann::json ToJson(const RovdepthConfig& config, ArmInJson arm = ArmInJson::kInline);

// Writes `document` (pretty-printed) to `file` so that a crash leaves either the old or the new
// file, never a torn one: temporary file in the same folder, fsync, rename, fsync of the folder.
// Returns why it failed, or nullopt.
std::optional<std::string> SaveConfigAtomically(const std::filesystem::path& file,
                                                const nlohmann::json& document);

// shared/config.schema.json as compiled into this library. Aborts if the schema uses keywords
// the validator does not support (a programmer error, caught by the tests).
const JsonSchema& ConfigSchema();
// JSON pointers into ConfigSchema() of the two kinds of file.
inline constexpr const char* kConfigFileSchema = "";
inline constexpr const char* kArmFileSchema = "/$defs/arm_file";

// The rig section alone ("rig" of a config file), for the calibration tools. RigToJson writes it
// as ToJson does; RigFromJson checks it against the schema's rig and binds it as LoadConfig
// does, throwing std::invalid_argument with one message ("WHERE: /rig/left/cx_px = 900: ...")
// when it is not a usable rig.
inline constexpr const char* kRigSchema = "/properties/rig";
nlohmann::json RigToJson(const camera::StereoRig& rig);
camera::StereoRig RigFromJson(const nlohmann::json& rig_json, const std::string& where);

}  // namespace rovdepth::config
