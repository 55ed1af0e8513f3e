#include "sources/file_stereo.h"

#include <fnmatch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <system_error>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace rovdepth::sources {
namespace {

using Clock = std::chrono::steady_clock;

bool IsGlob(const std::filesystem::path& pattern) {
  return pattern.filename().string().find_first_of("*?[") != std::string::npos;
}

int64_t UnixMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string SizeText(const cv::Size& size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

}  // namespace

std::optional<std::string> FileStereoOptions::Check() const {
  const bool pair = !left.empty() || !right.empty();
  if (pair && !side_by_side.empty()) return "give either left and right, or side_by_side, not both";
  if (!pair && side_by_side.empty())
    return "no input: expected left and right (globs of images or videos), or side_by_side";
  if (pair && (left.empty() || right.empty()))
    return std::string(left.empty() ? "left" : "right") + " is missing: left and right go together";
  if (!(fps > 0 && fps <= 120)) return "fps = " + std::to_string(fps) + ": expected 0 < fps <= 120";
  return std::nullopt;
}

std::vector<std::filesystem::path> ExpandGlob(const std::filesystem::path& pattern) {
  std::vector<std::filesystem::path> matches;
  const std::filesystem::path folder =
      pattern.has_parent_path() ? pattern.parent_path() : std::filesystem::path(".");
  const std::string name_pattern = pattern.filename().string();
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(folder, error)) {
    if (!entry.is_regular_file(error)) continue;
    if (fnmatch(name_pattern.c_str(), entry.path().filename().c_str(), 0) == 0)
      matches.push_back(entry.path());
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

std::unique_ptr<FrameReader> FrameReader::Open(const std::filesystem::path& pattern,
                                               std::string& error) {
  auto reader = std::unique_ptr<FrameReader>(new FrameReader());
  reader->pattern_ = pattern;
  if (IsGlob(pattern)) {
    reader->images_ = ExpandGlob(pattern);
    if (reader->images_.empty()) {
      error = pattern.string() + ": no file matches";
      return nullptr;
    }
    return reader;
  }
  if (!std::filesystem::is_regular_file(pattern)) {
    error = pattern.string() + ": no such file (expected a video, or a glob of images)";
    return nullptr;
  }
  reader->video_ = std::make_unique<cv::VideoCapture>(pattern.string(), cv::CAP_FFMPEG);
  if (!reader->video_->isOpened()) {
    error = pattern.string() + ": not a video OpenCV can read";
    return nullptr;
  }
  return reader;
}

bool FrameReader::Next(cv::Mat& image, std::string& error) {
  if (video_) return video_->read(image) && !image.empty();
  if (next_image_ >= images_.size()) return false;
  const std::filesystem::path& file = images_[next_image_++];
  image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) {
    error = file.string() + ": not an image OpenCV can read";
    return false;
  }
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    error = file.string() + ": expected 8-bit grey or colour, not " +
            std::to_string(image.channels()) + " channels of depth " +
            std::to_string(image.depth());
    image.release();
    return false;
  }
  return true;
}

void FrameReader::Rewind() {
  next_image_ = 0;
  if (video_) video_->set(cv::CAP_PROP_POS_FRAMES, 0);
}

std::string FrameReader::description() const {
  if (video_) return "video " + pattern_.string();
  return std::to_string(images_.size()) + " images " + pattern_.string();
}

size_t FrameReader::frame_count() const {
  if (video_) return static_cast<size_t>(std::max(0.0, video_->get(cv::CAP_PROP_FRAME_COUNT)));
  return images_.size();
}

FileStereoSource::FileStereoSource(const camera::StereoRig& rig, FileStereoOptions options)
    : rig_(rig), options_(std::move(options)) {}

std::string FileStereoSource::name() const {
  if (!options_.side_by_side.empty()) return "files " + options_.side_by_side.filename().string();
  return "files " + options_.left.filename().string() + " + " + options_.right.filename().string();
}

void FileStereoSource::Start() {
  const auto now = Clock::now();
  std::string error;
  left_.reset();
  right_.reset();
  side_by_side_.reset();
  ended_ = false;
  sequence_ = 0;
  next_frame_time_ = now;
  board_.Set(HealthState::kStarting, "", now);
  if (!options_.side_by_side.empty()) {
    side_by_side_ = FrameReader::Open(options_.side_by_side, error);
  } else {
    left_ = FrameReader::Open(options_.left, error);
    if (left_) right_ = FrameReader::Open(options_.right, error);
  }
  if (!error.empty()) {
    board_.Set(HealthState::kNoDevice, error, now);
    return;
  }
  std::vector<ChannelHealth> channels;
  if (side_by_side_) {
    channels.push_back({"left | right", true, side_by_side_->description(), -1});
  } else {
    channels.push_back({"left", true, left_->description(), -1});
    channels.push_back({"right", true, right_->description(), -1});
    if (left_->frame_count() != right_->frame_count() && left_->frame_count() > 0 &&
        right_->frame_count() > 0)
      board_.Set(HealthState::kBusError,
                 "left has " + std::to_string(left_->frame_count()) + " frames, right " +
                     std::to_string(right_->frame_count()) + ": pairs end with the shorter",
                 now);
  }
  board_.SetChannels(std::move(channels));
}

void FileStereoSource::Stop() {
  left_.reset();
  right_.reset();
  side_by_side_.reset();
  board_.Set(HealthState::kStopped, "", Clock::now());
}

