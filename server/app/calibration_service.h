#pragma once
// Calibration in the running server (issue 11 §4): net::CalibrationApi over the calibration
// library (calibration/calibration.h), fed by the pipeline's frame tap.
//
// - Live detection: a thread of its own at a lower priority (nice 10, as the recorder's) takes
//   the newest pair from the frame tap a few times a second, while someone asked for the state
//   in the last seconds or automatic capture is on (nothing is detected for nobody), and finds
//   the board in both images. The corners are given in the raw images and, for the left one, in
//   the rectified left image too, so that the page can draw them on the rectified video.
// - Coverage: per camera, a coarse grid of how many captured views' board outlines cover each
//   cell.
// - Capture: the pair of the newest detection (the board seen in both) as
//   STATE/calibration/session-YYYYMMDD-HHMMSS/left_NN.png and right_NN.png; automatic capture
//   takes it when the board has stood still for a second and adds coverage.
// - Run: calibration::Calibrate on a thread of its own (nice 10), with progress; the result
//   (calibration.json beside the views) and its per-view residuals; dropping a view and running
//   again.
// - Apply: the result's rig to the running rig (Rig::ApplyCalibration: rectification rebuilt,
//   swapped in at a frame boundary, the stream never stops).
// - Save: the config file rewritten atomically with the result's rig, the previous file first
//   copied beside it as NAME.backup-UNIXTIME.json (a config that loads as it was: rename it
//   back to undo).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibration/calibration.h"
#include "net/calibration_api.h"
#include "pipeline/pipeline.h"

namespace rovdepth::app {

// Where the board has been seen in one camera's image: a grid of kCols x kRows cells over the
// image, each counting the captured views whose board outline covers its centre.
class CoverageGrid {
 public:
  static constexpr int kCols = 16, kRows = 12;
  using Cells = std::vector<uint8_t>;  // kCols * kRows, row by row: 1 = covered

  // The cells whose centre lies inside the outline of the board (its four outer corners) seen
  // at `corners` (Board::ObjectPoints order, board.cols * board.rows of them) in an image of
  // `image_size`.
  static Cells CellsOf(const std::vector<cv::Point2f>& corners, const calibration::Board& board,
                       cv::Size image_size);

  void Add(const Cells& cells);
  void Remove(const Cells& cells);  // precondition: added before
  // Of `cells`, how many no view covers yet.
  int NewCells(const Cells& cells) const;
  double CoveredFraction() const;  // of all cells, covered by at least one view
  const std::vector<int>& counts() const { return counts_; }

 private:
  std::vector<int> counts_ = std::vector<int>(kCols * kRows, 0);
};

// How long the board has stood still: detections of it (the corners of both cameras) whose
// corners each moved less than `tolerance_px` from the previous detection's.
class StillnessTracker {
 public:
  explicit StillnessTracker(double tolerance_px = 2.0) : tolerance_px_(tolerance_px) {}
  // A detection at `now_s` (seconds on any steady clock): the corners (left then right, empty
  // when the board was not found in both). Returns the seconds the board has been still,
  // 0 when it moved or was not found.
  double Update(const std::vector<cv::Point2f>& corners, double now_s);

 private:
  double tolerance_px_;
  std::vector<cv::Point2f> previous_;
  double still_since_s_ = 0;
};

struct CalibrationServiceOptions {
  std::filesystem::path folder;       // STATE/calibration: a session-* folder per session
  std::filesystem::path config_file;  // the file save rewrites (the one the server loaded)
  calibration::Board board;           // until POST board changes it
  double detections_per_s = 4;        // at most
  double interest_s = 10;  // detection runs this long after the last GET (or while auto is on)
  double still_s = 1.0;    // automatic capture: the board still this long ...
  double still_tolerance_px = 2.0;
  int min_new_cells = 3;         // ... and covering this many cells no view covers, in a camera
  double max_capture_age_s = 3;  // capture refuses a detection older than this
  std::optional<std::string> Check() const;
};

class CalibrationService final : public net::CalibrationApi {
 public:
  // Hands a calibration to the running rig: applies_from_frame, or why it was refused.
  using ApplyRig = std::function<std::variant<uint64_t, std::string>(const camera::StereoRig&)>;

