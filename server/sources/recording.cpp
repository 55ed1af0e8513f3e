#include "sources/recording.h"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <system_error>

#include <opencv2/imgcodecs.hpp>

#include "sources/can_channel.h"

namespace rovdepth::sources {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
constexpr const char* kFormat = "rovdepth-recording";
constexpr int kVersion = 1;

int64_t NanosBetween(SteadyTime from, SteadyTime to) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(to - from).count();
}

std::optional<uint64_t> FreeBytes(const std::filesystem::path& folder) {
  struct statvfs info {};
  if (statvfs(folder.c_str(), &info) != 0) return std::nullopt;
  return static_cast<uint64_t>(info.f_bavail) * info.f_frsize;
}

// The recording's threads yield to the pilot's pipeline: when both cannot keep up, the
// recording drops pairs (counted in its manifest) rather than the live view losing frames.
void LowerPriority() { setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10); }

std::string Megabytes(uint64_t bytes) { return std::to_string(bytes >> 20) + " MB"; }

// Writes `text` to `file` through a temporary beside it and a rename: a reader sees the old
// file or the new one, never a part.
bool WriteAtomically(const std::filesystem::path& file, const std::string& text,
                     std::string& error) {
  const std::filesystem::path temporary = file.string() + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) {
      error = temporary.string() + ": " + std::strerror(errno);
      std::error_code ignored;
      std::filesystem::remove(temporary, ignored);
      return false;
    }
  }
  std::error_code failed;
  std::filesystem::rename(temporary, file, failed);
  if (failed) {
    error = file.string() + ": " + failed.message();
    return false;
  }
  return true;
}

