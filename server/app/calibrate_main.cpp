// rovdepth-calibrate: a camera or a stereo pair calibrated from images of a planar target
// (issue 11 §3), by Zhang's method or Rahman–Krouglicof's (server/calibration/calibration.h).
// Writes the result as JSON (its "rig" in the config's shape), a residual plot and a coverage
// map beside it, and optionally one view's exterior orientation for rovdepth-camera-chain.

#include <glob.h>
#include <glog/logging.h>

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <string>
#include <vector>

#include "app/command_line.h"
#include "calibration/calibration.h"
#include "calibration/plots.h"
#include "config/rovdepth_config.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using rovdepth::calibration::Board;
namespace calibration = rovdepth::calibration;

constexpr const char* kName = "rovdepth-calibrate";
constexpr int kExitOk = 0;
constexpr int kExitCannotWrite = 1;
constexpr int kExitBadInput = 2;

struct CommandLine {
  std::string mode;  // mono or stereo
  std::string left_glob, right_glob;
  std::string board_text = "9x6";
  double square_mm = 0;
  std::string method = "zhang";
  bool circles = false;
  double outlier_factor = 3.0;
  int exterior_view = 0;  // 0: none
  std::string exterior_out;
  std::string out;
};

// "9x6" → 9 columns, 6 rows of inner corners; nullopt if it is not COLSxROWS.
std::optional<std::pair<int, int>> ParseBoardSize(const std::string& text) {
  const size_t x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 == text.size()) return std::nullopt;
  int cols = 0, rows = 0;
  const char* begin = text.data();
  const auto [cols_end, cols_ec] = std::from_chars(begin, begin + x, cols);
  const auto [rows_end, rows_ec] = std::from_chars(begin + x + 1, begin + text.size(), rows);
  if (cols_ec != std::errc() || rows_ec != std::errc() || cols_end != begin + x ||
      rows_end != begin + text.size()) {
    return std::nullopt;
  }
  return std::pair{cols, rows};
}

std::optional<int> ParseCommandLine(int argc, char** argv, CommandLine& command_line,
                                    rovdepth::app::CommandLine& parser) {
  CLI::App& app = parser.app();
  app.add_option("MODE", command_line.mode, "mono (one camera, --left) or stereo (--left, --right)")
      ->required()
      ->type_name("mono|stereo")
      ->check(rovdepth::app::OneOf({"mono", "stereo"}));
  app.add_option("--left", command_line.left_glob,
                 "the left (or only) camera's images: a file pattern, quoted\n"
                 "(\"data/left*.png\"); sorted by name, paired in that order")
      ->required()
      ->type_name("GLOB")
      ->check(rovdepth::app::NotEmpty("a file pattern"));
  app.add_option("--right", command_line.right_glob, "stereo: the right camera's images, likewise")
      ->type_name("GLOB")
      ->check(rovdepth::app::NotEmpty("a file pattern"));
  const CLI::Validator board_size(
      [](std::string& text) -> std::string {
        return ParseBoardSize(text)
                   ? std::string()
                   : "expected COLSxROWS inner corners (e.g. 9x6), got '" + text + "'";
      },
      "");
  app.add_option("--board", command_line.board_text,
                 "inner corners of the chessboard (or circles of the grid),\n"
                 "columns x rows as OpenCV counts them (default 9x6)")
      ->type_name("COLSxROWS")
      ->check(board_size);
  const CLI::Validator positive(
      [](std::string& text) -> std::string {
        double value = 0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (ec != std::errc() || ptr != end || !(value > 0)) {
          return "expected a number > 0, got '" + text + "'";
        }
        return {};
      },
      "");
  app.add_option("--square", command_line.square_mm,
                 "the squares' side (circle spacing) [mm]; the rig's translations\n"
                 "are in these units")
      ->required()
      ->type_name("MM")
      ->check(positive);
  app.add_option("--method", command_line.method,
                 "zhang (OpenCV calibrateCamera + stereoCalibrate) or\n"
                 "rahman-krouglicof (the photogrammetric model, Ceres); default zhang")
      ->type_name("METHOD")
      ->check(rovdepth::app::OneOf({"zhang", "rahman-krouglicof"}));
  app.add_flag("--circles", command_line.circles,
               "the target is a symmetric grid of dark circles, not a chessboard");
  const CLI::Validator above_one(
      [](std::string& text) -> std::string {
        calibration::Options options;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, options.outlier_factor);
        if (ec != std::errc() || ptr != end) return "expected a number, got '" + text + "'";
        return options.Check().value_or("");
      },
      "");
  app.add_option("--outlier-factor", command_line.outlier_factor,
                 "a view whose RMS exceeds F x the median view's is flagged and\n"
                 "left out of a second solve (default 3)")
      ->type_name("F")
      ->check(above_one);
  app.add_option("--exterior-view", command_line.exterior_view,
                 "write view N's exterior orientation (1 = the first file)")
      ->type_name("N")
      ->check(rovdepth::app::IntegerIn(1, 100000));
  app.add_option("--exterior-out", command_line.exterior_out,
                 "... to FILE, as {\"camera_from_world\": {rotation, translation_mm}}:\n"
                 "the entry of a rovdepth-camera-chain measurements file")
      ->type_name("FILE")
      ->check(rovdepth::app::NotEmpty("a file name"));
  app.add_option("--out", command_line.out,
                 "the result (JSON); FILE.residuals.png and FILE.coverage.png\n"
                 "are written beside it (FILE without its .json)")
      ->required()
      ->type_name("FILE.json")
      ->check(rovdepth::app::NotEmpty("a file name"));
  return parser.Parse(argc, argv);
}

