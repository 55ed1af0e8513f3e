// Recorded dives (issue 9 §4): the writer's folder read back pixel for pixel, its stops (queue
// full, disk full, a folder in the way), malformed files named, and the replay's clock keeping
// every frame's and joint sample's recorded offsets; the files and V4L2 sources.

#include <sys/statvfs.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "sources/file_stereo.h"
#include "sources/recording.h"

namespace rovdepth::sources {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

class TempFolder {
 public:
  TempFolder() {
    std::random_device random;
    path_ = fs::temp_directory_path() / ("rovdepth-recording-test-" + std::to_string(random()));
    fs::create_directories(path_);
  }
  ~TempFolder() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

camera::StereoRig RigOfSize(int width, int height) {
  camera::StereoRig rig;
  rig.image_size = {width, height};
  rig.left.fx_px = rig.left.fy_px = 300;
  rig.left.cx_px = width / 2.0;
  rig.left.cy_px = height / 2.0;
  rig.right = rig.left;
  return rig;
}

StereoFrame RandomFrame(int width, int height, uint64_t sequence, SteadyTime time, int seed) {
  StereoFrame frame;
  cv::RNG random(seed);
  frame.left.create(height, width, CV_8UC3);
  frame.right.create(height, width, CV_8UC3);
  random.fill(frame.left, cv::RNG::UNIFORM, 0, 256);
  random.fill(frame.right, cv::RNG::UNIFORM, 0, 256);
  frame.sequence = sequence;
  frame.capture_time = time;
  frame.capture_unix_us = 1'700'000'000'000'000 + static_cast<int64_t>(sequence);
  return frame;
}

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

const nlohmann::json kConfig = {{"name", "recording test"}, {"rig", {{"image_width_px", 64}}}};

TEST(RecordingWriter, WhatIsWrittenReadsBackPixelForPixelWithTheJointSamples) {
  TempFolder temp;
  JointHistory joints;
  const SteadyTime before = Clock::now();
  joints.Push({{0.1, 0.2, 0.3, 0.4, 0.5}, before - 50ms, 1});  // before the start: kept
  std::string error;
  auto writer = RecordingWriter::Create({temp.path() / "dive"}, kConfig, &joints, error);
  ASSERT_TRUE(writer) << error;
  std::vector<StereoFrame> sent;
  for (uint64_t i = 0; i < 5; ++i) {
    const SteadyTime t = Clock::now();
    sent.push_back(RandomFrame(64, 48, 100 + i, t, static_cast<int>(i)));
    joints.Push({{0.1 * i, -0.2, 1.0 / 3.0, 0.4, 0.5}, t + 3ms, 2 + i});
    ASSERT_TRUE(writer->Add(sent.back()));
    std::this_thread::sleep_for(20ms);
  }
  const RecordingProgress progress = writer->Stop();
  EXPECT_EQ(progress.state, "complete");
  EXPECT_EQ(progress.frames, 5u);
  EXPECT_EQ(progress.joint_samples, 6u);
  EXPECT_FALSE(writer->Add(sent.front())) << "a stopped writer takes nothing";

  const auto recording = Recording::Read(temp.path() / "dive", error);
  ASSERT_TRUE(recording) << error;
  EXPECT_EQ(recording->manifest["state"], "complete");
  EXPECT_EQ(recording->manifest["config"], kConfig);
  ASSERT_EQ(recording->pairs.size(), 5u);
  for (size_t i = 0; i < sent.size(); ++i) {
    const RecordedPair& pair = recording->pairs[i];
    EXPECT_EQ(pair.sequence, sent[i].sequence);
    EXPECT_EQ(pair.capture_unix_us, sent[i].capture_unix_us);
    EXPECT_TRUE(SameImage(cv::imread(pair.left.string(), cv::IMREAD_UNCHANGED), sent[i].left));
    EXPECT_TRUE(SameImage(cv::imread(pair.right.string(), cv::IMREAD_UNCHANGED), sent[i].right));
    if (i > 0) {
      // Offsets between frames are kept to the nanosecond.
      EXPECT_EQ(pair.time_ns - recording->pairs[i - 1].time_ns,
                std::chrono::nanoseconds(sent[i].capture_time - sent[i - 1].capture_time).count());
    }
  }
  ASSERT_EQ(recording->joint_samples.size(), 6u);
  EXPECT_LT(recording->joint_samples[0].sample_time.time_since_epoch().count(), 0)
      << "a sample from before the start has a negative time";
  EXPECT_EQ(recording->joint_samples[3].q_rad[2], 1.0 / 3.0) << "angles kept exactly";
  // Each sample keeps its offset from its frame: 3 ms after it.
  for (size_t i = 0; i < 5; ++i)
    EXPECT_EQ(recording->joint_samples[1 + i].sample_time.time_since_epoch().count() -
                  recording->pairs[i].time_ns,
              3'000'000);
}

TEST(RecordingWriter, RefusesAFolderInTheWayAndCountsWhatItCannotKeepUpWith) {
  TempFolder temp;
  std::ofstream(temp.path() / "occupied");
  std::string error;
  EXPECT_FALSE(RecordingWriter::Create({temp.path()}, kConfig, nullptr, error));
  EXPECT_NE(error.find("exists and is not empty"), std::string::npos) << error;

  RecordingWriterOptions options{temp.path() / "fast"};
  options.queue_pairs = 1;
  auto writer = RecordingWriter::Create(options, kConfig, nullptr, error);
  ASSERT_TRUE(writer) << error;
  const StereoFrame frame = RandomFrame(640, 480, 1, Clock::now(), 1);
  int accepted = 0;
  for (int i = 0; i < 20; ++i) accepted += writer->Add(frame) ? 1 : 0;  // faster than PNG
  const RecordingProgress progress = writer->Stop();
  EXPECT_EQ(progress.frames, static_cast<uint64_t>(accepted));
  EXPECT_EQ(progress.dropped_frames, static_cast<uint64_t>(20 - accepted));
  EXPECT_GT(progress.dropped_frames, 0u);
}

uint64_t FreeBytes(const fs::path& folder) {
  struct statvfs info {};
  EXPECT_EQ(statvfs(folder.c_str(), &info), 0);
  return static_cast<uint64_t>(info.f_bavail) * info.f_frsize;
}

TEST(RecordingWriter, StopsBeforeTheDiskIsFullLeavingEveryListedPairWhole) {
  TempFolder temp;
  RecordingWriterOptions options{temp.path() / "full"};
  // 6 MB from here on: a 640x480 pair of noise is about 1.8 MB of PNG.
  options.min_free_bytes = FreeBytes(temp.path()) - (6u << 20);
  std::string error;
  auto writer = RecordingWriter::Create(options, kConfig, nullptr, error);
  ASSERT_TRUE(writer) << error;
  for (int i = 0; i < 100 && !writer->stopped(); ++i) {
    writer->Add(RandomFrame(640, 480, i, Clock::now(), i));
    std::this_thread::sleep_for(30ms);
  }
  ASSERT_TRUE(writer->stopped()) << "100 pairs written and still not full";
  const RecordingProgress progress = writer->Stop();
  EXPECT_EQ(progress.state, "stopped");
  EXPECT_NE(progress.stop_reason.find("disk full"), std::string::npos) << progress.stop_reason;
  const auto recording = Recording::Read(options.folder, error);
  ASSERT_TRUE(recording) << error;
  EXPECT_EQ(recording->manifest["state"], "stopped");
  EXPECT_EQ(recording->manifest["stop_reason"], progress.stop_reason);
  EXPECT_EQ(recording->pairs.size(), progress.frames);
  for (const RecordedPair& pair : recording->pairs) {
    EXPECT_FALSE(cv::imread(pair.left.string()).empty()) << pair.left;
    EXPECT_FALSE(cv::imread(pair.right.string()).empty()) << pair.right;
  }
  for (const auto& entry : fs::directory_iterator(options.folder / "frames"))
    EXPECT_NE(entry.path().extension(), ".tmp") << entry.path() << " left half-written";
}

TEST(Recording, AMalformedLineIsNamedWithItsFileAndLine) {
  TempFolder temp;
  std::string error;
  EXPECT_FALSE(Recording::Read(temp.path(), error));
  EXPECT_NE(error.find("manifest.json: missing"), std::string::npos) << error;
  auto writer = RecordingWriter::Create({temp.path() / "r"}, kConfig, nullptr, error);
  ASSERT_TRUE(writer);
  writer->Add(RandomFrame(32, 24, 7, Clock::now(), 7));
  writer->Stop();
  std::ofstream(temp.path() / "r" / "frames.csv", std::ios::app) << "8,abc,1,x.png,y.png\n";
  EXPECT_FALSE(Recording::Read(temp.path() / "r", error));
  EXPECT_NE(error.find("frames.csv:3: \"8,abc,1,x.png,y.png\": expected integers"),
            std::string::npos)
      << error;
}

TEST(RecordingReplay, FramesAndJointSamplesKeepTheirRecordedOffsetsAndTheEndIsReported) {
  TempFolder temp;
  JointHistory joints;
  std::string error;
  auto writer = RecordingWriter::Create({temp.path() / "dive"}, kConfig, &joints, error);
  ASSERT_TRUE(writer) << error;
  for (uint64_t i = 0; i < 4; ++i) {
    const SteadyTime t = Clock::now();
    writer->Add(RandomFrame(32, 24, 10 + i, t, static_cast<int>(i)));
    joints.Push({{0.01 * i, 0, 0, 0, 0}, t + 7ms, i});
    std::this_thread::sleep_for(50ms);
  }
  writer->Stop();
  auto recording = Recording::Read(temp.path() / "dive", error);
  ASSERT_TRUE(recording) << error;
  const std::vector<RecordedPair> pairs = recording->pairs;

  auto replay = RecordingReplay::Make(std::move(*recording), {});
  auto stereo = replay->MakeStereoSource(RigOfSize(32, 24));
  auto joint_source = replay->MakeJointSource();
  stereo->Start();
  joint_source->Start();
  StereoFrame frame;
  std::vector<StereoFrame> got;
  const auto deadline = Clock::now() + 3s;
  while (got.size() < 4 && Clock::now() < deadline)
    if (stereo->Grab(frame, Clock::now() + 100ms)) got.push_back(frame);
  ASSERT_EQ(got.size(), 4u);
  // The last sample plays 7 ms after the last frame: wait for it (a loaded machine is late).
  const auto samples_deadline = Clock::now() + 2s;
  while (Clock::now() < samples_deadline &&
         joint_source->history().Latest().value_or(JointSample{}).sequence < 3)
    std::this_thread::sleep_for(5ms);
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].sequence, 10 + i) << "lap 0 keeps the recorded sequence";
    if (i > 0) {
      EXPECT_EQ(std::chrono::nanoseconds(got[i].capture_time - got[i - 1].capture_time).count(),
                pairs[i].time_ns - pairs[i - 1].time_ns);
    }
    const auto sample = joint_source->history().Nearest(got[i].capture_time);
    ASSERT_TRUE(sample);
    EXPECT_EQ(sample->q_rad[0], 0.01 * i);
    EXPECT_EQ(std::chrono::nanoseconds(sample->sample_time - got[i].capture_time).count(),
              7'000'000);
  }
  EXPECT_FALSE(stereo->Grab(frame, Clock::now() + 50ms));
  const SourceHealth ended = stereo->health();
  EXPECT_EQ(ended.state, HealthState::kTimedOut);
  EXPECT_EQ(ended.reason, "the recording ended after 4 frames");
  joint_source->Stop();
  stereo->Stop();
}

