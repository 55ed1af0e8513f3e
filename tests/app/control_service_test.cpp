// app::ControlService, the live parameters behind the REST routes (issue 8 §2): merge patches
// validated as a whole and applied all or nothing, refusals naming every offending path,
// persistence that survives restarts, corrupt files and kill -9, presets and history.

#include "app/control_service.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <thread>

#include "base/log.h"
#include "config/parameter_registry.h"

namespace rovdepth::app {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using net::Role;

const fs::path kShippedConfig = fs::path(ROVDEPTH_SOURCE_DIR) / "config" / "synthetic-dive.json";
constexpr int64_t kUnixTime = 1797500000;  // 2026-12-17T09:33:20Z

// RFC 7396 appendix A, every example: target, patch, result.
TEST(MergePatch, Rfc7396AppendixA) {
  const std::vector<std::array<const char*, 3>> examples = {
      {R"({"a":"b"})", R"({"a":"c"})", R"({"a":"c"})"},
      {R"({"a":"b"})", R"({"b":"c"})", R"({"a":"b","b":"c"})"},
      {R"({"a":"b"})", R"({"a":null})", R"({})"},
      {R"({"a":"b","b":"c"})", R"({"a":null})", R"({"b":"c"})"},
      {R"({"a":["b"]})", R"({"a":"c"})", R"({"a":"c"})"},
      {R"({"a":"c"})", R"({"a":["b"]})", R"({"a":["b"]})"},
      {R"({"a":{"b":"c"}})", R"({"a":{"b":"d","c":null}})", R"({"a":{"b":"d"}})"},
      {R"({"a":[{"b":"c"}]})", R"({"a":[1]})", R"({"a":[1]})"},
      {R"(["a","b"])", R"(["c","d"])", R"(["c","d"])"},
      {R"({"a":"b"})", R"(["c"])", R"(["c"])"},
      {R"({"a":"foo"})", R"(null)", R"(null)"},
      {R"({"a":"foo"})", R"("bar")", R"("bar")"},
      {R"({"e":null})", R"({"a":1})", R"({"e":null,"a":1})"},
      {R"([1,2])", R"({"a":"b","c":null})", R"({"a":"b"})"},
      {R"({})", R"({"a":{"bb":{"ccc":null}}})", R"({"a":{"bb":{}}})"},
  };
  for (const auto& [target, patch, result] : examples) {
    EXPECT_EQ(MergePatch(json::parse(target), json::parse(patch)), json::parse(result))
        << target << " + " << patch;
  }
}

TEST(MergePatch, DiffIsThePatchBetweenTwoDocuments) {
  const json from = json::parse(R"({"a": 1, "b": {"c": [1, 2], "d": "x"}, "e": true})");
  const json to = json::parse(R"({"a": 1, "b": {"c": [1, 3], "f": 2}, "g": {"h": 0}})");
  const json diff = MergeDiff(from, to);
  EXPECT_EQ(diff, json::parse(R"({"b": {"c": [1, 3], "d": null, "f": 2}, "e": null,
                                  "g": {"h": 0}})"));
  EXPECT_EQ(MergePatch(from, diff), to);
  EXPECT_EQ(MergeDiff(from, from), json::object());
}

// Log lines while it lives.
class LogCapture {
 public:
  LogCapture() {
    log::SetSink([this](std::string_view line) { lines_.emplace_back(line); });
  }
  ~LogCapture() { log::SetSink({}); }
  std::string Joined() const {
    std::string all;
    for (const std::string& line : lines_) all += line + "\n";
    return all;
  }

 private:
  std::vector<std::string> lines_;
};

testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return testing::AssertionSuccess();
  return testing::AssertionFailure() << "\"" << text << "\"\n  does not contain \"" << part << "\"";
}

std::vector<fs::path> FilesStartingWith(const fs::path& folder, const std::string& prefix) {
  std::vector<fs::path> found;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    if (entry.path().filename().string().rfind(prefix, 0) == 0) found.push_back(entry.path());
  }
  return found;
}

json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  return json::parse(in);
}

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

