#include "app/calibration_service.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/log.h"
#include "config/rovdepth_config.h"

namespace rovdepth::app {
namespace {

using nlohmann::json;

net::ApiAnswer Error(int status, const std::string& code, const std::string& message) {
  return {status, {{"error", {{"status", status}, {"code", code}, {"message", message}}}}};
}

// Detection and solving yield to the pilot's pipeline, as the recorder does.
void LowerPriority() { setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10); }

double Round(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

json PointsJson(const std::vector<cv::Point2f>& points) {
  json out = json::array();
  for (const cv::Point2f& p : points) out.push_back({Round(p.x, 2), Round(p.y, 2)});
  return out;
}

std::string UtcStamp(const char* format) {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[40];
  std::strftime(text, sizeof text, format, &utc);
  return text;
}

std::string TwoDigits(int number) {
  return number < 10 ? "0" + std::to_string(number) : std::to_string(number);
}

const char* RunStateName(int state) {
  static constexpr const char* kNames[] = {"idle", "running", "done", "failed"};
  return kNames[state];
}

std::string SizeText(cv::Size size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

// The board's four outer corners, in outline order.
std::vector<cv::Point2f> Outline(const std::vector<cv::Point2f>& corners,
                                 const calibration::Board& board) {
  const int cols = board.cols, rows = board.rows;
  return {corners[0], corners[cols - 1], corners[cols * rows - 1], corners[cols * (rows - 1)]};
}

// The per-corner residuals are for the saved calibration.json: the state the page polls a few
// times a second keeps the per-view figures only.
json WithoutResiduals(json result) {
  if (result.contains("views") && result["views"].is_array()) {
    for (json& view : result["views"]) {
      if (!view.is_object()) continue;
      for (auto it = view.begin(); it != view.end();) {
        if (it.value().is_array() && it.value().size() > 8)
          it = view.erase(it);
        else
          ++it;
      }
    }
  }
  return result;
}

}  // namespace

CoverageGrid::Cells CoverageGrid::CellsOf(const std::vector<cv::Point2f>& corners,
                                          const calibration::Board& board, cv::Size image_size) {
  Cells cells(kCols * kRows, 0);
  if (corners.size() != static_cast<size_t>(board.cols * board.rows) || image_size.area() <= 0)
    return cells;
  // The outline in cell units, the cell (i, j) at [i, i+1) x [j, j+1): a centre is inside when
  // the polygon holds (i + 0.5, j + 0.5).
  std::vector<cv::Point2f> outline;
  for (const cv::Point2f& p : Outline(corners, board))
    outline.emplace_back(p.x * kCols / image_size.width, p.y * kRows / image_size.height);
  for (int j = 0; j < kRows; ++j) {
    for (int i = 0; i < kCols; ++i) {
      const cv::Point2f centre(static_cast<float>(i) + 0.5f, static_cast<float>(j) + 0.5f);
      if (cv::pointPolygonTest(outline, centre, false) >= 0) cells[j * kCols + i] = 1;
    }
  }
  return cells;
}

void CoverageGrid::Add(const Cells& cells) {
  for (size_t i = 0; i < counts_.size(); ++i) counts_[i] += cells[i];
}

void CoverageGrid::Remove(const Cells& cells) {
  for (size_t i = 0; i < counts_.size(); ++i) counts_[i] -= cells[i];
}

int CoverageGrid::NewCells(const Cells& cells) const {
  int fresh = 0;
  for (size_t i = 0; i < counts_.size(); ++i) fresh += cells[i] && counts_[i] == 0;
  return fresh;
}

double CoverageGrid::CoveredFraction() const {
  const auto covered = std::count_if(counts_.begin(), counts_.end(), [](int n) { return n > 0; });
  return static_cast<double>(covered) / static_cast<double>(counts_.size());
}

double StillnessTracker::Update(const std::vector<cv::Point2f>& corners, double now_s) {
  bool still = !corners.empty() && corners.size() == previous_.size();
  for (size_t i = 0; still && i < corners.size(); ++i)
    still = cv::norm(corners[i] - previous_[i]) < tolerance_px_;
  if (!still) still_since_s_ = now_s;
  previous_ = corners;
  return corners.empty() ? 0 : now_s - still_since_s_;
}

std::optional<std::string> CalibrationServiceOptions::Check() const {
  if (auto why = board.Check()) return "board: " + *why;
  if (!(detections_per_s > 0 && detections_per_s <= 30))
    return "detections_per_s = " + std::to_string(detections_per_s) + ": expected 0 < x <= 30";
  if (folder.empty()) return "folder: expected the calibration folder in the state directory";
  return std::nullopt;
}

CalibrationService::CalibrationService(CalibrationServiceOptions options,
                                       pipeline::Pipeline& pipeline, ApplyRig apply)
    : options_(std::move(options)),
      pipeline_(pipeline),
      apply_(std::move(apply)),
      board_(options_.board),
      stillness_(options_.still_tolerance_px) {
  detect_thread_ = std::thread([this] { DetectLoop(); });
  pthread_setname_np(detect_thread_.native_handle(), "calib-detect");
  // The capture thread only copies the pair when the detector asked for one.
  pipeline_.SetFrameTap("calibration", [this](const sources::StereoFrame& frame) {
    if (!frame_wanted_.load(std::memory_order_relaxed)) return;
    std::lock_guard lock(frame_mutex_);
    frame.left.copyTo(pending_.left);
    frame.right.copyTo(pending_.right);
    pending_.sequence = frame.sequence;
    pending_.capture_time = frame.capture_time;
    pending_.capture_unix_us = frame.capture_unix_us;
    pending_full_ = true;
    frame_wanted_ = false;
    frame_ready_.notify_one();
  });
}

CalibrationService::~CalibrationService() {
  pipeline_.SetFrameTap("calibration", {});  // returns once no tap call runs
  {
    std::lock_guard lock(frame_mutex_);
    stopping_ = true;
  }
  frame_ready_.notify_all();
  detect_thread_.join();
  std::thread run;
  {
    std::lock_guard lock(mutex_);
    run = std::move(run_thread_);
  }
  if (run.joinable()) run.join();
}

double CalibrationService::Now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void CalibrationService::Detect(Detection& detection) const {
  calibration::Board board;
  {
    std::lock_guard lock(mutex_);
    board = board_;
  }
  const auto start = std::chrono::steady_clock::now();
  // The live preview's quick detector; a run detects its views again with the accurate one.
  detection.left_corners =
      calibration::DetectBoard(detection.left, board, calibration::DetectionMode::kFast);
  detection.right_corners =
      calibration::DetectBoard(detection.right, board, calibration::DetectionMode::kFast);
  detection.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!detection.left_corners) return;
  // Through the rectification of the frames on screen now: ideal ray, rotated by R1, projected
  // with the rectified camera (the same for every frame until a change is swapped in).
  const std::shared_ptr<const pipeline::FrameParts> parts = pipeline_.parts();
  const camera::Rectifier& rectifier = *parts->rectifier;
  const camera::RectifiedGeometry& geometry = rectifier.geometry();
  for (const cv::Point2f& corner : *detection.left_corners) {
    const auto ideal = rectifier.rig().left.IdealFromPixel(corner.x, corner.y);
    if (!ideal) continue;
    const cv::Vec3d ray = geometry.rectified_from_camera * cv::Vec3d((*ideal)(0), (*ideal)(1), 1);
    if (ray[2] <= 0) continue;
    detection.left_rectified.emplace_back(
        static_cast<float>(geometry.focal_px * ray[0] / ray[2] + geometry.cx_px),
        static_cast<float>(geometry.focal_px * ray[1] / ray[2] + geometry.cy_px));
  }
}

void CalibrationService::DetectLoop() {
  LowerPriority();
  const auto period = std::chrono::duration<double>(1.0 / options_.detections_per_s);
  auto next_due = std::chrono::steady_clock::now();
  uint64_t last_sequence = 0;
  bool any = false;
  // The detection replaced last: once nobody holds it (a capture writing its pair), its images
  // become the tap's buffers again, so that the capture thread copies without allocating.
  std::shared_ptr<const Detection> replaced;
  for (;;) {
    bool interested = false;
    {
      std::lock_guard lock(mutex_);
      interested = auto_capture_ || Now() - last_interest_s_ < options_.interest_s;
    }
    auto detection = std::make_shared<Detection>();
    {
      std::unique_lock lock(frame_mutex_);
      if (stopping_) return;
      frame_wanted_ = interested;
      frame_ready_.wait_for(lock, std::chrono::milliseconds(250),
                            [&] { return stopping_ || pending_full_; });
      if (stopping_) return;
      if (!pending_full_) continue;
      pending_full_ = false;
      // The copies move into the detection; the tap copies the next ones into the buffers of
      // the detection before last when it is free, else into new ones.
      detection->left = std::move(pending_.left);
      detection->right = std::move(pending_.right);
      pending_.left = cv::Mat();
      pending_.right = cv::Mat();
      if (replaced && replaced.use_count() == 1 && !replaced->left.empty() &&
          !replaced->right.empty()) {
        pending_.left = replaced->left;
        pending_.right = replaced->right;
      }
      replaced.reset();
      detection->sequence = pending_.sequence;
    }
    if (any && detection->sequence == last_sequence) continue;
    any = true;
    last_sequence = detection->sequence;
    try {
      Detect(*detection);
    } catch (const cv::Exception& error) {
      log::Warning("calibration", "detection failed on frame ", detection->sequence, ": ",
                   error.what());
      continue;
    }
    detection->time_s = Now();

    bool capture_now = false;
    {
      std::lock_guard lock(mutex_);
      std::vector<cv::Point2f> both;
      if (detection->left_corners && detection->right_corners) {
        both = *detection->left_corners;
        both.insert(both.end(), detection->right_corners->begin(), detection->right_corners->end());
      }
      detection->still_s = stillness_.Update(both, detection->time_s);
      if (auto_capture_ && !both.empty() && detection->still_s >= options_.still_s &&
          run_state_ != RunState::kRunning && !captured_sequences_.contains(detection->sequence)) {
        const cv::Size size = detection->left.size();
        const int fresh = std::max(
            left_coverage_.NewCells(CoverageGrid::CellsOf(*detection->left_corners, board_, size)),
            right_coverage_.NewCells(
                CoverageGrid::CellsOf(*detection->right_corners, board_, size)));
        capture_now = views_.empty() || fresh >= options_.min_new_cells;
      }
      replaced = std::exchange(detection_, detection);
    }
    if (capture_now) {
      const net::ApiAnswer answer = CaptureDetection(*detection, true);
      if (answer.status >= 300)
        log::Warning("calibration", "automatic capture failed: ", answer.body.dump());
    }
    next_due += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    const auto now = std::chrono::steady_clock::now();
    if (next_due < now) next_due = now;
    std::unique_lock lock(frame_mutex_);
    frame_ready_.wait_until(lock, next_due, [&] { return stopping_; });
  }
}

net::ApiAnswer CalibrationService::CaptureDetection(const Detection& detection, bool automatic) {
  std::filesystem::path folder;
  int number = 0;
  calibration::Board board;
  {
    std::lock_guard lock(mutex_);
    if (captured_sequences_.contains(detection.sequence))
      return Error(409, "already_captured",
                   "frame " + std::to_string(detection.sequence) +
                       " is captured already: move the board (or wait for the next frame)");
    if (run_state_ == RunState::kRunning)
      return Error(409, "calibration_running", "a calibration runs: capture when it is done");
    if (session_folder_.empty())
      session_folder_ = options_.folder / ("session-" + UtcStamp("%Y%m%d-%H%M%S"));
    folder = session_folder_;
    number = next_view_number_++;
    captured_sequences_.insert(detection.sequence);
    board = board_;
  }
  CapturedView view;
  view.number = number;
  view.name = "view-" + TwoDigits(number);
  view.sequence = detection.sequence;
  view.left = *detection.left_corners;
  view.right = *detection.right_corners;
  view.left_file = folder / ("left_" + TwoDigits(number) + ".png");
  view.right_file = folder / ("right_" + TwoDigits(number) + ".png");
  view.left_cells = CoverageGrid::CellsOf(view.left, board, detection.left.size());
  view.right_cells = CoverageGrid::CellsOf(view.right, board, detection.right.size());
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  // Fast PNG compression: the pair is written while the pilot waits for the answer.
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, 1};
  bool written = !error;
  try {
    written = written && cv::imwrite(view.left_file.string(), detection.left, png) &&
              cv::imwrite(view.right_file.string(), detection.right, png);
  } catch (const cv::Exception&) {
    written = false;
  }
  std::lock_guard lock(mutex_);
  if (!written) {
    captured_sequences_.erase(detection.sequence);
    return Error(500, "capture_failed",
                 "cannot write the pair to " + folder.string() +
                     (error ? ": " + error.message() : std::string()));
  }
  if (board.cols != board_.cols || board.rows != board_.rows) {
    // The board changed while the pair was written: its corners belong to the old one.
    captured_sequences_.erase(detection.sequence);
    return Error(409, "board_changed", "the board changed meanwhile: capture again");
  }
  left_coverage_.Add(view.left_cells);
  right_coverage_.Add(view.right_cells);
  views_.push_back(view);
  if (automatic) ++auto_captured_;
  log::Info("calibration", automatic ? "captured automatically " : "captured ", view.name,
            " (frame ", view.sequence, ") in ", folder.string());
  return {201, ViewJsonLocked(views_.back())};
}

