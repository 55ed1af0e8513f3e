#pragma once
// Recorded dives: a folder with the stereo frames (lossless) and their capture times, the
// joint samples with theirs, the config and parameters they ran with, and a manifest saying
// whether the recording is complete. Written while the server runs (RecordingWriter) and
// replayed as source.type "recording" / joints.type "recording" (RecordingPlayer), in sync, so
// that the replay measures the same distances as the live run.
//
// Layout of a recording folder:
//   manifest.json   {"format": "rovdepth-recording", "version": 1, "state": "recording" |
//                   "complete" | "stopped", "stop_reason", "frames", "joint_samples", ...,
//                   "config": {the config document}}; rewritten atomically (temp + rename)
//   frames.csv      sequence,time_ns,capture_unix_us,left,right — one line per complete pair;
//                   time_ns: capture time since the recording's start (steady clock)
//   frames/NNNNNNNN_left.png, frames/NNNNNNNN_right.png (.tiff, uncompressed, if so chosen)
//   joints.csv      sequence,time_ns,q1_rad,...,q5_rad
//   can.log         the joint source's bus frames in can-utils' candump -l format (only when
//                   the joints come from a bus or a candump log): joints.type candump replays it
// A pair's images are written under temporary names and renamed before its line is appended,
// so every line names two complete files; a recording cut short (disk full, power lost) stays
// readable up to its last line.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "sources/joint_source.h"
#include "sources/stereo_source.h"
#include "sources/stop_signal.h"

namespace rovdepth::sources {

struct RecordingWriterOptions {
  std::filesystem::path folder;  // created; must not exist, or be empty
  // The writer stops (state "stopped", reason "disk full") before the free space of the
  // folder's file system falls below this.
  uint64_t min_free_bytes = 512ull << 20;
  // Pairs waiting to be written; a pair that finds the queue full is dropped and counted.
  size_t queue_pairs = 6;
  // Bus frames waiting to be written (a 1 Mbit/s bus carries < 10k frames/s; the writer takes
  // them at least every 50 ms).
  size_t queue_can_frames = 20000;
  // PNG compression (0 = none .. 9), Huffman coding only: 1280x960 of the dive is ~1.8 MB in
  // ~60 ms (level 3 takes twice as long for 2 % less).
  int png_compression = 1;
  // false: uncompressed TIFF instead (~4 ms a 1280x960 image, 3.7 MB): every pair is kept on
  // a loaded machine, at twice the disk space.
  bool compress = true;
};

struct RecordingProgress {
  std::string state;        // "recording", "finishing" (writing what was queued), "complete",
                            // "stopped"
  std::string stop_reason;  // "disk full: 498 MB free, the limit is 512 MB", "write failed: ..."
  std::filesystem::path folder;
  uint64_t frames = 0, dropped_frames = 0, joint_samples = 0, bytes = 0;
  uint64_t can_frames = 0, dropped_can_frames = 0;
  double seconds = 0;  // since the start
};

class RecordingWriter {
 public:
  // Why Create refused, for an answer's status (409, 507, 500).
  enum class Refusal { kFolderNotEmpty, kDiskFull, kCannotWrite };
  // Creates the folder and its manifest ("recording"). nullptr, `error` naming the folder and
  // `refusal` (when given) when it cannot. `joints` (may be nullptr) is polled for new samples
  // by the writer's thread.
  static std::unique_ptr<RecordingWriter> Create(const RecordingWriterOptions& options,
                                                 const nlohmann::json& config_document,
                                                 const JointHistory* joints, std::string& error,
                                                 Refusal* refusal = nullptr);
  ~RecordingWriter();  // Stop()
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // From the capture thread: queues a copy of the pair (false, counted, when the queue is full
  // or the writer has stopped). Never blocks on the disk.
  bool Add(const StereoFrame& frame);
  // From the joint source's thread (a CanFrameTap): queues a bus frame for can.log.
  void AddCanFrame(const can_frame& frame, SteadyTime received);
  // Takes no more pairs; what is queued is still written, then the final manifest ("complete",
  // or "stopped" with the reason of an earlier stop). Returns at once. Idempotent.
  void RequestStop();
  // RequestStop(), then waits for the writer to finish. Idempotent.
  RecordingProgress Stop();
  // The writer's thread has finished (after RequestStop, or a fault): Stop() returns at once.
  bool finished() const { return finished_.load(); }
  RecordingProgress progress() const;
  bool stopped() const { return stopped_.load(); }

 private:
  RecordingWriter() = default;
  void Run();
  bool WritePair(const StereoFrame& frame);
  void PollJoints();
  void WriteCanFrames();
  void WriteManifest();
  void StopWith(std::string reason);  // on the writer's thread: a fault ends the recording

  RecordingWriterOptions options_;
  nlohmann::json config_document_;
  const JointHistory* joints_ = nullptr;
  SteadyTime start_{};
  int64_t start_unix_us_ = 0;
  std::ofstream frames_csv_, joints_csv_, can_log_;
  uint64_t joint_cursor_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<StereoFrame> queue_;
  std::vector<StereoFrame> spare_;  // buffers of written pairs, reused by Add
  std::vector<std::pair<can_frame, SteadyTime>> can_queue_;
  bool finishing_ = false;
  RecordingProgress progress_;
  std::atomic<bool> stopped_{false}, finished_{false};
  std::thread thread_;
};

// A recording read back: its manifest, its pairs and joint samples (times since its start).
struct RecordedPair {
  uint64_t sequence = 0;
  int64_t time_ns = 0;
  int64_t capture_unix_us = 0;
  std::filesystem::path left, right;
};

struct Recording {
  std::filesystem::path folder;
  nlohmann::json manifest;
  std::vector<RecordedPair> pairs;
  std::vector<JointSample> joint_samples;  // sample_time: since the start (time_since_epoch)
  // Reads a folder RecordingWriter wrote; nullopt and `error` (file, line, what was expected).
  static std::optional<Recording> Read(const std::filesystem::path& folder, std::string& error);
};

struct RecordingReplayOptions {
  double speed = 1;   // times real time
  bool loop = false;  // start again at the end
  std::optional<std::string> Check() const;
};

// One recording replayed: its frames and joint samples on one clock. Replayed times are the
// recorded ones shifted by the replay's start (and scaled by 1/speed), so the joint sample
// nearest each frame is the one that was nearest in the live run. The sources it makes share it.
class RecordingReplay : public std::enable_shared_from_this<RecordingReplay> {
 public:
  static std::shared_ptr<RecordingReplay> Make(Recording recording, RecordingReplayOptions options);
  // Its frames (sequence numbers as recorded in the first lap) and its joint samples.
  std::unique_ptr<StereoSource> MakeStereoSource(const camera::StereoRig& rig);
  std::unique_ptr<JointSource> MakeJointSource();
  const Recording& recording() const { return recording_; }
  const RecordingReplayOptions& options() const { return options_; }

  // The replay's start (fixed by the first call: a source's Start()).
  SteadyTime EnsureStarted();
  // The replay time of a recorded instant (ns since the recording's start) in lap `lap`.
  // Precondition: EnsureStarted() was called.
  SteadyTime ReplayTime(int64_t recorded_ns, uint64_t lap) const;

 private:
  RecordingReplay(Recording recording, RecordingReplayOptions options);

  Recording recording_;
  RecordingReplayOptions options_;
  int64_t lap_ns_ = 0;  // the recording's length plus one frame interval
  std::mutex start_mutex_;
  std::optional<SteadyTime> start_;
};

}  // namespace rovdepth::sources