// A state directory per test and an apply function that records what it was given.
class ControlServiceTest : public testing::Test {
 protected:
  void SetUp() override {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    state_ = fs::temp_directory_path() /
             ("rovdepth-control-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(state_);
    config::LoadResult loaded = config::LoadConfig(kShippedConfig);
    ASSERT_TRUE(loaded.ok()) << loaded.error;
    file_config_ = *loaded.config;
    config::ResolveStatePaths(file_config_, state_, {});
  }
  void TearDown() override { fs::remove_all(state_); }

  std::unique_ptr<ControlService> Make() {
    return std::make_unique<ControlService>(
        file_config_,
        [this](const config::RovdepthConfig& next) {
          applied_.push_back(next);
          return static_cast<uint64_t>(100 + applied_.size());
        },
        [] { return kUnixTime; });
  }

  static std::vector<std::string> ProblemPaths(const net::ApiAnswer& answer) {
    std::vector<std::string> paths;
    for (const json& problem : answer.body.at("error").at("problems")) {
      paths.push_back(problem.at("path").get<std::string>());
    }
    return paths;
  }

  fs::path state_;
  config::RovdepthConfig file_config_;
  std::vector<config::RovdepthConfig> applied_;
};

TEST_F(ControlServiceTest, ParamsIsTheEffectiveConfigWithTheArmInline) {
  auto service = Make();
  const json params = service->Params();
  EXPECT_EQ(params, config::ToJson(file_config_));
  EXPECT_TRUE(params.at("arm").is_object());
  EXPECT_TRUE(config::ConfigSchema().Validate(params).empty());
  const json schema = service->ParamsSchema();
  EXPECT_EQ(schema.at("$id"), "urn:rovdepth:params.schema.json");
  // source and joints as the branches the document's types select (config::ParamsSchema).
  const json& source = schema.at("properties").at("source");
  EXPECT_FALSE(source.contains("oneOf"));
  EXPECT_EQ(source.at("properties").at("type").at("const"), params.at("source").at("type"));
  EXPECT_EQ(source.at("properties").at("fps").at("x-effect"), "live");
  EXPECT_EQ(schema.at("properties").at("joints").at("properties").at("type").at("const"),
            params.at("joints").at("type"));
  EXPECT_EQ(service->revision(), 0u);
}

TEST_F(ControlServiceTest, ALiveChangeIsAppliedSavedAndAnnounced) {
  auto service = Make();
  std::vector<json> events;
  service->SetChangeListener([&](const json& event) { events.push_back(event); });
  const net::ApiAnswer answer = service->PatchParams(
      {{"overlay", {{"alpha", 0.3}, {"colormap", "colour-blind-safe"}}}}, Role::kPilot);
  ASSERT_EQ(answer.status, 200) << answer.body.dump();
  EXPECT_EQ(answer.body.at("applies_from_frame"), 101);
  EXPECT_EQ(answer.body.at("changed"), json({"/overlay/alpha", "/overlay/colormap"}));
  EXPECT_EQ(answer.body.at("restart_required"), json::array());
  EXPECT_EQ(answer.body.at("params").at("overlay").at("alpha"), 0.3);
  ASSERT_EQ(applied_.size(), 1u);
  EXPECT_EQ(applied_[0].overlay.alpha, 0.3);
  EXPECT_EQ(applied_[0].overlay.colormap, depth::ColormapKind::kColourBlindSafe);
  EXPECT_EQ(applied_[0].arm_reference, "comas-arm.json");  // the arm as the file named it
  EXPECT_EQ(service->current().overlay.alpha, 0.3);
  EXPECT_EQ(service->Params().at("overlay").at("alpha"), 0.3);
  EXPECT_EQ(service->revision(), 1u);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].at("type"), "params");
  EXPECT_EQ(events[0].at("revision"), 1);
  EXPECT_EQ(events[0].at("applies_from_frame"), 101);
  EXPECT_EQ(events[0].at("changed"), answer.body.at("changed"));
  EXPECT_EQ(events[0].at("params"), service->Params());
  // Saved as the merge patch of the config file's values.
  const json saved = ReadJson(state_ / "params.json");
  EXPECT_EQ(saved.at("revision"), 1);
  EXPECT_EQ(saved.at("patch"),
            json({{"overlay", {{"alpha", 0.3}, {"colormap", "colour-blind-safe"}}}}));
  // The same again changes nothing, applies nothing and counts no revision.
  const net::ApiAnswer again = service->PatchParams({{"overlay", {{"alpha", 0.3}}}}, Role::kPilot);
  EXPECT_EQ(again.status, 200);
  EXPECT_EQ(again.body.at("changed"), json::array());
  EXPECT_TRUE(again.body.at("applies_from_frame").is_null());
  EXPECT_EQ(applied_.size(), 1u);
  EXPECT_EQ(service->revision(), 1u);
}

