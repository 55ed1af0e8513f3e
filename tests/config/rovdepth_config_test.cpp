// Loading, refusing, writing back and saving configurations. Bad configs are variations of the
// shipped ones, written into a temporary folder per test.

#include "config/rovdepth_config.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <set>

namespace rovdepth::config {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kSourceDir = ROVDEPTH_SOURCE_DIR;
const fs::path kShippedConfig = kSourceDir / "config" / "synthetic-dive.json";
const fs::path kShippedArm = kSourceDir / "config" / "comas-arm.json";
constexpr double kPi = std::numbers::pi;

json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  EXPECT_TRUE(in) << "cannot open " << file;
  return json::parse(in);
}

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return testing::AssertionSuccess();
  return testing::AssertionFailure() << "\"" << text << "\"\n  does not contain \"" << part << "\"";
}

// A scratch folder with copies of the shipped files, edited per test.
class ConfigFiles : public testing::Test {
 protected:
  void SetUp() override {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    folder_ = fs::temp_directory_path() / ("rovdepth-config-" + std::to_string(::getpid()) + "-" +
                                           info->test_suite_name() + "-" + info->name());
    fs::remove_all(folder_);
    fs::create_directories(folder_);
    config_ = ReadJson(kShippedConfig);
    arm_ = ReadJson(kShippedArm);
  }
  void TearDown() override { fs::remove_all(folder_); }

  // Writes config_ and arm_ (as "comas-arm.json" beside it) and loads the config.
  LoadResult Load() {
    WriteText(folder_ / "comas-arm.json", arm_.dump(2));
    WriteText(config_file(), config_.dump(2));
    return LoadConfig(config_file());
  }
  std::string Refusal() {
    const LoadResult result = Load();
    EXPECT_FALSE(result.ok()) << "accepted a bad config";
    return result.error;
  }
  fs::path config_file() const { return folder_ / "dive.json"; }

  fs::path folder_;
  json config_;
  json arm_;
};

// What is checked here is what the paper fixes and what loading does with it: the arm file is
// found beside the config, Table 1 (CoMAS arm DH parameters) and the joint limits arrive in
// radians, eq. (5) composes base_from_camera, and a value's "status" note is kept. The dive's own
// choices (rig, matcher, port, the plausible four-bar and tool values) are the config's to
// change and are not pinned here.
TEST(ShippedConfig, SyntheticDiveLoadsWithTheArmOfThePaper) {
  const LoadResult result = LoadConfig(kShippedConfig);
  ASSERT_TRUE(result.ok()) << result.error;
  const RovdepthConfig& config = *result.config;
  EXPECT_EQ(config.file, kShippedConfig);
  EXPECT_EQ(config.arm_reference, "comas-arm.json");
  EXPECT_EQ(config.arm.file, kShippedConfig.parent_path() / "comas-arm.json");

  // Table 1, converted to radians once.
  const geometry::ArmParameters& arm = config.arm.parameters;
  EXPECT_DOUBLE_EQ(arm.dh[0].theta_offset_rad, 0);
  EXPECT_DOUBLE_EQ(arm.dh[0].d_mm, 229);
  EXPECT_DOUBLE_EQ(arm.dh[0].a_mm, 0);
  EXPECT_DOUBLE_EQ(arm.dh[0].alpha_rad, kPi / 2);
  EXPECT_DOUBLE_EQ(arm.dh[1].theta_offset_rad, 0);
  EXPECT_DOUBLE_EQ(arm.dh[1].d_mm, 0);
  EXPECT_DOUBLE_EQ(arm.dh[1].a_mm, 450);
  EXPECT_DOUBLE_EQ(arm.dh[1].alpha_rad, kPi);
  EXPECT_DOUBLE_EQ(arm.dh[2].theta_offset_rad, kPi / 2);
  EXPECT_DOUBLE_EQ(arm.dh[2].d_mm, 0);
  EXPECT_DOUBLE_EQ(arm.dh[2].a_mm, 0);
  EXPECT_DOUBLE_EQ(arm.dh[2].alpha_rad, -kPi / 2);
  EXPECT_DOUBLE_EQ(arm.dh[3].theta_offset_rad, 0);
  EXPECT_DOUBLE_EQ(arm.dh[3].d_mm, 225);
  EXPECT_DOUBLE_EQ(arm.dh[3].a_mm, 0);
  EXPECT_DOUBLE_EQ(arm.dh[3].alpha_rad, 0);
  // The paper's joint limits, degrees in the file.
  EXPECT_DOUBLE_EQ(arm.limits[0].min_rad, -kPi / 2);
  EXPECT_DOUBLE_EQ(arm.limits[0].max_rad, 20 * kPi / 180);
  EXPECT_DOUBLE_EQ(arm.limits[3].max_rad, kPi);
  EXPECT_DOUBLE_EQ(arm.limits[4].max_rad, kPi / 2);

  // Sign convention of right_from_left (points of the left camera's frame into the right's):
  // the right camera sits at +x of {C}, so the translation points to -x.
  EXPECT_LT(config.rig.right_from_left.translation_mm().x(), 0);

  // Paper eq. (5).
  EXPECT_TRUE(config.base_from_camera().IsApprox(
      config.arm.base_from_housing * config.housing_from_camera, 1e-12, 1e-9));
  EXPECT_EQ(config.statuses.count("/arm/four_bar"), 1u);
  EXPECT_TRUE(Contains(config.statuses.at("/arm/four_bar"), "to be measured on the vehicle"));
}

