// Runs the real rovdepth-camera-chain binary on measurement files written here: a synthetic
// survey with a known answer, and the bad inputs it must refuse with exit status 2.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "geometry/pose_testing.h"
#include "geometry/rigid_transform.h"
#include "support/run_program.h"

namespace rovdepth::geometry {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::rovdepth::geometry::testing::PoseNear;
using ::rovdepth::geometry::testing::RandomPose;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

using RunResult = ::rovdepth::test_support::ProgramRun;
using ::rovdepth::test_support::ReadWholeFile;

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary);
  file << text;
  ASSERT_TRUE(file.good()) << path;
}

class CameraChainTool : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    folder_ = fs::temp_directory_path() /
              ("rovdepth-camera-chain-" + std::to_string(getpid()) + "-" + info->name());
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  // Runs the tool with `args`, stdout and stderr captured in files (no shell involved).
  RunResult Run(const std::vector<std::string>& args) {
    return ::rovdepth::test_support::RunProgram(ROVDEPTH_CAMERA_CHAIN_TOOL, args, folder_);
  }

  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path path = folder_ / name;
    WriteFile(path, text);
    return path;
  }

  fs::path folder_;
};

json TransformJson(const Eigen::Matrix4d& m) {
  return {{"rotation",
           {{m(0, 0), m(0, 1), m(0, 2)}, {m(1, 0), m(1, 1), m(1, 2)}, {m(2, 0), m(2, 1), m(2, 2)}}},
          {"translation_mm", {m(0, 3), m(1, 3), m(2, 3)}}};
}

json MatrixJson(const Eigen::Matrix4d& m) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return {{"matrix", rows}};
}

RigidTransform ParseTransform(const json& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = t.at("rotation").at(r).at(c).get<double>();
    m(r, 3) = t.at("translation_mm").at(r).get<double>();
  }
  EXPECT_EQ(RigidTransform::WhyNotRigid(m, 1e-9), std::nullopt);
  return RigidTransform::FromMatrix(m);
}

// Known answer: random true poses, and what each instrument would report about them.
struct Survey {
  RigidTransform base_from_housing, housing_from_camera, tracker_from_housing, tracker_from_world;
  json Measurements() const {
    const RigidTransform camera_from_world =
        housing_from_camera.inverse() * tracker_from_housing.inverse() * tracker_from_world;
    return {{"comment", "synthetic survey, known answer"},
            {"base_from_housing", TransformJson(base_from_housing.matrix())},
            {"camera_from_world", MatrixJson(camera_from_world.matrix())},
            {"tracker_from_housing", TransformJson(tracker_from_housing.matrix())},
            {"tracker_from_world", TransformJson(tracker_from_world.matrix())}};
  }
};

Survey RandomSurvey(uint64_t seed) {
  std::mt19937_64 rng(seed);
  Survey survey;
  survey.base_from_housing = RandomPose(rng, 800);
  survey.housing_from_camera = RandomPose(rng, 100);
  survey.tracker_from_housing = RandomPose(rng, 3000);
  survey.tracker_from_world = RandomPose(rng, 3000);
  return survey;
}

TEST_F(CameraChainTool, RecoversTheKnownAnswer) {
  const Survey survey = RandomSurvey(1);
  const RunResult run = Run({Write("measurements.json", survey.Measurements().dump()).string()});
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_EQ(run.err, "");  // exactly rigid input: nothing re-orthonormalised
  const json output = json::parse(run.out);
  EXPECT_THAT(ParseTransform(output.at("housing_from_camera")),
              PoseNear(survey.housing_from_camera, 1e-9, 1e-9));
  EXPECT_THAT(ParseTransform(output.at("base_from_camera")),
              PoseNear(survey.base_from_housing * survey.housing_from_camera, 1e-9, 1e-9));
}

TEST_F(CameraChainTool, PrintedFourDecimalInputIsReorthonormalisedWithANote) {
  // The paper's printed base_from_housing (det 1.00006) with otherwise exact measurements.
  json measurements = RandomSurvey(2).Measurements();
  measurements["base_from_housing"] = {
      {"rotation", {{-0.2249, -0.9744, 0}, {-0.5359, 0.1237, 0.8352}, {-0.8138, 0.1878, -0.5500}}},
      {"translation_mm", {679.45, 38.47, 125.80}}};
  const RunResult run = Run({Write("measurements.json", measurements.dump()).string()});
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_THAT(run.err, HasSubstr("note: base_from_housing was re-orthonormalised"));
  const RigidTransform base_from_camera =
      ParseTransform(json::parse(run.out).at("base_from_camera"));
  EXPECT_EQ(RigidTransform::WhyNotRigid(base_from_camera.matrix(), 1e-12), std::nullopt);
}