TEST_F(ControlServiceTest, AllOrNothingNamingEveryOffendingPath) {
  auto service = Make();
  const json before = service->Params();
  const json patch = {
      {"overlay", {{"alpha", 2}, {"glow", true}}},                   // range, unknown key
      {"source", {{"fps", "fast"}, {"haze", 0.1}}},                  // type (and one good value)
      {"matcher", {{"type", "bm"}, {"sgbm", {{"block_size", 4}}}}},  // enum, odd rule
      {"arm", {{"name", "another arm"}}},                            // read-only
      {"rig", {{"left", {{"fx_px", 800}}}}},                         // read-only calibration
  };
  const net::ApiAnswer answer = service->PatchParams(patch, Role::kPilot);
  ASSERT_EQ(answer.status, 422) << answer.body.dump();
  const json& error = answer.body.at("error");
  EXPECT_EQ(error.at("status"), 422);
  EXPECT_EQ(error.at("code"), "invalid_params");
  const std::vector<std::string> paths = ProblemPaths(answer);
  for (const char* path : {"/overlay/alpha", "/overlay/glow", "/source/fps", "/matcher/type",
                           "/matcher/sgbm/block_size", "/arm/name", "/rig/left/fx_px"}) {
    EXPECT_NE(std::find(paths.begin(), paths.end(), path), paths.end()) << path;
  }
  EXPECT_EQ(paths.size(), 7u) << error.dump(1);
  for (const json& problem : error.at("problems")) {
    if (problem.at("path") == "/overlay/alpha") {
      EXPECT_EQ(problem.at("value"), 2);
      EXPECT_TRUE(Contains(problem.at("expected"), "at most 1"));
    }
    if (problem.at("path") == "/arm/name") {
      EXPECT_TRUE(Contains(problem.at("expected"), "read-only"));
      EXPECT_EQ(problem.at("value"), "another arm");
    }
  }
  EXPECT_EQ(service->Params(), before);  // nothing changed, not even the good haze value
  EXPECT_TRUE(applied_.empty());
  EXPECT_FALSE(fs::exists(state_ / "params.json"));
  EXPECT_EQ(service->revision(), 0u);
  EXPECT_EQ(service->ParamsHistory().at("changes"), json::array());
}

TEST_F(ControlServiceTest, CrossFieldRulesNameThePathTheChangeTouched) {
  auto service = Make();
  net::ApiAnswer answer =
      service->PatchParams({{"overlay", {{"min_distance_mm", 2000}}}}, Role::kPilot);
  ASSERT_EQ(answer.status, 422);
  ASSERT_EQ(ProblemPaths(answer), std::vector<std::string>{"/overlay/min_distance_mm"});
  EXPECT_TRUE(Contains(answer.body.dump(), "below /overlay/max_distance_mm = 1500"));
  answer = service->PatchParams({{"matcher", {{"elas", {{"disp_max", 0}}}}}}, Role::kPilot);
  ASSERT_EQ(answer.status, 422);
  EXPECT_EQ(ProblemPaths(answer), std::vector<std::string>{"/matcher/elas/disp_max"});
  // Both ends moved together is fine.
  answer = service->PatchParams(
      {{"overlay", {{"min_distance_mm", 2000}, {"max_distance_mm", 3000}}}}, Role::kPilot);
  EXPECT_EQ(answer.status, 200) << answer.body.dump();
  // A rule only binding knows (the principal point must stay inside a smaller image) is named
  // by the pointer binding gives.
  answer = service->PatchParams({{"rig", {{"image_width_px", 640}}}}, Role::kPilot);
  ASSERT_EQ(answer.status, 422);
  EXPECT_EQ(ProblemPaths(answer), std::vector<std::string>{"/rig/left/cx_px"});
  EXPECT_EQ(answer.body.at("error").at("problems")[0].at("value"), 641.2);
  EXPECT_TRUE(Contains(answer.body.at("error").at("problems")[0].at("expected"),
                       "a principal point inside the image"));
}

