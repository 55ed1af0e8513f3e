// Renders the shipped synthetic dive once and writes, into the folder given as the argument,
// left.png, right.png (clean), left_frame.png (one Grab: noise and marine snow) and depth.png
// (false-colour ground truth of the left view, near = red, far = blue, black = no ground truth).
//   sources_dive_preview /tmp/dive

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sources/dive_testing.h"
#include "sources/synthetic_dive.h"

int main(int argc, char** argv) {
  using namespace rovdepth;
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT_FOLDER\n", argv[0]);
    return 2;
  }
  const std::filesystem::path folder(argv[1]);
  std::filesystem::create_directories(folder);
  const sources::testing::ShippedDive shipped = sources::testing::LoadShippedDive();
  const sources::SyntheticDiveOptions options;
  sources::SyntheticDive dive(shipped.rig, options, sources::testing::ShippedWorkspace(shipped));
  std::printf("rendered %dx%d x2 in %.2f s\n", shipped.rig.image_size.width,
              shipped.rig.image_size.height, dive.render_seconds());

  cv::imwrite((folder / "left.png").string(), dive.CleanLeft());
  cv::imwrite((folder / "right.png").string(), dive.CleanRight());
  sources::StereoFrame frame;
  dive.Grab(frame, sources::SteadyTime::max());
  cv::imwrite((folder / "left_frame.png").string(), frame.left);

  const cv::Mat& depth = dive.GroundTruthDepthLeft();
  double min_mm = 0, max_mm = 0;
  cv::minMaxLoc(depth, &min_mm, &max_mm, nullptr, nullptr, depth > 0);
  cv::Mat scaled;
  depth.convertTo(scaled, CV_8U, -255.0 / (max_mm - min_mm), 255.0 * max_mm / (max_mm - min_mm));
  cv::Mat colour;
  cv::applyColorMap(scaled, colour, cv::COLORMAP_JET);
  colour.setTo(cv::Scalar::all(0), depth <= 0);
  cv::imwrite((folder / "depth.png").string(), colour);
  if (const char* dump = std::getenv("DIVE_DEPTH_YML")) {
    cv::FileStorage out(dump, cv::FileStorage::WRITE);
    out << "depth" << depth;
  }
  std::printf("ground truth depth %.0f .. %.0f mm\n", min_mm, max_mm);
  return 0;
}