TEST(ShippedConfig, PaperBaseFromHousingIsAcceptedAndReorthonormalisedWithANote) {
  const LoadResult result = LoadConfig(kShippedConfig);
  ASSERT_TRUE(result.ok()) << result.error;
  const Eigen::Matrix3d& rotation = result.config->arm.base_from_housing.rotation();
  Eigen::Matrix3d printed;
  printed << -0.2249, -0.9744, 0, -0.5359, 0.1237, 0.8352, -0.8138, 0.1878, -0.5500;
  EXPECT_NEAR(printed.determinant(), 1.00006, 1e-5);
  EXPECT_LT((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
            1e-12);
  EXPECT_NEAR(rotation.determinant(), 1, 1e-12);
  EXPECT_LT((rotation - printed).cwiseAbs().maxCoeff(), 1e-4);  // within the printed decimals
  EXPECT_TRUE(result.config->arm.base_from_housing.translation_mm().isApprox(
      Eigen::Vector3d(679.45, 38.47, 125.80)));
  bool noted = false;
  for (const std::string& note : result.config->notes) {
    if (note.find("re-orthonormalised /base_from_housing") == std::string::npos) continue;
    noted = true;
    EXPECT_TRUE(Contains(note, "comas-arm.json"));
    EXPECT_TRUE(Contains(note, "det 1.00006"));
  }
  EXPECT_TRUE(noted) << "no re-orthonormalisation note";
  // The ones rigid to 1e-9 (written with 12 decimals) are used as given, without a note.
  for (const std::string& note : result.config->notes) {
    if (note.find("re-orthonormalised") == std::string::npos) continue;
    EXPECT_FALSE(Contains(note, "housing_from_camera")) << note;
    EXPECT_FALSE(Contains(note, "right_from_left")) << note;
  }
}

TEST(ShippedConfig, ArmFileValidatesOnItsOwnAndTheConfigAgainstTheRoot) {
  EXPECT_TRUE(ConfigSchema().Validate(ReadJson(kShippedArm), kArmFileSchema).empty());
  EXPECT_TRUE(ConfigSchema().Validate(ReadJson(kShippedConfig), kConfigFileSchema).empty());
  // The arm file is not a config file, nor the other way round.
  EXPECT_FALSE(ConfigSchema().Validate(ReadJson(kShippedArm), kConfigFileSchema).empty());
  EXPECT_FALSE(ConfigSchema().Validate(ReadJson(kShippedConfig), kArmFileSchema).empty());
}

// ToJson writes every bound field; the schema lists every field. Equal key sets mean the
// binding table and the schema agree (the build already checks table vs struct).
TEST(ShippedConfig, ToJsonWritesExactlyTheSchemasFields) {
  LoadResult result = LoadConfig(kShippedConfig);
  ASSERT_TRUE(result.ok()) << result.error;
  ResolveStatePaths(*result.config, "", StateEnvironment{std::nullopt, "/home/diver"});
  const json effective = ToJson(*result.config);
  const json& schema = ConfigSchema().document();
  const auto keys = [](const json& object) {
    std::set<std::string> out;
    for (auto it = object.begin(); it != object.end(); ++it) {
      if (it.key() != "status") out.insert(it.key());
    }
    return out;
  };
  const auto schema_keys = [&](const std::string& pointer) {
    return keys(schema.at(json::json_pointer(pointer)).at("properties"));
  };
  EXPECT_EQ(keys(effective), schema_keys(""));
  // source and joints: the branches of their unions that the shipped config's tags select.
  EXPECT_EQ(keys(effective["source"]), schema_keys("/$defs/source_synthetic"));
  EXPECT_EQ(keys(effective["joints"]), schema_keys("/$defs/joints_simulated"));
  EXPECT_EQ(keys(effective["matcher"]["sgbm"]), schema_keys("/$defs/sgbm"));
  EXPECT_EQ(keys(effective["matcher"]["elas"]), schema_keys("/$defs/elas"));
  EXPECT_EQ(keys(effective["overlay"]), schema_keys("/properties/overlay"));
  EXPECT_EQ(keys(effective["nearest_surface"]), schema_keys("/properties/nearest_surface"));
  EXPECT_EQ(keys(effective["staleness"]), schema_keys("/properties/staleness"));
  EXPECT_EQ(keys(effective["server"]), schema_keys("/properties/server"));
  EXPECT_EQ(keys(effective["rig"]), schema_keys("/properties/rig"));
  // An OpenCV camera: "model" is its default and is not written.
  std::set<std::string> opencv_keys = schema_keys("/$defs/intrinsics_opencv");
  opencv_keys.erase("model");
  EXPECT_EQ(keys(effective["rig"]["left"]), opencv_keys);
  EXPECT_EQ(keys(effective["arm"]), schema_keys("/properties/arm"));
  EXPECT_EQ(keys(effective["rectification"]), schema_keys("/properties/rectification"));
  EXPECT_EQ(keys(effective["streams"]), schema_keys("/properties/streams"));
  EXPECT_EQ(keys(effective["streams"]["left"]), schema_keys("/$defs/video_stream"));
  EXPECT_EQ(keys(effective["state"]), schema_keys("/properties/state"));
  EXPECT_EQ(keys(effective["access"]), schema_keys("/properties/access"));
}

TEST(StatePaths, FlagThenFileThenXdgThenHome) {
  LoadResult loaded = LoadConfig(kShippedConfig);
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const RovdepthConfig shipped = *loaded.config;
  EXPECT_EQ(NameSlug(shipped.name), "synthetic-dive");
  EXPECT_EQ(NameSlug("  CoMAS Arm #2 (pool)! "), "comas-arm-2-pool");
  EXPECT_EQ(NameSlug("???"), "rovdepth");

  RovdepthConfig config = shipped;
  ResolveStatePaths(config, "", StateEnvironment{"/xdg/state", "/home/diver"});
  EXPECT_EQ(config.state.directory, fs::path("/xdg/state/rovdepth/synthetic-dive"));
  EXPECT_EQ(config.access.pilot_token_file, config.state.directory / "pilot.token");
  EXPECT_EQ(config.access.observer_token_file, config.state.directory / "observer.token");

  config = shipped;
  // A relative $XDG_STATE_HOME is invalid by the specification and ignored.
  ResolveStatePaths(config, "", StateEnvironment{"relative", "/home/diver"});
  EXPECT_EQ(config.state.directory, fs::path("/home/diver/.local/state/rovdepth/synthetic-dive"));

  config = shipped;
  config.state.directory = "/from/the/file";
  config.access.pilot_token_file = "/secrets/pilot";
  ResolveStatePaths(config, "", StateEnvironment{"/xdg/state", "/home/diver"});
  EXPECT_EQ(config.state.directory, fs::path("/from/the/file"));
  EXPECT_EQ(config.access.pilot_token_file, fs::path("/secrets/pilot"));
  EXPECT_EQ(config.access.observer_token_file, fs::path("/from/the/file/observer.token"));

  config = shipped;
  config.state.directory = "/from/the/file";
  ResolveStatePaths(config, "/flag/dir", StateEnvironment{"/xdg/state", "/home/diver"});
  EXPECT_EQ(config.state.directory, fs::path("/flag/dir"));
  EXPECT_EQ(config.access.pilot_token_file, fs::path("/flag/dir/pilot.token"));
}

TEST(ShippedConfig, EffectiveJsonValidatesAndLoadsBackToTheSameConfig) {
  const LoadResult first = LoadConfig(kShippedConfig);
  ASSERT_TRUE(first.ok()) << first.error;
  const json effective = ToJson(*first.config);
  for (const SchemaViolation& v : ConfigSchema().Validate(effective)) {
    ADD_FAILURE() << v.ToString();
  }
  EXPECT_EQ(effective["arm"]["joint_limits"][0]["min_deg"], -90);  // degrees, exactly
  EXPECT_EQ(effective["arm"]["dh"][2]["theta_offset_deg"], 90);
  EXPECT_EQ(effective["arm"]["four_bar"]["status"], first.config->statuses.at("/arm/four_bar"));
  const LoadResult second = ConfigFromJson(effective, kShippedConfig);
  ASSERT_TRUE(second.ok()) << second.error;
  EXPECT_EQ(ToJson(*second.config), effective);
  EXPECT_TRUE(second.config->arm_reference.empty());  // now inline
  EXPECT_TRUE(second.config->arm.base_from_housing.IsApprox(first.config->arm.base_from_housing,
                                                            1e-15, 1e-12));

  const json by_reference = ToJson(*first.config, ArmInJson::kReference);
  EXPECT_EQ(by_reference["arm"], "comas-arm.json");
  EXPECT_TRUE(ConfigSchema().Validate(by_reference).empty());
}

TEST_F(ConfigFiles, TheCopiesLoad) {
  const LoadResult result = Load();
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.config->arm.file, folder_ / "comas-arm.json");
}