std::string PairName(uint64_t index, const char* side, const char* extension) {
  char name[48];
  std::snprintf(name, sizeof name, "%08llu_%s%s", static_cast<unsigned long long>(index), side,
                extension);
  return name;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  std::string field;
  while (std::getline(stream, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

template <class T>
bool ParseNumber(const std::string& text, T& value) {
  const char* end = text.data() + text.size();
  const auto [at, error] = std::from_chars(text.data(), end, value);
  return error == std::errc{} && at == end;
}

}  // namespace

std::unique_ptr<RecordingWriter> RecordingWriter::Create(const RecordingWriterOptions& options,
                                                         const nlohmann::json& config_document,
                                                         const JointHistory* joints,
                                                         std::string& error, Refusal* refusal) {
  const auto refuse = [&](Refusal why, std::string message) {
    error = std::move(message);
    if (refusal) *refusal = why;
    return nullptr;
  };
  std::error_code failed;
  const std::filesystem::path& folder = options.folder;
  if (std::filesystem::exists(folder, failed) && !std::filesystem::is_empty(folder, failed)) {
    return refuse(
        Refusal::kFolderNotEmpty,
        folder.string() + ": exists and is not empty (a recording is never written over)");
  }
  std::filesystem::create_directories(folder / "frames", failed);
  if (failed) {
    return refuse(Refusal::kCannotWrite,
                  folder.string() + ": cannot create it: " + failed.message());
  }
  if (const auto free = FreeBytes(folder); free && *free < options.min_free_bytes) {
    return refuse(Refusal::kDiskFull, folder.string() + ": disk full: " + Megabytes(*free) +
                                          " free, a recording needs " +
                                          Megabytes(options.min_free_bytes));
  }
  auto writer = std::unique_ptr<RecordingWriter>(new RecordingWriter());
  writer->options_ = options;
  writer->config_document_ = config_document;
  writer->joints_ = joints;
  writer->start_ = Clock::now();
  writer->start_unix_us_ = std::chrono::duration_cast<std::chrono::microseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
  writer->progress_.state = "recording";
  writer->progress_.folder = folder;
  writer->frames_csv_.open(folder / "frames.csv", std::ios::trunc);
  writer->joints_csv_.open(folder / "joints.csv", std::ios::trunc);
  if (!writer->frames_csv_ || !writer->joints_csv_) {
    error = folder.string() + ": cannot create frames.csv and joints.csv";
    if (refusal) *refusal = Refusal::kCannotWrite;
    return nullptr;
  }
  writer->frames_csv_ << "sequence,time_ns,capture_unix_us,left,right\n" << std::flush;
  writer->joints_csv_ << "sequence,time_ns,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad\n" << std::flush;
  writer->WriteManifest();
  writer->thread_ = std::thread([raw = writer.get()] { raw->Run(); });
  pthread_setname_np(writer->thread_.native_handle(), "recording");
  return writer;
}

RecordingWriter::~RecordingWriter() { Stop(); }

bool RecordingWriter::Add(const StereoFrame& frame) {
  std::lock_guard lock(mutex_);
  if (stopped_ || finishing_) return false;
  if (queue_.size() >= options_.queue_pairs) {
    ++progress_.dropped_frames;
    return false;
  }
  StereoFrame copy;
  if (!spare_.empty()) {
    copy = std::move(spare_.back());
    spare_.pop_back();
  }
  frame.left.copyTo(copy.left);
  frame.right.copyTo(copy.right);
  copy.sequence = frame.sequence;
  copy.capture_time = frame.capture_time;
  copy.capture_unix_us = frame.capture_unix_us;
  queue_.push_back(std::move(copy));
  wake_.notify_one();
  return true;
}

void RecordingWriter::AddCanFrame(const can_frame& frame, SteadyTime received) {
  std::lock_guard lock(mutex_);
  if (stopped_ || finishing_) return;
  if (can_queue_.size() >= options_.queue_can_frames) {
    ++progress_.dropped_can_frames;
    return;
  }
  can_queue_.emplace_back(frame, received);
}

void RecordingWriter::WriteCanFrames() {
  std::vector<std::pair<can_frame, SteadyTime>> frames;
  {
    std::lock_guard lock(mutex_);
    frames.swap(can_queue_);
  }
  if (frames.empty()) return;
  if (!can_log_.is_open()) can_log_.open(options_.folder / "can.log", std::ios::trunc);
  char stamp[40];
  for (const auto& [frame, received] : frames) {
    const int64_t unix_us = start_unix_us_ + NanosBetween(start_, received) / 1000;
    std::snprintf(stamp, sizeof stamp, "(%lld.%06lld) can0 ",
                  static_cast<long long>(unix_us / 1'000'000),
                  static_cast<long long>(unix_us % 1'000'000));
    can_log_ << stamp << FormatCanFrame(frame) << '\n';
  }
  can_log_.flush();
  std::lock_guard lock(mutex_);
  progress_.can_frames += frames.size();
}

void RecordingWriter::RequestStop() {
  {
    std::lock_guard lock(mutex_);
    finishing_ = true;
    if (progress_.state == "recording") progress_.state = "finishing";
  }
  wake_.notify_one();
}

RecordingProgress RecordingWriter::Stop() {
  RequestStop();
  if (thread_.joinable()) thread_.join();
  return progress();
}

RecordingProgress RecordingWriter::progress() const {
  std::lock_guard lock(mutex_);
  RecordingProgress progress = progress_;
  if (progress.state == "recording" || progress.state == "finishing")
    progress.seconds = std::chrono::duration<double>(Clock::now() - start_).count();
  return progress;
}

void RecordingWriter::StopWith(std::string reason) {
  std::lock_guard lock(mutex_);
  progress_.state = "stopped";
  progress_.stop_reason = std::move(reason);
  queue_.clear();
  stopped_ = true;
}

void RecordingWriter::Run() {
  LowerPriority();
  auto last_manifest = Clock::now();
  while (true) {
    StereoFrame frame;
    bool have_frame = false, finishing = false;
    {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, std::chrono::milliseconds(50),
                     [this] { return finishing_ || !queue_.empty(); });
      finishing = finishing_;
      if (!queue_.empty() && !stopped_) {
        frame = std::move(queue_.front());
        queue_.pop_front();
        have_frame = true;
      }
    }
    PollJoints();
    WriteCanFrames();
    if (have_frame) {
      const bool written = WritePair(frame);
      std::lock_guard lock(mutex_);
      if (written) ++progress_.frames;
      if (spare_.size() < options_.queue_pairs) spare_.push_back(std::move(frame));
    }
    if (finishing && !have_frame) break;
    if (stopped_) {
      if (finishing) break;
      continue;  // a fault ended it: wait for Stop(), writing nothing more
    }
    if (Clock::now() - last_manifest > std::chrono::seconds(1)) {
      WriteManifest();
      last_manifest = Clock::now();
    }
  }
  {
    std::lock_guard lock(mutex_);
    if (progress_.state == "recording" || progress_.state == "finishing")
      progress_.state = "complete";
    progress_.seconds = std::chrono::duration<double>(Clock::now() - start_).count();
    stopped_ = true;
  }
  WriteCanFrames();
  frames_csv_.close();
  joints_csv_.close();
  can_log_.close();
  WriteManifest();
  finished_ = true;
}

bool RecordingWriter::WritePair(const StereoFrame& frame) {
  if (const auto free = FreeBytes(options_.folder); free && *free < options_.min_free_bytes) {
    StopWith("disk full: " + Megabytes(*free) + " free, the limit is " +
             Megabytes(options_.min_free_bytes));
    return false;
  }
  uint64_t index;
  {
    std::lock_guard lock(mutex_);
    index = progress_.frames;
  }
  // Both images are encoded at once, the right one on a second thread: a 1280x960 image of
  // the dive takes ~60 ms as PNG (measured), so one thread alone would keep only ~8 pairs/s.
  const char* extension = options_.compress ? ".png" : ".tiff";
  const std::vector<int> parameters =
      options_.compress
          ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, options_.png_compression,
                             cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY}
          : std::vector<int>{cv::IMWRITE_TIFF_COMPRESSION, 1};
  std::array<std::vector<uchar>, 2> encoded;
  bool right_encoded = false;
  std::thread right_encoder([&] {
    LowerPriority();
    right_encoded = cv::imencode(extension, frame.right, encoded[1], parameters);
  });
  const bool left_encoded = cv::imencode(extension, frame.left, encoded[0], parameters);
  right_encoder.join();
  uint64_t written_bytes = 0;
  std::array<std::filesystem::path, 2> names;
  const std::array<bool, 2> encoded_ok = {left_encoded, right_encoded};
  const std::array<const char*, 2> sides = {"left", "right"};
  for (int side = 0; side < 2; ++side) {
    names[side] = std::filesystem::path("frames") / PairName(index, sides[side], extension);
    const std::filesystem::path file = options_.folder / names[side];
    const std::filesystem::path temporary = file.string() + ".tmp";
    const std::vector<uchar>& bytes = encoded[side];
    if (!encoded_ok[side]) {
      StopWith("the " + std::string(sides[side]) + " image of frame " +
               std::to_string(frame.sequence) + " cannot be encoded as " + (extension + 1));
      return false;
    }
    std::FILE* out = std::fopen(temporary.c_str(), "wb");
    const bool ok =
        out != nullptr && std::fwrite(bytes.data(), 1, bytes.size(), out) == bytes.size();
    const int write_errno = errno;
    const bool closed = out != nullptr && std::fclose(out) == 0;
    if (!ok || !closed) {
      std::error_code ignored;
      std::filesystem::remove(temporary, ignored);
      if (side == 1) std::filesystem::remove(options_.folder / names[0], ignored);
      StopWith(write_errno == ENOSPC || errno == ENOSPC
                   ? "disk full: writing " + temporary.filename().string() + " failed"
                   : "write failed: " + temporary.string() + ": " + std::strerror(write_errno));
      return false;
    }
    std::error_code failed;
    std::filesystem::rename(temporary, file, failed);
    if (failed) {
      StopWith("write failed: " + file.string() + ": " + failed.message());
      return false;
    }
    written_bytes += bytes.size();
  }
  frames_csv_ << frame.sequence << ',' << NanosBetween(start_, frame.capture_time) << ','
              << frame.capture_unix_us << ',' << names[0].string() << ',' << names[1].string()
              << '\n'
              << std::flush;
  if (!frames_csv_) {
    StopWith("write failed: frames.csv");
    return false;
  }
  std::lock_guard lock(mutex_);
  progress_.bytes += written_bytes;
  return true;
}

