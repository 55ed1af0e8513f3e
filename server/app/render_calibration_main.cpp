// rovdepth-render-calibration: a synthetic calibration set with known truth (issue 11 §3): a
// chessboard rendered at varied poses through a rig's exact model (sources/calibration_target.h),
// the left and right images and ground_truth.json (the rig in the config's shape, the board, the
// poses), so that any calibration can be checked against the rig it should recover.

#include <charconv>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/command_line.h"
#include "app/rig_file.h"
#include "config/rovdepth_config.h"
#include "sources/calibration_target.h"

namespace {

constexpr int kExitCannotWrite = 1;
constexpr int kExitBadInput = 2;
constexpr const char* kProgram = "rovdepth-render-calibration";

struct Arguments {
  std::filesystem::path out;
  std::filesystem::path rig;  // empty: the synthetic dive's
  std::string board = "9x6";
  std::optional<double> k1;
  rovdepth::sources::CalibrationTargetOptions target;
};

// "9x6" -> cols 9, rows 6; nullopt when it is not two integers joined by an x.
std::optional<std::pair<int, int>> ParseBoard(const std::string& text) {
  const size_t x = text.find('x');
  if (x == std::string::npos) return std::nullopt;
  int cols = 0, rows = 0;
  const char* begin = text.data();
  const char* end = begin + text.size();
  const auto [cols_end, cols_error] = std::from_chars(begin, begin + x, cols);
  const auto [rows_end, rows_error] = std::from_chars(begin + x + 1, end, rows);
  if (cols_error != std::errc() || cols_end != begin + x || rows_error != std::errc() ||
      rows_end != end)
    return std::nullopt;
  return std::pair{cols, rows};
}

std::optional<int> ParseArguments(int argc, char** argv, Arguments& args) {
  using rovdepth::app::IntegerIn;
  using rovdepth::app::NotEmpty;
  rovdepth::app::CommandLine command_line(
      kProgram,
      "--out DIR [--views N] [--board COLSxROWS] [--square MM] [--rig FILE] [--seed S]\n"
      "       [--noise-sigma DN] [--k1 K]",
      "Renders a chessboard calibration target at varied poses through a stereo rig's exact\n"
      "camera model (every pixel's ray from the model, intersected with the board, edge pixels\n"
      "integrated over 4x4 sub-pixel rays; mild shading and Gaussian noise), and writes\n"
      "DIR/left_NN.png, DIR/right_NN.png (8-bit grey) and DIR/ground_truth.json:\n"
      "  {\"rig\": the true rig in the config's rig shape,\n"
      "   \"board\": {\"cols\", \"rows\", \"square_mm\"},\n"
      "   \"views\": [{\"left\", \"right\", \"camera_from_world\"}]}\n"
      "camera_from_world maps the board frame {W} (origin at the first inner corner, x along the\n"
      "cols, y along the rows, z = 0 on the board) to the left camera {C}. The poses aim the\n"
      "board at the image centre, corners and edges in turn, tilted 12 .. 35 deg; every inner\n"
      "corner stays 24 px inside both images, and the board's white margin inside them. The\n"
      "images get a 0.6 px Gaussian blur (the optics) before the noise.",
      "Progress goes to stderr. Exit status: 0 done; 1 the output cannot be written; 2 bad\n"
      "command line, a rig that cannot be used, or a board no pose of which fits both images.");
  CLI::App& app = command_line.app();
  app.add_option("--out", args.out, "folder for the images and ground_truth.json (created)")
      ->type_name("DIR")
      ->required()
      ->check(NotEmpty("a folder"));
  app.add_option("--views", args.target.views, "stereo views, 1 .. 200 (default 15)")
      ->type_name("N")
      ->check(IntegerIn(1, 200));
  app.add_option("--board", args.board, "inner corners, cols x rows, 2 .. 40 each (default 9x6)")
      ->type_name("COLSxROWS")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            const auto board = ParseBoard(text);
            if (board && board->first >= 2 && board->first <= 40 && board->second >= 2 &&
                board->second <= 40)
              return {};
            return "expected COLSxROWS inner corners, 2 .. 40 each (e.g. 9x6), got '" + text + "'";
          },
          ""));
  app.add_option("--square", args.target.square_mm, "square side, (0, 1000] mm (default 25)")
      ->type_name("MM")
      ->check(CLI::Range(1e-3, 1000.0).description(""));
  app.add_option("--rig", args.rig,
                 "JSON file with a \"rig\" in the config's shape (a rovdepth config, a\n"
                 "rovdepth-calibrate output, a ground_truth.json); default: the synthetic\n"
                 "dive's, config/synthetic-dive.json")
      ->type_name("FILE")
      ->check(NotEmpty("a file"));
  app.add_option("--seed", args.target.seed, "poses and noise (default 1)")->type_name("S");
  app.add_option("--noise-sigma", args.target.noise_sigma_dn,
                 "Gaussian sensor noise, 0 .. 20 DN (default 2)")
      ->type_name("DN")
      ->check(CLI::Range(0.0, 20.0).description(""));
  app.add_option("--k1", args.k1,
                 "rescale the lenses' radial distortion so that the left one's k1 is K\n"
                 "(both lenses' k1, k2, k3 scaled by one factor: each keeps its shape and\n"
                 "the pair its difference), -1 .. 1")
      ->type_name("K")
      ->check(CLI::Range(-1.0, 1.0).description(""));
  if (auto exit_code = command_line.Parse(argc, argv)) return exit_code;
  const auto board = ParseBoard(args.board);
  args.target.cols = board->first;
  args.target.rows = board->second;
  if (auto why = args.target.Check()) return command_line.Refuse(*why);
  return std::nullopt;
}

