#include "stereo/stereo_io.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "stereo/disparity.h"
#include "stereo/stereo_test_support.h"

namespace rovdepth::stereo {
namespace {

namespace fs = std::filesystem;

// A fresh folder per test, removed afterwards.
class StereoIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("rovdepth_stereo_io_" + std::to_string(getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void WriteText(const std::string& name, const std::string& text) const {
    std::ofstream out(Path(name), std::ios::binary);
    out << text;
  }
  fs::path dir_;
};

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

cv::Mat SmallDisparity() {
  cv::Mat d(3, 4, CV_32FC1);
  for (int v = 0; v < d.rows; ++v) {
    for (int u = 0; u < d.cols; ++u) d.at<float>(v, u) = 10.0f * v + u + 0.25f;
  }
  d.at<float>(1, 2) = kInvalidDisparity;
  return d;
}

TEST_F(StereoIoTest, PfmIsWrittenTheMiddleburyWay) {
  ASSERT_EQ(WritePfmDisparity(Path("d.pfm"), SmallDisparity()), std::nullopt);
  const std::string bytes = ReadBytes(Path("d.pfm"));
  const std::string header = "Pf\n4 3\n-1.0\n";
  ASSERT_EQ(bytes.size(), header.size() + 4 * 3 * sizeof(float));
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  // The first stored row is the bottom one, little-endian.
  float first = 0;
  std::memcpy(&first, bytes.data() + header.size(), sizeof(float));
  EXPECT_FLOAT_EQ(first, 20.25f);
  // The invalid pixel (row 1, column 2) is +inf: stored row 1 (rows go 2, 1, 0).
  float invalid = 0;
  std::memcpy(&invalid, bytes.data() + header.size() + (4 + 2) * sizeof(float), sizeof(float));
  EXPECT_TRUE(std::isinf(invalid) && invalid > 0);
}

TEST_F(StereoIoTest, PfmRoundTripKeepsValuesAndInvalidity) {
  const cv::Mat d = SmallDisparity();
  ASSERT_EQ(WritePfmDisparity(Path("d.pfm"), d), std::nullopt);
  cv::Mat raw;
  ASSERT_EQ(ReadPfm(Path("d.pfm"), raw), std::nullopt);
  ASSERT_EQ(raw.type(), CV_32FC1);
  ASSERT_EQ(raw.size(), d.size());
  EXPECT_TRUE(std::isinf(raw.at<float>(1, 2)));
  EXPECT_FLOAT_EQ(raw.at<float>(0, 0), 0.25f);
  EXPECT_FLOAT_EQ(raw.at<float>(2, 3), 23.25f);
  cv::Mat gt;
  const GroundTruthEncoding pfm{GroundTruthEncoding::Format::kPfm, 1.0,
                                GroundTruthEncoding::Invalid::kInfinity};
  ASSERT_EQ(ReadGroundTruth(Path("d.pfm"), pfm, gt), std::nullopt);
  for (int v = 0; v < d.rows; ++v) {
    for (int u = 0; u < d.cols; ++u) EXPECT_FLOAT_EQ(gt.at<float>(v, u), d.at<float>(v, u));
  }
}

TEST_F(StereoIoTest, ReadsBigEndianPfm) {
  // 2x1 image, positive scale = big-endian.
  std::string bytes = "Pf\n2 1\n1.0\n";
  for (float value : {1.5f, -2.0f}) {
    uint32_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    for (int shift = 24; shift >= 0; shift -= 8) bytes.push_back(static_cast<char>(bits >> shift));
  }
  WriteText("be.pfm", bytes);
  cv::Mat raw;
  ASSERT_EQ(ReadPfm(Path("be.pfm"), raw), std::nullopt);
  EXPECT_FLOAT_EQ(raw.at<float>(0, 0), 1.5f);
  EXPECT_FLOAT_EQ(raw.at<float>(0, 1), -2.0f);
}

TEST_F(StereoIoTest, BadPfmFilesGiveClearErrors) {
  cv::Mat raw;
  const auto missing = ReadPfm(Path("missing.pfm"), raw);
  ASSERT_TRUE(missing.has_value());
  EXPECT_NE(missing->find("missing.pfm"), std::string::npos);
  EXPECT_NE(missing->find("no such file"), std::string::npos);

  WriteText("p5.pfm", "P5\n2 2\n255\nabcd");
  const auto not_pfm = ReadPfm(Path("p5.pfm"), raw);
  ASSERT_TRUE(not_pfm.has_value());
  EXPECT_NE(not_pfm->find("'Pf'"), std::string::npos) << *not_pfm;

  WriteText("colour.pfm", "PF\n1 1\n-1.0\n............");
  const auto colour = ReadPfm(Path("colour.pfm"), raw);
  ASSERT_TRUE(colour.has_value());
  EXPECT_NE(colour->find("single-channel"), std::string::npos) << *colour;

  WriteText("size.pfm", "Pf\n-3 2\n-1.0\n");
  const auto size = ReadPfm(Path("size.pfm"), raw);
  ASSERT_TRUE(size.has_value());
  EXPECT_NE(size->find("expected two integers"), std::string::npos) << *size;

  WriteText("huge.pfm", "Pf\n100000 100000\n-1.0\n");
  EXPECT_TRUE(ReadPfm(Path("huge.pfm"), raw).has_value());

  WriteText("scale.pfm", "Pf\n1 1\n0\n....");
  const auto scale = ReadPfm(Path("scale.pfm"), raw);
  ASSERT_TRUE(scale.has_value());
  EXPECT_NE(scale->find("scale"), std::string::npos) << *scale;

  WriteText("short.pfm", "Pf\n4 4\n-1.0\n0123456789");
  const auto truncated = ReadPfm(Path("short.pfm"), raw);
  ASSERT_TRUE(truncated.has_value());
  EXPECT_NE(truncated->find("ends early"), std::string::npos) << *truncated;
  EXPECT_NE(truncated->find("64 bytes"), std::string::npos) << *truncated;

  // The largest allowed sizes with hardly any data: refused before reserving 4 GiB.
  for (const std::string& huge :
       {std::string("Pf\n32768 32768\n-1.0\n0123"), std::string("Pf\n32768 32768\n-1.0")}) {
    WriteText("short-huge.pfm", huge);
    const auto why = ReadPfm(Path("short-huge.pfm"), raw);
    ASSERT_TRUE(why.has_value());
    EXPECT_NE(why->find("ends early"), std::string::npos) << *why;
    EXPECT_EQ(ReadPfmFromMemory(huge, Path("short-huge.pfm"), raw), why);
  }

  WriteText("header.pfm", "Pf\n4");
  EXPECT_TRUE(ReadPfm(Path("header.pfm"), raw).has_value());
  EXPECT_TRUE(ReadPfm(dir_.string(), raw).has_value());  // a folder
}

TEST_F(StereoIoTest, Png16IsKittiEncoded) {
  cv::Mat d(1, 5, CV_32FC1);
  d.at<float>(0, 0) = 1.0f;
  d.at<float>(0, 1) = kInvalidDisparity;
  d.at<float>(0, 2) = 0.0f;    // valid: must not read back as "invalid"
  d.at<float>(0, 3) = 300.0f;  // beyond 65535 / 256: clamped
  d.at<float>(0, 4) = std::numeric_limits<float>::quiet_NaN();
  ASSERT_EQ(WritePng16Disparity(Path("d.png"), d), std::nullopt);
  const cv::Mat stored = cv::imread(Path("d.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(stored.type(), CV_16UC1);
  EXPECT_EQ(stored.at<uint16_t>(0, 0), 256);
  EXPECT_EQ(stored.at<uint16_t>(0, 1), 0);
  EXPECT_EQ(stored.at<uint16_t>(0, 2), 1);
  EXPECT_EQ(stored.at<uint16_t>(0, 3), 65535);
  EXPECT_EQ(stored.at<uint16_t>(0, 4), 0);
  cv::Mat gt;
  const GroundTruthEncoding kitti{GroundTruthEncoding::Format::kPng16, 256.0,
                                  GroundTruthEncoding::Invalid::kZero};
  ASSERT_EQ(ReadGroundTruth(Path("d.png"), kitti, gt), std::nullopt);
  EXPECT_FLOAT_EQ(gt.at<float>(0, 0), 1.0f);
  EXPECT_FALSE(IsValidDisparity(gt.at<float>(0, 1)));
  EXPECT_TRUE(IsValidDisparity(gt.at<float>(0, 2)));
  EXPECT_LT(gt.at<float>(0, 2), 1.0f / 128);

  EXPECT_TRUE(WritePng16Disparity(Path("d.jpg"), d).has_value());
  EXPECT_TRUE(WritePng16Disparity(Path("e.png"), cv::Mat()).has_value());
  EXPECT_TRUE(WritePng16Disparity(Path("e.png"), cv::Mat(2, 2, CV_8UC1)).has_value());
  EXPECT_TRUE(WritePfmDisparity(Path("no/such/folder/d.pfm"), d).has_value());
}

TEST_F(StereoIoTest, Png8GroundTruthIsScaledAndZeroIsUnknown) {
  cv::Mat stored(1, 3, CV_8UC1);
  stored.at<uint8_t>(0, 0) = 0;
  stored.at<uint8_t>(0, 1) = 22;
  stored.at<uint8_t>(0, 2) = 255;
  ASSERT_TRUE(cv::imwrite(Path("disp2.png"), stored));
  cv::Mat gt;
  const GroundTruthEncoding mb2003{GroundTruthEncoding::Format::kPng8, 4.0,
                                   GroundTruthEncoding::Invalid::kZero};
  ASSERT_EQ(ReadGroundTruth(Path("disp2.png"), mb2003, gt), std::nullopt);
  EXPECT_FALSE(IsValidDisparity(gt.at<float>(0, 0)));
  EXPECT_FLOAT_EQ(gt.at<float>(0, 1), 5.5f);
  EXPECT_FLOAT_EQ(gt.at<float>(0, 2), 63.75f);

  // A 16-bit file where 8-bit is expected is refused, naming both.
  ASSERT_TRUE(cv::imwrite(Path("wide.png"), cv::Mat(2, 2, CV_16UC1, cv::Scalar(300))));
  const auto why = ReadGroundTruth(Path("wide.png"), mb2003, gt);
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("8-bit grey PNG"), std::string::npos) << *why;
  EXPECT_NE(why->find("CV_16UC1"), std::string::npos) << *why;

  WriteText("garbage.png", "this is not a PNG");
  const auto garbage = ReadGroundTruth(Path("garbage.png"), mb2003, gt);
  ASSERT_TRUE(garbage.has_value());
  EXPECT_NE(garbage->find("garbage.png"), std::string::npos);
}

TEST_F(StereoIoTest, MaskEncodings) {
  cv::Mat stored(1, 3, CV_8UC1);
  stored.at<uint8_t>(0, 0) = 0;
  stored.at<uint8_t>(0, 1) = 128;
  stored.at<uint8_t>(0, 2) = 255;
  ASSERT_TRUE(cv::imwrite(Path("mask.png"), stored));
  const auto read = [&](MaskEncoding encoding) {
    cv::Mat mask;
    EXPECT_EQ(ReadMask(Path("mask.png"), encoding, mask), std::nullopt);
    return std::vector<int>{mask.at<uint8_t>(0, 0), mask.at<uint8_t>(0, 1), mask.at<uint8_t>(0, 2)};
  };
  EXPECT_EQ(read(MaskEncoding::kEvaluateWhere255), (std::vector<int>{0, 0, 255}));
  EXPECT_EQ(read(MaskEncoding::kEvaluateWhereNonZero), (std::vector<int>{0, 255, 255}));
  EXPECT_EQ(read(MaskEncoding::kSkipWhere255), (std::vector<int>{255, 255, 0}));
  ASSERT_TRUE(cv::imwrite(Path("colour.png"), cv::Mat(2, 2, CV_8UC3, cv::Scalar(1, 2, 3))));
  cv::Mat mask;
  EXPECT_TRUE(ReadMask(Path("colour.png"), MaskEncoding::kEvaluateWhere255, mask).has_value());
  // Grey stored as RGB (Middlebury 2003 does this) is fine.
  ASSERT_TRUE(cv::imwrite(Path("rgb.png"), cv::Mat(2, 2, CV_8UC3, cv::Scalar(255, 255, 255))));
  ASSERT_EQ(ReadMask(Path("rgb.png"), MaskEncoding::kEvaluateWhere255, mask), std::nullopt);
  EXPECT_EQ(cv::countNonZero(mask), 4);
}

TEST_F(StereoIoTest, ReadGrey8ConvertsColourAlphaAndSixteenBit) {
  ASSERT_TRUE(cv::imwrite(Path("bgr.png"), cv::Mat(2, 3, CV_8UC3, cv::Scalar(10, 100, 200))));
  ASSERT_TRUE(cv::imwrite(Path("bgra.png"), cv::Mat(2, 3, CV_8UC4, cv::Scalar(10, 100, 200, 7))));
  ASSERT_TRUE(cv::imwrite(Path("grey16.png"), cv::Mat(2, 3, CV_16UC1, cv::Scalar(51200))));
  cv::Mat grey;
  for (const char* name : {"bgr.png", "bgra.png"}) {
    ASSERT_EQ(ReadGrey8(Path(name), grey), std::nullopt) << name;
    ASSERT_EQ(grey.type(), CV_8UC1);
    EXPECT_NEAR(grey.at<uint8_t>(1, 2), 0.114 * 10 + 0.587 * 100 + 0.299 * 200, 1.0) << name;
  }
  ASSERT_EQ(ReadGrey8(Path("grey16.png"), grey), std::nullopt);
  EXPECT_EQ(grey.at<uint8_t>(0, 0), 200);
}

TEST_F(StereoIoTest, LoadSceneFromManifest) {
  cv::Mat image(20, 30, CV_8UC1, cv::Scalar(90));
  ASSERT_TRUE(cv::imwrite(Path("l.png"), image));
  ASSERT_TRUE(cv::imwrite(Path("r.png"), image));
  cv::Mat gt_stored(20, 30, CV_8UC1, cv::Scalar(200));  // 100 px at scale 2
  gt_stored.at<uint8_t>(0, 0) = 0;
  ASSERT_TRUE(cv::imwrite(Path("gt.png"), gt_stored));
  cv::Mat occ(20, 30, CV_8UC1, cv::Scalar(0));
  occ.at<uint8_t>(5, 5) = 255;
  ASSERT_TRUE(cv::imwrite(Path("occ.png"), occ));
  WriteText("scene.txt",
            "# comment\nname = tiny\nleft = l.png\nright = r.png\ngt_left = gt.png\n"
            "gt_format = png8\ngt_scale = 2\ngt_invalid = 0\nmask_occ = occ.png\n");
  StereoScene scene;
  ASSERT_EQ(LoadScene(dir_.string(), scene), std::nullopt);
  EXPECT_EQ(scene.name, "tiny");
  EXPECT_EQ(scene.left.size(), cv::Size(30, 20));
  EXPECT_FLOAT_EQ(scene.gt.at<float>(1, 1), 100.0f);
  EXPECT_FALSE(IsValidDisparity(scene.gt.at<float>(0, 0)));
  EXPECT_EQ(scene.mask.at<uint8_t>(5, 5), 0);  // occluded: not evaluated
  EXPECT_EQ(scene.mask.at<uint8_t>(5, 6), 255);
  EXPECT_EQ(scene.disp_max, 110);  // 1.1 x the largest GT disparity

  WriteText("scene.txt", "left = l.png\nright = r.png\nndisp = 60\n");
  ASSERT_EQ(LoadScene(dir_.string(), scene), std::nullopt);
  EXPECT_EQ(scene.disp_max, 59);
  EXPECT_TRUE(scene.gt.empty());

  WriteText("scene.txt", "left = l.png\nright = r.png\n");
  ASSERT_EQ(LoadScene(dir_.string(), scene), std::nullopt);
  EXPECT_EQ(scene.disp_max, 64);  // without GT or ndisp: the smallest range
}

TEST_F(StereoIoTest, LoadSceneRefusesBadManifests) {
  ASSERT_TRUE(cv::imwrite(Path("l.png"), cv::Mat(20, 30, CV_8UC1, cv::Scalar(1))));
  ASSERT_TRUE(cv::imwrite(Path("small.png"), cv::Mat(10, 30, CV_8UC1, cv::Scalar(1))));
  StereoScene scene;
  const auto expect_error = [&](const std::string& manifest, const std::string& needle) {
    WriteText("scene.txt", manifest);
    const auto why = LoadScene(dir_.string(), scene);
    ASSERT_TRUE(why.has_value()) << manifest;
    EXPECT_NE(why->find(needle), std::string::npos) << *why;
  };
  expect_error("left = l.png\nright = small.png\n", "30x10, expected the left image's 30x20");
  expect_error("left = l.png\n", "no 'right' key");
  expect_error("left = l.png\nright = l.png\nthis line has no equals sign\n", "line 3");
  expect_error("left = l.png\nright = l.png\nndisp = many\n", "ndisp");
  expect_error("left = l.png\nright = l.png\ngt_left = l.png\ngt_format = jpeg\n", "gt_format");
  expect_error("left = l.png\nright = l.png\ngt_left = l.png\ngt_format = png8\ngt_scale = -1\n",
               "gt_scale");
  expect_error("left = l.png\nright = gone.png\n", "gone.png");
  const auto no_folder = LoadScene(Path("nothing_here"), scene);
  ASSERT_TRUE(no_folder.has_value());
  EXPECT_NE(no_folder->find("scene.txt"), std::string::npos);
}

// Every shared scene with ground truth decodes to what its manifest says about it.
TEST(StereoIoSharedData, GroundTruthMatchesManifests) {
  const auto root = test_support::StereoDataDir();
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared stereo data at " << root;
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(root)) {
    const auto manifest_path = entry.path() / "scene.txt";
    if (!fs::exists(manifest_path)) continue;
    std::map<std::string, std::string> manifest;
    std::ifstream in(manifest_path);
    for (std::string line; std::getline(in, line);) {
      const auto eq = line.find(" = ");
      if (line.empty() || line[0] == '#' || eq == std::string::npos) continue;
      manifest[line.substr(0, eq)] = line.substr(eq + 3);
    }
    StereoScene scene;
    ASSERT_EQ(LoadScene(entry.path().string(), scene), std::nullopt) << entry.path();
    EXPECT_EQ(scene.left.cols, std::stoi(manifest["width"])) << scene.name;
    EXPECT_EQ(scene.left.rows, std::stoi(manifest["height"])) << scene.name;
    if (manifest["gt_format"].empty()) {
      EXPECT_TRUE(scene.gt.empty()) << scene.name;
      continue;
    }
    ASSERT_FALSE(scene.gt.empty()) << scene.name;
    double largest = 0, smallest = 1e9;
    int valid = 0;
    for (int v = 0; v < scene.gt.rows; ++v) {
      for (int u = 0; u < scene.gt.cols; ++u) {
        const float d = scene.gt.at<float>(v, u);
        if (!IsValidDisparity(d)) continue;
        ++valid;
        largest = std::max(largest, static_cast<double>(d));
        smallest = std::min(smallest, static_cast<double>(d));
      }
    }
    const double valid_percent = 100.0 * valid / scene.gt.total();
    EXPECT_NEAR(valid_percent, std::stod(manifest["gt_valid_fraction"]), 0.051) << scene.name;
    EXPECT_NEAR(largest, std::stod(manifest["gt_disp_max"]), 0.0051) << scene.name;
    EXPECT_NEAR(smallest, std::stod(manifest["gt_disp_min"]), 0.0051) << scene.name;
    EXPECT_GE(scene.disp_max, largest) << scene.name;
    if (!manifest["mask_nonocc"].empty() || !manifest["mask_occ"].empty()) {
      ASSERT_FALSE(scene.mask.empty()) << scene.name;
      const double kept = 100.0 * cv::countNonZero(scene.mask) / scene.mask.total();
      EXPECT_GT(kept, 50.0) << scene.name;
      EXPECT_LT(kept, 100.0) << scene.name;
    }
    ++checked;
  }
  EXPECT_GE(checked, 1);
}

TEST(StereoIoSharedData, OpencvDocAloe) {
  if (!fs::exists(fs::path(kOpencvDocDataDir) / "aloeGT.png")) {
    GTEST_SKIP() << "opencv-doc's aloe pair is not installed in " << kOpencvDocDataDir;
  }
  StereoScene scene;
  ASSERT_EQ(LoadOpencvDocAloe(kOpencvDocDataDir, scene), std::nullopt);
  EXPECT_EQ(scene.left.size(), cv::Size(1282, 1110));
  EXPECT_EQ(scene.right.size(), scene.left.size());
  EXPECT_EQ(scene.gt.size(), scene.left.size());
  EXPECT_EQ(scene.disp_max, 255);
  EXPECT_GT(cv::countNonZero(scene.gt > 0), static_cast<int>(scene.gt.total() / 2));
}

}  // namespace
}  // namespace rovdepth::stereo
