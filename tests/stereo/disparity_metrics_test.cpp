#include "stereo/disparity_metrics.h"

#include <gtest/gtest.h>

#include "stereo/disparity.h"

namespace rovdepth::stereo {
namespace {

cv::Mat Row(std::initializer_list<float> values) {
  cv::Mat m(1, static_cast<int>(values.size()), CV_32FC1);
  int u = 0;
  for (float v : values) m.at<float>(0, u++) = v;
  return m;
}

constexpr float kNone = kInvalidDisparity;

TEST(DisparityMetrics, CountsErrorsOnlyWhereTheMatcherAnswered) {
  // Errors 0, 0.5, 1 (not > 1), 1.5, 2 (not > 2), 3; one pixel without estimate, one without GT.
  const cv::Mat gt = Row({10, 10, 10, 10, 10, 10, 10, kNone});
  const cv::Mat est = Row({10, 10.5f, 9, 11.5f, 12, 7, kNone, 30});
  DisparityMetrics m;
  ASSERT_EQ(EvaluateDisparity(est, gt, cv::Mat(), m), std::nullopt);
  EXPECT_EQ(m.ground_truth_pixels, 7);
  EXPECT_EQ(m.estimated_pixels, 6);
  EXPECT_DOUBLE_EQ(m.bad1_percent, 100.0 * 3 / 6);  // 1.5, 2, 3
  EXPECT_DOUBLE_EQ(m.bad2_percent, 100.0 * 1 / 6);  // 3
  EXPECT_DOUBLE_EQ(m.mae_px, (0 + 0.5 + 1 + 1.5 + 2 + 3) / 6.0);
  EXPECT_DOUBLE_EQ(m.density_percent, 100.0 * 6 / 7);
}

TEST(DisparityMetrics, MaskSelectsPixels) {
  const cv::Mat gt = Row({5, 5, 5, 5});
  const cv::Mat est = Row({5, 9, kNone, 5.5f});
  cv::Mat mask(1, 4, CV_8UC1, cv::Scalar(255));
  mask.at<uint8_t>(0, 1) = 0;  // the bad pixel is excluded
  DisparityMetrics m;
  ASSERT_EQ(EvaluateDisparity(est, gt, mask, m), std::nullopt);
  EXPECT_EQ(m.ground_truth_pixels, 3);
  EXPECT_EQ(m.estimated_pixels, 2);
  EXPECT_DOUBLE_EQ(m.bad1_percent, 0.0);
  EXPECT_DOUBLE_EQ(m.mae_px, 0.25);
  EXPECT_NEAR(m.density_percent, 200.0 / 3, 1e-12);
}

TEST(DisparityMetrics, TwoDimensionalMapAndPerfectEstimate) {
  cv::Mat gt(3, 4, CV_32FC1);
  cv::randu(gt, 0, 50);
  DisparityMetrics m;
  ASSERT_EQ(EvaluateDisparity(gt, gt, cv::Mat(), m), std::nullopt);
  EXPECT_EQ(m.ground_truth_pixels, 12);
  EXPECT_DOUBLE_EQ(m.bad2_percent, 0.0);
  EXPECT_DOUBLE_EQ(m.mae_px, 0.0);
  EXPECT_DOUBLE_EQ(m.density_percent, 100.0);
  const cv::Mat shifted = gt + 1.5;
  ASSERT_EQ(EvaluateDisparity(shifted, gt, cv::Mat(), m), std::nullopt);
  EXPECT_DOUBLE_EQ(m.bad1_percent, 100.0);
  EXPECT_DOUBLE_EQ(m.bad2_percent, 0.0);
  EXPECT_NEAR(m.mae_px, 1.5, 1e-5);
}

TEST(DisparityMetrics, NoGroundTruthGivesZeros) {
  const cv::Mat gt = Row({kNone, kNone});
  DisparityMetrics m;
  m.mae_px = 42;
  ASSERT_EQ(EvaluateDisparity(Row({1, 2}), gt, cv::Mat(), m), std::nullopt);
  EXPECT_EQ(m.ground_truth_pixels, 0);
  EXPECT_EQ(m.estimated_pixels, 0);
  EXPECT_DOUBLE_EQ(m.mae_px, 0.0);
  EXPECT_DOUBLE_EQ(m.density_percent, 0.0);
}

TEST(DisparityMetrics, RefusesMismatchedInputs) {
  DisparityMetrics m;
  const auto sizes = EvaluateDisparity(Row({1, 2, 3}), Row({1, 2}), cv::Mat(), m);
  ASSERT_TRUE(sizes.has_value());
  EXPECT_NE(sizes->find("sizes differ"), std::string::npos) << *sizes;
  EXPECT_TRUE(EvaluateDisparity(cv::Mat(1, 2, CV_8UC1), Row({1, 2}), cv::Mat(), m).has_value());
  EXPECT_TRUE(EvaluateDisparity(Row({1, 2}), cv::Mat(), cv::Mat(), m).has_value());
  EXPECT_TRUE(EvaluateDisparity(Row({1, 2}), Row({1, 2}), cv::Mat(1, 3, CV_8UC1), m).has_value());
  EXPECT_TRUE(EvaluateDisparity(Row({1, 2}), Row({1, 2}), cv::Mat(1, 2, CV_32FC1), m).has_value());
}

}  // namespace
}  // namespace rovdepth::stereo