TEST(FileStereoSource, PlaysGlobsInNameOrderLoopsAndNamesWhatItCannotRead) {
  TempFolder temp;
  for (int i = 0; i < 3; ++i) {
    const StereoFrame frame = RandomFrame(40, 30, i, Clock::now(), i);
    cv::imwrite((temp.path() / ("L" + std::to_string(i) + ".png")).string(), frame.left);
    cv::imwrite((temp.path() / ("R" + std::to_string(i) + ".png")).string(), frame.right);
  }
  FileStereoOptions options;
  options.left = temp.path() / "L*.png";
  options.right = temp.path() / "R*.png";
  options.fps = 100;
  ASSERT_EQ(options.Check(), std::nullopt);
  FileStereoSource source(RigOfSize(40, 30), options);
  source.Start();
  EXPECT_EQ(source.health().channels.at(0).detail, "3 images " + options.left.string());
  StereoFrame frame;
  std::vector<cv::Mat> lefts;
  while (lefts.size() < 4)
    if (source.Grab(frame, Clock::now() + 200ms)) lefts.push_back(frame.left.clone());
  EXPECT_EQ(source.health().state, HealthState::kOk);
  EXPECT_TRUE(SameImage(lefts[0], RandomFrame(40, 30, 0, {}, 0).left));
  EXPECT_TRUE(SameImage(lefts[2], RandomFrame(40, 30, 2, {}, 2).left));
  EXPECT_TRUE(SameImage(lefts[3], lefts[0])) << "loops";

  options.left = temp.path() / "none*.png";
  FileStereoSource missing(RigOfSize(40, 30), options);
  missing.Start();
  EXPECT_EQ(missing.health().state, HealthState::kNoDevice);
  EXPECT_EQ(missing.health().reason, options.left.string() + ": no file matches");
  EXPECT_FALSE(missing.Grab(frame, Clock::now() + 10ms));

  FileStereoOptions both = options;
  both.side_by_side = temp.path() / "x.avi";
  EXPECT_EQ(both.Check(), "give either left and right, or side_by_side, not both");
  FileStereoOptions none;
  EXPECT_NE(none.Check()->find("no input"), std::string::npos);
}