// The files a pattern names, sorted; why not, or nullopt.
std::optional<std::string> Expand(const std::string& flag, const std::string& pattern,
                                  std::vector<std::string>& files) {
  glob_t matches{};
  const int status = glob(pattern.c_str(), 0, nullptr, &matches);
  if (status == 0) {
    for (size_t i = 0; i < matches.gl_pathc; ++i) {
      if (!fs::is_directory(matches.gl_pathv[i])) files.emplace_back(matches.gl_pathv[i]);
    }
  }
  globfree(&matches);
  if (status != 0 && status != GLOB_NOMATCH) return flag + " '" + pattern + "': cannot be read";
  if (files.empty()) return flag + " '" + pattern + "' matches no file";
  return std::nullopt;
}

// FILE.json → FILE.<suffix> (the extension replaced, or appended when there is none).
fs::path Beside(const fs::path& out, const std::string& suffix) {
  fs::path path = out;
  if (path.extension() == ".json") path.replace_extension();
  return path.string() + suffix;
}

json TransformJson(const rovdepth::geometry::RigidTransform& transform) {
  json rotation = json::array();
  for (int r = 0; r < 3; ++r) {
    rotation.push_back(
        {transform.rotation()(r, 0), transform.rotation()(r, 1), transform.rotation()(r, 2)});
  }
  const Eigen::Vector3d& t = transform.translation_mm();
  return {{"rotation", rotation}, {"translation_mm", {t.x(), t.y(), t.z()}}};
}

