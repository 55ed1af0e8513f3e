// rovdepth-pipeline-bench: the live pipeline end to end (issue 12 §"The benchmark"). Starts the
// real rovdepth on loopback with the synthetic dive raised to a 30 fps source, and measures what
// MJPEG viewers get: frames per second at the client and capture -> part received latency, with
// 1 viewer, 1 viewer plus a point-cloud subscriber, and N viewers; beside it the server's own
// status (fps, capture -> encoded latency, stage times) and its CPU per thread per frame. In the
// same run: ELAS alone against OpenCV's StereoSGBM_3WAY on a dive frame, and a scaling table over
// resolution, disparity range and threads. Targets are printed as PASS/MISS; the exit status
// enforces only generous sanity bounds.
//
// Clocks. X-Timestamp is the source's capture instant on the wall clock (system_clock, Unix
// epoch, microseconds: SyntheticDive::Grab stamps it when the frame is due, before rendering its
// noise). The client stamps a part when its last byte is read, on the same wall clock of the same
// machine, so the difference is capture -> received. The cloud message carries the same
// capture_unix_us (shared/cloud.md, offset 16).

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/command_line.h"
#include "stereo/elas_params.h"
#include "stereo/matcher.h"
#include "stereo/stereo_test_support.h"

#include "bench/dive_frame.h"
#include "bench/matcher_timing.h"

namespace {

namespace fs = std::filesystem;
using SteadyClock = std::chrono::steady_clock;
using Json = nlohmann::json;

// Issue 12's targets (this machine, 1280x960, the dive's matcher settings, a 30 fps source).
constexpr double kTargetFps = 15;
constexpr double kTargetP50Ms = 100;
constexpr double kTargetP95Ms = 130;
constexpr double kTargetViewerFpsLoss = 0.05;  // N viewers may cost 5 % of one viewer's fps
constexpr double kSourceFps = 30;

// Sanity bounds the exit status holds (never the targets: timings depend on the machine).
constexpr double kSaneMinFps = 1;
constexpr double kSaneMaxP50Ms = 2000;

// ELAS as the server runs it: the config's matcher.elas (robotics preset assumed, as the dive's).
struct ServerElas {
  int disp_max = 127;
  int threads = 3;
};

// Set by SIGINT/SIGTERM: every loop ends early and the server is stopped and reaped.
volatile std::sig_atomic_t g_interrupted = 0;
void OnStopSignal(int) { g_interrupted = 1; }
bool Interrupted() { return g_interrupted != 0; }

struct Options {
  bool quick = false;  // short windows, 640x480 matcher tables: a smoke test of this program
  int seconds = 10;
  int warmup_seconds = 3;
  int viewers = 30;
  int runs = 11;
  std::string out_dir = ROVDEPTH_BENCH_ARTIFACT_DIR;
  std::string server = ROVDEPTH_PIPELINE_BENCH_SERVER;
  std::string config = std::string(ROVDEPTH_SOURCE_DIR) + "/config/synthetic-dive.json";
  bool skip_matchers = false;
};

std::optional<int> ParseArguments(int argc, char** argv, Options& options) {
  rovdepth::app::CommandLine command_line(
      "rovdepth-pipeline-bench",
      "[--quick] [--seconds S] [--warmup S] [--viewers N] [--runs N] [--out DIR] [--server PATH] "
      "[--config FILE] [--no-matchers]",
      "Runs the real rovdepth on 127.0.0.1 with the synthetic dive at a 30 fps source and "
      "measures\n"
      "fps and capture -> received latency at MJPEG clients (1 viewer, 1 viewer + point cloud,\n"
      "N viewers), beside the server's status; then times ELAS and OpenCV StereoSGBM_3WAY on a\n"
      "dive frame over resolution, disparity range and threads. Writes pipeline_bench.csv and\n"
      "pipeline_latency.png to --out.",
      "Exit status: 0 done (the issue's targets are reported as PASS/MISS, not enforced); 1 the\n"
      "server did not start or stop cleanly, or a row is not sane (no frames, fps <= 1, latency\n"
      "p50 >= 2 s); 2 bad command line; 130 interrupted.");
  CLI::App& app = command_line.app();
  app.add_flag("--quick", options.quick,
               "2 s windows, 1 s warm-up, 640x480 matcher tables with 1 run: a smoke test");
  CLI::Option* seconds_option =
      app.add_option("--seconds", options.seconds,
                     "measured window per row, 1 .. 600 s (default 10; 2 with --quick)")
          ->type_name("S")
          ->check(rovdepth::app::IntegerIn(1, 600));
  CLI::Option* warmup_option =
      app.add_option("--warmup", options.warmup_seconds,
                     "time the server runs with one viewer before the first row, 0 .. 120 s\n"
                     "(default 3; 1 with --quick)")
          ->type_name("S")
          ->check(rovdepth::app::IntegerIn(0, 120));
  app.add_option("--viewers", options.viewers,
                 "MJPEG clients of the many-viewer row, 2 .. 200 (default 30)")
      ->type_name("N")
      ->check(rovdepth::app::IntegerIn(2, 200));
  CLI::Option* runs_option =
      app.add_option("--runs", options.runs,
                     "timed runs per matcher at 640x480, 1 .. 100; fewer (by area, at least 5)\n"
                     "for larger frames (default 11; 1 with --quick)")
          ->type_name("N")
          ->check(rovdepth::app::IntegerIn(1, 100));
  app.add_option("--out", options.out_dir,
                 "folder for the CSV, plot and server log\n(default: " + options.out_dir + ")")
      ->type_name("DIR")
      ->check(rovdepth::app::NotEmpty("a folder"));
  app.add_option("--server", options.server,
                 "the rovdepth binary to run (default: the one built with this bench)")
      ->type_name("PATH")
      ->check(rovdepth::app::NotEmpty("a program"));
  app.add_option("--config", options.config,
                 "the config whose source is raised to 30 fps (default: the synthetic dive)")
      ->type_name("FILE")
      ->check(rovdepth::app::NotEmpty("a file"));
  app.add_flag("--no-matchers", options.skip_matchers,
               "skip the matcher tables (ELAS vs SGBM, scaling)");
  if (auto exit_code = command_line.Parse(argc, argv)) return exit_code;
  if (options.quick) {
    if (seconds_option->count() == 0) options.seconds = 2;
    if (warmup_option->count() == 0) options.warmup_seconds = 1;
    if (runs_option->count() == 0) options.runs = 1;
  }
  if (!fs::is_regular_file(options.server))
    return command_line.Refuse("--server " + options.server + ": no such program");
  if (!fs::is_regular_file(options.config))
    return command_line.Refuse("--config " + options.config + ": no such file");
  return std::nullopt;
}

// A whole unsigned number in `text` (no sign, no trailing bytes), or nullopt: the server's
// numbers are parsed without exceptions, and a malformed one fails the row, not the program.
std::optional<uint64_t> ParseUnsigned(std::string_view text, int base = 10) {
  uint64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value, base);
  if (ec != std::errc() || end != text.data() + text.size() || text.empty()) return std::nullopt;
  return value;
}

int64_t UnixMicrosNow() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double SecondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

// ---------------------------------------------------------------------------------------------
// The server child.

struct ServerExit {
  bool clean = false;  // exited 0 by itself within the grace time after SIGTERM
  std::string what;    // "exit 0", "signal 9 (killed after 5 s)", ...
};