net::ApiAnswer CalibrationService::Capture() {
  std::shared_ptr<const Detection> detection;
  {
    std::lock_guard lock(mutex_);
    last_interest_s_ = Now();
    detection = detection_;
  }
  if (!detection)
    return Error(409, "no_detection",
                 "nothing detected yet: detection runs while the calibration state is asked for "
                 "(GET /api/v1/calibration), a few times a second");
  const double age_s = Now() - detection->time_s;
  if (age_s > options_.max_capture_age_s) {
    std::ostringstream why;
    why.precision(1);
    why << std::fixed << "the newest detection is " << age_s
        << " s old (is the camera delivering frames?)";
    return Error(409, "stale_detection", why.str());
  }
  if (!detection->left_corners || !detection->right_corners) {
    const std::string missing = !detection->left_corners && !detection->right_corners
                                    ? "either camera"
                                : !detection->left_corners ? "the left camera"
                                                           : "the right camera";
    return Error(409, "board_not_seen",
                 "the board is not seen whole in " + missing + " (frame " +
                     std::to_string(detection->sequence) + ")");
  }
  return CaptureDetection(*detection, false);
}

net::ApiAnswer CalibrationService::SetAuto(const json& body) {
  if (!body.contains("on") || !body["on"].is_boolean())
    return Error(422, "invalid_calibration", "/on: expected true or false");
  std::lock_guard lock(mutex_);
  auto_capture_ = body["on"].get<bool>();
  last_interest_s_ = Now();
  return {200, {{"on", auto_capture_}, {"captured", auto_captured_}}};
}

