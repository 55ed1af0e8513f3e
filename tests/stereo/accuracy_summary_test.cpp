// The accuracy summary's coverage rule on scene lists of one and more: medians are judged only
// over a complete set, and the report says how many scenes it covers.

#include <gtest/gtest.h>

#include "stereo/accuracy_summary.h"

namespace rovdepth::stereo::testing {
namespace {

TEST(SceneCoverage, AListOfOnePresentSceneIsComplete) {
  const SceneCoverage coverage{{"aloe_opencv_doc"}, {}};
  EXPECT_TRUE(coverage.complete());
  EXPECT_EQ(coverage.Describe(), "1 of 1 scene checked");
}

TEST(SceneCoverage, OneSceneOfManyIsNotJudged) {
  // A fresh clone without ../shared: only opencv-doc's aloe pair is on the machine.
  const SceneCoverage coverage{{"aloe_opencv_doc"}, {"mb2003_cones_Q", "kitti2012_000070"}};
  EXPECT_FALSE(coverage.complete());
  EXPECT_EQ(coverage.Describe(),
            "1 of 3 scenes checked; missing: mb2003_cones_Q, kitti2012_000070");
}

TEST(SceneCoverage, NoSceneAtAllIsNotComplete) {
  EXPECT_FALSE(SceneCoverage{}.complete());
  EXPECT_EQ(SceneCoverage{}.Describe(), "0 of 0 scenes checked");
  const SceneCoverage none_present{{}, {"aloe_opencv_doc"}};
  EXPECT_FALSE(none_present.complete());
  EXPECT_EQ(none_present.Describe(), "0 of 1 scene checked; missing: aloe_opencv_doc");
}

}  // namespace
}  // namespace rovdepth::stereo::testing