bool FileStereoSource::ReadPair(StereoFrame& frame, std::string& error) {
  if (side_by_side_) {
    if (!side_by_side_->Next(both_, error)) return false;
    if (both_.cols != 2 * rig_.image_size.width || both_.rows != rig_.image_size.height) {
      error = "a side-by-side image of " + SizeText(both_.size()) + ": expected " +
              SizeText({2 * rig_.image_size.width, rig_.image_size.height}) +
              " (twice the rig's width)";
      return false;
    }
    both_(cv::Rect(0, 0, rig_.image_size.width, rig_.image_size.height)).copyTo(frame.left);
    both_(cv::Rect(rig_.image_size.width, 0, rig_.image_size.width, rig_.image_size.height))
        .copyTo(frame.right);
    return true;
  }
  return left_->Next(frame.left, error) && right_->Next(frame.right, error);
}

bool FileStereoSource::Grab(StereoFrame& frame, SteadyTime deadline) {
  if ((!left_ && !side_by_side_) || ended_) {
    std::this_thread::sleep_until(deadline);
    return false;
  }
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / options_.fps));
  const auto now = Clock::now();
  if (next_frame_time_ + period < now) next_frame_time_ = now;  // fell behind: no burst
  if (next_frame_time_ > deadline) {
    std::this_thread::sleep_until(deadline);
    return false;
  }
  std::this_thread::sleep_until(next_frame_time_);
  std::string error;
  bool read = ReadPair(frame, error);
  if (!read && error.empty() && options_.loop) {
    for (FrameReader* reader : {left_.get(), right_.get(), side_by_side_.get()})
      if (reader) reader->Rewind();
    read = ReadPair(frame, error);
  }
  if (!read) {
    ended_ = error.empty();
    board_.Set(
        error.empty() ? HealthState::kTimedOut : HealthState::kBusError,
        error.empty() ? "the files ended after " + std::to_string(sequence_) + " frames" : error,
        Clock::now());
    return false;
  }
  frame.capture_time = Clock::now();
  frame.capture_unix_us = UnixMicros();
  frame.sequence = sequence_++;
  next_frame_time_ += period;
  board_.Set(HealthState::kOk, "", frame.capture_time);
  board_.Count("frames");
  return true;
}

std::optional<std::string> V4l2StereoOptions::Check() const {
  if (device.empty()) return "device is empty: expected a V4L2 device such as /dev/video0";
  if (!(fps > 0 && fps <= 120)) return "fps = " + std::to_string(fps) + ": expected 0 < fps <= 120";
  return std::nullopt;
}

V4l2StereoSource::V4l2StereoSource(const camera::StereoRig& rig, V4l2StereoOptions options)
    : rig_(rig), options_(std::move(options)) {}

void V4l2StereoSource::Start() {
  board_.Set(HealthState::kStarting, "", Clock::now());
  next_open_attempt_ = {};
}

void V4l2StereoSource::Stop() {
  capture_.release();
  board_.Set(HealthState::kStopped, "", Clock::now());
}

bool V4l2StereoSource::Open(SteadyTime now) {
  next_open_attempt_ = now + std::chrono::seconds(1);
  if (!std::filesystem::exists(options_.device)) {
    board_.Set(HealthState::kNoDevice,
               options_.device + ": no such device (is the camera plugged in?)", now);
    return false;
  }
  if (!capture_.open(options_.device, cv::CAP_V4L2)) {
    board_.Set(HealthState::kNoDevice, options_.device + ": OpenCV's V4L2 backend cannot open it",
               now);
    return false;
  }
  capture_.set(cv::CAP_PROP_FRAME_WIDTH, 2 * rig_.image_size.width);
  capture_.set(cv::CAP_PROP_FRAME_HEIGHT, rig_.image_size.height);
  capture_.set(cv::CAP_PROP_FPS, options_.fps);
  board_.SetChannels({{"left | right", true, options_.device, -1}});
  return true;
}

bool V4l2StereoSource::Grab(StereoFrame& frame, SteadyTime deadline) {
  const auto now = Clock::now();
  if (!capture_.isOpened()) {
    if (now < next_open_attempt_ || !Open(now)) {
      std::this_thread::sleep_until(std::min(deadline, next_open_attempt_));
      return false;
    }
  }
  if (!capture_.read(both_) || both_.empty()) {
    capture_.release();
    board_.Set(HealthState::kTimedOut, options_.device + ": no frame (the camera was lost)",
               Clock::now());
    return false;
  }
  frame.capture_time = Clock::now();
  frame.capture_unix_us = UnixMicros();
  if (both_.cols != 2 * rig_.image_size.width || both_.rows != rig_.image_size.height) {
    board_.Set(HealthState::kBusError,
               options_.device + " delivers " + SizeText(both_.size()) + ": expected " +
                   SizeText({2 * rig_.image_size.width, rig_.image_size.height}) +
                   " (left | right at the rig's size)",
               frame.capture_time);
    return false;
  }
  both_(cv::Rect(0, 0, rig_.image_size.width, rig_.image_size.height)).copyTo(frame.left);
  both_(cv::Rect(rig_.image_size.width, 0, rig_.image_size.width, rig_.image_size.height))
      .copyTo(frame.right);
  frame.sequence = sequence_++;
  last_frame_time_ = frame.capture_time;
  board_.Set(HealthState::kOk, "", frame.capture_time);
  board_.Count("frames");
  return true;
}

}  // namespace rovdepth::sources