TEST_F(ConfigFiles, OmittedOptionalSectionsAndFieldsTakeTheStructDefaults) {
  for (const char* section : {"overlay", "nearest_surface", "staleness", "server"}) {
    config_.erase(section);
  }
  config_["source"] = {{"type", "synthetic"}};
  config_["joints"] = {{"type", "simulated"}};
  config_["matcher"] = {{"type", "elas"}};
  const LoadResult result = Load();
  ASSERT_TRUE(result.ok()) << result.error;
  const RovdepthConfig& config = *result.config;
  EXPECT_EQ(config.overlay.max_distance_mm, depth::OverlayOptions{}.max_distance_mm);
  EXPECT_EQ(config.staleness.arm_limit_ms, pipeline::StalenessOptions{}.arm_limit_ms);
  EXPECT_EQ(config.synthetic_dive.seed, sources::SyntheticDiveOptions{}.seed);
  EXPECT_EQ(config.simulated_arm.rate_hz, sources::SimulatedArmOptions{}.rate_hz);
  EXPECT_EQ(config.sgbm.block_size, stereo::SgbmParams{}.block_size);
  EXPECT_EQ(config.matcher_type, MatcherType::kElas);
  EXPECT_EQ(config.elas.gamma, stereo::ElasParams::Robotics().gamma);
  EXPECT_EQ(config.server.port, ServerEndpoint{}.port);
  EXPECT_EQ(config.server.bind, ServerEndpoint{}.bind);
}

