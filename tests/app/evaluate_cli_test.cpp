// rovdepth-evaluate's command line, run as a separate process: --help, and every bad argument
// exits 2 with a message naming it, before anything is rendered. (A full run is the CTest test
// app/evaluate_tool_one_frame.)

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

extern char** environ;

namespace {

namespace fs = std::filesystem;

struct ToolRun {
  int exit_status = -1;  // -1: did not exit normally
  std::string out, err;
};

std::string Slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

class EvaluateTool : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() /
              ("rovdepth-evaluate-cli-" + std::to_string(getpid()) + "-" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  // The tool with `args`; stdout and stderr go to files in the test's folder.
  ToolRun Run(std::vector<std::string> args) {
    args.insert(args.begin(), ROVDEPTH_EVALUATE_TOOL);
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    const fs::path out = folder_ / "out.txt", err = folder_ / "err.txt";
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, out.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&files, STDERR_FILENO, err.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = 0;
    ToolRun run;
    const int spawned = posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&files);
    if (spawned != 0) {
      ADD_FAILURE() << "cannot start " << argv[0];
      return run;
    }
    int status = 0;
    waitpid(pid, &status, 0);
    if (WIFEXITED(status)) run.exit_status = WEXITSTATUS(status);
    run.out = Slurp(out);
    run.err = Slurp(err);
    return run;
  }

  fs::path folder_;
};

TEST_F(EvaluateTool, HelpDescribesTheFlags) {
  const ToolRun run = Run({"--help"});
  EXPECT_EQ(run.exit_status, 0);
  for (const char* flag : {"--config FILE", "--frames N", "--out DIR", "--matcher elas|sgbm"})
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

}  // namespace
