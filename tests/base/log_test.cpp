// The logger: one whole line per message with a monotonic timestamp, the level and the component;
// lines below the level dropped; a throttle that lets one message through per interval and says
// how many it held back.

#include <cctype>
#include <chrono>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/log.h"

namespace rovdepth::log {
namespace {
using namespace std::chrono_literals;

// Whether `line` is "[  seconds.mmm] " + `rest` + newline. (Not std::regex: GCC 12 warns inside
// it at -O1 under the sanitizers, which -Werror turns into a failed build.)
bool IsLine(const std::string& line, const std::string& rest) {
  const size_t close = line.find("] ");
  if (line.empty() || line[0] != '[' || close == std::string::npos) return false;
  const std::string stamp = line.substr(1, close - 1);
  const size_t dot = stamp.find('.');
  if (dot == std::string::npos || stamp.size() - dot - 1 != 3) return false;
  for (size_t i = 0; i < stamp.size(); ++i) {
    const char c = stamp[i];
    if (!(std::isdigit(static_cast<unsigned char>(c)) || c == ' ' || i == dot)) return false;
  }
  return line.substr(close + 2) == rest + "\n";
}

class LogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SetSink([this](std::string_view line) { lines.emplace_back(line); });
    SetLevel(Level::kInfo);
  }
  void TearDown() override {
    SetSink({});
    SetLevel(Level::kInfo);
  }
  std::vector<std::string> lines;
};

TEST_F(LogTest, ALineCarriesTimeLevelComponentAndMessage) {
  Info("pipeline", "matched ", 3, " frames");
  Error("net", "lws says hello\n");  // lws's lines end in a newline: no empty line follows
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_TRUE(IsLine(lines[0], "I pipeline: matched 3 frames")) << lines[0];
  EXPECT_TRUE(IsLine(lines[1], "E net: lws says hello")) << lines[1];
  EXPECT_FALSE(IsLine("[12.3] I x: y\n", "I x: y")) << "a stamp without milliseconds";
}

TEST_F(LogTest, AMessageIsAlwaysOneLine) {
  Warning("net", "bad request: GET /x\n[    1.000] E forged: line\r\n");
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].find("bad request: GET /x [    1.000] E forged: line\n"), std::string::npos)
      << lines[0];
  EXPECT_EQ(lines[0].find('\n'), lines[0].size() - 1);
}

TEST_F(LogTest, LinesBelowTheLevelAreDropped) {
  Debug("x", "hidden");
  SetLevel(Level::kWarning);
  Info("x", "hidden too");
  Warning("x", "shown");
  Error("x", "shown");
  SetLevel(Level::kDebug);
  Debug("x", "shown");
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_NE(lines[0].find("] W x: shown"), std::string::npos) << lines[0];
  EXPECT_NE(lines[2].find("] D x: shown"), std::string::npos) << lines[2];
}

TEST_F(LogTest, LevelsParseByName) {
  Level level = Level::kInfo;
  EXPECT_TRUE(ParseLevel("debug", level));
  EXPECT_EQ(level, Level::kDebug);
  EXPECT_TRUE(ParseLevel("error", level));
  EXPECT_EQ(level, Level::kError);
  EXPECT_FALSE(ParseLevel("loud", level));
  EXPECT_EQ(level, Level::kError) << "a refused name changed the level";
  EXPECT_EQ(LevelName(Level::kWarning), "warning");
}

TEST_F(LogTest, AThrottleLetsOneThroughPerIntervalAndCountsTheRest) {
  Throttle throttle(1s);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(throttle.Write(Level::kError, "match", "failed", t0));
  for (int i = 1; i <= 4; ++i)
    EXPECT_FALSE(throttle.Write(Level::kError, "match", "failed", t0 + i * 100ms));
  EXPECT_EQ(throttle.suppressed(), 4u);
  EXPECT_TRUE(throttle.Write(Level::kError, "match", "failed again", t0 + 1100ms));
  EXPECT_EQ(throttle.suppressed(), 0u);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[1].find("failed again (and 4 like it held back since the last)"),
            std::string::npos)
      << lines[1];
}

}  // namespace
}  // namespace rovdepth::log