net::ApiAnswer CalibrationService::Run(const json& body) {
  calibration::Method method = calibration::Method::kZhang;
  if (body.contains("method")) {
    const auto parsed = body["method"].is_string()
                            ? calibration::ParseMethod(body["method"].get<std::string>())
                            : std::nullopt;
    if (!parsed)
      return Error(422, "invalid_calibration",
                   "/method = " + body["method"].dump().substr(0, 80) +
                       ": expected \"zhang\" or \"rahman-krouglicof\"");
    method = *parsed;
  }
  std::lock_guard lock(mutex_);
  if (run_state_ == RunState::kRunning)
    return Error(409, "calibration_running", "a calibration runs already");
  if (views_.size() < 3)
    return Error(409, "too_few_views",
                 "too few views: " + std::to_string(views_.size()) +
                     " captured, expected at least 3 (capture the board at varied poses)");
  if (run_thread_.joinable()) run_thread_.join();  // done: returns at once
  std::vector<calibration::View> views;
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> files;
  for (const CapturedView& view : views_) {
    views.push_back({view.name, view.left, view.right});
    files.emplace_back(view.left_file, view.right_file);
  }
  const cv::Size image_size = pipeline_.parts()->rectifier->rig().image_size;
  run_state_ = RunState::kRunning;
  run_progress_ = 0;
  run_stage_ = "starting";
  run_error_.clear();
  run_method_ = calibration::MethodName(method);
  const calibration::Board board = board_;
  const std::filesystem::path folder = session_folder_;
  run_thread_ = std::thread([this, views = std::move(views), files = std::move(files), board,
                             image_size, method, folder]() mutable {
    LowerPriority();
    const auto report = [this](double fraction, const std::string& stage) {
      std::lock_guard lock(mutex_);
      run_progress_ = std::clamp(fraction, 0.0, 1.0);
      run_stage_ = stage;
    };
    // The corners of the live preview's quick detector, replaced by the accurate detector's
    // from the saved pair (a third of the way: the slow part of a small run). A view where the
    // accurate detector misses keeps its quick corners.
    constexpr double kDetectShare = 0.35;
    for (size_t i = 0; i < views.size(); ++i) {
      report(kDetectShare * i / views.size(), "detecting corners accurately " +
                                                  std::to_string(i + 1) + "/" +
                                                  std::to_string(views.size()));
      try {
        const auto left = calibration::DetectBoard(cv::imread(files[i].first.string()), board);
        const auto right = calibration::DetectBoard(cv::imread(files[i].second.string()), board);
        if (left && right) {
          views[i].left = *left;
          views[i].right = *right;
        }
      } catch (const cv::Exception& error) {
        log::Warning("calibration", views[i].name, ": accurate detection failed: ", error.what());
      }
    }
    calibration::Options options;
    options.method = method;
    options.progress = [&report](double fraction, const std::string& stage) {
      report(kDetectShare + (1 - kDetectShare) * fraction, stage);
    };
    std::variant<calibration::Result, calibration::Refusal> outcome;
    try {
      outcome = calibration::Calibrate(views, board, image_size, true, options);
    } catch (const std::exception& error) {
      outcome = calibration::Refusal{std::string("the solver failed: ") + error.what()};
    }
    json full;
    if (auto* result = std::get_if<calibration::Result>(&outcome)) {
      full = calibration::ToJson(*result);
      // Beside the views: the whole result, per-corner residuals included.
      std::ofstream(folder / "calibration.json") << full.dump(1) << "\n";
    }
    std::lock_guard lock(mutex_);
    if (auto* refusal = std::get_if<calibration::Refusal>(&outcome)) {
      run_state_ = RunState::kFailed;
      run_error_ = refusal->reason;
      log::Warning("calibration", "refused: ", refusal->reason);
      return;
    }
    result_ = std::get<calibration::Result>(std::move(outcome));
    result_json_ = WithoutResiduals(std::move(full));
    applied_from_frame_.reset();
    run_state_ = RunState::kDone;
    run_progress_ = 1;
    run_stage_ = "done";
    log::Info("calibration", run_method_, ": rms ", result_->rms_px, " px over ",
              result_->views.size(), " views in ", result_->seconds, " s");
  });
  pthread_setname_np(run_thread_.native_handle(), "calib-run");
  return {202, {{"state", "running"}, {"method", run_method_}, {"views", views_.size()}}};
}