TEST_F(ConfigFiles, ElasPresetThenOverrides) {
  config_["matcher"]["elas"] = {{"preset", "middlebury"}, {"gamma", 4.5}, {"threads", 1}};
  const LoadResult result = Load();
  ASSERT_TRUE(result.ok()) << result.error;
  const stereo::ElasParams middlebury = stereo::ElasParams::Middlebury();
  EXPECT_EQ(result.config->elas_preset, ElasPreset::kMiddlebury);
  EXPECT_EQ(result.config->elas.ipol_gap_width, middlebury.ipol_gap_width);  // from the preset
  EXPECT_EQ(result.config->elas.filter_median, middlebury.filter_median);
  EXPECT_EQ(result.config->elas.gamma, 4.5);  // overridden
  EXPECT_EQ(result.config->elas.threads, 1);
}

TEST_F(ConfigFiles, ValuesAreBoundToTheirFields) {
  config_["source"]["seed"] = 4000000000u;
  config_["source"]["haze"] = 0.25;
  config_["source"]["marine_snow"] = false;
  config_["joints"]["encoder_bits"] = 12;
  config_["matcher"]["sgbm"]["disp12_max_diff"] = -1;
  config_["streams"]["left"]["jpeg_quality"] = 65.0;  // an integer written with a decimal point
  config_["streams"]["cloud_max_fps"] = 2.5;
  config_["overlay"]["colormap"] = "colour-blind-safe";
  config_["rectification"]["alpha"] = 0.4;
  config_["access"] = {{"open_reads", "never"}, {"pilot_token_file", "tokens/pilot"}};
  config_["state"] = {{"directory", "state"}};
  config_["nearest_surface"]["closest_pixels"] = 350;
  config_["staleness"]["stereo_limit_ms"] = 750;
  config_["server"] = {{"bind", "127.0.0.1"}, {"port", 0}};
  config_["rig"]["right"]["k3"] = -0.02;
  config_["joints"]["approach_q_deg"] = {-10, 45, 30, 160, 70};
  const LoadResult result = Load();
  ASSERT_TRUE(result.ok()) << result.error;
  const RovdepthConfig& config = *result.config;
  EXPECT_EQ(config.synthetic_dive.seed, 4000000000u);
  EXPECT_EQ(config.synthetic_dive.haze, 0.25);
  EXPECT_FALSE(config.synthetic_dive.marine_snow);
  EXPECT_EQ(config.simulated_arm.encoder_bits, 12);
  EXPECT_EQ(config.sgbm.disp12_max_diff, -1);
  EXPECT_EQ(config.streams.left.jpeg_quality, 65);
  EXPECT_EQ(config.streams.overlay.jpeg_quality, 80);
  EXPECT_EQ(config.streams.cloud_max_fps, 2.5);
  EXPECT_EQ(config.overlay.colormap, depth::ColormapKind::kColourBlindSafe);
  EXPECT_EQ(config.rectification.alpha, 0.4);
  EXPECT_EQ(config.access.open_reads, OpenReads::kNever);
  EXPECT_EQ(config.access.pilot_token_file, folder_ / "tokens" / "pilot");  // beside the file
  EXPECT_TRUE(config.access.observer_token_file.empty());  // until ResolveStatePaths
  EXPECT_EQ(config.state.directory, folder_ / "state");
  EXPECT_EQ(config.nearest_surface.closest_pixels, 350);
  EXPECT_EQ(config.staleness.stereo_limit_ms, 750);
  EXPECT_EQ(config.server.bind, "127.0.0.1");
  EXPECT_EQ(config.server.port, 0);
  EXPECT_EQ(config.rig.right.k3, -0.02);
  EXPECT_DOUBLE_EQ(config.simulated_arm.approach_q_rad[1], 45 * kPi / 180);  // degrees in files
  EXPECT_DOUBLE_EQ(config.simulated_arm.approach_q_rad[3], 160 * kPi / 180);
  EXPECT_EQ(ToJson(config)["joints"]["approach_q_deg"], json({-10, 45, 30, 160, 70}));
}

