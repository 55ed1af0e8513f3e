// rovdepth-camera-chain: the camera-to-arm calibration chain of the paper's section 5
// (eq. 5-9). Reads the four measured transforms, checks each is rigid, and prints
// housing_from_camera and base_from_camera in the config's transform format.

#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Core>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "app/command_line.h"
#include "geometry/camera_chain.h"
#include "geometry/rigid_transform.h"

namespace {

using nlohmann::json;
using rovdepth::geometry::CameraChainMeasurements;
using rovdepth::geometry::CameraChainSolution;
using rovdepth::geometry::MeasuredTransformOptions;
using rovdepth::geometry::RigidTransform;

constexpr int kExitOk = 0;
constexpr int kExitCannotWrite = 1;
constexpr int kExitBadInput = 2;

constexpr std::array<const char*, 4> kMeasurementKeys = {
    "base_from_housing", "camera_from_world", "tracker_from_housing", "tracker_from_world"};

struct CommandLine {
  std::string measurements_path;
  std::string out_path;  // empty: stdout only
  MeasuredTransformOptions transform_options;
};

// Parses the command line into `command_line`; nullopt: compute, otherwise the exit status.
std::optional<int> ParseCommandLine(int argc, char** argv, CommandLine& command_line) {
  rovdepth::app::CommandLine parser(
      "rovdepth-camera-chain", "MEASUREMENTS.json [--out FILE] [--tolerance T]",
      "Computes where the left camera {C} sits in its housing {C'} and on the arm base {0}\n"
      "(paper section 5):\n"
      "  housing_from_camera = inverse(tracker_from_housing) * tracker_from_world\n"
      "                        * inverse(camera_from_world)              (eq. 6-9)\n"
      "  base_from_camera    = base_from_housing * housing_from_camera   (eq. 5)\n"
      "\n"
      "MEASUREMENTS.json is an object with exactly these keys (and optionally \"comment\"):\n"
      "  base_from_housing     the housing on the arm base\n"
      "  camera_from_world     the calibration target {W} seen from the camera (exterior\n"
      "                        orientation)\n"
      "  tracker_from_housing  the housing as the optical tracker measures it\n"
      "  tracker_from_world    the calibration target as the optical tracker measures it\n"
      "each a transform mapping points from its source frame to its target frame, given as\n"
      "  {\"rotation\": [[r00,r01,r02],[r10,r11,r12],[r20,r21,r22]], \"translation_mm\": "
      "[x,y,z]}\n"
      "or {\"matrix\": [[...4 numbers...] x 4 rows]} (last row 0 0 0 1); millimetres.\n"
      "\n"
      "Every matrix must be rigid (orthonormal rotation, det +1) within the tolerance\n"
      "(default 1e-3, enough for matrices printed to 4 decimals). One that is rigid only\n"
      "within it is replaced by the nearest rigid transform, and a note on stderr says so.\n"
      "\n"
      "Prints {\"housing_from_camera\": ..., \"base_from_camera\": ...} on stdout in the\n"
      "rotation/translation_mm format above.",
      "exit status: 0 done; 1 FILE could not be written; 2 bad command line or bad input\n"
      "(unreadable file, malformed JSON, missing or unknown keys, wrong shapes, matrices\n"
      "that are not rigid), with the reason on stderr.");
  CLI::App& app = parser.app();
  app.add_option("MEASUREMENTS.json", command_line.measurements_path,
                 "the four measured transforms (above)")
      ->required()
      ->type_name("FILE");
  app.add_option("--out", command_line.out_path,
                 "also write that JSON to FILE (atomically: a temporary file in\n"
                 "the same folder, renamed over FILE)")
      ->type_name("FILE")
      ->check(rovdepth::app::NotEmpty("a file name"));
  // MeasuredTransformOptions::Check decides what is a usable tolerance; the validator asks it.
  const CLI::Validator usable_tolerance(
      [](std::string& text) -> std::string {
        MeasuredTransformOptions options;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, options.rigid_tolerance);
        if (ec != std::errc() || ptr != end) return "expected a number, got '" + text + "'";
        return options.Check().value_or("");
      },
      "");
  app.add_option("--tolerance", command_line.transform_options.rigid_tolerance,
                 "rigidity tolerance, in (0, 0.1] (default 1e-3)")
      ->type_name("T")
      ->check(usable_tolerance);
  return parser.Parse(argc, argv);
}