nlohmann::json TransformJson(const rovdepth::geometry::RigidTransform& transform) {
  nlohmann::json rotation = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    rotation.push_back(
        {transform.rotation()(i, 0), transform.rotation()(i, 1), transform.rotation()(i, 2)});
  const Eigen::Vector3d& t = transform.translation_mm();
  return {{"rotation", rotation}, {"translation_mm", {t.x(), t.y(), t.z()}}};
}

std::string ViewFile(const char* side, int view) {
  std::ostringstream name;
  name << side << "_" << std::setw(2) << std::setfill('0') << view << ".png";
  return name.str();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rovdepth;
  Arguments args;
  if (auto exit_code = ParseArguments(argc, argv, args)) return *exit_code;

  const std::filesystem::path dive_file =
      std::filesystem::path(ROVDEPTH_SOURCE_DIR) / "config/synthetic-dive.json";
  config::LoadResult loaded = config::LoadConfig(dive_file);
  if (!loaded.ok()) {
    std::cerr << kProgram << ": " << loaded.error << "\n";
    return kExitBadInput;
  }
  config::RovdepthConfig config = std::move(*loaded.config);
  std::string error;
  if (!args.rig.empty()) {
    auto with_rig = app::ConfigWithRigFromFile(args.rig, config, error);
    if (!with_rig) {
      std::cerr << kProgram << ": --rig " << error << "\n";
      return kExitBadInput;
    }
    config = std::move(*with_rig);
  }
  if (args.k1) {
    auto scaled = sources::WithRadialDistortionScaled(config.rig, *args.k1, error);
    if (!scaled) {
      std::cerr << kProgram << ": --k1 " << *args.k1 << ": " << error << "\n";
      return kExitBadInput;
    }
    config.rig = *scaled;
  }

  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  if (ec) {
    std::cerr << kProgram << ": cannot create " << args.out.string() << ": " << ec.message()
              << "\n";
    return kExitCannotWrite;
  }

  std::cerr << kProgram << ": " << args.target.views << " views of a " << args.target.cols << "x"
            << args.target.rows << " board (" << args.target.square_mm << " mm squares), rig "
            << (args.rig.empty() ? dive_file : args.rig).string() << ", k1 " << config.rig.left.k1
            << "\n";
  const sources::CalibrationTargetRenderer renderer(config.rig, args.target);
  const auto poses = renderer.ChoosePoses(error);
  if (!poses) {
    std::cerr << kProgram << ": " << error << "\n";
    return kExitBadInput;
  }
  nlohmann::json views = nlohmann::json::array();
  for (size_t i = 0; i < poses->size(); ++i) {
    const int number = static_cast<int>(i) + 1;
    const sources::CalibrationView view =
        renderer.Render((*poses)[i], args.target.seed * 1000003 + i);
    const std::string left = ViewFile("left", number), right = ViewFile("right", number);
    for (const auto& [name, image] : {std::pair{left, &view.left}, std::pair{right, &view.right}}) {
      const std::filesystem::path file = args.out / name;
      bool written = false;
      try {
        written = cv::imwrite(file.string(), *image);
      } catch (const cv::Exception&) {
        written = false;
      }
      if (!written) {
        std::cerr << kProgram << ": cannot write " << file.string() << "\n";
        return kExitCannotWrite;
      }
    }
    views.push_back({{"left", left},
                     {"right", right},
                     {"camera_from_world", TransformJson(view.camera_from_world)}});
    std::cerr << kProgram << ": view " << number << "/" << poses->size() << "\n";
  }

  const nlohmann::json truth = {{"generator", kProgram},
                                {"rig", config::ToJson(config)["rig"]},
                                {"board",
                                 {{"cols", args.target.cols},
                                  {"rows", args.target.rows},
                                  {"square_mm", args.target.square_mm}}},
                                {"seed", args.target.seed},
                                {"noise_sigma_dn", args.target.noise_sigma_dn},
                                {"views", views}};
  const std::filesystem::path truth_file = args.out / "ground_truth.json";
  {
    std::ofstream out(truth_file);
    out << truth.dump(2) << "\n";
    if (!out) {
      std::cerr << kProgram << ": cannot write " << truth_file.string() << "\n";
      return kExitCannotWrite;
    }
  }
  std::cerr << kProgram << ": wrote " << poses->size() << " pairs and " << truth_file.string()
            << "\n";
  return 0;
}