TEST_F(ConfigFiles, InlineArmLoadsWithoutAnArmFile) {
  config_["arm"] = arm_;
  WriteText(config_file(), config_.dump(2));
  const LoadResult result = LoadConfig(config_file());
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_TRUE(result.config->arm.file.empty());
  EXPECT_DOUBLE_EQ(result.config->arm.parameters.dh[1].a_mm, 450);
}

// --- Refusals: each names the file, the JSON path, the value and what was expected. ---------

TEST_F(ConfigFiles, RefusesAnUnknownKey) {
  config_["matcher"]["sgbm"]["blok_size"] = 7;
  const std::string error = Refusal();
  EXPECT_TRUE(Contains(error, config_file().string() + ": /matcher/sgbm/blok_size = 7"));
  EXPECT_TRUE(Contains(error, "no such key here"));
  EXPECT_TRUE(Contains(error, "block_size"));
}

TEST_F(ConfigFiles, RefusesAWrongType) {
  config_["source"]["fps"] = "ten";
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /source/fps = \"ten\": expected a number"));
  config_["source"]["fps"] = 10;
  config_["joints"]["encoder_bits"] = 13.5;
  EXPECT_TRUE(Contains(Refusal(), "/joints/encoder_bits = 13.5: expected an integer"));
}

TEST_F(ConfigFiles, RefusesAnOutOfRangeElasParameter) {
  config_["matcher"]["elas"]["beta"] = 20;
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /matcher/elas/beta = 20: expected at most 10"));
}

TEST_F(ConfigFiles, RefusesANegativeAlpha) {
  config_["overlay"]["alpha"] = -0.2;
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /overlay/alpha = -0.2: expected at least 0"));
}

TEST_F(ConfigFiles, RefusesAMissingRequiredKey) {
  config_["rig"]["left"].erase("fx_px");
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /rig/left/fx_px is missing"));
}

TEST_F(ConfigFiles, RefusesABadEnumValue) {
  config_["matcher"]["type"] = "bm";
  EXPECT_TRUE(
      Contains(Refusal(), "dive.json: /matcher/type = \"bm\": expected one of \"sgbm\", \"elas\""));
}

TEST_F(ConfigFiles, RefusesAnUnknownSourceOrJointsTypeNamingTheTypes) {
  config_["joints"]["type"] = "can";
  EXPECT_TRUE(Contains(Refusal(),
                       "dive.json: /joints/type = \"can\": expected one of "
                       "\"simulated\", \"canopen\", \"candump\", \"fixed\""));
  config_["joints"].erase("type");
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /joints = {"));
  EXPECT_TRUE(Contains(Refusal(), "expected `type`, one of \"simulated\", \"canopen\""));
  config_["joints"]["type"] = "simulated";
  config_["source"]["type"] = "camera";
  EXPECT_TRUE(
      Contains(Refusal(), "dive.json: /source/type = \"camera\": expected one of \"synthetic\""));
  // A field of another branch is unknown in this one.
  config_["source"]["type"] = "synthetic";
  config_["joints"]["interface"] = "can0";
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /joints/interface = \"can0\": expected no such key"));
}

// Every joint type the schema admits is bound, with or without the schema (joints_config_test
// checks the fields).
TEST_F(ConfigFiles, BindsEveryJointTypeTheSchemaAdmits) {
  json encoders = json::array();
  for (int node = 1; node <= 5; ++node)
    encoders.push_back({{"node_id", node}, {"counts_per_revolution", 4096}});
  const std::pair<json, JointsType> sections[] = {
      {{{"type", "canopen"}, {"interface", "can0"}, {"joints", encoders}}, JointsType::kCanopen},
      {{{"type", "candump"}, {"file", "dive.log"}, {"joints", encoders}}, JointsType::kCandump},
      {{{"type", "fixed"}, {"q_deg", {0, 10, 20, 30, 40}}}, JointsType::kFixed},
  };
  for (const auto& [joints, type] : sections) {
    SCOPED_TRACE(joints.at("type").get<std::string>());
    config_["joints"] = joints;
    EXPECT_TRUE(ConfigSchema().Validate(config_).empty()) << "the schema admits it";
    const LoadResult loaded = Load();
    ASSERT_TRUE(loaded.ok()) << loaded.error;
    EXPECT_EQ(loaded.config->joints_type, type);
    const LoadResult unchecked = ConfigFromJson(config_, config_file(), Validation::kChecksOnly);
    ASSERT_TRUE(unchecked.ok()) << unchecked.error;
    EXPECT_EQ(unchecked.config->joints_type, type);
  }
}