// Reads `count` numbers from a JSON array at `where` into `out`; why not, or nullopt.
std::optional<std::string> ReadNumbers(const json& value, const std::string& where, int count,
                                       double* out) {
  if (!value.is_array() || static_cast<int>(value.size()) != count) {
    std::ostringstream why;
    why << where << ": expected an array of " << count << " numbers, got ";
    if (value.is_array()) {
      why << "an array of " << value.size();
    } else {
      why << value.type_name();
    }
    return why.str();
  }
  for (int i = 0; i < count; ++i) {
    if (!value[i].is_number()) {
      return where + "[" + std::to_string(i) + "]: expected a number, got " + value[i].type_name();
    }
    out[i] = value[i].get<double>();
  }
  return std::nullopt;
}

// Reads `rows` rows of `cols` numbers (JSON array of arrays) into the top-left of `matrix`.
std::optional<std::string> ReadRows(const json& value, const std::string& where, int rows, int cols,
                                    Eigen::Matrix4d* matrix) {
  if (!value.is_array() || static_cast<int>(value.size()) != rows) {
    std::ostringstream why;
    why << where << ": expected " << rows << " rows of " << cols << " numbers, got ";
    if (value.is_array()) {
      why << value.size() << " rows";
    } else {
      why << value.type_name();
    }
    return why.str();
  }
  for (int r = 0; r < rows; ++r) {
    std::array<double, 4> row{};
    if (auto why = ReadNumbers(value[r], where + "[" + std::to_string(r) + "]", cols, row.data())) {
      return why;
    }
    for (int c = 0; c < cols; ++c) (*matrix)(r, c) = row[c];
  }
  return std::nullopt;
}

// One transform, in either accepted form, as a raw 4x4 matrix (rigidity is checked later).
std::optional<std::string> ReadTransform(const json& value, const std::string& key,
                                         Eigen::Matrix4d* matrix) {
  if (!value.is_object()) {
    return key +
           ": expected an object with \"rotation\" and \"translation_mm\" (or \"matrix\"), "
           "got " +
           std::string(value.type_name());
  }
  for (const auto& item : value.items()) {
    const std::string& member = item.key();
    if (member != "rotation" && member != "translation_mm" && member != "matrix") {
      return key + ": unknown key \"" + member +
             "\" (expected \"rotation\" and \"translation_mm\", or \"matrix\")";
    }
  }
  const bool has_matrix = value.contains("matrix");
  const bool has_rotation = value.contains("rotation");
  const bool has_translation = value.contains("translation_mm");
  if (has_matrix && (has_rotation || has_translation)) {
    return key + ": give either \"matrix\" or \"rotation\" with \"translation_mm\", not both";
  }
  *matrix = Eigen::Matrix4d::Identity();
  if (has_matrix) return ReadRows(value["matrix"], key + ".matrix", 4, 4, matrix);
  if (!has_rotation) return key + ": \"rotation\" is missing";
  if (auto why = ReadRows(value["rotation"], key + ".rotation", 3, 3, matrix)) return why;
  if (!has_translation) return key + ": \"translation_mm\" is missing";
  std::array<double, 3> translation{};
  if (auto why =
          ReadNumbers(value["translation_mm"], key + ".translation_mm", 3, translation.data())) {
    return why;
  }
  for (int i = 0; i < 3; ++i) (*matrix)(i, 3) = translation[i];
  return std::nullopt;
}

// Every problem found in the document, each naming its key (all of them, so that one run shows
// everything to fix).
std::vector<std::string> ReadMeasurements(const json& document,
                                          CameraChainMeasurements* measurements) {
  if (!document.is_object()) {
    return {
        "expected a JSON object with keys base_from_housing, camera_from_world, "
        "tracker_from_housing, tracker_from_world; got " +
        std::string(document.type_name())};
  }
  std::vector<std::string> problems;
  for (const auto& item : document.items()) {
    const std::string& key = item.key();
    bool known = key == "comment";
    for (const char* expected : kMeasurementKeys) known = known || key == expected;
    if (!known) {
      problems.push_back("unknown key \"" + key +
                         "\" (expected base_from_housing, camera_from_world, "
                         "tracker_from_housing, tracker_from_world, comment)");
    }
  }
  Eigen::Matrix4d* targets[] = {&measurements->base_from_housing, &measurements->camera_from_world,
                                &measurements->tracker_from_housing,
                                &measurements->tracker_from_world};
  for (size_t i = 0; i < kMeasurementKeys.size(); ++i) {
    const std::string key = kMeasurementKeys[i];
    if (!document.contains(key)) {
      problems.push_back(key + ": missing");
      continue;
    }
    if (auto why = ReadTransform(document[key], key, targets[i])) problems.push_back(*why);
  }
  return problems;
}

// Shortest text that reads back as the same double (nlohmann's number formatting).
std::string NumberText(double value) { return json(value).dump(); }