class ServerProcess {
 public:
  ServerProcess() = default;
  ~ServerProcess() {
    if (pid_ > 0) Stop(std::chrono::milliseconds(0));
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Starts `args` (args[0]: the program) with stdout and stderr into `log_path`; returns why not.
  std::optional<std::string> Start(std::vector<std::string> args, const fs::path& log_path) {
    log_path_ = log_path;
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    const std::string log = log_path.string();
    const pid_t parent = getpid();
    // A log of an earlier run would show its URL line (another port) before the child wrote.
    std::error_code ec;
    fs::remove(log_path, ec);
    std::cout.flush();
    const pid_t pid = fork();
    if (pid < 0) return std::string("fork: ") + std::strerror(errno);
    if (pid == 0) {
      // Only async-signal-safe calls until exec. The server dies with us, even if we crash.
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int in = open("/dev/null", O_RDONLY);
      if (out < 0 || in < 0) _exit(127);
      dup2(in, STDIN_FILENO);
      dup2(out, STDOUT_FILENO);
      dup2(out, STDERR_FILENO);
      // The bench blocks no signals, but be explicit: the server's own sigwait needs defaults.
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    pid_ = pid;
    return std::nullopt;
  }

  // Waits for the server's "http://HOST:PORT/" line in its log; the port, or why not.
  std::variant<int, std::string> WaitForPort(std::chrono::seconds timeout) {
    const auto deadline = SteadyClock::now() + timeout;
    const std::regex url(R"(http://[^:/\s]+:(\d+)/)");
    while (SteadyClock::now() < deadline && !Interrupted()) {
      std::ifstream log(log_path_);
      std::stringstream text;
      text << log.rdbuf();
      const std::string content = text.str();
      std::smatch match;
      if (std::regex_search(content, match, url))
        if (const auto port = ParseUnsigned(match[1].str()); port && *port <= 65535)
          return static_cast<int>(*port);
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return "rovdepth exited (" + Describe(status) + ") before serving; see " +
               log_path_.string();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return std::string(Interrupted() ? "interrupted" : "no URL line") + " within " +
           std::to_string(timeout.count()) + " s; see " + log_path_.string();
  }

  // SIGTERM, then SIGKILL after `grace`; always reaps the child.
  ServerExit Stop(std::chrono::milliseconds grace) {
    ServerExit result;
    if (pid_ <= 0) {
      result.what = "not running";
      return result;
    }
    kill(pid_, SIGTERM);
    const auto deadline = SteadyClock::now() + grace;
    int status = 0;
    pid_t reaped = 0;
    while ((reaped = waitpid(pid_, &status, WNOHANG)) == 0 && SteadyClock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    bool killed = false;
    if (reaped == 0) {
      kill(pid_, SIGKILL);
      reaped = waitpid(pid_, &status, 0);
      killed = true;
    }
    pid_ = -1;
    result.clean = !killed && reaped > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0;
    result.what = Describe(status) + (killed ? " (killed: no exit within the grace time)" : "");
    return result;
  }

  pid_t pid() const { return pid_; }

 private:
  static std::string Describe(int status) {
    if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
    if (WIFSIGNALED(status)) return std::string("signal ") + strsignal(WTERMSIG(status));
    return "status " + std::to_string(status);
  }

  pid_t pid_ = -1;
  fs::path log_path_;
};

// ---------------------------------------------------------------------------------------------
// Loopback HTTP.

// A TCP connection to 127.0.0.1:port, or -1.
int ConnectLoopback(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    close(fd);
    return -1;
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

bool SendAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = send(fd, data.data(), data.size(), MSG_NOSIGNAL);
    if (n <= 0) return false;
    data.remove_prefix(static_cast<size_t>(n));
  }
  return true;
}

std::string Lowercase(std::string_view text) {
  std::string lower(text);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return lower;
}

// The value of header `name` (lowercase, without the colon) in a header block, or empty.
std::string HeaderValue(std::string_view block, std::string_view name) {
  const std::string lower = Lowercase(block);
  size_t at = 0;
  while ((at = lower.find(name, at)) != std::string::npos) {
    const bool line_start = at == 0 || lower[at - 1] == '\n';
    const size_t colon = at + name.size();
    if (line_start && colon < lower.size() && lower[colon] == ':') {
      size_t begin = colon + 1;
      while (begin < block.size() && block[begin] == ' ') ++begin;
      const size_t end = block.find("\r\n", begin);
      return std::string(block.substr(begin, end == std::string::npos ? end : end - begin));
    }
    at = colon;
  }
  return {};
}

struct HttpResponse {
  int status = 0;  // 0: no answer
  std::string body;
};

// GET `path` with Connection: close; the body read by Content-Length, chunks or to the end.
HttpResponse HttpGet(int port, const std::string& path, std::chrono::milliseconds timeout) {
  HttpResponse response;
  const int fd = ConnectLoopback(port);
  if (fd < 0) return response;
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((timeout.count() % 1000) * 1000);
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  std::string raw;
  if (SendAll(fd, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                      "\r\nConnection: close\r\n\r\n")) {
    char buffer[16384];
    size_t header_end = std::string::npos;
    long content_length = -1;
    for (;;) {
      const ssize_t n = recv(fd, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      raw.append(buffer, static_cast<size_t>(n));
      if (header_end == std::string::npos && (header_end = raw.find("\r\n\r\n")) != raw.npos) {
        const std::string length =
            HeaderValue(std::string_view(raw).substr(0, header_end), "content-length");
        if (const auto length_value = ParseUnsigned(length))
          content_length = static_cast<long>(*length_value);
      }
      if (header_end != std::string::npos && content_length >= 0 &&
          raw.size() >= header_end + 4 + static_cast<size_t>(content_length))
        break;
    }
  }
  close(fd);
  const size_t header_end = raw.find("\r\n\r\n");
  if (raw.rfind("HTTP/1.", 0) != 0 || header_end == std::string::npos) return response;
  response.status = std::atoi(raw.c_str() + 9);
  const std::string_view headers = std::string_view(raw).substr(0, header_end);
  std::string body = raw.substr(header_end + 4);
  if (Lowercase(HeaderValue(headers, "transfer-encoding")) == "chunked") {
    std::string joined;
    size_t at = 0;
    while (at < body.size()) {
      const size_t line_end = body.find("\r\n", at);
      if (line_end == std::string::npos) break;
      const std::optional<uint64_t> size =
          ParseUnsigned(std::string_view(body).substr(at, line_end - at), 16);
      if (!size || *size == 0) break;
      joined.append(body, line_end + 2, *size);
      at = line_end + 2 + *size + 2;
    }
    body = std::move(joined);
  }
  const std::string length = HeaderValue(headers, "content-length");
  if (const auto length_value = ParseUnsigned(length))
    body.resize(std::min<size_t>(body.size(), *length_value));
  response.body = std::move(body);
  return response;
}

// ---------------------------------------------------------------------------------------------
// Stream clients: MJPEG parts and WebSocket cloud messages, all served by one poll loop.

// "1766417509.123456" (X-Timestamp) as microseconds; nullopt if it is not that.
std::optional<int64_t> ParseUnixSeconds(std::string_view text) {
  const size_t dot = text.find('.');
  if (dot == std::string_view::npos || text.size() - dot - 1 != 6) return std::nullopt;
  int64_t seconds = 0, micros = 0;
  const auto a = std::from_chars(text.data(), text.data() + dot, seconds);
  const auto b = std::from_chars(text.data() + dot + 1, text.data() + text.size(), micros);
  if (a.ec != std::errc() || b.ec != std::errc() || a.ptr != text.data() + dot ||
      b.ptr != text.data() + text.size())
    return std::nullopt;
  return seconds * 1000000 + micros;
}

// What one client received inside the measured window.
struct ClientFigures {
  uint64_t parts = 0;              // every part / message received in the window
  uint64_t new_frames = 0;         // parts showing a frame this client had not seen yet
  std::vector<double> latency_ms;  // capture -> received, of the new frames
};

class StreamClient {
 public:
  virtual ~StreamClient() {
    if (fd_ >= 0) close(fd_);
  }
  int fd() const { return fd_; }
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  const ClientFigures& figures() const { return figures_; }
  // Consumes received bytes stamped `received_unix_us`; counts only while `measuring`.
  virtual void Feed(const char* data, size_t size, int64_t received_unix_us, bool measuring) = 0;
  void Fail(std::string why) {
    if (error_.empty()) error_ = std::move(why);
  }

 protected:
  // Records a complete part/message of frame `sequence` captured at `capture_unix_us`.
  void Record(uint64_t sequence, int64_t capture_unix_us, int64_t received_unix_us,
              bool measuring) {
    const bool is_new = !seen_any_ || sequence > last_sequence_;
    seen_any_ = true;
    if (is_new) last_sequence_ = sequence;
    if (!measuring) return;
    ++figures_.parts;
    if (!is_new) return;  // a banner refresh of a frame already shown is no new capture
    ++figures_.new_frames;
    figures_.latency_ms.push_back((received_unix_us - capture_unix_us) / 1000.0);
  }

  int fd_ = -1;
  std::string error_;
  ClientFigures figures_;
  bool seen_any_ = false;
  uint64_t last_sequence_ = 0;
};

// GET /stream/overlay.mjpg: a multipart/x-mixed-replace body of parts, each "--boundary",
// headers with Content-Length, X-Timestamp and X-Frame-Sequence, the JPEG, CRLF.
class MjpegClient : public StreamClient {
 public:
  MjpegClient(int port, const std::string& path) {
    fd_ = ConnectLoopback(port);
    if (fd_ < 0 || !SendAll(fd_, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1:" +
                                     std::to_string(port) + "\r\n\r\n"))
      Fail("cannot connect to or send to 127.0.0.1:" + std::to_string(port));
  }

  void Feed(const char* data, size_t size, int64_t received_unix_us, bool measuring) override {
    while (size > 0 && !failed()) {
      if (body_left_ > 0) {
        const size_t take = std::min(size, body_left_);
        body_left_ -= take;
        data += take;
        size -= take;
        if (body_left_ == 0) Record(sequence_, capture_unix_us_, received_unix_us, measuring);
        continue;
      }
      // Headers: gather up to the blank line. Bytes between parts (CRLF) are skipped first.
      const char* stop = data + size;
      while (pending_.empty() && data < stop && (*data == '\r' || *data == '\n')) ++data;
      const size_t scan_from = pending_.size() >= 3 ? pending_.size() - 3 : 0;
      pending_.append(data, static_cast<size_t>(stop - data));
      const size_t end = pending_.find("\r\n\r\n", scan_from);
      if (end == std::string::npos) {
        if (pending_.size() > 65536) Fail("a header block of more than 64 KiB");
        return;
      }
      const std::string block = pending_.substr(0, end + 2);
      const std::string rest = pending_.substr(end + 4);
      pending_.clear();
      if (!in_body_) {
        OnResponseHeaders(block);
      } else {
        OnPartHeaders(block);
      }
      // The rest is re-fed from our own copy (it holds the start of the JPEG).
      Feed(rest.data(), rest.size(), received_unix_us, measuring);
      return;
    }
  }

 private:
  void OnResponseHeaders(const std::string& block) {
    if (block.rfind("HTTP/1.1 200", 0) != 0 && block.rfind("HTTP/1.0 200", 0) != 0) {
      Fail("the stream answered " + block.substr(0, block.find("\r\n")));
      return;
    }
    if (Lowercase(HeaderValue(block, "transfer-encoding")) == "chunked") {
      Fail("a chunked MJPEG response, which this bench does not parse");
      return;
    }
    if (Lowercase(HeaderValue(block, "content-type")).find("multipart/x-mixed-replace") ==
        std::string::npos) {
      Fail("the stream is " + HeaderValue(block, "content-type") + ", not multipart");
      return;
    }
    in_body_ = true;
  }

  void OnPartHeaders(const std::string& block) {
    if (block.rfind("--", 0) != 0) {
      Fail("a part that does not start with its boundary");
      return;
    }
    const std::optional<uint64_t> length = ParseUnsigned(HeaderValue(block, "content-length"));
    const std::optional<int64_t> capture = ParseUnixSeconds(HeaderValue(block, "x-timestamp"));
    const std::optional<uint64_t> sequence = ParseUnsigned(HeaderValue(block, "x-frame-sequence"));
    if (!length || !capture || !sequence) {
      Fail("a part without Content-Length, X-Timestamp or X-Frame-Sequence");
      return;
    }
    body_left_ = *length;
    capture_unix_us_ = *capture;
    sequence_ = *sequence;
    if (body_left_ == 0) Fail("an empty part");
  }

  bool in_body_ = false;  // the response's headers are read
  std::string pending_;   // a header block being gathered
  size_t body_left_ = 0;  // JPEG bytes of the current part still to come
  int64_t capture_unix_us_ = 0;
  uint64_t sequence_ = 0;
};

// A WebSocket on /ws/v1/cloud, by hand (RFC 6455): a fixed key (the server does not care which),
// server frames are never masked. The default subscription is the full cloud; each binary
// message's header has the frame's sequence at offset 8 and capture_unix_us at 16 (little end).
class CloudClient : public StreamClient {
 public:
  explicit CloudClient(int port) {
    fd_ = ConnectLoopback(port);
    if (fd_ < 0 ||
        !SendAll(fd_, "GET /ws/v1/cloud HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                          "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                          "Sec-WebSocket-Key: cm92ZGVwdGgtYmVuY2gxMg==\r\n"
                          "Sec-WebSocket-Version: 13\r\n\r\n"))
      Fail("cannot connect to or send to 127.0.0.1:" + std::to_string(port));
  }

  void Feed(const char* data, size_t size, int64_t received_unix_us, bool measuring) override {
    const char* const stop = data + size;
    while (data < stop && !failed()) {
      if (!upgraded_) {
        const size_t scan_from = pending_.size() >= 3 ? pending_.size() - 3 : 0;
        pending_.append(data, static_cast<size_t>(stop - data));
        const size_t end = pending_.find("\r\n\r\n", scan_from);
        if (end == std::string::npos) return;
        if (pending_.rfind("HTTP/1.1 101", 0) != 0) {
          Fail("the cloud socket answered " + pending_.substr(0, pending_.find("\r\n")));
          return;
        }
        upgraded_ = true;
        const std::string rest = pending_.substr(end + 4);
        pending_.clear();
        Feed(rest.data(), rest.size(), received_unix_us, measuring);
        return;
      }
      if (!in_frame_) {
        if (!ReadFrameHeader(data, stop)) return;
        in_frame_ = true;
      }
      const size_t take = std::min<size_t>(static_cast<size_t>(stop - data), payload_left_);
      if (message_is_binary_ && message_head_.size() < kHeadBytes) {
        message_head_.append(data, std::min(take, kHeadBytes - message_head_.size()));
      }
      data += take;
      payload_left_ -= take;
      if (payload_left_ == 0) {
        in_frame_ = false;
        FinishFrame(received_unix_us, measuring);
      }
    }
  }

 private:
  static constexpr size_t kHeadBytes = 24;  // magic/version, sequence, capture_unix_us

  // Gathers a frame header from [data, stop); true once it is complete (data moved past it).
  bool ReadFrameHeader(const char*& data, const char* stop) {
    while (data < stop) {
      header_.push_back(static_cast<uint8_t>(*data++));
      if (header_.size() < 2) continue;
      const uint8_t length7 = header_[1] & 0x7f;
      const size_t extra = length7 == 126 ? 2 : length7 == 127 ? 8 : 0;
      const size_t mask = (header_[1] & 0x80) ? 4 : 0;
      if (header_.size() < 2 + extra + mask) continue;
      uint64_t length = length7;
      if (extra > 0) {
        length = 0;
        for (size_t i = 0; i < extra; ++i) length = (length << 8) | header_[2 + i];
      }
      if (mask != 0) {
        Fail("a masked frame from the server");
        return false;
      }
      frame_opcode_ = header_[0] & 0x0f;
      frame_fin_ = (header_[0] & 0x80) != 0;
      if (frame_opcode_ == 0x2 || frame_opcode_ == 0x1) {
        message_is_binary_ = frame_opcode_ == 0x2;
        message_head_.clear();
      }
      if (frame_opcode_ == 0x8) Fail("the server closed the cloud socket");
      header_.clear();
      payload_left_ = length;
      return true;
    }
    return false;
  }

  void FinishFrame(int64_t received_unix_us, bool measuring) {
    const bool data_frame = frame_opcode_ <= 0x2;  // continuation, text, binary
    if (!data_frame || !frame_fin_ || !message_is_binary_) return;
    if (message_head_.size() < kHeadBytes) {
      Fail("a cloud message shorter than its header");
      return;
    }
    uint64_t sequence = 0;
    int64_t capture_unix_us = 0;
    std::memcpy(&sequence, message_head_.data() + 8, sizeof sequence);  // x86: little end
    std::memcpy(&capture_unix_us, message_head_.data() + 16, sizeof capture_unix_us);
    Record(sequence, capture_unix_us, received_unix_us, measuring);
    message_is_binary_ = false;
  }

  bool upgraded_ = false;
  std::string pending_;
  std::vector<uint8_t> header_;
  uint64_t payload_left_ = 0;
  uint8_t frame_opcode_ = 0;
  bool frame_fin_ = false;
  bool message_is_binary_ = false;
  bool in_frame_ = false;  // a frame's header is read, its payload_left_ bytes are to come
  std::string message_head_;
};

// Reads every client until `end`, counting what completes within [measure_from, end).
void ServeClients(std::vector<std::unique_ptr<StreamClient>>& clients,
                  SteadyClock::time_point measure_from, SteadyClock::time_point end) {
  std::vector<pollfd> fds;
  for (const auto& client : clients) fds.push_back({client->fd(), POLLIN, 0});
  std::vector<char> buffer(1 << 18);
  while (!Interrupted()) {
    const auto now = SteadyClock::now();
    if (now >= end) break;
    const int wait_ms = static_cast<int>(
        std::chrono::duration_cast<std::chrono::milliseconds>(end - now).count() + 1);
    const int ready = poll(fds.data(), fds.size(), std::min(wait_ms, 100));
    if (ready < 0 && errno != EINTR) break;
    if (ready <= 0) continue;
    for (size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].fd < 0 || (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      const ssize_t n = recv(fds[i].fd, buffer.data(), buffer.size(), 0);
      const int64_t received = UnixMicrosNow();
      const bool measuring = SteadyClock::now() >= measure_from;
      if (n <= 0) {
        clients[i]->Fail(n == 0 ? "the server closed the connection" : std::strerror(errno));
        fds[i].fd = -1;
        continue;
      }
      clients[i]->Feed(buffer.data(), static_cast<size_t>(n), received, measuring);
      if (clients[i]->failed()) fds[i].fd = -1;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The server's own figures: its status document and its threads' CPU time.

// CPU time (user + system, ms) of each thread of `pid`, summed by thread name.
std::map<std::string, double> ThreadCpuMs(pid_t pid) {
  std::map<std::string, double> by_name;
  const double ms_per_tick = 1000.0 / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::error_code ec;
  for (const auto& task : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream file(task.path() / "stat");
    std::string line;
    if (!std::getline(file, line)) continue;
    // "tid (name) state ppid ...": the name may hold spaces and parentheses; it ends at the last
    // ')'. utime and stime are fields 14 and 15, the 12th and 13th after the name.
    const size_t open = line.find('('), close_paren = line.rfind(')');
    if (open == std::string::npos || close_paren == std::string::npos) continue;
    // Threads nobody named carry the process's name: tell the main thread (the lws loop) from
    // the others (the matcher's pool workers, the simulated joints, the signal thread).
    std::string name = line.substr(open + 1, close_paren - open - 1);
    const std::string process_name = "rovdepth";
    if (task.path().filename() == std::to_string(pid))
      name = "main(lws)";
    else if (name == process_name)
      name = "unnamed";
    std::istringstream fields(line.substr(close_paren + 2));
    std::string field;
    double ticks = 0;
    for (int index = 3; index <= 15 && fields >> field; ++index)
      if (index >= 14) ticks += static_cast<double>(ParseUnsigned(field).value_or(0));
    by_name[name] += ticks * ms_per_tick;
  }
  return by_name;
}

struct StatusSample {
  double fps = 0, p50_ms = 0, p95_ms = 0;
  int viewers = 0;
  std::map<std::string, double> stage_ms;
};

StatusSample StatusFrom(const Json& status) {
  StatusSample sample;
  sample.fps = status.value("fps", 0.0);
  if (status.contains("latency_ms")) {
    sample.p50_ms = status["latency_ms"].value("p50", 0.0);
    sample.p95_ms = status["latency_ms"].value("p95", 0.0);
  }
  if (status.contains("viewers")) sample.viewers = status["viewers"].value("overlay", 0);
  if (status.contains("stage_ms") && status["stage_ms"].is_object())
    for (const auto& [stage, ms] : status["stage_ms"].items())
      if (ms.is_number()) sample.stage_ms[stage] = ms.get<double>();
  return sample;
}

std::optional<StatusSample> ReadStatus(int port) {
  const HttpResponse response = HttpGet(port, "/api/v1/status", std::chrono::milliseconds(2000));
  if (response.status != 200) return std::nullopt;
  const Json status = Json::parse(response.body, nullptr, false);
  if (status.is_discarded() || !status.is_object()) return std::nullopt;
  // A field of another type than documented makes json::value throw: no sample then.
  try {
    return StatusFrom(status);
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

// Samples the status every half second on its own thread, so that the clients' reads are never
// held up by it.
class StatusSampler {
 public:
  explicit StatusSampler(int port) : thread_([this, port] { Loop(port); }) {}
  ~StatusSampler() { Finish(); }
  StatusSampler(const StatusSampler&) = delete;
  StatusSampler& operator=(const StatusSampler&) = delete;
  std::vector<StatusSample> Finish() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    std::lock_guard lock(mutex_);
    return samples_;
  }

 private:
  void Loop(int port) {
    while (!stop_ && !Interrupted()) {
      if (auto sample = ReadStatus(port)) {
        std::lock_guard lock(mutex_);
        samples_.push_back(std::move(*sample));
      }
      for (int i = 0; i < 10 && !stop_; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<StatusSample> samples_;
  std::thread thread_;  // last: starts once the rest is there
};

// ---------------------------------------------------------------------------------------------
// One pipeline row: a set of clients for a window.

struct PipelineRow {
  std::string name;
  int viewers = 0;
  bool cloud = false;
  double seconds = 0;
  std::string error;  // why the row has no figures, or empty
  // At the clients (viewers pooled; fps is the mean over viewers of their new frames/s).
  double client_fps = 0, client_fps_min = 0;
  std::vector<double> latency_ms;
  double repeats_per_s = 0;  // parts re-sending a frame already shown (banner refreshes)
  double cloud_messages_per_s = 0, cloud_p50_ms = 0;
  // The server's status over the window (medians of the half-second samples; its latency is
  // capture -> encoded over its last 100 frames).
  double server_fps = 0, server_p50_ms = 0, server_p95_ms = 0;
  int server_viewers = 0;
  std::map<std::string, double> stage_ms;
  // The server's CPU over the window, per new frame the first viewer received, by thread name.
  std::map<std::string, double> cpu_ms_per_frame;
  double cpu_ms_per_frame_total = 0;
};

PipelineRow RunRow(const std::string& name, int port, pid_t server_pid, int viewers, bool cloud,
                   double seconds) {
  PipelineRow row;
  row.name = name;
  row.viewers = viewers;
  row.cloud = cloud;
  row.seconds = seconds;
  std::vector<std::unique_ptr<StreamClient>> clients;
  for (int i = 0; i < viewers; ++i)
    clients.push_back(std::make_unique<MjpegClient>(port, "/stream/overlay.mjpg"));
  if (cloud) clients.push_back(std::make_unique<CloudClient>(port));
  // A second for the server to see every client and settle before the window.
  const auto start = SteadyClock::now();
  const auto measure_from = start + std::chrono::seconds(1);
  const auto end = measure_from + std::chrono::duration_cast<SteadyClock::duration>(
                                      std::chrono::duration<double>(seconds));
  std::map<std::string, double> cpu_before;
  std::optional<StatusSampler> sampler;
  std::thread window_start([&] {
    std::this_thread::sleep_until(measure_from);
    cpu_before = ThreadCpuMs(server_pid);
    sampler.emplace(port);
  });
  ServeClients(clients, measure_from, end);
  window_start.join();
  const std::map<std::string, double> cpu_after = ThreadCpuMs(server_pid);
  const std::vector<StatusSample> samples =
      sampler ? sampler->Finish() : std::vector<StatusSample>{};
  if (Interrupted()) {
    row.error = "interrupted";
    return row;
  }
  for (const auto& client : clients)
    if (client->failed()) {
      row.error = client->error();
      return row;
    }

  std::vector<double> fps;
  uint64_t repeats = 0;
  for (int i = 0; i < viewers; ++i) {
    const ClientFigures& f = clients[static_cast<size_t>(i)]->figures();
    fps.push_back(static_cast<double>(f.new_frames) / seconds);
    repeats += f.parts - f.new_frames;
    row.latency_ms.insert(row.latency_ms.end(), f.latency_ms.begin(), f.latency_ms.end());
  }
  double sum = 0;
  for (double f : fps) sum += f;
  row.client_fps = sum / viewers;
  row.client_fps_min = *std::min_element(fps.begin(), fps.end());
  row.repeats_per_s = static_cast<double>(repeats) / viewers / seconds;
  if (cloud) {
    const ClientFigures& f = clients.back()->figures();
    row.cloud_messages_per_s = static_cast<double>(f.parts) / seconds;
    row.cloud_p50_ms = rovdepth::bench::Median(f.latency_ms);
  }

  std::vector<double> server_fps, server_p50, server_p95, server_viewers;
  std::map<std::string, std::vector<double>> stages;
  for (const StatusSample& s : samples) {
    server_fps.push_back(s.fps);
    server_p50.push_back(s.p50_ms);
    server_p95.push_back(s.p95_ms);
    server_viewers.push_back(s.viewers);
    for (const auto& [stage, ms] : s.stage_ms) stages[stage].push_back(ms);
  }
  row.server_fps = rovdepth::bench::Median(server_fps);
  // Its percentiles cover its last 100 frames: the last sample is the window's own.
  if (!samples.empty()) {
    row.server_p50_ms = samples.back().p50_ms;
    row.server_p95_ms = samples.back().p95_ms;
  }
  row.server_viewers = static_cast<int>(rovdepth::bench::Median(server_viewers));
  for (const auto& [stage, values] : stages) row.stage_ms[stage] = rovdepth::bench::Median(values);

  const double frames = static_cast<double>(clients.front()->figures().new_frames);
  if (frames > 0) {
    for (const auto& [thread, after] : cpu_after) {
      const auto before = cpu_before.find(thread);
      const double used = after - (before == cpu_before.end() ? 0 : before->second);
      row.cpu_ms_per_frame[thread] = used / frames;
      row.cpu_ms_per_frame_total += used / frames;
    }
  }
  return row;
}

// The config of `path` with its source at `fps` and its relative file references made absolute
// (the copy lives elsewhere); nullopt and `why` if it cannot be read.
std::optional<Json> RaisedConfig(const fs::path& path, double fps, std::string& why) {
  std::ifstream file(path);
  Json config = Json::parse(file, nullptr, false);
  if (config.is_discarded() || !config.is_object() || !config.contains("source")) {
    why = path.string() + " is not a config with a source";
    return std::nullopt;
  }
  if (config["source"].value("type", "") != "synthetic") {
    why = path.string() + ": the bench raises a synthetic source's fps; this one is " +
          config["source"].value("type", "?");
    return std::nullopt;
  }
  config["source"]["fps"] = fps;
  if (config.contains("arm") && config["arm"].is_string()) {
    const fs::path arm = config["arm"].get<std::string>();
    if (arm.is_relative()) config["arm"] = (fs::absolute(path).parent_path() / arm).string();
  }
  return config;
}

// ---------------------------------------------------------------------------------------------
// The matchers on a dive frame.

struct MatcherCell {
  std::string matcher;  // "elas" or "sgbm_3way"
  cv::Size size;
  int disparities = 0;  // searched: 0 .. disparities - 1
  int threads = 0;
  rovdepth::bench::RunTimes times;
};

MatcherCell TimeElas(const cv::Mat& left, const cv::Mat& right, int disparities, int threads,
                     int runs) {
  auto params = rovdepth::stereo::ElasParams::Robotics();
  params.disp_max = disparities - 1;
  params.threads = threads;
  auto matcher = rovdepth::test_support::MakeElasMatcher(params);
  cv::Mat disparity;
  return {"elas", left.size(), disparities, threads,
          rovdepth::bench::TimeRuns(runs, [&] { matcher->Match(left, right, disparity); })};
}

MatcherCell TimeSgbm(const cv::Mat& left, const cv::Mat& right, int disparities, int threads,
                     int runs) {
  auto sgbm = rovdepth::bench::MakeOpencvSgbm3Way(disparities - 1);
  cv::Mat fixed_point;
  const rovdepth::bench::OpencvThreads scope(threads);
  return {"sgbm_3way", left.size(), disparities, threads,
          rovdepth::bench::TimeRuns(runs, [&] { sgbm->compute(left, right, fixed_point); })};
}

// Fewer runs for larger frames, so that the table stays within a few minutes on two cores.
int RunsFor(cv::Size size, int runs) {
  const double area_ratio = (640.0 * 480.0) / (size.width * static_cast<double>(size.height));
  return std::max(std::min(runs, 5), static_cast<int>(std::lround(runs * area_ratio)));
}

struct MatcherTables {
  std::vector<MatcherCell> side_by_side, scaling;
};

ServerElas ServerElasOf(const Json& config) {
  ServerElas elas;
  if (config.contains("matcher") && config["matcher"].contains("elas")) {
    const Json& section = config["matcher"]["elas"];
    if (section.contains("disp_max") && section["disp_max"].is_number_integer())
      elas.disp_max = section["disp_max"].get<int>();
    if (section.contains("threads") && section["threads"].is_number_integer())
      elas.threads = section["threads"].get<int>();
  }
  return elas;
}

std::optional<std::string> TimeMatchers(const Options& options, const ServerElas& server_elas,
                                        MatcherTables& tables) {
  const cv::Size dive_size = options.quick ? cv::Size(640, 480) : cv::Size(1280, 960);
  cv::Mat left, right;
  if (auto why = rovdepth::bench::RenderDiveFrame(dive_size, left, right)) return why;
  const int dive_disparities = server_elas.disp_max + 1;
  const int runs = RunsFor(dive_size, options.runs);
  std::cout << "matchers: ELAS (robotics) and SGBM_3WAY on the dive frame " << dive_size.width
            << "x" << dive_size.height << ", disparities 0.." << server_elas.disp_max
            << ", 2 threads, and ELAS with the server's " << server_elas.threads << "\n"
            << std::flush;
  tables.side_by_side.push_back(TimeElas(left, right, dive_disparities, 2, runs));
  if (server_elas.threads != 2)
    tables.side_by_side.push_back(
        TimeElas(left, right, dive_disparities, server_elas.threads, runs));
  tables.side_by_side.push_back(TimeSgbm(left, right, dive_disparities, 2, runs));
  if (Interrupted()) return std::string("interrupted");

  const std::vector<cv::Size> sizes =
      options.quick ? std::vector<cv::Size>{{640, 480}}
                    : std::vector<cv::Size>{{640, 480}, {1280, 960}, {1920, 1440}};
  const std::vector<int> ranges =
      options.quick ? std::vector<int>{64, 128} : std::vector<int>{64, 128, 256};
  for (const cv::Size& size : sizes) {
    cv::Mat scaled_left, scaled_right;
    const int interpolation = size.width < dive_size.width ? cv::INTER_AREA : cv::INTER_LINEAR;
    cv::resize(left, scaled_left, size, 0, 0, interpolation);
    cv::resize(right, scaled_right, size, 0, 0, interpolation);
    const int cell_runs = RunsFor(size, options.runs);
    std::cout << "scaling: " << size.width << "x" << size.height << ", " << cell_runs
              << " runs per cell\n"
              << std::flush;
    for (int disparities : ranges) {
      for (int threads : {1, 2}) {
        tables.scaling.push_back(
            TimeElas(scaled_left, scaled_right, disparities, threads, cell_runs));
        if (Interrupted()) return std::string("interrupted");
      }
      tables.scaling.push_back(TimeSgbm(scaled_left, scaled_right, disparities, 2, cell_runs));
      if (Interrupted()) return std::string("interrupted");
    }
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// Output.

const char* Verdict(bool pass) { return pass ? "PASS" : "MISS"; }

std::string Fixed(double value, int decimals) {
  // A value that rounds to zero is printed "0.0", never "-0.0".
  if (std::fabs(value) < 0.5 * std::pow(10.0, -decimals)) value = 0;
  std::ostringstream text;
  text << std::fixed << std::setprecision(decimals) << value;
  return text.str();
}

// The cumulative distribution of each row's capture -> received latency, one colour per row.
void PlotLatency(const std::vector<const PipelineRow*>& rows, const fs::path& path) {
  const int width = 900, height = 520, left = 70, right = 20, top = 40, bottom = 60;
  cv::Mat plot(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double x_max = 200;
  for (const PipelineRow* row : rows)
    if (!row->latency_ms.empty())
      x_max = std::max(x_max, rovdepth::bench::Percentile(row->latency_ms, 99) * 1.1);
  x_max = std::ceil(x_max / 50) * 50;
  const auto to_x = [&](double ms) {
    return left + static_cast<int>(ms / x_max * (width - left - right));
  };
  const auto to_y = [&](double fraction) {
    return height - bottom - static_cast<int>(fraction * (height - top - bottom));
  };
  const cv::Scalar grey(200, 200, 200), black(0, 0, 0);
  for (double ms = 0; ms <= x_max + 1e-9; ms += 50) {
    cv::line(plot, {to_x(ms), to_y(0)}, {to_x(ms), to_y(1)}, grey);
    cv::putText(plot, Fixed(ms, 0), {to_x(ms) - 12, height - bottom + 20}, cv::FONT_HERSHEY_SIMPLEX,
                0.45, black);
  }
  for (double f = 0; f <= 1.0001; f += 0.25) {
    cv::line(plot, {to_x(0), to_y(f)}, {to_x(x_max), to_y(f)}, grey);
    cv::putText(plot, Fixed(f, 2), {left - 45, to_y(f) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black);
  }
  // The targets: p50 and p95.
  cv::line(plot, {to_x(kTargetP50Ms), to_y(0)}, {to_x(kTargetP50Ms), to_y(1)},
           cv::Scalar(0, 160, 0), 1, cv::LINE_AA);
  cv::line(plot, {to_x(kTargetP95Ms), to_y(0)}, {to_x(kTargetP95Ms), to_y(1)},
           cv::Scalar(0, 160, 0), 1, cv::LINE_AA);
  cv::putText(plot, "capture -> MJPEG part received [ms]", {width / 2 - 150, height - 15},
              cv::FONT_HERSHEY_SIMPLEX, 0.55, black);
  cv::putText(plot, "fraction of frames (green: target p50 100 ms, p95 130 ms)", {left, 25},
              cv::FONT_HERSHEY_SIMPLEX, 0.55, black);
  const cv::Scalar colours[] = {{200, 80, 0}, {0, 0, 220}, {0, 140, 255}, {120, 0, 120}};
  for (size_t r = 0; r < rows.size(); ++r) {
    std::vector<double> sorted = rows[r]->latency_ms;
    std::sort(sorted.begin(), sorted.end());
    std::vector<cv::Point> curve;
    for (size_t i = 0; i < sorted.size(); ++i)
      curve.emplace_back(to_x(std::min(sorted[i], x_max)),
                         to_y(static_cast<double>(i + 1) / static_cast<double>(sorted.size())));
    const cv::Scalar colour = colours[r % 4];
    if (curve.size() > 1) cv::polylines(plot, curve, false, colour, 2, cv::LINE_AA);
    // The legend bottom right, where a cumulative curve never goes.
    const int legend_y = height - bottom - 15 - 22 * static_cast<int>(rows.size() - 1 - r);
    cv::putText(plot, rows[r]->name, {width - 200, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.55,
                colour, 2);
  }
  cv::imwrite(path.string(), plot);
}

void PrintAndWrite(const Options& options, const std::vector<PipelineRow>& rows,
                   const MatcherTables& tables, std::ostream& csv) {
  csv << "table,case,metric,value,unit\n";
  const auto put = [&](const std::string& table, const std::string& name, const std::string& metric,
                       double value, const std::string& unit) {
    csv << table << "," << name << "," << metric << "," << value << "," << unit << "\n";
  };

  std::cout << "\npipeline: synthetic dive, source " << kSourceFps << " fps, "
            << Fixed(options.seconds, 0)
            << " s per row; client = MJPEG /stream/overlay.mjpg on loopback, server = "
               "/api/v1/status\n"
            << std::left << std::setw(22) << "row" << std::right << std::setw(9) << "fps"
            << std::setw(9) << "fps min" << std::setw(8) << "p50" << std::setw(8) << "p95"
            << std::setw(8) << "max" << std::setw(8) << "frames" << std::setw(9) << "srv fps"
            << std::setw(9) << "enc p50" << std::setw(9) << "enc p95" << std::setw(10)
            << "CPU/frame"
            << "\n";
  for (const PipelineRow& row : rows) {
    std::cout << std::left << std::setw(22) << row.name << std::right;
    if (!row.error.empty()) {
      std::cout << "  no figures: " << row.error << "\n";
      continue;
    }
    const double p50 = rovdepth::bench::Percentile(row.latency_ms, 50);
    const double p95 = rovdepth::bench::Percentile(row.latency_ms, 95);
    const double max = row.latency_ms.empty()
                           ? 0
                           : *std::max_element(row.latency_ms.begin(), row.latency_ms.end());
    std::cout << std::setw(9) << Fixed(row.client_fps, 2) << std::setw(9)
              << Fixed(row.client_fps_min, 2) << std::setw(8) << Fixed(p50, 1) << std::setw(8)
              << Fixed(p95, 1) << std::setw(8) << Fixed(max, 1) << std::setw(8)
              << row.latency_ms.size() << std::setw(9) << Fixed(row.server_fps, 2) << std::setw(9)
              << Fixed(row.server_p50_ms, 1) << std::setw(9) << Fixed(row.server_p95_ms, 1)
              << std::setw(10) << Fixed(row.cpu_ms_per_frame_total, 1) << "\n";
    std::cout << "    stage ms (status, median of samples):";
    for (const auto& [stage, ms] : row.stage_ms) std::cout << " " << stage << " " << Fixed(ms, 1);
    std::cout << "\n    CPU ms per frame by server thread:";
    for (const auto& [thread, ms] : row.cpu_ms_per_frame)
      if (ms >= 0.05) std::cout << " " << thread << " " << Fixed(ms, 1);
    std::cout << "\n";
    if (row.cloud)
      std::cout << "    point cloud: " << Fixed(row.cloud_messages_per_s, 2)
                << " messages/s, capture -> received p50 " << Fixed(row.cloud_p50_ms, 1) << " ms\n";
    if (row.repeats_per_s > 0.01)
      std::cout << "    parts re-sending a frame already shown: " << Fixed(row.repeats_per_s, 2)
                << " /s per viewer\n";
    if (row.server_viewers != row.viewers)
      std::cout << "    the status counted " << row.server_viewers << " overlay viewers\n";
    const std::string table = "pipeline";
    put(table, row.name, "viewers", row.viewers, "clients");
    put(table, row.name, "client_fps_mean", row.client_fps, "frames/s");
    put(table, row.name, "client_fps_min", row.client_fps_min, "frames/s");
    put(table, row.name, "latency_p50", p50, "ms");
    put(table, row.name, "latency_p95", p95, "ms");
    put(table, row.name, "latency_max", max, "ms");
    put(table, row.name, "frames_received", static_cast<double>(row.latency_ms.size()), "parts");
    put(table, row.name, "server_fps", row.server_fps, "frames/s");
    put(table, row.name, "server_latency_p50", row.server_p50_ms, "ms");
    put(table, row.name, "server_latency_p95", row.server_p95_ms, "ms");
    put(table, row.name, "server_cpu_per_frame", row.cpu_ms_per_frame_total, "ms");
    for (const auto& [stage, ms] : row.stage_ms) put(table, row.name, "stage_" + stage, ms, "ms");
    for (const auto& [thread, ms] : row.cpu_ms_per_frame)
      put(table, row.name, "cpu_thread_" + thread, ms, "ms");
    if (row.cloud) {
      put(table, row.name, "cloud_messages", row.cloud_messages_per_s, "messages/s");
      put(table, row.name, "cloud_latency_p50", row.cloud_p50_ms, "ms");
    }
  }

  const auto print_cell = [&](const std::string& table, const MatcherCell& cell) {
    const std::string name = cell.matcher + "_" + std::to_string(cell.size.width) + "x" +
                             std::to_string(cell.size.height) + "_d" +
                             std::to_string(cell.disparities) + "_" + std::to_string(cell.threads) +
                             "t";
    std::cout << std::left << std::setw(12) << cell.matcher << std::right << std::setw(11)
              << (std::to_string(cell.size.width) + "x" + std::to_string(cell.size.height))
              << std::setw(7) << cell.disparities << std::setw(8) << cell.threads << std::setw(10)
              << Fixed(cell.times.median_ms, 1) << std::setw(10) << Fixed(cell.times.min_ms, 1)
              << std::setw(10) << Fixed(cell.times.max_ms, 1) << std::setw(6)
              << cell.times.ms.size();
    put(table, name, "median", cell.times.median_ms, "ms");
    put(table, name, "min", cell.times.min_ms, "ms");
    put(table, name, "runs", static_cast<double>(cell.times.ms.size()), "runs");
  };
  const auto header = [] {
    std::cout << std::left << std::setw(12) << "matcher" << std::right << std::setw(11) << "size"
              << std::setw(7) << "disp" << std::setw(8) << "threads" << std::setw(10) << "median"
              << std::setw(10) << "min" << std::setw(10) << "max" << std::setw(6) << "runs";
  };
  if (!tables.side_by_side.empty()) {
    std::cout << "\nmatching alone, the same dive frame (ms per frame)\n";
    header();
    std::cout << std::setw(10) << "ELAS/SGBM"
              << "\n";
    const double sgbm_ms = tables.side_by_side.back().times.median_ms;
    for (const MatcherCell& cell : tables.side_by_side) {
      print_cell("side_by_side", cell);
      if (cell.matcher == "elas" && sgbm_ms > 0) {
        std::cout << std::setw(10) << Fixed(cell.times.median_ms / sgbm_ms, 2);
        put("side_by_side", "elas_" + std::to_string(cell.threads) + "t_over_sgbm_2t", "ratio",
            cell.times.median_ms / sgbm_ms, "");
      }
      std::cout << "\n";
    }
  }
  if (!tables.scaling.empty()) {
    std::cout << "\nscaling: the dive frame resized (ms per frame)\n";
    header();
    std::cout << "\n";
    for (const MatcherCell& cell : tables.scaling) {
      print_cell("scaling", cell);
      std::cout << "\n";
    }
  }

  // The targets, against the rows they are stated for.
  const auto find = [&](const std::string& name) -> const PipelineRow* {
    for (const PipelineRow& row : rows)
      if (row.name == name && row.error.empty()) return &row;
    return nullptr;
  };
  const PipelineRow* one = find("1 viewer");
  const PipelineRow* with_cloud = find("1 viewer + cloud");
  const PipelineRow* many = find(std::to_string(options.viewers) + " viewers");
  std::cout << "\ntargets (issue 12)\n";
  const auto target = [&](const std::string& what, const PipelineRow* row, double value, bool pass,
                          const std::string& bound) {
    std::cout << "  " << std::left << std::setw(46) << what << std::right;
    if (row == nullptr) {
      std::cout << "   no figure\n";
      return;
    }
    std::cout << std::setw(9) << Fixed(value, 1) << "  " << std::left << std::setw(10) << bound
              << std::right << Verdict(pass) << "\n";
    csv << "targets,\"" << what << "\"," << Verdict(pass) << "," << value << "," << bound << "\n";
  };
  if (one) {
    const double p50 = rovdepth::bench::Percentile(one->latency_ms, 50);
    const double p95 = rovdepth::bench::Percentile(one->latency_ms, 95);
    target("fps, 1 viewer", one, one->client_fps, one->client_fps >= kTargetFps, ">= 15");
    target("capture -> received p50 ms, 1 viewer", one, p50, p50 <= kTargetP50Ms, "<= 100");
    target("capture -> received p95 ms, 1 viewer", one, p95, p95 <= kTargetP95Ms, "<= 130");
  } else {
    target("1 viewer", nullptr, 0, false, "");
  }
  if (with_cloud) {
    target("fps, 1 viewer + point cloud", with_cloud, with_cloud->client_fps,
           with_cloud->client_fps >= kTargetFps, ">= 15");
  } else {
    target("fps, 1 viewer + point cloud", nullptr, 0, false, "");
  }
  if (many && one && one->client_fps > 0) {
    // Rounded to 0.1 % so that equal rates read 0, not a rounding residue.
    const double loss = std::round(1000 * (1 - many->client_fps / one->client_fps)) / 1000 + 0.0;
    target("fps lost with " + std::to_string(options.viewers) + " viewers, %", many, 100 * loss,
           loss <= kTargetViewerFpsLoss, "<= 5");
    const double p50 = rovdepth::bench::Percentile(many->latency_ms, 50);
    const double p95 = rovdepth::bench::Percentile(many->latency_ms, 95);
    target("capture -> received p50 ms, " + std::to_string(options.viewers) + " viewers", many, p50,
           p50 <= kTargetP50Ms, "<= 100");
    target("capture -> received p95 ms, " + std::to_string(options.viewers) + " viewers", many, p95,
           p95 <= kTargetP95Ms, "<= 130");
  } else {
    target("fps lost with " + std::to_string(options.viewers) + " viewers", nullptr, 0, false, "");
  }
}

// The generous bounds the exit status holds; the reasons a row is not sane.
std::vector<std::string> SanityProblems(const std::vector<PipelineRow>& rows) {
  std::vector<std::string> problems;
  for (const PipelineRow& row : rows) {
    if (!row.error.empty()) {
      problems.push_back(row.name + ": " + row.error);
      continue;
    }
    if (row.latency_ms.empty()) problems.push_back(row.name + ": no frames received");
    if (!(row.client_fps_min > kSaneMinFps))
      problems.push_back(row.name + ": a viewer got " + Fixed(row.client_fps_min, 2) + " fps");
    const double p50 = rovdepth::bench::Percentile(row.latency_ms, 50);
    if (!(p50 < kSaneMaxP50Ms)) problems.push_back(row.name + ": p50 " + Fixed(p50, 0) + " ms");
    if (row.cloud && row.cloud_messages_per_s <= 0)
      problems.push_back(row.name + ": no point cloud received");
  }
  return problems;
}

int Run(int argc, char** argv) {
  Options options;
  if (auto exit_code = ParseArguments(argc, argv, options)) return *exit_code;
  struct sigaction action {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  const fs::path out_dir = options.out_dir;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    std::cerr << "rovdepth-pipeline-bench: cannot create " << out_dir.string() << ": "
              << ec.message() << "\n";
    return 1;
  }

  // The config first (a wrong one is refused before minutes of matching): the server's source
  // raised to 30 fps; its state goes to a fresh folder of ours (so that parameter changes saved
  // elsewhere do not leak in).
  std::string why;
  const std::optional<Json> config = RaisedConfig(options.config, kSourceFps, why);
  if (!config) {
    std::cerr << "rovdepth-pipeline-bench: " << why << "\n";
    return 1;
  }

  MatcherTables tables;
  if (!options.skip_matchers) {
    if (auto failed = TimeMatchers(options, ServerElasOf(*config), tables)) {
      std::cerr << "rovdepth-pipeline-bench: matcher tables: " << *failed << "\n";
      if (Interrupted()) return 130;
    }
  }
  const fs::path config_path = out_dir / "pipeline_bench_config.json";
  const fs::path state_dir = out_dir / "pipeline_server_state";
  fs::remove_all(state_dir, ec);
  std::ofstream(config_path) << config->dump(2) << "\n";
  ServerProcess server;
  if (auto failed = server.Start({options.server, "--config", config_path.string(), "--port", "0",
                                  "--bind", "127.0.0.1", "--state-dir", state_dir.string()},
                                 out_dir / "pipeline_server.log")) {
    std::cerr << "rovdepth-pipeline-bench: cannot start " << options.server << ": " << *failed
              << "\n";
    return 1;
  }
  const auto started = SteadyClock::now();
  const auto port_or_error = server.WaitForPort(std::chrono::seconds(30));
  if (const std::string* failed = std::get_if<std::string>(&port_or_error)) {
    std::cerr << "rovdepth-pipeline-bench: " << *failed << "\n";
    return Interrupted() ? 130 : 1;
  }
  const int port = std::get<int>(port_or_error);
  std::cout << "\nrovdepth pid " << server.pid() << " serving on 127.0.0.1:" << port << " after "
            << Fixed(SecondsSince(started), 1) << " s; warming up with one viewer for "
            << Fixed(options.warmup_seconds, 0) << " s\n"
            << std::flush;
  {
    // The first frames (first-touch allocations, the matcher's pool) are not the steady state.
    std::vector<std::unique_ptr<StreamClient>> warm;
    warm.push_back(std::make_unique<MjpegClient>(port, "/stream/overlay.mjpg"));
    const auto end =
        SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(
                                 std::chrono::duration<double>(options.warmup_seconds));
    ServeClients(warm, end, end);
  }

  std::vector<PipelineRow> rows;
  struct RowPlan {
    std::string name;
    int viewers;
    bool cloud;
  };
  for (const RowPlan& plan :
       {RowPlan{"1 viewer", 1, false}, RowPlan{"1 viewer + cloud", 1, true},
        RowPlan{std::to_string(options.viewers) + " viewers", options.viewers, false}}) {
    if (Interrupted()) break;
    std::cout << "row: " << plan.name << "\n" << std::flush;
    rows.push_back(
        RunRow(plan.name, port, server.pid(), plan.viewers, plan.cloud, options.seconds));
    // The server notices closed clients on its next write: give it a moment between rows.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  const ServerExit exit = server.Stop(std::chrono::seconds(5));
  if (Interrupted()) {
    std::cerr << "rovdepth-pipeline-bench: interrupted; rovdepth " << exit.what << "\n";
    return 130;
  }

  const fs::path csv_path = out_dir / "pipeline_bench.csv";
  std::ofstream csv(csv_path);
  PrintAndWrite(options, rows, tables, csv);
  std::vector<const PipelineRow*> plotted;
  for (const PipelineRow& row : rows)
    if (row.error.empty() && !row.cloud) plotted.push_back(&row);
  const fs::path plot_path = out_dir / "pipeline_latency.png";
  PlotLatency(plotted, plot_path);
  std::cout << "\nrovdepth stopped: " << exit.what << "\nwrote " << csv_path.string() << " and "
            << plot_path.string() << "\n";

  std::vector<std::string> problems = SanityProblems(rows);
  if (!exit.clean) problems.push_back("rovdepth did not stop cleanly: " + exit.what);
  for (const std::string& problem : problems)
    std::cerr << "rovdepth-pipeline-bench: not sane: " << problem << "\n";
  return problems.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  // Unwinding runs ServerProcess's destructor, which stops and reaps the server.
  try {
    return Run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "rovdepth-pipeline-bench: " << error.what() << "\n";
    return 1;
  }
}
