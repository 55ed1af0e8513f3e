// A rig's cameras in either model (issue 11 §1): the photogrammetric form read with its OpenCV
// equivalent filled in, written back as given, and its refusals.

#include <gtest/gtest.h>

#include <string>

#include "camera/model_conversion.h"
#include "config/config_testing.h"
#include "config/rovdepth_config.h"

namespace rovdepth::config {
namespace {

using nlohmann::json;

json PhotogrammetricCamera() {
  return {{"model", "photogrammetric"},
          {"principal_distance_px", 700.5},
          {"x0_px", 641.2},
          {"y0_px", 481.7},
          {"k1", 0.237},
          {"k2", 0.361},
          {"k3", -0.172},
          {"p1", 0.00124},
          {"p2", -0.00159},
          {"b1", 0.004},
          {"b2", -0.002}};
}

LoadResult LoadWith(const std::function<void(json&)>& edit) {
  json document = testing::ShippedDive();
  edit(document);
  return ConfigFromJson(document, "dive.json");
}

TEST(CameraModelConfig, PhotogrammetricCameraIsTheModelInForceWithItsOpenCvEquivalent) {
  const LoadResult loaded = LoadWith([](json& c) { c["rig"]["left"] = PhotogrammetricCamera(); });
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const camera::CameraIntrinsics& left = loaded.config->rig.left;
  ASSERT_TRUE(left.photogrammetric.has_value());
  EXPECT_EQ(left.photogrammetric->principal_distance_px, 700.5);
  EXPECT_EQ(left.photogrammetric->b1, 0.004);
  EXPECT_EQ(left.photogrammetric->k3, -0.172);
  // The OpenCV fields: the exact linear part, the fitted distortion.
  EXPECT_DOUBLE_EQ(left.fx_px, 700.5 / 1.004);
  EXPECT_DOUBLE_EQ(left.fy_px, 700.5);
  EXPECT_DOUBLE_EQ(left.skew, 0.002);
  EXPECT_DOUBLE_EQ(left.cx_px, 641.2);
  const camera::CameraIntrinsics expected =
      camera::OpenCvFromPhotogrammetric(*left.photogrammetric, loaded.config->rig.image_size);
  EXPECT_EQ(left.k1, expected.k1);
  EXPECT_LT(left.k1, -0.1);  // barrel, in OpenCV's direction
  EXPECT_FALSE(loaded.config->rig.right.photogrammetric.has_value());
  bool noted = false;
  for (const std::string& note : loaded.config->notes) {
    noted = noted || (note.find("/rig/left: photogrammetric model") != std::string::npos &&
                      note.find("px RMS") != std::string::npos);
  }
  EXPECT_TRUE(noted);
}

TEST(CameraModelConfig, EachCameraIsWrittenBackInTheFormItWasGiven) {
  const LoadResult loaded = LoadWith([](json& c) {
    c["rig"]["right"] = PhotogrammetricCamera();
    c["rig"]["left"]["model"] = "opencv";
  });
  ASSERT_TRUE(loaded.ok()) << loaded.error;
  const json written = ToJson(*loaded.config);
  EXPECT_EQ(written["rig"]["right"], PhotogrammetricCamera());
  // OpenCV's form as it always was ("model" is its default and is not written).
  json left = testing::ShippedDive()["rig"]["left"];
  EXPECT_EQ(written["rig"]["left"], left);
  testing::ExpectRoundTrip(*loaded.config);
}

TEST(CameraModelConfig, RefusesAPhotogrammetricPrincipalPointOutsideTheImage) {
  const LoadResult loaded = LoadWith([](json& c) {
    c["rig"]["left"] = PhotogrammetricCamera();
    c["rig"]["left"]["y0_px"] = 960;
  });
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/rig/left/y0_px = 960: expected a principal point inside the "
                              "image, 0 .. 960 px"),
            std::string::npos)
      << loaded.error;
}

TEST(CameraModelConfig, TheSchemaRefusesWhatPhotogrammetricModelCheckRefuses) {
  for (const auto& [key, value] : {std::pair{"principal_distance_px", 0.0},
                                   {"principal_distance_px", -3.0},
                                   {"b1", 0.5},
                                   {"b2", -0.5}}) {
    const LoadResult loaded = LoadWith([&](json& c) {
      c["rig"]["right"] = PhotogrammetricCamera();
      c["rig"]["right"][key] = value;
    });
    ASSERT_FALSE(loaded.ok()) << key << " = " << value;
    EXPECT_NE(loaded.error.find(std::string("/rig/right/") + key), std::string::npos)
        << loaded.error;
    // The same bound in PhotogrammetricModel::Check.
    camera::PhotogrammetricModel model;
    model.principal_distance_px = 700;
    if (std::string(key) == "principal_distance_px") model.principal_distance_px = value;
    if (std::string(key) == "b1") model.b1 = value;
    if (std::string(key) == "b2") model.b2 = value;
    EXPECT_TRUE(model.Check().has_value()) << key << " = " << value;
  }
  // Just inside the schema's bounds passes Check() too.
  camera::PhotogrammetricModel model;
  model.principal_distance_px = 1e-9;
  model.b1 = 0.4999;
  model.b2 = -0.4999;
  EXPECT_EQ(model.Check(), std::nullopt);
}

TEST(CameraModelConfig, RefusesAModelThatFoldsOverInsideTheImage) {
  // OpenCV's k1 of the dive's lens given as Fraser's K1: the sign is the other way round.
  const LoadResult loaded = LoadWith([](json& c) {
    c["rig"]["left"] = PhotogrammetricCamera();
    c["rig"]["left"]["k1"] = -0.6;
    c["rig"]["left"]["k2"] = 0;
    c["rig"]["left"]["k3"] = 0;
  });
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("dive.json: /rig/left: the photogrammetric model folds over inside "
                              "the image: only "),
            std::string::npos)
      << loaded.error;
  EXPECT_NE(loaded.error.find("a lens with barrel distortion has K1 > 0"), std::string::npos);
}

TEST(CameraModelConfig, RefusesAnUnknownModelNamingTheForms) {
  const LoadResult loaded = LoadWith([](json& c) { c["rig"]["left"]["model"] = "fisheye"; });
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/rig/left/model"), std::string::npos) << loaded.error;
  EXPECT_NE(loaded.error.find("one of \"opencv\", \"photogrammetric\""), std::string::npos)
      << loaded.error;
}

TEST(CameraModelConfig, RefusesOneModelsFieldInTheOther) {
  const LoadResult loaded = LoadWith([](json& c) {
    c["rig"]["left"] = PhotogrammetricCamera();
    c["rig"]["left"]["fx_px"] = 700;
  });
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error.find("/rig/left/fx_px"), std::string::npos) << loaded.error;
}

}  // namespace
}  // namespace rovdepth::config