// One transform in the rotation/translation_mm form, a rotation row per line, indented by
// `indent` spaces, so that it can be pasted into a config as it is.
std::string TransformText(const RigidTransform& transform, int indent) {
  const std::string pad(indent, ' ');
  std::ostringstream text;
  text << "{\n" << pad << "  \"rotation\": [\n";
  for (int r = 0; r < 3; ++r) {
    text << pad << "    [" << NumberText(transform.rotation()(r, 0)) << ", "
         << NumberText(transform.rotation()(r, 1)) << ", " << NumberText(transform.rotation()(r, 2))
         << "]" << (r < 2 ? "," : "") << "\n";
  }
  const Eigen::Vector3d& t = transform.translation_mm();
  text << pad << "  ],\n"
       << pad << "  \"translation_mm\": [" << NumberText(t.x()) << ", " << NumberText(t.y()) << ", "
       << NumberText(t.z()) << "]\n"
       << pad << "}";
  return text.str();
}

// Writes `text` to `path` through a temporary file in the same folder and a rename, so that a
// reader never sees half a file and a failed write leaves any old file intact.
std::optional<std::string> WriteAtomically(const std::string& path, const std::string& text) {
  const std::filesystem::path target(path);
  const std::filesystem::path folder =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string temp_name = (folder / ("." + target.filename().string() + ".XXXXXX")).string();
  const int fd = mkstemp(temp_name.data());
  if (fd < 0)
    return "cannot create a temporary file in " + folder.string() + ": " + strerror(errno);
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = strerror(errno);
      close(fd);
      unlink(temp_name.c_str());
      return "cannot write " + temp_name + ": " + why;
    }
    written += static_cast<size_t>(n);
  }
  // mkstemp makes the file 0600; a config file should be as readable as one written normally.
  const mode_t umask_bits = umask(0);
  umask(umask_bits);
  if (fchmod(fd, 0666 & ~umask_bits) != 0 || fsync(fd) != 0 || close(fd) != 0) {
    const std::string why = strerror(errno);
    unlink(temp_name.c_str());
    return "cannot finish " + temp_name + ": " + why;
  }
  if (rename(temp_name.c_str(), path.c_str()) != 0) {
    const std::string why = strerror(errno);
    unlink(temp_name.c_str());
    return "cannot rename " + temp_name + " to " + path + ": " + why;
  }
  return std::nullopt;
}

int Run(int argc, char** argv) {
  CommandLine command_line;
  if (auto exit_code = ParseCommandLine(argc, argv, command_line)) return *exit_code;
  const std::string& path = command_line.measurements_path;

  std::error_code ignored;
  if (std::filesystem::is_directory(path, ignored)) {
    std::cerr << "rovdepth-camera-chain: " << path << ": is a folder, not a file\n";
    return kExitBadInput;
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    std::cerr << "rovdepth-camera-chain: " << path << ": cannot open: " << strerror(errno) << "\n";
    return kExitBadInput;
  }
  std::ostringstream contents;
  contents << file.rdbuf();
  if (file.bad()) {
    std::cerr << "rovdepth-camera-chain: " << path << ": cannot read\n";
    return kExitBadInput;
  }
  json document;
  try {
    document = json::parse(contents.str());
  } catch (const json::exception& error) {  // parse_error, or out_of_range for 1e999
    std::cerr << "rovdepth-camera-chain: " << path << ": malformed JSON: " << error.what() << "\n";
    return kExitBadInput;
  }

  CameraChainMeasurements measurements;
  const std::vector<std::string> problems = ReadMeasurements(document, &measurements);
  for (const std::string& problem : problems) {
    std::cerr << "rovdepth-camera-chain: " << path << ": " << problem << "\n";
  }
  if (!problems.empty()) return kExitBadInput;

  const CameraChainSolution solution =
      SolveCameraChain(measurements, command_line.transform_options);
  for (const std::string& error : solution.errors) {
    std::cerr << "rovdepth-camera-chain: " << path << ": " << error << "\n";
  }
  if (!solution.errors.empty()) return kExitBadInput;
  for (const std::string& note : solution.notes) {
    std::cerr << "rovdepth-camera-chain: note: " << note << "\n";
  }

  const std::string text =
      "{\n  \"housing_from_camera\": " + TransformText(*solution.housing_from_camera, 2) +
      ",\n  \"base_from_camera\": " + TransformText(*solution.base_from_camera, 2) + "\n}\n";
  std::cout << text;
  if (!command_line.out_path.empty()) {
    if (auto why = WriteAtomically(command_line.out_path, text)) {
      std::cerr << "rovdepth-camera-chain: " << *why << "\n";
      return kExitCannotWrite;
    }
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  // Everything that can throw on bad input is caught where it is read; this is the last line
  // against a crash on something unforeseen (e.g. out of memory).
  try {
    return Run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "rovdepth-camera-chain: unexpected error: " << error.what() << "\n";
    return kExitBadInput;
  }
}