net::ApiAnswer CalibrationService::Drop(const json& body) {
  if (!body.contains("view") || !body["view"].is_string())
    return Error(422, "invalid_calibration", "/view: expected a view's name, e.g. \"view-03\"");
  const std::string name = body["view"].get<std::string>();
  std::lock_guard lock(mutex_);
  const auto it = std::find_if(views_.begin(), views_.end(),
                               [&](const CapturedView& view) { return view.name == name; });
  if (it == views_.end())
    return Error(404, "no_such_view", "no view \"" + name.substr(0, 80) + "\" in this session");
  left_coverage_.Remove(it->left_cells);
  right_coverage_.Remove(it->right_cells);
  views_.erase(it);
  log::Info("calibration", "dropped ", name, " (its pair stays on disk)");
  return {200, {{"dropped", name}, {"views", views_.size()}}};
}

net::ApiAnswer CalibrationService::Apply() {
  camera::StereoRig rig;
  {
    std::lock_guard lock(mutex_);
    if (!result_) return Error(409, "no_result", "nothing to apply: run a calibration first");
    rig = result_->rig;
  }
  // Outside the lock: the rectifier is built here (tens of ms) and GET must not wait for it.
  const auto applied = apply_(rig);
  if (const auto* why = std::get_if<std::string>(&applied))
    return Error(409, "calibration_mismatch", "not applied: " + *why);
  std::lock_guard lock(mutex_);
  applied_from_frame_ = std::get<uint64_t>(applied);
  return {200, {{"applies_from_frame", *applied_from_frame_}, {"rig", config::RigToJson(rig)}}};
}