TEST_F(ControlServiceTest, ReadOnlyPartsCannotBeChangedOrRemoved) {
  auto service = Make();
  for (const json& patch :
       {json{{"housing_from_camera", {{"translation_mm", {0, 0, 0}}}}},
        json{{"state", {{"directory", "/tmp/elsewhere"}}}},
        json{{"access", {{"open_reads", "always"}}}}, json{{"source", {{"seed", 7}}}},
        json{{"joints", {{"rate_hz", 10}}}}, json{{"rig", {{"status", nullptr}}}}}) {
    const net::ApiAnswer answer = service->PatchParams(patch, Role::kPilot);
    ASSERT_EQ(answer.status, 422) << patch.dump();
    ASSERT_EQ(answer.body.at("error").at("problems").size(), 1u) << answer.body.dump();
    EXPECT_TRUE(Contains(answer.body.at("error").at("problems")[0].at("expected"), "read-only"));
  }
  EXPECT_TRUE(applied_.empty());
  // Not an object at all.
  EXPECT_EQ(service->PatchParams(json::array({1}), Role::kPilot).status, 422);
  // An observer may not write (the server checks first; this is the second line).
  EXPECT_EQ(service->PatchParams({{"overlay", {{"alpha", 0.2}}}}, Role::kObserver).status, 403);
}

TEST_F(ControlServiceTest, RestartParametersAreSavedButWaitForARestart) {
  auto service = Make();
  net::ApiAnswer answer = service->PatchParams({{"server", {{"port", 9000}}}}, Role::kPilot);
  ASSERT_EQ(answer.status, 200) << answer.body.dump();
  EXPECT_EQ(answer.body.at("restart_required"), json({"/server/port"}));
  EXPECT_EQ(answer.body.at("changed"), json({"/server/port"}));
  EXPECT_TRUE(answer.body.at("applies_from_frame").is_null());  // nothing running changed
  EXPECT_TRUE(applied_.empty());
  EXPECT_EQ(service->current().server.port, 8080);             // keeps running as started
  EXPECT_EQ(service->Params().at("server").at("port"), 9000);  // the accepted value
  // A live change still applies, with the running port.
  answer = service->PatchParams({{"overlay", {{"alpha", 0.2}}}}, Role::kPilot);
  ASSERT_EQ(answer.status, 200);
  EXPECT_EQ(answer.body.at("restart_required"), json({"/server/port"}));
  ASSERT_EQ(applied_.size(), 1u);
  EXPECT_EQ(applied_[0].server.port, 8080);
  // After a restart it is in force.
  service.reset();
  auto restarted = Make();
  EXPECT_EQ(restarted->current().server.port, 9000);
  answer = restarted->PatchParams({{"overlay", {{"alpha", 0.25}}}}, Role::kPilot);
  EXPECT_EQ(answer.body.at("restart_required"), json::array());
}

TEST_F(ControlServiceTest, ANewElasPresetStartsFromItsOwnValues) {
  auto service = Make();
  const net::ApiAnswer answer = service->PatchParams(
      {{"matcher", {{"elas", {{"preset", "middlebury"}, {"threads", 1}}}}}}, Role::kPilot);
  ASSERT_EQ(answer.status, 200) << answer.body.dump();
  const json& elas = answer.body.at("params").at("matcher").at("elas");
  EXPECT_EQ(elas.at("support_threshold"), stereo::ElasParams::Middlebury().support_threshold);
  EXPECT_EQ(elas.at("ipol_gap_width"), stereo::ElasParams::Middlebury().ipol_gap_width);
  EXPECT_EQ(elas.at("threads"), 1);
  ASSERT_EQ(applied_.size(), 1u);
  EXPECT_EQ(applied_[0].elas_preset, config::ElasPreset::kMiddlebury);
  EXPECT_TRUE(applied_[0].elas.filter_median);
}

