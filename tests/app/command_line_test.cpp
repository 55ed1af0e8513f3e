// Every program's command line (app/command_line.h), each built binary run as a user would:
// --help and --version exit 0; an unknown flag, a flag without its value, a value out of range,
// a repeated flag and missing or extra positional arguments exit 2 with one line naming the
// problem and the usage line on stderr, before the program does anything. A run that does not
// end within a few seconds is killed and fails: it went on (e.g. the server serving) instead.

#include <chrono>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "support/run_program.h"

namespace {

using Arguments = std::vector<std::string>;

// Refusing a command line takes milliseconds; even the sanitizer build starts in well under this.
constexpr auto kTimeout = std::chrono::seconds(20);

struct Tool {
  const char* name;
  const char* path;         // empty: not built in this configuration (ROVDEPTH_ONLY)
  Arguments positionals;    // the positional arguments it needs, so that only flags are wrong
  Arguments out_of_range;   // a flag and a value outside its range
  const char* expected;     // what the message says was expected instead
  Arguments repeated;       // a flag given twice, each time with a valid value
  const char* needs_value;  // a flag that takes a value
  std::vector<Arguments> wrong_positionals;  // missing or extra ones
};

// ROVDEPTH_*_TOOL are set by tests/app/CMakeLists.txt once every folder is configured.
const Tool kTools[] = {
    {"rovdepth",
     ROVDEPTH_SERVER_TOOL,
     {},
     {"--port", "99999"},
     "0 .. 65535",
     {"--port", "0", "--port", "0"},
     "--bind",
     {{"serve"}}},
    {"rovdepth-evaluate",
     ROVDEPTH_EVALUATE_TOOL,
     {},
     {"--frames", "0"},
     "1 .. 1000",
     {"--frames", "1", "--frames", "2"},
     "--frames",
     {{"extra"}}},
    {"rovdepth-match",
     ROVDEPTH_MATCH_TOOL,
     {"left.png", "right.png", "out.pfm"},
     {"--disp-max", "1024"},
     "1 .. 1023",
     {"--threads", "1", "--threads", "2"},
     "--threads",
     {{}, {"left.png", "right.png"}, {"left.png", "right.png", "out.pfm", "more.pfm"}}},
    {"rovdepth-camera-chain",
     ROVDEPTH_CAMERA_CHAIN_TOOL,
     {"measurements.json"},
     {"--tolerance", "0.5"},
     "(0, 0.1]",
     {"--out", "a.json", "--out", "b.json"},
     "--out",
     {{}, {"measurements.json", "more.json"}}},
    {"rovdepth-bench",
     ROVDEPTH_BENCH_TOOL,
     {},
     {"--runs", "0"},
     "1 .. 1000",
     {"--quick", "--quick"},
     "--runs",
     {{"extra"}}},
    {"rovdepth-pipeline-bench",
     ROVDEPTH_PIPELINE_BENCH_TOOL,
     {},
     {"--viewers", "1"},
     "2 .. 200",
     {"--seconds", "2", "--seconds", "3"},
     "--seconds",
     {{"extra"}}},
};

using rovdepth::test_support::ProgramRun;

std::string Quoted(const Arguments& args) {
  std::string text;
  for (const std::string& arg : args) text += " '" + arg + "'";
  return text;
}

class CommandLine : public ::testing::TestWithParam<Tool> {
 protected:
  void SetUp() override {
    folder_ = std::make_unique<rovdepth::test_support::TestFolder>("rovdepth-command-line");
  }

  ProgramRun RunTool(const Arguments& args) {
    return rovdepth::test_support::RunProgram(GetParam().path, args, folder_->path(), kTimeout);
  }