TEST(FileStereoSource, ASideBySideVideoIsSplitAndAWrongWidthIsNamed) {
  TempFolder temp;
  const fs::path video = temp.path() / "pair.avi";
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                           cv::Size(80, 30));
    ASSERT_TRUE(writer.isOpened());
    for (int i = 0; i < 5; ++i) {
      cv::Mat both(30, 80, CV_8UC3, cv::Scalar(0, 0, 0));
      both(cv::Rect(40, 0, 40, 30)).setTo(cv::Scalar(255, 255, 255));  // right half white
      writer.write(both);
    }
  }
  FileStereoOptions options;
  options.side_by_side = video;
  options.fps = 100;
  options.loop = false;
  FileStereoSource source(RigOfSize(40, 30), options);
  source.Start();
  StereoFrame frame;
  int frames = 0;
  const auto deadline = Clock::now() + 3s;
  while (Clock::now() < deadline && source.health().state != HealthState::kTimedOut)
    if (source.Grab(frame, Clock::now() + 100ms)) {
      ++frames;
      EXPECT_LT(cv::mean(frame.left)[0], 30);
      EXPECT_GT(cv::mean(frame.right)[0], 225);
    }  // else: paced, or ended
  EXPECT_EQ(frames, 5);
  EXPECT_EQ(source.health().reason, "the files ended after 5 frames");

  FileStereoSource narrow(RigOfSize(64, 30), options);
  narrow.Start();
  EXPECT_FALSE(narrow.Grab(frame, Clock::now() + 200ms));
  EXPECT_EQ(narrow.health().state, HealthState::kBusError);
  EXPECT_EQ(narrow.health().reason,
            "a side-by-side image of 80x30: expected 128x30 (twice the rig's width)");
}

TEST(V4l2StereoSource, NoDeviceIsNamedAndRetriedWithoutACrash) {
  V4l2StereoOptions options;
  options.device = "/dev/video-rovdepth-test-absent";
  V4l2StereoSource source(RigOfSize(64, 48), options);
  source.Start();
  StereoFrame frame;
  EXPECT_FALSE(source.Grab(frame, Clock::now() + 50ms));
  EXPECT_EQ(source.health().state, HealthState::kNoDevice);
  EXPECT_EQ(source.health().reason,
            options.device + ": no such device (is the camera plugged in?)");
  source.Stop();
  EXPECT_EQ(source.health().state, HealthState::kStopped);
}

}  // namespace
}  // namespace rovdepth::sources