TEST_F(ControlServiceTest, ChangesAreRestoredAtTheNextStartWithALogLine) {
  {
    auto service = Make();
    ASSERT_EQ(service->PatchParams({{"source", {{"haze", 0.2}}}}, Role::kPilot).status, 200);
    ASSERT_EQ(service->PatchParams({{"matcher", {{"type", "sgbm"}}}}, Role::kPilot).status, 200);
  }
  LogCapture log;
  auto restored = Make();
  EXPECT_EQ(restored->current().synthetic_dive.haze, 0.2);
  EXPECT_EQ(restored->current().matcher_type, config::MatcherType::kSgbm);
  EXPECT_EQ(restored->Params().at("source").at("haze"), 0.2);
  EXPECT_EQ(restored->revision(), 2u);
  EXPECT_TRUE(applied_.size() == 2u);  // the restore itself applies nothing: the rig is built
  EXPECT_TRUE(Contains(log.Joined(), "restored 2 changed parameters (revision 2) from " +
                                         (state_ / "params.json").string()));
  EXPECT_TRUE(Contains(log.Joined(), "/matcher/type"));
  // An edit of the config file shows wherever no change overrides it.
  file_config_.overlay.alpha = 0.9;
  auto after_edit = Make();
  EXPECT_EQ(after_edit->current().overlay.alpha, 0.9);
  EXPECT_EQ(after_edit->current().synthetic_dive.haze, 0.2);
}

TEST_F(ControlServiceTest, ACorruptStateFileIsMovedAsideAndTheConfigUsed) {
  fs::create_directories(state_);
  WriteText(state_ / "params.json", "{\"format\": 1, \"revision\": 2, \"patch\": {\"ov");
  LogCapture log;
  auto service = Make();
  EXPECT_EQ(service->Params(), config::ToJson(file_config_));
  EXPECT_FALSE(fs::exists(state_ / "params.json"));
  const auto aside = FilesStartingWith(state_, "params.json.corrupt-");
  ASSERT_EQ(aside.size(), 1u);
  EXPECT_EQ(aside[0].filename(), "params.json.corrupt-" + std::to_string(kUnixTime));
  EXPECT_TRUE(Contains(log.Joined(), (state_ / "params.json").string() + " refused: not JSON"));
  // And the service works on: the next change is saved afresh.
  EXPECT_EQ(service->PatchParams({{"overlay", {{"alpha", 0.4}}}}, Role::kPilot).status, 200);
  EXPECT_EQ(ReadJson(state_ / "params.json").at("patch"), json({{"overlay", {{"alpha", 0.4}}}}));
}

TEST_F(ControlServiceTest, AStateFileThatNoLongerFitsIsRefusedByName) {
  fs::create_directories(state_);
  for (const json& patch : {json{{"overlay", {{"alpha", 7}}}},             // out of range
                            json{{"overlay", {{"jpeg_quality", 80}}}},     // moved by an upgrade
                            json{{"rig", {{"left", {{"fx_px", 900}}}}}}})  // read-only
  {
    WriteText(state_ / "params.json",
              json({{"format", 1}, {"revision", 4}, {"patch", patch}}).dump());
    LogCapture log;
    auto service = Make();
    EXPECT_EQ(service->Params(), config::ToJson(file_config_)) << patch.dump();
    EXPECT_EQ(service->revision(), 0u);
    EXPECT_FALSE(fs::exists(state_ / "params.json"));
    EXPECT_TRUE(Contains(log.Joined(), "params.json refused: it does not fit"));
    EXPECT_TRUE(Contains(log.Joined(), patch.flatten().begin().key()));
    for (const fs::path& file : FilesStartingWith(state_, "params.json.corrupt-")) {
      fs::remove(file);
    }
  }
  // JSON of the wrong shape.
  WriteText(state_ / "params.json", R"({"overlay": {"alpha": 0.3}})");
  LogCapture log;
  auto service = Make();
  EXPECT_TRUE(Contains(log.Joined(), "refused: expected {\"format\": 1"));
  EXPECT_EQ(FilesStartingWith(state_, "params.json.corrupt-").size(), 1u);
}

TEST_F(ControlServiceTest, AChangeThatCannotBeSavedIsNotMade) {
  // The state directory cannot exist: its parent is a file.
  fs::create_directories(state_);
  WriteText(state_ / "a-file", "");
  file_config_.state.directory = state_ / "a-file" / "state";
  auto service = Make();
  const json before = service->Params();
  const net::ApiAnswer answer = service->PatchParams({{"overlay", {{"alpha", 0.2}}}}, Role::kPilot);
  EXPECT_EQ(answer.status, 500);
  EXPECT_EQ(answer.body.at("error").at("code"), "state_not_saved");
  EXPECT_EQ(service->Params(), before);
  EXPECT_TRUE(applied_.empty());
  EXPECT_EQ(service->revision(), 0u);
}