  // Runs `args` and expects the refusal: exit 2, nothing on stdout, on stderr a line that starts
  // with the tool's name and contains every one of `named`, then the usage line.
  void ExpectRefused(const Arguments& args, const std::vector<std::string>& named) {
    const Tool& tool = GetParam();
    const ProgramRun run = RunTool(args);
    const std::string command = tool.name + Quoted(args);
    EXPECT_FALSE(run.timed_out) << command << ": still running after " << kTimeout.count()
                                << " s instead of refusing the command line\n"
                                << run.err;
    EXPECT_EQ(run.exit_status, 2) << command << "\n" << run.err;
    EXPECT_EQ(run.out, "") << command;
    const std::string prefix = std::string(tool.name) + ": ";
    EXPECT_EQ(run.err.rfind(prefix, 0), 0u) << command << "\n" << run.err;
    const std::string first_line = run.err.substr(0, run.err.find('\n'));
    for (const std::string& word : named)
      EXPECT_NE(first_line.find(word), std::string::npos) << command << ": no " << word << "\n"
                                                          << run.err;
    EXPECT_NE(run.err.find("\nusage: " + std::string(tool.name) + " "), std::string::npos)
        << command << "\n"
        << run.err;
  }

  Arguments With(Arguments args) const {
    Arguments all = GetParam().positionals;
    all.insert(all.end(), args.begin(), args.end());
    return all;
  }

  std::unique_ptr<rovdepth::test_support::TestFolder> folder_;
};

TEST_P(CommandLine, HelpPrintsTheUsageAndExits0) {
  const Tool& tool = GetParam();
  for (const char* flag : {"--help", "-h"}) {
    const ProgramRun run = RunTool({flag});
    EXPECT_EQ(run.exit_status, 0) << flag << "\n" << run.err;
    EXPECT_EQ(run.out.rfind("usage: " + std::string(tool.name) + " ", 0), 0u) << run.out;
    for (const char* word : {"--help", "--version", tool.needs_value})
      EXPECT_NE(run.out.find(word), std::string::npos) << word << "\n" << run.out;
    EXPECT_EQ(run.err, "") << flag;
  }
}

TEST_P(CommandLine, VersionPrintsNameAndVersionAndExits0) {
  const ProgramRun run = RunTool({"--version"});
  EXPECT_EQ(run.exit_status, 0) << run.err;
  EXPECT_EQ(run.out, std::string(GetParam().name) + " " + ROVDEPTH_VERSION + "\n");
  EXPECT_EQ(run.err, "");
}

TEST_P(CommandLine, UnknownFlagExits2) {
  ExpectRefused(With({"--frobnicate"}), {"--frobnicate"});
  ExpectRefused(With({"-z"}), {"-z"});
}

TEST_P(CommandLine, FlagWithoutItsValueExits2) {
  ExpectRefused(With({GetParam().needs_value}), {GetParam().needs_value});
}

TEST_P(CommandLine, ValueOutOfRangeExits2NamingFlagValueAndRange) {
  const Tool& tool = GetParam();
  ExpectRefused(With(tool.out_of_range),
                {tool.out_of_range[0], tool.out_of_range[1], tool.expected});
}

TEST_P(CommandLine, RepeatedFlagExits2) {
  ExpectRefused(With(GetParam().repeated), {GetParam().repeated[0]});
}

TEST_P(CommandLine, MissingOrExtraPositionalExits2) {
  for (const Arguments& args : GetParam().wrong_positionals) ExpectRefused(args, {});
}

// CTest names each case by what this prints: app/EveryProgram/CommandLine.<Case>/<program>.
void PrintTo(const Tool& tool, std::ostream* out) { *out << tool.name; }

// Only the programs this configuration builds (ROVDEPTH_ONLY may leave some out): a case for a
// program that is not here would be a skip that says nothing.
std::vector<Tool> BuiltTools() {
  std::vector<Tool> built;
  for (const Tool& tool : kTools)
    if (*tool.path != '\0') built.push_back(tool);
  return built;
}

INSTANTIATE_TEST_SUITE_P(EveryProgram, CommandLine, ::testing::ValuesIn(BuiltTools()));

// The server's own flags beyond the shared cases.
class ServerCommandLine : public CommandLine {};

TEST_P(ServerCommandLine, AnUnknownLogLevelIsRefused) {
  ExpectRefused({"--log-level", "loud"}, {"--log-level", "debug, info, warning or error", "loud"});
}

std::vector<Tool> ServerIfBuilt() {
  std::vector<Tool> server;
  for (const Tool& tool : BuiltTools())
    if (std::string_view(tool.name) == "rovdepth") server.push_back(tool);
  return server;
}

INSTANTIATE_TEST_SUITE_P(Server, ServerCommandLine, ::testing::ValuesIn(ServerIfBuilt()));

}  // namespace