void RecordingWriter::PollJoints() {
  if (!joints_) return;
  std::vector<JointSample> samples;
  joints_->CopySince(joint_cursor_, samples);
  if (samples.empty()) return;
  char number[32];
  for (const JointSample& sample : samples) {
    joints_csv_ << sample.sequence << ',' << NanosBetween(start_, sample.sample_time);
    for (double q : sample.q_rad) {
      std::snprintf(number, sizeof number, "%.17g", q);
      joints_csv_ << ',' << number;
    }
    joints_csv_ << '\n';
  }
  joints_csv_.flush();
  std::lock_guard lock(mutex_);
  progress_.joint_samples += samples.size();
}

void RecordingWriter::WriteManifest() {
  nlohmann::json manifest;
  {
    std::lock_guard lock(mutex_);
    manifest = {{"format", kFormat},
                {"version", kVersion},
                {"state", progress_.state},
                {"stop_reason", progress_.stop_reason},
                {"started_unix_us", start_unix_us_},
                {"seconds", progress_.seconds},
                {"frames", progress_.frames},
                {"dropped_frames", progress_.dropped_frames},
                {"joint_samples", progress_.joint_samples},
                {"bytes", progress_.bytes},
                {"can_frames", progress_.can_frames},
                {"dropped_can_frames", progress_.dropped_can_frames},
                {"files",
                 {{"frames", "frames.csv"},
                  {"joints", "joints.csv"},
                  {"can", progress_.can_frames > 0 ? json("can.log") : json()}}},
                {"config", config_document_}};
  }
  std::string error;
  WriteAtomically(options_.folder / "manifest.json", manifest.dump(2) + "\n", error);
}