  // Installs the frame tap "calibration" on `pipeline` and starts the detection thread.
  // Precondition: options.Check() passed.
  CalibrationService(CalibrationServiceOptions options, pipeline::Pipeline& pipeline,
                     ApplyRig apply);
  // Removes the tap, stops detection and waits for a run to end (a solve cannot be cut short).
  ~CalibrationService() override;
  CalibrationService(const CalibrationService&) = delete;
  CalibrationService& operator=(const CalibrationService&) = delete;

  // {"board", "image", "auto", "detection", "coverage", "session", "views", "run", "result",
  //  "applied", "saved"}: shared/openapi.json's CalibrationState.
  nlohmann::json Calibration() override;
  // capture {}, auto {"on"}, run {"method"?}, drop {"view"}, apply {}, save {}, reset {},
  // board {"cols", "rows", "square_mm"}. 403 for an observer, 404 for another action, 409 when
  // the state does not allow it (naming why), 422 naming what is wrong with the body.
  net::ApiAnswer Control(const std::string& action, const nlohmann::json& body,
                         net::Role role) override;

 private:
  struct Detection {
    uint64_t sequence = 0;
    double time_s = 0;    // steady clock
    double seconds = 0;   // the detection's own time
    cv::Mat left, right;  // the pair it was made on (owned copies)
    std::optional<std::vector<cv::Point2f>> left_corners, right_corners;
    std::vector<cv::Point2f> left_rectified;  // left corners in the rectified left image
    double still_s = 0;
  };
  struct CapturedView {
    std::string name;  // "view-03"
    int number = 0;
    uint64_t sequence = 0;
    std::filesystem::path left_file, right_file;
    std::vector<cv::Point2f> left, right;
    CoverageGrid::Cells left_cells, right_cells;
  };
  enum class RunState { kIdle, kRunning, kDone, kFailed };

  void DetectLoop();
  void Detect(Detection& detection) const;
  // Writes the pair of `detection` as the next view and adds it; the answer or the refusal.
  // Called without mutex_ held (it writes files); `automatic` for the log.
  net::ApiAnswer CaptureDetection(const Detection& detection, bool automatic);
  net::ApiAnswer Capture();
  net::ApiAnswer SetAuto(const nlohmann::json& body);
  net::ApiAnswer Run(const nlohmann::json& body);
  net::ApiAnswer Drop(const nlohmann::json& body);
  net::ApiAnswer Apply();
  net::ApiAnswer Save();
  net::ApiAnswer Reset();
  net::ApiAnswer SetBoard(const nlohmann::json& body);
  void ClearViewsLocked();
  nlohmann::json ViewJsonLocked(const CapturedView& view) const;
  double Now() const;

  const CalibrationServiceOptions options_;
  pipeline::Pipeline& pipeline_;
  ApplyRig apply_;

  // The tap hands the detection thread one pair at a time, when it asked for one.
  std::atomic<bool> frame_wanted_{false};
  std::mutex frame_mutex_;
  std::condition_variable frame_ready_;
  sources::StereoFrame pending_;  // guarded by frame_mutex_
  bool pending_full_ = false;     // likewise
  bool stopping_ = false;         // likewise
  std::thread detect_thread_;

  mutable std::mutex mutex_;  // guards everything below
  calibration::Board board_;
  double last_interest_s_ = -1e9;
  bool auto_capture_ = false;
  int auto_captured_ = 0;
  std::shared_ptr<const Detection> detection_;
  StillnessTracker stillness_;
  CoverageGrid left_coverage_, right_coverage_;
  std::vector<CapturedView> views_;
  std::set<uint64_t> captured_sequences_;
  int next_view_number_ = 1;
  std::filesystem::path session_folder_;  // empty until the session's first capture
  RunState run_state_ = RunState::kIdle;
  double run_progress_ = 0;
  std::string run_stage_, run_error_, run_method_;
  std::thread run_thread_;
  std::optional<calibration::Result> result_;
  nlohmann::json result_json_;  // ToJson(result_) without the per-corner residuals
  std::optional<uint64_t> applied_from_frame_;
  nlohmann::json saved_;  // {"file", "backup"} of the newest save, or null
};

}  // namespace rovdepth::app
