#pragma once
// Stereo pairs from files (source.type "files"): two image sequences (globs), two videos, or one
// side-by-side sequence or video, paced at a frame rate; and from a V4L2 stereo USB camera
// (source.type "v4l2"), which delivers one side-by-side image per frame.

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/videoio.hpp>

#include "sources/stereo_source.h"
#include "sources/stop_signal.h"

namespace rovdepth::sources {

struct FileStereoOptions {
  // Each a glob of images ("left/*.png", sorted by name) or a video file, absolute or made
  // absolute by the config; either left and right, or side_by_side (left half | right half).
  std::filesystem::path left, right, side_by_side;
  double fps = 10;
  bool loop = true;
  // Why these options cannot run, naming the field; nullopt when they can.
  std::optional<std::string> Check() const;
};

// Frames of one file input, in order: the images of a glob, or the frames of a video.
class FrameReader {
 public:
  // A glob ("*", "?" in the last component) lists the matching files; anything else is opened
  // as a video. nullptr and `error` (naming the path) when nothing can be read.
  static std::unique_ptr<FrameReader> Open(const std::filesystem::path& pattern,
                                           std::string& error);
  // The next frame (BGR or grey as stored), false at the end; `error` when a file is unreadable.
  bool Next(cv::Mat& image, std::string& error);
  void Rewind();
  std::string description() const;  // "12 images left/*.png", "video left.mkv"
  // Frames it holds, when known (images: their number; videos: the container's count or 0).
  size_t frame_count() const;

 private:
  std::filesystem::path pattern_;
  std::vector<std::filesystem::path> images_;
  size_t next_image_ = 0;
  std::unique_ptr<cv::VideoCapture> video_;
};

// The glob's matches, sorted by name (no recursion): empty when none.
std::vector<std::filesystem::path> ExpandGlob(const std::filesystem::path& pattern);

class FileStereoSource final : public StereoSource {
 public:
  // Precondition: options.Check() passed. The inputs are opened by Start() (health names what
  // cannot be read).
  FileStereoSource(const camera::StereoRig& rig, FileStereoOptions options);
  std::string name() const override;
  std::string type() const override { return "files"; }
  const camera::StereoRig& rig() const override { return rig_; }
  void Start() override;
  void Stop() override;
  SourceHealth health() const override { return board_.Get(); }
  bool Grab(StereoFrame& frame, SteadyTime deadline) override;

 private:
  bool ReadPair(StereoFrame& frame, std::string& error);

  camera::StereoRig rig_;
  FileStereoOptions options_;
  std::unique_ptr<FrameReader> left_, right_, side_by_side_;
  HealthBoard board_;
  SteadyTime next_frame_time_{};
  uint64_t sequence_ = 0;
  bool ended_ = false;
  cv::Mat both_;
};

struct V4l2StereoOptions {
  std::string device = "/dev/video0";
  double fps = 30;
  std::optional<std::string> Check() const;
};

// A stereo USB camera through OpenCV's V4L2 backend: one image of twice the rig's width per
// frame, split into left and right. Opened (and reopened a second after a loss) by Grab's thread.
class V4l2StereoSource final : public StereoSource {
 public:
  V4l2StereoSource(const camera::StereoRig& rig, V4l2StereoOptions options);
  std::string name() const override { return "V4L2 " + options_.device; }
  std::string type() const override { return "v4l2"; }
  const camera::StereoRig& rig() const override { return rig_; }
  void Start() override;
  void Stop() override;
  SourceHealth health() const override { return board_.Get(); }
  bool Grab(StereoFrame& frame, SteadyTime deadline) override;

 private:
  bool Open(SteadyTime now);

  camera::StereoRig rig_;
  V4l2StereoOptions options_;
  cv::VideoCapture capture_;
  HealthBoard board_;
  SteadyTime next_open_attempt_{};
  SteadyTime last_frame_time_{};
  uint64_t sequence_ = 0;
  cv::Mat both_;
};

}  // namespace rovdepth::sources