// The paper's printed ᶜ′T_C (§5.2) has det ≈ −1.03: a proper rotation with its third row
// negated and scaled by 1.03 stands in for it.
TEST_F(ConfigFiles, RefusesPaperSection52CPrimeTCAsPrintedDetAboutMinus1_03) {
  Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  rotation.row(2) *= -1.03;
  ASSERT_NEAR(rotation.determinant(), -1.03, 1e-9);
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({rotation(r, 0), rotation(r, 1), rotation(r, 2)});
  config_["housing_from_camera"]["rotation"] = rows;
  const std::string error = Refusal();
  EXPECT_TRUE(Contains(error, "dive.json: /housing_from_camera is not rigid"));
  EXPECT_TRUE(Contains(error, "determinant -1.03, expected 1"));
}

TEST_F(ConfigFiles, RefusesANonOrthonormalRotationWithDeterminantOne) {
  config_["rig"]["right_from_left"]["rotation"] = {{1, 0.05, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::string error = Refusal();
  EXPECT_TRUE(Contains(error, "dive.json: /rig/right_from_left is not rigid"));
  EXPECT_TRUE(Contains(error, "not orthonormal"));
}

TEST_F(ConfigFiles, RefusesAWrongSizedRotation) {
  config_["housing_from_camera"]["rotation"] = {{1, 0, 0}, {0, 1, 0}};
  EXPECT_TRUE(Contains(Refusal(),
                       "/housing_from_camera/rotation = [[1,0,0],[0,1,0]]: expected at "
                       "least 3 item(s)"));
}

TEST_F(ConfigFiles, RefusesMalformedJsonNamingFileAndPosition) {
  WriteText(config_file(), "{\n  \"name\": \"x\",\n  \"arm\" \"comas-arm.json\"\n}\n");
  const LoadResult result = LoadConfig(config_file());
  ASSERT_FALSE(result.ok());
  EXPECT_TRUE(Contains(result.error, config_file().string() + ": malformed JSON (byte "));
  EXPECT_TRUE(Contains(result.error, "line 3"));
  EXPECT_TRUE(Contains(result.error, "syntax error"));
}

// Found by tests/fuzz/config_fuzz: nlohmann reports such a number as out_of_range, which used to
// escape LoadConfig and terminate the server.
TEST_F(ConfigFiles, RefusesANumberBeyondDoubleRange) {
  WriteText(config_file(), "{\n  \"name\": \"x\",\n  \"fx\": 451e3080\n}\n");
  const LoadResult result = LoadConfig(config_file());
  ASSERT_FALSE(result.ok());
  EXPECT_TRUE(Contains(result.error, config_file().string() + ": malformed JSON: "));
  EXPECT_TRUE(Contains(result.error, "451e3080"));
}

TEST_F(ConfigFiles, RefusesAKeyGivenTwice) {
  WriteText(folder_ / "comas-arm.json", arm_.dump(2));
  std::string text = config_.dump(2);
  const std::string haze = "\"haze\": 0.6";
  text.replace(text.find(haze), haze.size(), haze + ", \"haze\": 0.9");
  WriteText(config_file(), text);
  const LoadResult result = LoadConfig(config_file());
  ASSERT_FALSE(result.ok());
  EXPECT_TRUE(Contains(result.error, "dive.json: /source/haze is given twice"));
}

TEST_F(ConfigFiles, RefusesAMissingArmFileNamingBothPaths) {
  config_["arm"] = "no-such-arm.json";
  const std::string error = Refusal();
  EXPECT_TRUE(Contains(error, config_file().string() + ": /arm = \"no-such-arm.json\""));
  EXPECT_TRUE(Contains(error, (folder_ / "no-such-arm.json").string()));
}

TEST_F(ConfigFiles, RefusesAMissingConfigFile) {
  const LoadResult result = LoadConfig(folder_ / "absent.json");
  ASSERT_FALSE(result.ok());
  EXPECT_TRUE(Contains(result.error, (folder_ / "absent.json").string() + ": cannot read"));
}

TEST_F(ConfigFiles, ArmFileErrorsNameTheArmFileAndItsConfig) {
  arm_["dh"][0]["d_mm"] = "229";
  const std::string error = Refusal();
  EXPECT_TRUE(Contains(error, (folder_ / "comas-arm.json").string() + " (the arm of " +
                                  config_file().string() + "): /dh/0/d_mm = \"229\""));
  arm_ = ReadJson(kShippedArm);
  arm_["joint_limits"][2] = {{"min_deg", 50}, {"max_deg", 45}};
  EXPECT_TRUE(Contains(Refusal(), "/joint_limits/2/min_deg = 50: expected at most max_deg = 45"));
  arm_ = ReadJson(kShippedArm);
  WriteText(config_file(), config_.dump());
  WriteText(folder_ / "comas-arm.json", "{\"name\": ");
  const LoadResult malformed = LoadConfig(config_file());
  ASSERT_FALSE(malformed.ok());
  EXPECT_TRUE(Contains(malformed.error, "comas-arm.json: malformed JSON"));
  EXPECT_TRUE(Contains(malformed.error, "(the arm of " + config_file().string() + ")"));
}

TEST_F(ConfigFiles, RefusesWhatTheOptionsChecksRefuse) {
  config_["overlay"]["min_distance_mm"] = 900;
  config_["overlay"]["max_distance_mm"] = 800;
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /overlay: overlay.max_distance_mm = 800"));
  config_ = ReadJson(kShippedConfig);
  config_["matcher"]["sgbm"]["block_size"] = 4;
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /matcher/sgbm: sgbm.block_size = 4"));
  config_ = ReadJson(kShippedConfig);
  config_["matcher"]["elas"]["disp_min"] = 300;
  config_["matcher"]["elas"]["disp_max"] = 200;
  EXPECT_TRUE(Contains(Refusal(), "dive.json: /matcher/elas: elas.disp_min = 300"));
}

TEST_F(ConfigFiles, RefusesASimulatedDiveOutsideTheArmsJointLimits) {
  config_["joints"]["approach_q_deg"][2] = 45;  // q3 limit 0 .. 45 deg, no margin left
  const std::string error = Refusal();
  EXPECT_TRUE(Contains(error, "dive.json: /joints: "));
  EXPECT_TRUE(Contains(error, "q3"));
}

TEST_F(ConfigFiles, RefusesAPrincipalPointOutsideTheImage) {
  config_["rig"]["right"]["cx_px"] = 1500;
  EXPECT_TRUE(Contains(Refusal(),
                       "dive.json: /rig/right/cx_px = 1500: expected a principal point "
                       "inside the image, 0 .. 1280 px"));
}

TEST_F(ConfigFiles, RefusesARigWithoutBaseline) {
  config_["rig"]["right_from_left"]["translation_mm"] = {0, 0, 0};
  EXPECT_TRUE(Contains(Refusal(),
                       "dive.json: /rig/right_from_left/translation_mm = [0,0,0]: "
                       "expected the cameras apart"));
}

TEST_F(ConfigFiles, SaveConfigAtomicallyWritesALoadableFileAndLeavesNoTemporary) {
  const LoadResult loaded = Load();
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  json changed = ToJson(*loaded.config, ArmInJson::kReference);
  changed["overlay"]["alpha"] = 0.3;
  ASSERT_EQ(SaveConfigAtomically(config_file(), changed), std::nullopt);
  const LoadResult reloaded = LoadConfig(config_file());
  ASSERT_TRUE(reloaded.ok()) << reloaded.error;
  EXPECT_EQ(reloaded.config->overlay.alpha, 0.3);
  EXPECT_EQ(reloaded.config->arm_reference, "comas-arm.json");
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder_)) {
    names.insert(entry.path().filename().string());
  }
  EXPECT_EQ(names, (std::set<std::string>{"comas-arm.json", "dive.json"}));
  const auto permissions = fs::status(config_file()).permissions();
  EXPECT_NE(permissions & fs::perms::others_read, fs::perms::none);
}