TEST_F(ControlServiceTest, PresetsCrudApplyAndPersist) {
  auto service = Make();
  const json presets = service->Presets();
  json names = json::array();
  for (const json& preset : presets.at("presets")) names.push_back(preset.at("name"));
  EXPECT_EQ(names, json({"clear-water", "turbid"}));  // the built-in examples, saved at first start
  EXPECT_TRUE(fs::exists(state_ / "presets.json"));

  const json patch = {{"source", {{"haze", 0.3}}}, {"overlay", {{"max_distance_mm", 900}}}};
  EXPECT_EQ(service->PutPreset("dusk", patch, Role::kPilot).status, 201);
  EXPECT_EQ(service->PutPreset("dusk", patch, Role::kPilot).status, 200);
  const net::ApiAnswer bad = service->PutPreset(
      "broken", {{"overlay", {{"alpha", -1}}}, {"arm", {{"name", "x"}}}}, Role::kPilot);
  EXPECT_EQ(bad.status, 422);
  EXPECT_EQ(ProblemPaths(bad), std::vector<std::string>({"/overlay/alpha", "/arm/name"}));
  EXPECT_EQ(service->GetPreset("broken").status, 404);
  EXPECT_EQ(service->PutPreset("no spaces", patch, Role::kPilot).status, 404);
  EXPECT_EQ(service->PutPreset("dusk", patch, Role::kObserver).status, 403);
  EXPECT_TRUE(applied_.empty());  // saving a preset applies nothing

  const net::ApiAnswer got = service->GetPreset("dusk");
  ASSERT_EQ(got.status, 200);
  EXPECT_EQ(got.body, json({{"name", "dusk"}, {"patch", patch}}));

  const net::ApiAnswer applied = service->ApplyPreset("dusk", Role::kPilot);
  ASSERT_EQ(applied.status, 200) << applied.body.dump();
  EXPECT_EQ(applied.body.at("changed"), json({"/overlay/max_distance_mm", "/source/haze"}));
  ASSERT_EQ(applied_.size(), 1u);
  EXPECT_EQ(applied_[0].overlay.max_distance_mm, 900);
  const json history = service->ParamsHistory().at("changes");
  ASSERT_EQ(history.size(), 1u);
  EXPECT_EQ(history[0].at("source"), "preset dusk");
  EXPECT_EQ(service->ApplyPreset("nothing-here", Role::kPilot).status, 404);
  EXPECT_EQ(service->ApplyPreset("turbid", Role::kPilot).status, 200);
  EXPECT_EQ(service->current().synthetic_dive.haze, 0.9);

  service.reset();
  auto restarted = Make();
  EXPECT_EQ(restarted->GetPreset("dusk").body.at("patch"), patch);
  EXPECT_EQ(restarted->DeletePreset("dusk", Role::kPilot).status, 204);
  EXPECT_EQ(restarted->DeletePreset("dusk", Role::kPilot).status, 404);
  EXPECT_EQ(restarted->GetPreset("dusk").status, 404);
  restarted.reset();
  auto again = Make();
  EXPECT_EQ(again->GetPreset("dusk").status, 404);
  EXPECT_EQ(again->GetPreset("clear-water").status, 200);  // a deleted preset stays deleted
}

TEST_F(ControlServiceTest, HistoryIsBoundedNewestLastAndPersisted) {
  auto service = Make();
  const size_t changes = ControlService::kHistoryLength + 5;
  for (size_t i = 0; i < changes; ++i) {
    const json patch = {{"overlay", {{"alpha", 0.001 * static_cast<double>(i + 1)}}}};
    ASSERT_EQ(service->PatchParams(patch, Role::kPilot).status, 200);
  }
  json history = service->ParamsHistory().at("changes");
  ASSERT_EQ(history.size(), ControlService::kHistoryLength);
  const json& newest = history.back();
  EXPECT_EQ(newest.at("time"), "2026-12-17T09:33:20Z");
  EXPECT_EQ(newest.at("role"), "pilot");
  EXPECT_EQ(newest.at("source"), "patch");
  ASSERT_EQ(newest.at("changes").size(), 1u);
  EXPECT_EQ(newest.at("changes")[0].at("path"), "/overlay/alpha");
  EXPECT_DOUBLE_EQ(newest.at("changes")[0].at("old").get<double>(), 0.001 * (changes - 1));
  EXPECT_DOUBLE_EQ(newest.at("changes")[0].at("new").get<double>(), 0.001 * changes);
  EXPECT_DOUBLE_EQ(history.front().at("changes")[0].at("new").get<double>(), 0.006);
  EXPECT_EQ(service->revision(), changes);
  service.reset();
  auto restarted = Make();
  EXPECT_EQ(restarted->ParamsHistory().at("changes"), history);
  EXPECT_EQ(restarted->revision(), changes);
}