TEST_F(CameraChainTool, OutWritesTheSameJsonAtomically) {
  const fs::path out = folder_ / "housing_from_camera.json";
  WriteFile(out, "old contents");
  const fs::path in = Write("measurements.json", RandomSurvey(3).Measurements().dump());
  const RunResult run = Run({in.string(), "--out", out.string()});
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_EQ(ReadWholeFile(out), run.out);
  // Only the input and the output are left: the temporary file was renamed, not leaked.
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder_)) {
    names.push_back(entry.path().filename().string());
  }
  EXPECT_THAT(names,
              ::testing::UnorderedElementsAre("measurements.json", "housing_from_camera.json"));
  // Readable like any file written normally, not mkstemp's 0600.
  EXPECT_NE(fs::status(out).permissions() & fs::perms::group_read, fs::perms::none);
}

TEST_F(CameraChainTool, OutputCanBeReadBackAsAMeasurement) {
  // The printed transforms are in the input format: feed housing_from_camera back in as
  // base_from_housing with identities elsewhere, and base_from_camera must equal it.
  const RunResult first =
      Run({Write("measurements.json", RandomSurvey(4).Measurements().dump()).string()});
  ASSERT_EQ(first.exit_status, 0) << first.err;
  const json housing_from_camera = json::parse(first.out).at("housing_from_camera");
  const json identity = TransformJson(Eigen::Matrix4d::Identity());
  const json again = {{"base_from_housing", housing_from_camera},
                      {"camera_from_world", identity},
                      {"tracker_from_housing", identity},
                      {"tracker_from_world", identity}};
  const RunResult second = Run({Write("again.json", again.dump()).string()});
  ASSERT_EQ(second.exit_status, 0) << second.err;
  EXPECT_THAT(ParseTransform(json::parse(second.out).at("base_from_camera")),
              PoseNear(ParseTransform(housing_from_camera), 0, 0));
}

TEST_F(CameraChainTool, RefusesANonRigidMatrixByName) {
  json measurements = RandomSurvey(5).Measurements();
  // Mirror the tracker's view of the target: a reflection (det -1).
  for (int r = 0; r < 3; ++r) {
    measurements["tracker_from_world"]["rotation"][r][2] =
        -measurements["tracker_from_world"]["rotation"][r][2].get<double>();
  }
  const fs::path out = folder_ / "result.json";
  const RunResult run =
      Run({Write("measurements.json", measurements.dump()).string(), "--out", out.string()});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_THAT(run.err, HasSubstr("measurements.json: tracker_from_world is not rigid: its "
                                 "rotation has determinant -1"));
  EXPECT_EQ(run.out, "");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CameraChainTool, RefusesAScaledRotationAndABadLastRow) {
  json measurements = RandomSurvey(6).Measurements();
  json& rotation = measurements["base_from_housing"]["rotation"];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) rotation[r][c] = rotation[r][c].get<double>() * std::cbrt(1.03);
  }
  measurements["camera_from_world"]["matrix"][3] = {0, 0, 1, 1};
  const RunResult run = Run({Write("measurements.json", measurements.dump()).string()});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_THAT(run.err, HasSubstr("base_from_housing is not rigid: its rotation has determinant "
                                 "1.03"));
  EXPECT_THAT(run.err, HasSubstr("camera_from_world is not rigid: its last row"));
}

TEST_F(CameraChainTool, RefusesMalformedJson) {
  const std::string text = RandomSurvey(7).Measurements().dump();
  const RunResult run = Run({Write("broken.json", text.substr(0, text.size() / 2)).string()});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_THAT(run.err, HasSubstr("broken.json: malformed JSON"));
  EXPECT_EQ(run.out, "");
  const RunResult empty = Run({Write("empty.json", "").string()});
  EXPECT_EQ(empty.exit_status, 2);
  EXPECT_THAT(empty.err, HasSubstr("empty.json: malformed JSON"));
  // A number no double can hold is refused the same way, not as an unexpected error.
  json with_marker = RandomSurvey(7).Measurements();
  with_marker["tracker_from_world"]["translation_mm"][0] = 123456.5;
  std::string huge = with_marker.dump();
  huge.replace(huge.find("123456.5"), 8, "1e999");
  const RunResult overflow = Run({Write("huge.json", huge).string()});
  EXPECT_EQ(overflow.exit_status, 2);
  EXPECT_THAT(overflow.err, HasSubstr("huge.json: malformed JSON"));
}

TEST_F(CameraChainTool, RefusesMissingAndUnknownKeys) {
  json measurements = RandomSurvey(8).Measurements();
  measurements.erase("camera_from_world");
  measurements["tracker_from_wrold"] = measurements["tracker_from_world"];
  measurements["tracker_from_housing"].erase("translation_mm");
  const RunResult run = Run({Write("measurements.json", measurements.dump()).string()});
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_THAT(run.err, HasSubstr("measurements.json: camera_from_world: missing"));
  EXPECT_THAT(run.err, HasSubstr("unknown key \"tracker_from_wrold\""));
  EXPECT_THAT(run.err, HasSubstr("tracker_from_housing: \"translation_mm\" is missing"));
}