TEST_F(ConfigFiles, SaveConfigAtomicallyReportsAFolderThatDoesNotExist) {
  const std::optional<std::string> why =
      SaveConfigAtomically(folder_ / "missing" / "dive.json", json::object());
  ASSERT_TRUE(why.has_value());
  EXPECT_TRUE(Contains(*why, (folder_ / "missing").string()));
}

TEST(ConfigNames, MatcherTypesRoundTrip) {
  EXPECT_EQ(MatcherTypeFromName("elas"), MatcherType::kElas);
  EXPECT_EQ(MatcherTypeFromName(Name(MatcherType::kSgbm)), MatcherType::kSgbm);
  EXPECT_EQ(MatcherTypeFromName("bm"), std::nullopt);
}

}  // namespace
}  // namespace rovdepth::config

// ---- source.type gige (issue 9 §2) ----

namespace rovdepth::config {
namespace {

// Every config shipped in config/ loads (and round-trips through ToJson).
TEST(ShippedConfig, EveryShippedConfigLoadsAndRoundTrips) {
  int configs = 0;
  for (const auto& entry : fs::directory_iterator(kSourceDir / "config")) {
    const fs::path file = entry.path();
    if (file.extension() != ".json" || file.filename() == "comas-arm.json") continue;
    SCOPED_TRACE(file.string());
    const LoadResult loaded = LoadConfig(file);
    ASSERT_TRUE(loaded.ok()) << loaded.error;
    const json effective = ToJson(*loaded.config);
    EXPECT_TRUE(ConfigSchema().Validate(effective).empty());
    const LoadResult again = ConfigFromJson(effective, file);
    ASSERT_TRUE(again.ok()) << again.error;
    EXPECT_EQ(ToJson(*again.config), effective);
    ++configs;
  }
  EXPECT_GE(configs, 3);
}

TEST(ShippedConfig, FakeGigeNamesTheTwoFakeCameras) {
  const LoadResult loaded = LoadConfig(kSourceDir / "config" / "fake-gige.json");
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const RovdepthConfig& config = *loaded.config;
  EXPECT_EQ(config.source_type, SourceType::kGige);
  EXPECT_EQ(config.gige.left_camera, "127.0.0.1");
  EXPECT_EQ(config.gige.right_camera, "127.0.0.2");
  EXPECT_EQ(config.gige.trigger, sources::GigeTrigger::kFreeRun);
  EXPECT_EQ(config.gige.width_px, config.rig.image_size.width);
  EXPECT_EQ(config.gige.height_px, config.rig.image_size.height);
  EXPECT_EQ(ToJson(config)["source"]["trigger"], "free_run");
  // The dive's rig, arm and transforms, only the source replaced.
  const LoadResult dive = LoadConfig(kShippedConfig);
  ASSERT_TRUE(dive.ok());
  json expected = ToJson(*dive.config);
  json actual = ToJson(config);
  expected.erase("source");
  actual.erase("source");
  expected.erase("name");
  actual.erase("name");
  EXPECT_EQ(actual, expected);
}

TEST(ShippedConfig, ComasGigeHasTheVehiclesCamerasAndThePapersArm) {
  const LoadResult loaded = LoadConfig(kSourceDir / "config" / "comas-gige.json");
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  EXPECT_EQ(loaded.config->source_type, SourceType::kGige);
  EXPECT_EQ(loaded.config->arm_reference, "comas-arm.json");
  EXPECT_EQ(loaded.config->joints_type, JointsType::kCanopen);
  EXPECT_TRUE(Contains(loaded.config->statuses.at("/rig"), "to be filled in"));
}

class GigeConfig : public ConfigFiles {
 protected:
  void SetUp() override {
    ConfigFiles::SetUp();
    config_["source"] = {{"type", "gige"},
                         {"left_camera", "Aravis-Fake-ROVL"},
                         {"right_camera", "ROVR"},
                         {"pixel_format", "BayerRG8"},
                         {"trigger", "line"},
                         {"trigger_line", "Line0"},
                         {"exposure_us", 2500},
                         {"gain", 3.5},
                         {"fps", 20}};
  }
};

TEST_F(GigeConfig, LoadsWithDefaultsForWhatIsLeftOut) {
  const LoadResult loaded = Load();
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const sources::GigeOptions& gige = loaded.config->gige;
  EXPECT_EQ(gige.left_camera, "Aravis-Fake-ROVL");
  EXPECT_EQ(gige.right_camera, "ROVR");
  EXPECT_EQ(gige.pixel_format, "BayerRG8");
  EXPECT_EQ(gige.trigger, sources::GigeTrigger::kLine);
  EXPECT_EQ(gige.trigger_line, "Line0");
  EXPECT_EQ(gige.exposure_us, 2500);
  EXPECT_EQ(gige.gain, 3.5);
  EXPECT_EQ(gige.fps, 20);
  EXPECT_EQ(gige.width_px, 1280);
  EXPECT_EQ(gige.pairing_tolerance_ms, sources::GigeOptions{}.pairing_tolerance_ms);
  const json effective = ToJson(*loaded.config);
  EXPECT_EQ(effective["source"]["type"], "gige");
  EXPECT_EQ(effective["source"]["trigger"], "line");
  const LoadResult again = ConfigFromJson(effective, config_file());
  ASSERT_TRUE(again.ok()) << again.error;
  EXPECT_EQ(again.config->gige, gige);
}

TEST_F(GigeConfig, BadValuesAreRefusedNamingTheField) {
  const auto refused = [&](const char* key, const json& value) {
    json saved = config_;
    config_["source"][key] = value;
    const std::string error = Refusal();
    config_ = saved;
    return error;
  };
  EXPECT_TRUE(Contains(refused("exposure_us", 0), "/source/exposure_us"));
  EXPECT_TRUE(Contains(refused("fps", 500), "/source/fps"));
  EXPECT_TRUE(Contains(refused("pixel_format", "Mono12"), "/source/pixel_format"));
  EXPECT_TRUE(Contains(refused("trigger", "hardware"), "/source/trigger"));
  EXPECT_TRUE(Contains(refused("left_camera", ""), "/source/left_camera"));
  EXPECT_TRUE(Contains(refused("frame_timeout_ms", 10), "/source/frame_timeout_ms"));
  EXPECT_TRUE(Contains(refused("haze", 0.5), "haze"));  // the dive's field is not the cameras'
  EXPECT_TRUE(Contains(refused("right_camera", "Aravis-Fake-ROVL"),
                       "left_camera and right_camera are both"));
  // The cameras must deliver the calibrated size.
  EXPECT_TRUE(Contains(refused("width_px", 1024),
                       "/source/width_px = 1024: expected the rig's image_width_px = 1280"));
  EXPECT_TRUE(Contains(refused("height_px", 480), "image_height_px = 960"));
  config_["source"].erase("right_camera");
  EXPECT_TRUE(Contains(Refusal(), "right_camera"));
}

}  // namespace
}  // namespace rovdepth::config