TEST_F(ControlServiceTest, TwoThreadsCannotTearIt) {
  auto service = Make();
  const auto writer = [&](double base) {
    for (int i = 0; i < 40; ++i) {
      const json patch = {{"overlay", {{"alpha", base + 0.001 * i}}}};
      EXPECT_EQ(service->PatchParams(patch, Role::kPilot).status, 200);
      EXPECT_TRUE(config::ConfigSchema().Validate(service->Params()).empty());
    }
  };
  std::thread first(writer, 0.1);
  std::thread second(writer, 0.5);
  first.join();
  second.join();
  EXPECT_EQ(service->revision(), 80u);
  EXPECT_EQ(applied_.size(), 80u);
  EXPECT_EQ(ReadJson(state_ / "params.json").at("revision"), 80);
}

// kill -9 at random moments while a child process saves changes in a loop: what is on disk is
// always a whole document, the old or a new one, that the next start restores without refusing.
TEST_F(ControlServiceTest, KillNineWhileSavingLeavesAWholeState) {
  { auto first = Make(); }  // presets.json written once, before the children
  std::mt19937 random(8);
  std::uniform_int_distribution<int> delay_us(1000, 60000);
  std::set<double> seen_alphas;
  int interrupted_saves = 0;
  for (int round = 0; round < 25; ++round) {
    // The child says when its first save is done, so that the kill falls among saves however
    // slow its start is (under the sanitizers it takes longer than the random delay).
    int ready[2];
    ASSERT_EQ(::pipe(ready), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(ready[0]);
      log::SetLevel(log::Level::kError);
      ControlService writer(
          file_config_, [](const config::RovdepthConfig&) { return 1; }, [] { return kUnixTime; });
      for (int i = 0;; ++i) {
        // Values differ from round to round, so that what survives shows which save it was.
        const json patch = {{"overlay", {{"alpha", 0.01 * ((round * 7 + i) % 90 + 1)}}},
                            {"source", {{"haze", 0.01 * (i % 50)}}}};
        writer.PatchParams(patch, Role::kPilot);
        if (i == 0) {
          const char byte = 1;
          (void)!::write(ready[1], &byte, 1);
          ::close(ready[1]);
        }
      }
    }
    ::close(ready[1]);
    char byte = 0;
    ASSERT_EQ(::read(ready[0], &byte, 1), 1) << "the child never saved";
    ::close(ready[0]);
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(random)));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));

    if (fs::exists(state_ / "params.json")) {
      const json saved = ReadJson(state_ / "params.json");  // throws (fails) if torn
      EXPECT_TRUE(saved.contains("patch"));
    }
    // A save the kill interrupted leaves its temporary file (the next start removes it).
    if (!FilesStartingWith(state_, ".").empty()) ++interrupted_saves;
    LogCapture log;
    auto restored = Make();
    EXPECT_TRUE(FilesStartingWith(state_, "params.json.corrupt-").empty()) << log.Joined();
    EXPECT_TRUE(FilesStartingWith(state_, "history.json.corrupt-").empty()) << log.Joined();
    EXPECT_TRUE(FilesStartingWith(state_, "presets.json.corrupt-").empty()) << log.Joined();
    EXPECT_TRUE(config::ConfigSchema().Validate(restored->Params()).empty());
    EXPECT_TRUE(FilesStartingWith(state_, ".").empty()) << "temporary files left";
    seen_alphas.insert(restored->current().overlay.alpha);
    if (fs::exists(state_ / "history.json")) ReadJson(state_ / "history.json");
  }
  // The kills landed at different moments (different saved states).
  EXPECT_GT(seen_alphas.size(), 5u);
  EXPECT_GT(interrupted_saves, 0) << "no kill landed inside a save";
  std::cout << interrupted_saves << " of 25 kills landed inside a save\n";
}

}  // namespace
}  // namespace rovdepth::app
