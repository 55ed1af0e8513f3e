// GigeOptions::Check() and the pairing rule, without cameras (issue 9 §2).

#include <gtest/gtest.h>

#include <cmath>

#include "sources/gige_stereo.h"

namespace rovdepth::sources {
namespace {

GigeOptions Valid() {
  GigeOptions options;
  options.left_camera = "Aravis-Fake-ROVL";
  options.right_camera = "127.0.0.2";
  return options;
}

void ExpectRefused(const GigeOptions& options, const std::string& mentions) {
  const auto why = options.Check();
  ASSERT_TRUE(why.has_value()) << mentions;
  EXPECT_NE(why->find(mentions), std::string::npos) << *why;
}

TEST(GigeOptions, DefaultsWithTwoCamerasPass) { EXPECT_EQ(Valid().Check(), std::nullopt); }

TEST(GigeOptions, RefusalsNameTheField) {
  GigeOptions options = Valid();
  options.left_camera = "";
  ExpectRefused(options, "left_camera is empty");
  options = Valid();
  options.right_camera = options.left_camera;
  ExpectRefused(options, "both \"Aravis-Fake-ROVL\"");
  options = Valid();
  options.pixel_format = "Mono12";
  ExpectRefused(options, "pixel_format = \"Mono12\" is not one of Mono8");
  options = Valid();
  options.width_px = 8;
  ExpectRefused(options, "width_px = 8 px is outside [16, 8192] px");
  options = Valid();
  options.offset_y_px = -1;
  ExpectRefused(options, "offset_y_px = -1");
  options = Valid();
  options.exposure_us = 0;
  ExpectRefused(options, "exposure_us = 0 us is outside [1, 1e+07] us");
  options = Valid();
  options.gain = -1;
  ExpectRefused(options, "gain = -1");
  options = Valid();
  options.fps = 0;
  ExpectRefused(options, "fps = 0 Hz is outside (0, 200] Hz");
  options = Valid();
  options.fps = std::nan("");
  ExpectRefused(options, "fps = nan");
  options = Valid();
  options.trigger = GigeTrigger::kLine;
  options.trigger_line = "";
  ExpectRefused(options, "trigger_line is empty");
  options = Valid();
  options.pairing_tolerance_ms = 0;
  ExpectRefused(options, "pairing_tolerance_ms = 0 ms");
  options = Valid();
  options.frame_timeout_ms = 10;
  ExpectRefused(options, "frame_timeout_ms = 10 ms is outside [50, 60000] ms");
  options = Valid();
  options.reconnect_interval_ms = 100000;
  ExpectRefused(options, "reconnect_interval_ms = 100000 ms");
}

TEST(GigeOptions, TriggerNames) {
  for (GigeTrigger trigger : {GigeTrigger::kFreeRun, GigeTrigger::kSoftware, GigeTrigger::kLine})
    EXPECT_EQ(GigeTriggerFromName(Name(trigger)), trigger);
  EXPECT_EQ(GigeTriggerFromName("hardware"), std::nullopt);
}

TEST(GigePairing, PairsWithinTheToleranceAndDropsTheOlderFrameOtherwise) {
  EXPECT_EQ(GigeStereoSource::PairDecision(1.000, 1.004, 0.005), 0);
  EXPECT_EQ(GigeStereoSource::PairDecision(1.004, 1.000, 0.005), 0);
  EXPECT_EQ(GigeStereoSource::PairDecision(1.000, 1.005, 0.005), 0) << "the tolerance is inclusive";
  EXPECT_EQ(GigeStereoSource::PairDecision(1.000, 1.020, 0.005), -1) << "the left is older";
  EXPECT_EQ(GigeStereoSource::PairDecision(1.020, 1.000, 0.005), 1) << "the right is older";
}

}  // namespace
}  // namespace rovdepth::sources