net::ApiAnswer CalibrationService::Save() {
  camera::StereoRig rig;
  {
    std::lock_guard lock(mutex_);
    if (!result_) return Error(409, "no_result", "nothing to save: run a calibration first");
    rig = result_->rig;
  }
  const std::filesystem::path& file = options_.config_file;
  // The file as written (its arm reference, its own order of keys), its rig replaced.
  std::ifstream in(file);
  json document = json::parse(in, nullptr, false);
  if (!in || document.is_discarded() || !document.is_object())
    return Error(500, "save_failed", file.string() + ": cannot be read back as JSON");
  config::LoadResult loaded = config::ConfigFromJson(document, file);
  if (!loaded.ok()) return Error(500, "save_failed", "the config does not load: " + loaded.error);
  if (loaded.config->rig.image_size != rig.image_size)
    return Error(409, "calibration_mismatch",
                 "not saved: the calibration is of " + SizeText(rig.image_size) + " px images, " +
                     file.string() + "'s rig of " + SizeText(loaded.config->rig.image_size) +
                     " px");
  document["rig"] = config::RigToJson(rig);
  if (config::LoadResult check = config::ConfigFromJson(document, file); !check.ok())
    return Error(500, "save_failed", "the calibrated config would not load: " + check.error);

  // The previous file, whole, beside it: a config that loads as it was.
  const std::string stem = file.stem().string();
  const auto unix_s = std::chrono::duration_cast<std::chrono::seconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  std::filesystem::path backup;
  for (int n = 1;; ++n) {
    backup = file.parent_path() / (stem + ".backup-" + std::to_string(unix_s) +
                                   (n > 1 ? "-" + std::to_string(n) : "") + ".json");
    if (!std::filesystem::exists(backup)) break;
  }
  std::error_code error;
  std::filesystem::copy_file(file, backup, error);
  if (error)
    return Error(500, "save_failed",
                 "cannot keep the previous config as " + backup.string() + ": " + error.message());
  if (auto why = config::SaveConfigAtomically(file, document))
    return Error(500, "save_failed", *why);
  log::Info("calibration", "saved the calibration to ", file.string(), " (the previous file is ",
            backup.string(), ")");
  std::lock_guard lock(mutex_);
  saved_ = {{"file", file.string()}, {"backup", backup.string()}};
  return {200, saved_};
}

