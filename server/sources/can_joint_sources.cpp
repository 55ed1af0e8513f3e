#include "sources/can_joint_sources.h"

#include <linux/can/error.h>

#include <cassert>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "base/log.h"

namespace rovdepth::sources {

using namespace std::chrono_literals;

namespace {

constexpr auto kReportPeriod = 50ms;  // health re-judged this often (timeouts pass silently)
constexpr auto kReopenDelay = 1s;

void SendAll(CanChannel& channel, const std::vector<can_frame>& frames,
             CanopenJointTracker& tracker) {
  for (const can_frame& frame : frames) {
    std::string error;
    if (!channel.Write(frame, error)) {
      tracker.Count("send failures");
      log::Warning("can", error);
    }
  }
}

bool IsHex(char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; }

}  // namespace

// ---- CANopen on a bus ----

CanopenJointSource::CanopenJointSource(CanopenOptions options, Opener open)
    : options_(std::move(options)), open_(std::move(open)) {
  assert(!options_.Check());
  if (!open_) open_ = [interface = options_.interface] { return CanChannel::Open(interface); };
}

CanopenJointSource::~CanopenJointSource() { Stop(); }

void CanopenJointSource::Start() {
  if (worker_.running()) return;
  board_.Set(HealthState::kStarting, "opening " + options_.interface,
             std::chrono::steady_clock::now());
  worker_.Start([this] { Run(); });
}

void CanopenJointSource::Stop() {
  if (worker_.Stop()) board_.Set(HealthState::kStopped, "", std::chrono::steady_clock::now());
}

void CanopenJointSource::Run() {
  std::string logged_failure;  // a bus that stays away is logged once, not every second
  while (!worker_.stop().requested()) {
    auto opened = open_();
    if (auto* error = std::get_if<std::string>(&opened)) {
      board_.Set(HealthState::kNoDevice, *error, std::chrono::steady_clock::now());
      if (worker_.stop().WaitFor(kReopenDelay)) return;
      continue;
    }
    std::unique_ptr<CanChannel> channel = std::move(std::get<std::unique_ptr<CanChannel>>(opened));
    if (logged_failure.empty()) log::Info("can", "reading joints on ", channel->name());
    CanopenJointTracker tracker(options_, /*sdo_possible=*/true, std::chrono::steady_clock::now());
    SendAll(*channel, tracker.StartupFrames(std::chrono::steady_clock::now()), tracker);
    auto next_report = std::chrono::steady_clock::now();
    std::string failure;
    while (!worker_.stop().requested()) {
      ReceivedCanFrame received;
      std::string error;
      const auto now = std::chrono::steady_clock::now();
      const CanRead result =
          channel->Read(received, std::min(next_report, now + kReportPeriod), error);
      if (result == CanRead::kFrame) {
        if (!logged_failure.empty()) {
          log::Info("can", "frames again on ", channel->name());
          logged_failure.clear();
        }
        tap_(received.frame, received.receive_time);
        if (auto sample = tracker.Accept(received.frame, received.receive_time))
          history_.Push(*sample);
        SendAll(*channel, tracker.TakeOutgoing(), tracker);
      } else if (result == CanRead::kMalformed) {
        tracker.Count("malformed records");
        log::Warning("can", error);
      } else if (result == CanRead::kClosed || result == CanRead::kError) {
        failure = result == CanRead::kClosed && error.empty()
                      ? channel->name() + ": the other end closed the bus"
                      : error;
        break;
      }
      if (std::chrono::steady_clock::now() >= next_report) {
        tracker.Report(std::chrono::steady_clock::now(), board_);
        next_report = std::chrono::steady_clock::now() + kReportPeriod;
      }
    }
    if (failure.empty()) return;  // stopped
    if (failure != logged_failure) log::Warning("can", failure, "; reopening every second");
    logged_failure = failure;
    board_.Set(HealthState::kNoDevice, failure, std::chrono::steady_clock::now());
    if (worker_.stop().WaitFor(kReopenDelay)) return;
  }
}

// ---- candump logs ----

std::variant<std::vector<CandumpRecord>, std::string> ParseCandumpLog(std::istream& in,
                                                                      const std::string& name) {
  std::vector<CandumpRecord> records;
  std::string text;
  int line_number = 0;
  while (std::getline(in, text)) {
    ++line_number;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    const auto refuse = [&](const std::string& what) {
      return name + ":" + std::to_string(line_number) + ": \"" + text.substr(0, 80) + "\": " + what;
    };
    std::istringstream fields(text);
    std::string stamp, interface, frame_text, direction, extra;
    if (!(fields >> stamp)) continue;  // blank
    if (!(fields >> interface >> frame_text))
      return refuse("expected \"(SECONDS) INTERFACE ID#DATA\", as candump -l writes");
    if ((fields >> direction) && direction != "R" && direction != "T")
      return refuse("unexpected \"" + direction + "\" after the frame (only R or T may follow)");
    if (fields >> extra) return refuse("unexpected \"" + extra + "\" at the end");

    CandumpRecord record;
    record.line = line_number;
    record.interface = interface;
    if (stamp.size() < 3 || stamp.front() != '(' || stamp.back() != ')')
      return refuse("the time must be in parentheses, \"(1436509052.249713)\"");
    const std::string seconds = stamp.substr(1, stamp.size() - 2);
    const auto [end, ec] =
        std::from_chars(seconds.data(), seconds.data() + seconds.size(), record.time_s);
    if (ec != std::errc() || end != seconds.data() + seconds.size() ||
        !std::isfinite(record.time_s) || record.time_s < 0)
      return refuse("the time \"" + seconds + "\" is not a number of seconds");
    if (!records.empty() && record.time_s < records.back().time_s)
      return refuse("the time goes back (line " + std::to_string(records.back().line) + " has " +
                    std::to_string(records.back().time_s) + ")");

    const size_t hash = frame_text.find('#');
    if (hash == std::string::npos) return refuse("the frame must be ID#DATA");
    if (frame_text.compare(hash, 2, "##") == 0)
      return refuse("a CAN FD frame (ID##...): only classic CAN frames are read");
    const std::string id_text = frame_text.substr(0, hash);
    std::string data_text = frame_text.substr(hash + 1);
    if ((id_text.size() != 3 && id_text.size() != 8) ||
        !std::all_of(id_text.begin(), id_text.end(), IsHex))
      return refuse("the id \"" + id_text +
                    "\" must be 3 hex digits (standard) or 8 (extended or error frame)");
    uint32_t id = 0;
    std::from_chars(id_text.data(), id_text.data() + id_text.size(), id, 16);
    can_frame& frame = record.frame;
    if (id_text.size() == 3) {
      if (id > CAN_SFF_MASK) return refuse("a standard id is at most 7FF");
      frame.can_id = id;
    } else if (id & CAN_ERR_FLAG) {
      frame.can_id = id & (CAN_ERR_FLAG | CAN_ERR_MASK);
    } else {
      if (id > CAN_EFF_MASK) return refuse("an extended id is at most 1FFFFFFF");
      frame.can_id = id | CAN_EFF_FLAG;
    }
    if (!data_text.empty() && (data_text[0] == 'R' || data_text[0] == 'r')) {
      frame.can_id |= CAN_RTR_FLAG;
      if (data_text.size() == 2 && data_text[1] >= '0' && data_text[1] <= '8')
        frame.len = static_cast<uint8_t>(data_text[1] - '0');
      else if (data_text.size() != 1)
        return refuse("a remote request is ID#R or ID#R0..R8");
    } else {
      std::erase(data_text, '.');
      if (data_text.size() % 2 != 0 || data_text.size() > 2 * CAN_MAX_DLEN ||
          !std::all_of(data_text.begin(), data_text.end(), IsHex))
        return refuse("the data must be 0 to 8 bytes as pairs of hex digits");
      frame.len = static_cast<uint8_t>(data_text.size() / 2);
      for (size_t i = 0; i < frame.len; ++i)
        std::from_chars(data_text.data() + 2 * i, data_text.data() + 2 * i + 2, frame.data[i], 16);
    }
    records.push_back(record);
  }
  if (in.bad()) return name + ": reading failed";
  if (records.empty()) return name + ": no frames (an empty log replays nothing)";
  return records;
}

std::variant<std::vector<CandumpRecord>, std::string> ReadCandumpLog(
    const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return file.string() + ": cannot open the candump log";
  return ParseCandumpLog(in, file.string());
}

CandumpJointSource::CandumpJointSource(CanopenOptions options, std::vector<CandumpRecord> records,
                                       std::string log_name, double speed, bool loop)
    : options_(std::move(options)),
      records_(std::move(records)),
      log_name_(std::move(log_name)),
      speed_(speed),
      loop_(loop) {
  assert(!options_.Check());
  assert(!records_.empty() && speed_ > 0);
}

CandumpJointSource::~CandumpJointSource() { Stop(); }

void CandumpJointSource::Start() {
  if (worker_.running()) return;
  board_.Set(HealthState::kStarting, "replaying " + log_name_, std::chrono::steady_clock::now());
  worker_.Start([this] { Run(); });
}

void CandumpJointSource::Stop() {
  if (worker_.Stop()) board_.Set(HealthState::kStopped, "", std::chrono::steady_clock::now());
}

void CandumpJointSource::Run() {
  CanopenJointTracker tracker(options_, /*sdo_possible=*/false, std::chrono::steady_clock::now());
  // One more mean interval after the last record before the log starts again.
  const double span_s = records_.back().time_s - records_.front().time_s;
  const double gap_s =
      records_.size() > 1 ? span_s / static_cast<double>(records_.size() - 1) : 0.01;
  auto loop_start = std::chrono::steady_clock::now();
  auto next_report = loop_start;
  for (;;) {
    for (const CandumpRecord& record : records_) {
      const auto due =
          loop_start +
          std::chrono::duration_cast<SteadyTime::duration>(
              std::chrono::duration<double>((record.time_s - records_.front().time_s) / speed_));
      while (std::chrono::steady_clock::now() < due) {
        if (worker_.stop().WaitUntil(std::min(due, next_report))) return;
        if (std::chrono::steady_clock::now() >= next_report) {
          tracker.Report(std::chrono::steady_clock::now(), board_);
          next_report = std::chrono::steady_clock::now() + kReportPeriod;
        }
      }
      tap_(record.frame, due);
      if (auto sample = tracker.Accept(record.frame, due)) history_.Push(*sample);
      ++replayed_;
    }
    if (!loop_) break;
    loop_start += std::chrono::duration_cast<SteadyTime::duration>(
        std::chrono::duration<double>((span_s + gap_s) / speed_));
  }
  // The end: positions age out and the report says so; the reason names the log.
  while (!worker_.stop().WaitFor(kReportPeriod)) {
    tracker.Report(std::chrono::steady_clock::now(), board_);
    const SourceHealth health = board_.Get();
    if (health.state != HealthState::kOk)
      board_.Set(health.state,
                 "the log " + log_name_ + " ended (" + std::to_string(records_.size()) +
                     " frames); " + health.reason,
                 std::chrono::steady_clock::now());
  }
}

// ---- a fixed pose ----

FixedJoints::FixedJoints(const geometry::JointVector& q_rad, double rate_hz)
    : q_rad_(q_rad), rate_hz_(rate_hz) {
  assert(rate_hz > 0);
}

FixedJoints::~FixedJoints() { Stop(); }

void FixedJoints::Start() {
  if (worker_.running()) return;
  board_.Set(HealthState::kOk, "", std::chrono::steady_clock::now());
  worker_.Start([this] {
    const auto period = std::chrono::duration_cast<SteadyTime::duration>(
        std::chrono::duration<double>(1.0 / rate_hz_));
    uint64_t sequence = 0;
    auto due = std::chrono::steady_clock::now();
    do {
      history_.Push({q_rad_, std::chrono::steady_clock::now(), sequence++});
      due = std::max(due + period, std::chrono::steady_clock::now());
    } while (!worker_.stop().WaitUntil(due));
  });
}

void FixedJoints::Stop() {
  if (worker_.Stop()) board_.Set(HealthState::kStopped, "", std::chrono::steady_clock::now());
}

}  // namespace rovdepth::sources