TEST_F(CameraChainTool, RefusesWrongShapes) {
  struct Case {
    std::string name;
    std::function<void(json&)> spoil;
    std::string expected_error;
  };
  const std::vector<Case> cases = {
      {"two rotation rows", [](json& m) { m["base_from_housing"]["rotation"].erase(2); },
       "base_from_housing.rotation: expected 3 rows of 3 numbers, got 2 rows"},
      {"short row", [](json& m) { m["base_from_housing"]["rotation"][1].erase(0); },
       "base_from_housing.rotation[1]: expected an array of 3 numbers, got an array of 2"},
      {"text entry", [](json& m) { m["tracker_from_world"]["rotation"][0][0] = "1"; },
       "tracker_from_world.rotation[0][0]: expected a number, got string"},
      {"four translation numbers",
       [](json& m) { m["tracker_from_world"]["translation_mm"].push_back(0); },
       "tracker_from_world.translation_mm: expected an array of 3 numbers, got an array of 4"},
      {"matrix of 3 rows", [](json& m) { m["camera_from_world"]["matrix"].erase(3); },
       "camera_from_world.matrix: expected 4 rows of 4 numbers, got 3 rows"},
      {"both forms",
       [](json& m) { m["camera_from_world"]["rotation"] = m["base_from_housing"]["rotation"]; },
       "camera_from_world: give either \"matrix\" or \"rotation\""},
      {"transform is a number", [](json& m) { m["tracker_from_housing"] = 3; },
       "tracker_from_housing: expected an object"},
      {"null entry", [](json& m) { m["tracker_from_housing"]["translation_mm"][2] = nullptr; },
       "tracker_from_housing.translation_mm[2]: expected a number, got null"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    json measurements = RandomSurvey(9).Measurements();
    c.spoil(measurements);
    const RunResult run = Run({Write("measurements.json", measurements.dump()).string()});
    EXPECT_EQ(run.exit_status, 2);
    EXPECT_THAT(run.err, HasSubstr("measurements.json: " + c.expected_error));
    EXPECT_EQ(run.out, "");
  }
  const RunResult array = Run({Write("array.json", "[1, 2, 3]").string()});
  EXPECT_EQ(array.exit_status, 2);
  EXPECT_THAT(array.err, HasSubstr("array.json: expected a JSON object"));
}

TEST_F(CameraChainTool, RefusesBadUsage) {
  const std::string in = Write("measurements.json", RandomSurvey(10).Measurements().dump());
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{{},
                                             {(folder_ / "no-such-file.json").string()},
                                             {folder_.string()},
                                             {in, "--frobnicate"},
                                             {in, "--out"},
                                             {in, "--tolerance", "abc"},
                                             {in, "--tolerance", "0"},
                                             {in, in}}) {
    const RunResult run = Run(args);
    EXPECT_EQ(run.exit_status, 2) << ::testing::PrintToString(args);
    EXPECT_THAT(run.err, HasSubstr("rovdepth-camera-chain: ")) << ::testing::PrintToString(args);
    EXPECT_EQ(run.out, "");
  }
}

TEST_F(CameraChainTool, ToleranceOptionDecidesWhatIsRigidEnough) {
  json measurements = RandomSurvey(11).Measurements();
  measurements["base_from_housing"]["rotation"] = {{1, 0.004, 0}, {0, 1, 0}, {0, 0, 1}};
  const fs::path in = Write("measurements.json", measurements.dump());
  EXPECT_EQ(Run({in.string()}).exit_status, 2);
  const RunResult loose = Run({in.string(), "--tolerance", "0.01"});
  EXPECT_EQ(loose.exit_status, 0) << loose.err;
  EXPECT_THAT(loose.err, HasSubstr("base_from_housing was re-orthonormalised"));
}

TEST_F(CameraChainTool, ReportsAnUnwritableOutputWithStatus1) {
  const fs::path in = Write("measurements.json", RandomSurvey(12).Measurements().dump());
  const RunResult run =
      Run({in.string(), "--out", (folder_ / "missing-folder" / "x.json").string()});
  EXPECT_EQ(run.exit_status, 1);
  EXPECT_THAT(run.err, HasSubstr("missing-folder"));
}

TEST_F(CameraChainTool, HelpDescribesTheInputAndTheOptions) {
  const RunResult run = Run({"--help"});
  EXPECT_EQ(run.exit_status, 0);
  for (const char* word : {"base_from_housing", "camera_from_world", "tracker_from_housing",
                           "tracker_from_world", "rotation", "translation_mm", "matrix", "--out",
                           "--tolerance", "atomically", "exit status"}) {
    EXPECT_THAT(run.out, HasSubstr(word));
  }
}

}  // namespace
}  // namespace rovdepth::geometry