void CalibrationService::ClearViewsLocked() {
  views_.clear();
  captured_sequences_.clear();
  left_coverage_ = CoverageGrid();
  right_coverage_ = CoverageGrid();
  session_folder_.clear();
  next_view_number_ = 1;
  auto_captured_ = 0;
}

net::ApiAnswer CalibrationService::Reset() {
  std::lock_guard lock(mutex_);
  if (run_state_ == RunState::kRunning)
    return Error(409, "calibration_running", "a calibration runs: reset when it is done");
  ClearViewsLocked();
  return {200, {{"views", 0}}};
}

net::ApiAnswer CalibrationService::SetBoard(const json& body) {
  calibration::Board board;
  for (const char* key : {"cols", "rows"}) {
    if (!body.contains(key) || !body[key].is_number_integer())
      return Error(422, "invalid_calibration",
                   std::string("/") + key + ": expected the board's inner corners, an integer");
  }
  if (!body.contains("square_mm") || !body["square_mm"].is_number() ||
      !(body["square_mm"].get<double>() > 0))
    return Error(422, "invalid_calibration", "/square_mm: expected a number > 0 [mm]");
  board.cols = body["cols"].get<int>();
  board.rows = body["rows"].get<int>();
  board.square_mm = body["square_mm"].get<double>();
  if (auto why = board.Check()) return Error(422, "invalid_calibration", *why);
  std::lock_guard lock(mutex_);
  if (run_state_ == RunState::kRunning)
    return Error(409, "calibration_running", "a calibration runs: change the board when done");
  board_ = board;
  ClearViewsLocked();  // their corners are of the old board
  return {200, {{"cols", board.cols}, {"rows", board.rows}, {"square_mm", board.square_mm}}};
}