std::optional<Recording> Recording::Read(const std::filesystem::path& folder, std::string& error) {
  Recording recording;
  recording.folder = folder;
  std::ifstream manifest_file(folder / "manifest.json");
  if (!manifest_file) {
    error = (folder / "manifest.json").string() + ": missing (expected a folder rovdepth recorded)";
    return std::nullopt;
  }
  try {
    recording.manifest = nlohmann::json::parse(manifest_file);
  } catch (const nlohmann::json::exception& failure) {
    error = (folder / "manifest.json").string() + ": not JSON: " + failure.what();
    return std::nullopt;
  }
  if (recording.manifest.value("format", "") != kFormat ||
      recording.manifest.value("version", 0) != kVersion) {
    error = (folder / "manifest.json").string() + ": expected format \"" + kFormat + "\" version " +
            std::to_string(kVersion);
    return std::nullopt;
  }
  const auto read_csv = [&](const char* name, size_t fields, const auto& take) -> bool {
    const std::filesystem::path file = folder / name;
    std::ifstream in(file);
    if (!in) {
      error = file.string() + ": missing";
      return false;
    }
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      if (number == 1 || line.empty()) continue;  // the header
      const std::vector<std::string> parts = SplitCsv(line);
      std::string why;
      if (parts.size() != fields || !take(parts, why)) {
        error = file.string() + ":" + std::to_string(number) + ": \"" + line + "\": expected " +
                (why.empty() ? std::to_string(fields) + " comma-separated fields" : why);
        return false;
      }
    }
    return true;
  };
  const bool frames_ok =
      read_csv("frames.csv", 5, [&](const std::vector<std::string>& parts, std::string& why) {
        RecordedPair pair;
        if (!ParseNumber(parts[0], pair.sequence) || !ParseNumber(parts[1], pair.time_ns) ||
            !ParseNumber(parts[2], pair.capture_unix_us)) {
          why = "integers sequence, time_ns and capture_unix_us";
          return false;
        }
        if (!recording.pairs.empty() && pair.time_ns < recording.pairs.back().time_ns) {
          why = "times that do not go back";
          return false;
        }
        pair.left = folder / parts[3];
        pair.right = folder / parts[4];
        recording.pairs.push_back(std::move(pair));
        return true;
      });
  if (!frames_ok) return std::nullopt;
  const bool joints_ok =
      read_csv("joints.csv", 2 + geometry::kArmJointCount,
               [&](const std::vector<std::string>& parts, std::string& why) {
                 JointSample sample;
                 int64_t time_ns = 0;
                 if (!ParseNumber(parts[0], sample.sequence) || !ParseNumber(parts[1], time_ns)) {
                   why = "integers sequence and time_ns";
                   return false;
                 }
                 for (size_t i = 0; i < sample.q_rad.size(); ++i) {
                   char* end = nullptr;
                   sample.q_rad[i] = std::strtod(parts[2 + i].c_str(), &end);
                   if (end == parts[2 + i].c_str() || *end != '\0') {
                     why = "joint angles in radians";
                     return false;
                   }
                 }
                 sample.sample_time = SteadyTime(std::chrono::nanoseconds(time_ns));
                 recording.joint_samples.push_back(sample);
                 return true;
               });
  if (!joints_ok) return std::nullopt;
  if (recording.pairs.empty()) {
    error = (folder / "frames.csv").string() + ": no frames recorded";
    return std::nullopt;
  }
  return recording;
}

