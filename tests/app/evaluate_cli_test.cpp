// rovdepth-evaluate's command line, run as a separate process: --help, and every bad argument
// exits 2 with a message naming it, before anything is rendered. (A full run is the CTest test
// app/evaluate_tool_one_frame.)

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/run_program.h"

namespace {

namespace fs = std::filesystem;

using ToolRun = rovdepth::test_support::ProgramRun;

class EvaluateTool : public ::testing::Test {
 protected:
  ToolRun Run(const std::vector<std::string>& args) {
    return rovdepth::test_support::RunProgram(ROVDEPTH_EVALUATE_TOOL, args, folder_);
  }

  rovdepth::test_support::TestFolder test_folder_{"rovdepth-evaluate-cli"};
  const fs::path& folder_ = test_folder_.path();
};

TEST_F(EvaluateTool, HelpDescribesTheFlags) {
  const ToolRun run = Run({"--help"});
  EXPECT_EQ(run.exit_status, 0);
  for (const char* flag :
       {"--config FILE", "--frames N", "--out DIR", "--matcher elas|sgbm", "--calibration FILE"})
    EXPECT_NE(run.out.find(flag), std::string::npos) << flag << "\n" << run.out;
  EXPECT_EQ(run.err, "");
}

TEST_F(EvaluateTool, BadArgumentsExit2NamingThem) {
  const struct {
    std::vector<std::string> args;
    const char* message;
  } cases[] = {
      {{"--frobnicate"}, "not expected: --frobnicate"},
      {{"--frames"}, "--frames needs a value"},
      {{"--frames", "0"}, "--frames: expected an integer in 1 .. 1000, got '0'"},
      {{"--frames", "2x"}, "--frames: expected an integer in 1 .. 1000, got '2x'"},
      {{"--frames", "1001"}, "got '1001'"},
      {{"--frames", "3", "--frames", "4"}, "--frames is given 2 times"},
      {{"--matcher", "bm"}, "--matcher: expected elas or sgbm, got 'bm'"},
      {{"--out", ""}, "--out: expected a folder, got an empty value"},
  };
  for (const auto& c : cases) {
    const ToolRun run = Run(c.args);
    EXPECT_EQ(run.exit_status, 2) << c.message;
    EXPECT_NE(run.err.find(c.message), std::string::npos) << run.err;
    EXPECT_EQ(run.out, "") << c.message;
  }
}

TEST_F(EvaluateTool, MissingOrBadConfigExits2) {
  const std::string out = (folder_ / "evaluation").string();
  ToolRun run = Run({"--config", (folder_ / "absent.json").string(), "--out", out});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("absent.json"), std::string::npos) << run.err;

  std::ofstream(folder_ / "broken.json") << "{\"name\": ";
  run = Run({"--config", (folder_ / "broken.json").string(), "--out", out});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("broken.json"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(folder_ / "evaluation")) << "nothing is written for a bad config";
}

TEST_F(EvaluateTool, MissingOrBadCalibrationExits2BeforeRendering) {
  const std::string out = (folder_ / "evaluation").string();
  ToolRun run = Run({"--calibration", (folder_ / "absent.json").string(), "--out", out});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(
      run.err.find("--calibration " + (folder_ / "absent.json").string() + ": cannot be read"),
      std::string::npos)
      << run.err;

  std::ofstream(folder_ / "no-rig.json") << R"({"method": "zhang", "rms_px": 0.2})";
  run = Run({"--calibration", (folder_ / "no-rig.json").string(), "--out", out});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("expected a JSON object with a \"rig\""), std::string::npos) << run.err;

  std::ofstream(folder_ / "bad-rig.json") << R"({"rig": {"image_width_px": 1280}})";
  run = Run({"--calibration", (folder_ / "bad-rig.json").string(), "--out", out});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("bad-rig.json"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("rig"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("rendering"), std::string::npos) << "refused before rendering";
  EXPECT_FALSE(fs::exists(folder_ / "evaluation"));
}

}  // namespace