json CalibrationService::ViewJsonLocked(const CapturedView& view) const {
  json out = {{"name", view.name},
              {"sequence", view.sequence},
              {"left_file", view.left_file.string()},
              {"right_file", view.right_file.string()},
              {"rms_left_px", nullptr},
              {"rms_right_px", nullptr},
              {"used", nullptr},
              {"outlier", nullptr}};
  if (result_) {
    for (const calibration::ViewResult& result : result_->views) {
      if (result.name != view.name) continue;
      out["rms_left_px"] = Round(result.rms_left_px, 4);
      out["rms_right_px"] = Round(result.rms_right_px, 4);
      out["used"] = result.used;
      out["outlier"] = result.outlier;
    }
  }
  return out;
}

json CalibrationService::Calibration() {
  std::lock_guard lock(mutex_);
  const double now = Now();
  last_interest_s_ = now;
  const cv::Size size = pipeline_.parts()->rectifier->rig().image_size;
  json detection = nullptr;
  if (detection_) {
    const Detection& d = *detection_;
    auto camera = [](const std::optional<std::vector<cv::Point2f>>& corners) {
      return json{{"found", corners.has_value()},
                  {"corners", corners ? PointsJson(*corners) : json::array()}};
    };
    detection = {{"sequence", d.sequence},
                 {"age_ms", Round((now - d.time_s) * 1000, 0)},
                 {"seconds", Round(d.seconds, 4)},
                 {"still_s", Round(d.still_s, 2)},
                 {"left", camera(d.left_corners)},
                 {"right", camera(d.right_corners)},
                 {"left_rectified", PointsJson(d.left_rectified)}};
  }
  auto coverage = [](const CoverageGrid& grid) {
    return json{{"counts", grid.counts()}, {"fraction", Round(grid.CoveredFraction(), 3)}};
  };
  json views = json::array();
  for (const CapturedView& view : views_) views.push_back(ViewJsonLocked(view));
  return {
      {"board", {{"cols", board_.cols}, {"rows", board_.rows}, {"square_mm", board_.square_mm}}},
      {"image", {{"width_px", size.width}, {"height_px", size.height}}},
      {"auto", {{"on", auto_capture_}, {"captured", auto_captured_}}},
      {"detection", detection},
      {"coverage",
       {{"cols", CoverageGrid::kCols},
        {"rows", CoverageGrid::kRows},
        {"left", coverage(left_coverage_)},
        {"right", coverage(right_coverage_)}}},
      {"session", session_folder_.empty() ? json() : json(session_folder_.string())},
      {"views", views},
      {"run",
       {{"state", RunStateName(static_cast<int>(run_state_))},
        {"progress", Round(run_progress_, 3)},
        {"stage", run_stage_},
        {"method", run_method_.empty() ? json() : json(run_method_)},
        {"error", run_error_.empty() ? json() : json(run_error_)}}},
      {"result", result_ ? result_json_ : json()},
      {"applied",
       applied_from_frame_ ? json{{"applies_from_frame", *applied_from_frame_}} : json()},
      {"saved", saved_}};
}

net::ApiAnswer CalibrationService::Control(const std::string& action, const json& body,
                                           net::Role role) {
  if (role != net::Role::kPilot)
    return Error(403, "forbidden", "an observer may read but not change anything");
  if (!body.is_object())
    return Error(422, "invalid_calibration", "the body: expected a JSON object");
  if (action == "capture") return Capture();
  if (action == "auto") return SetAuto(body);
  if (action == "run") return Run(body);
  if (action == "drop") return Drop(body);
  if (action == "apply") return Apply();
  if (action == "save") return Save();
  if (action == "reset") return Reset();
  if (action == "board") return SetBoard(body);
  return Error(404, "not_found",
               "no calibration action \"" + action +
                   "\": expected capture, auto, run, drop, apply, save, reset or board");
}

}  // namespace rovdepth::app