std::optional<std::string> RecordingReplayOptions::Check() const {
  if (!(speed > 0 && speed <= 100))
    return "speed = " + std::to_string(speed) + ": expected 0 < speed <= 100";
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------

namespace {

class RecordingStereo final : public StereoSource {
 public:
  RecordingStereo(std::shared_ptr<RecordingReplay> replay, const camera::StereoRig& rig)
      : player_(std::move(replay)), rig_(rig) {}
  std::string name() const override {
    return "recording " + player_->recording().folder.filename().string();
  }
  std::string type() const override { return "recording"; }
  const camera::StereoRig& rig() const override { return rig_; }
  void Start() override {
    player_->EnsureStarted();
    next_ = 0;
    lap_ = 0;
    board_.Set(HealthState::kOk, "", Clock::now());
    board_.SetChannels(
        {{"left | right", true,
          std::to_string(player_->recording().pairs.size()) + " recorded pairs", -1}});
  }
  void Stop() override { board_.Set(HealthState::kStopped, "", Clock::now()); }
  SourceHealth health() const override { return board_.Get(); }

  bool Grab(StereoFrame& frame, SteadyTime deadline) override {
    const std::vector<RecordedPair>& pairs = player_->recording().pairs;
    if (next_ >= pairs.size()) {
      if (!player_->options().loop) {
        if (!ended_) {
          board_.Set(HealthState::kTimedOut,
                     "the recording ended after " + std::to_string(pairs.size()) + " frames",
                     Clock::now());
          ended_ = true;
        }
        std::this_thread::sleep_until(deadline);
        return false;
      }
      next_ = 0;
      ++lap_;
    }
    const RecordedPair& pair = pairs[next_];
    const SteadyTime due = player_->ReplayTime(pair.time_ns, lap_);
    if (due > deadline) {
      std::this_thread::sleep_until(deadline);
      return false;
    }
    // Decoded before the frame's time (≈15 ms a PNG), so it is delivered on time.
    frame.left = cv::imread(pair.left.string(), cv::IMREAD_UNCHANGED);
    frame.right = cv::imread(pair.right.string(), cv::IMREAD_UNCHANGED);
    ++next_;
    if (frame.left.empty() || frame.right.empty()) {
      board_.Set(HealthState::kBusError,
                 (frame.left.empty() ? pair.left : pair.right).string() + ": cannot be read",
                 Clock::now());
      return false;
    }
    std::this_thread::sleep_until(due);
    frame.capture_time = due;
    frame.capture_unix_us = pair.capture_unix_us;
    // Lap 0 keeps the recorded sequence numbers, so a replay compares frame by frame.
    frame.sequence = pair.sequence + lap_ * (pairs.back().sequence + 1);
    board_.Count("frames");
    const double done = static_cast<double>(next_) / pairs.size();
    board_.SetChannels({{"left | right", true,
                         "frame " + std::to_string(next_) + " of " + std::to_string(pairs.size()) +
                             " (" + std::to_string(static_cast<int>(done * 100)) + " %)" +
                             (lap_ > 0 ? ", lap " + std::to_string(lap_ + 1) : ""),
                         0}});
    return true;
  }

 private:
  std::shared_ptr<RecordingReplay> player_;
  camera::StereoRig rig_;
  HealthBoard board_;
  size_t next_ = 0;
  uint64_t lap_ = 0;
  bool ended_ = false;
};

class RecordingJoints final : public JointSource {
 public:
  explicit RecordingJoints(std::shared_ptr<RecordingReplay> replay) : player_(std::move(replay)) {}
  ~RecordingJoints() override { Stop(); }
  std::string name() const override {
    return "joints of recording " + player_->recording().folder.filename().string();
  }
  std::string type() const override { return "recording"; }
  const JointHistory& history() const override { return history_; }
  void Start() override {
    if (worker_.running()) return;
    player_->EnsureStarted();
    board_.Set(HealthState::kOk, "", Clock::now());
    worker_.Start([this] { Run(); });
  }
  void Stop() override {
    if (worker_.Stop()) board_.Set(HealthState::kStopped, "", Clock::now());
  }
  SourceHealth health() const override { return board_.Get(); }

 private:
  void Run() {
    const std::vector<JointSample>& samples = player_->recording().joint_samples;
    if (samples.empty()) {
      board_.Set(HealthState::kNoDevice, "the recording holds no joint samples", Clock::now());
      return;
    }
    const uint64_t per_lap = samples.back().sequence + 1;
    for (uint64_t lap = 0;; ++lap) {
      for (const JointSample& recorded : samples) {
        const SteadyTime due =
            player_->ReplayTime(recorded.sample_time.time_since_epoch().count(), lap);
        if (worker_.stop().WaitUntil(due)) return;
        JointSample sample = recorded;
        sample.sample_time = due;
        sample.sequence = recorded.sequence + lap * per_lap;
        history_.Push(sample);
        board_.Count("samples");
      }
      if (!player_->options().loop) break;
    }
    board_.Set(HealthState::kTimedOut,
               "the recording's joint samples ended after " + std::to_string(samples.size()),
               Clock::now());
  }

  std::shared_ptr<RecordingReplay> player_;
  JointHistory history_;
  HealthBoard board_;
  SourceThread worker_;
};

}  // namespace

std::shared_ptr<RecordingReplay> RecordingReplay::Make(Recording recording,
                                                       RecordingReplayOptions options) {
  return std::shared_ptr<RecordingReplay>(new RecordingReplay(std::move(recording), options));
}

RecordingReplay::RecordingReplay(Recording recording, RecordingReplayOptions options)
    : recording_(std::move(recording)), options_(options) {
  int64_t end_ns = recording_.pairs.back().time_ns;
  if (!recording_.joint_samples.empty())
    end_ns = std::max<int64_t>(
        end_ns, recording_.joint_samples.back().sample_time.time_since_epoch().count());
  const int64_t step_ns =
      recording_.pairs.size() > 1
          ? (recording_.pairs.back().time_ns - recording_.pairs.front().time_ns) /
                static_cast<int64_t>(recording_.pairs.size() - 1)
          : 100'000'000;
  lap_ns_ = end_ns + step_ns;
}

std::unique_ptr<StereoSource> RecordingReplay::MakeStereoSource(const camera::StereoRig& rig) {
  return std::make_unique<RecordingStereo>(shared_from_this(), rig);
}

std::unique_ptr<JointSource> RecordingReplay::MakeJointSource() {
  return std::make_unique<RecordingJoints>(shared_from_this());
}

SteadyTime RecordingReplay::EnsureStarted() {
  std::lock_guard lock(start_mutex_);
  // The first frame plays 0.2 s after the start, so the joint samples before it are there.
  if (!start_) start_ = Clock::now() + std::chrono::milliseconds(200);
  return *start_;
}

SteadyTime RecordingReplay::ReplayTime(int64_t recorded_ns, uint64_t lap) const {
  const double scaled_ns =
      (static_cast<double>(recorded_ns) + static_cast<double>(lap) * lap_ns_) / options_.speed;
  return *start_ + std::chrono::duration_cast<SteadyTime::duration>(
                       std::chrono::duration<double, std::nano>(scaled_ns));
}

}  // namespace rovdepth::sources