int Run(int argc, char** argv) {
  rovdepth::app::CommandLine parser(
      kName,
      "mono|stereo --left GLOB [--right GLOB] --board COLSxROWS --square MM\n"
      "       [--method zhang|rahman-krouglicof] [--circles] [--outlier-factor F]\n"
      "       [--exterior-view N --exterior-out FILE] --out FILE.json",
      "Calibrates one camera (mono) or a stereo pair from images of a planar target: a\n"
      "chessboard (its inner corners) or a symmetric circle grid. Every image must show the\n"
      "whole target; pairs are taken in the files' sorted order.\n"
      "\n"
      "Methods: zhang (OpenCV's calibrateCamera per camera, then stereoCalibrate) or\n"
      "rahman-krouglicof (the photogrammetric model: principal distance, principal point,\n"
      "K1-K3, P1-P2, affinity b1 and shear b2, solved with residuals in the distortion-free\n"
      "plane and unit-quaternion poses).\n"
      "\n"
      "FILE.json holds method, rms_px (stereo: of both cameras), rms_left_px, rms_right_px,\n"
      "the rig in the config's \"rig\" shape (mono: \"camera\"), every view (file, RMS, used,\n"
      "outlier, camera_from_world, residuals), skipped_views (file, reason: the board was not\n"
      "seen whole in it), the standard deviations and the seconds taken. Progress goes to\n"
      "stderr.",
      "exit status: 0 done; 1 an output could not be written; 2 bad command line or bad input\n"
      "(no files, unreadable images, a board size mismatch, too few views with the board seen,\n"
      "degenerate views), with the reason on stderr.");
  CommandLine command_line;
  if (auto exit_code = ParseCommandLine(argc, argv, command_line, parser)) return *exit_code;
  const bool stereo = command_line.mode == "stereo";
  if (stereo && command_line.right_glob.empty()) return parser.Refuse("stereo needs --right GLOB");
  if (!stereo && !command_line.right_glob.empty()) {
    return parser.Refuse("mono takes --left only (give stereo for a pair)");
  }
  if ((command_line.exterior_view > 0) != !command_line.exterior_out.empty()) {
    return parser.Refuse("--exterior-view N and --exterior-out FILE go together");
  }
  const auto size = ParseBoardSize(command_line.board_text);
  Board board;
  board.kind = command_line.circles ? Board::Kind::kCircleGrid : Board::Kind::kChessboard;
  board.cols = size->first;
  board.rows = size->second;
  board.square_mm = command_line.square_mm;
  if (auto why = board.Check()) return parser.Refuse("--board/--square: " + *why);

  std::vector<std::string> left_files, right_files;
  if (auto why = Expand("--left", command_line.left_glob, left_files)) {
    std::cerr << kName << ": " << *why << "\n";
    return kExitBadInput;
  }
  if (stereo) {
    if (auto why = Expand("--right", command_line.right_glob, right_files)) {
      std::cerr << kName << ": " << *why << "\n";
      return kExitBadInput;
    }
    if (right_files.size() != left_files.size()) {
      std::cerr << kName << ": --left matches " << left_files.size() << " files but --right "
                << right_files.size() << ": expected one right image per left one\n";
      return kExitBadInput;
    }
  }
  if (command_line.exterior_view > static_cast<int>(left_files.size())) {
    std::cerr << kName << ": --exterior-view " << command_line.exterior_view << ": there are "
              << left_files.size() << " views\n";
    return kExitBadInput;
  }

  std::vector<calibration::View> views;
  json skipped = json::array();  // views left out: {"file", "reason"}
  cv::Size image_size;
  for (size_t i = 0; i < left_files.size(); ++i) {
    const std::string name = fs::path(left_files[i]).filename().string();
    std::cerr << kName << ": detecting " << i + 1 << "/" << left_files.size() << " " << name
              << (stereo ? " + " + fs::path(right_files[i]).filename().string() : "") << "\n";
    std::vector<cv::Mat> images;
    for (const std::string* file : {&left_files[i], stereo ? &right_files[i] : nullptr}) {
      if (file == nullptr) break;
      images.push_back(cv::imread(*file, cv::IMREAD_GRAYSCALE));
      if (images.back().empty()) {
        std::cerr << kName << ": " << *file << ": cannot read it as an image\n";
        return kExitBadInput;
      }
      if (images.size() == 1 && i == 0) image_size = images[0].size();
      if (images.back().size() != image_size) {
        std::cerr << kName << ": " << *file << ": " << images.back().cols << "x"
                  << images.back().rows << " px, expected " << image_size.width << "x"
                  << image_size.height << " like the first image (the same cameras throughout)\n";
        return kExitBadInput;
      }
    }
    const cv::Mat& left = images[0];
    const cv::Mat right = stereo ? images[1] : cv::Mat();
    auto view = calibration::DetectView(static_cast<int>(i + 1), name, left, right, board);
    if (const auto* refusal = std::get_if<calibration::Refusal>(&view)) {
      // A view where the board is not seen whole is left out, as a person would drop the photo;
      // a board size mismatch is the command line's mistake and holds for every view.
      if (refusal->cause != calibration::Refusal::Cause::kBoardNotSeen) {
        std::cerr << kName << ": " << refusal->reason << "\n";
        return kExitBadInput;
      }
      std::cerr << kName << ": skipped: " << refusal->reason << "\n";
      skipped.push_back({{"file", name}, {"reason", refusal->reason}});
      continue;
    }
    views.push_back(std::get<calibration::View>(std::move(view)));
  }

  calibration::Options options;
  options.method = *calibration::ParseMethod(command_line.method);
  options.outlier_factor = command_line.outlier_factor;
  options.progress = [](double fraction, const std::string& what) {
    std::fprintf(stderr, "%s: [%3d%%] %s\n", kName, static_cast<int>(std::lround(fraction * 100)),
                 what.c_str());
  };
  const auto outcome = calibration::Calibrate(views, board, image_size, stereo, options);
  if (const auto* refusal = std::get_if<calibration::Refusal>(&outcome)) {
    std::cerr << kName << ": " << refusal->reason << "\n";
    return kExitBadInput;
  }
  const calibration::Result& result = std::get<calibration::Result>(outcome);

  json document = calibration::ToJson(result);
  document["skipped_views"] = skipped;
  document["board"] = {{"kind", command_line.circles ? "circle_grid" : "chessboard"},
                       {"cols", board.cols},
                       {"rows", board.rows},
                       {"square_mm", board.square_mm}};
  const fs::path out(command_line.out);
  if (auto why = rovdepth::config::SaveConfigAtomically(out, document)) {
    std::cerr << kName << ": " << *why << "\n";
    return kExitCannotWrite;
  }
  for (const auto& [suffix, image] :
       {std::pair{".residuals.png", calibration::ResidualPlot(result)},
        {".coverage.png", calibration::CoveragePlot(result, views)}}) {
    const fs::path file = Beside(out, suffix);
    bool written = false;
    try {
      written = cv::imwrite(file.string(), image);
    } catch (const cv::Exception&) {
      written = false;
    }
    if (!written) {
      std::cerr << kName << ": cannot write " << file.string() << "\n";
      return kExitCannotWrite;
    }
  }
  if (command_line.exterior_view > 0) {
    const calibration::ViewResult& view = result.views[command_line.exterior_view - 1];
    const json exterior = {
        {"comment", std::string("exterior orientation of view ") +
                        std::to_string(command_line.exterior_view) + " (" + view.name + ") by " +
                        calibration::MethodName(result.method) +
                        ": the target {W} in the left camera {C}, mm; paste it into a "
                        "rovdepth-camera-chain measurements file"},
        {"camera_from_world", TransformJson(view.camera_from_world)}};
    if (auto why = rovdepth::config::SaveConfigAtomically(command_line.exterior_out, exterior)) {
      std::cerr << kName << ": " << *why << "\n";
      return kExitCannotWrite;
    }
  }
  int outliers = 0;
  for (const calibration::ViewResult& view : result.views) outliers += view.outlier ? 1 : 0;
  std::printf("%s: %s, %zu views (%d outliers left out): rms %.3f px", kName,
              calibration::MethodName(result.method), result.views.size(), outliers, result.rms_px);
  if (stereo) std::printf(" (left %.3f, right %.3f)", result.rms_left_px, result.rms_right_px);
  std::printf(", %.2f s; wrote %s\n", result.seconds, out.string().c_str());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres reports through glog: its warnings (a rejected step, retried) are not for the user.
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = google::GLOG_ERROR;
  try {
    return Run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << kName << ": unexpected error: " << error.what() << "\n";
    return kExitBadInput;
  }
}
