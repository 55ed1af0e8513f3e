// The overlay MJPEG stream and the snapshots, with frames the TestBackend really encodes.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "net/http_client.h"
#include "net/server_fixture.h"

namespace rovdepth::net::testing {
namespace {

using std::chrono::milliseconds;

// Publishes a frame every `period` in its own thread until destroyed.
class Publisher {
 public:
  Publisher(TestBackend& backend, milliseconds period, bool noise = false)
      : thread_([this, &backend, period, noise] {
          while (!stop_.load()) {
            backend.Publish(noise);
            std::this_thread::sleep_for(period);
          }
        }) {}
  ~Publisher() {
    stop_.store(true);
    thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Opens the stream and checks the response head.
std::unique_ptr<HttpConnection> OpenStream(int port, int receive_buffer_bytes = 0) {
  auto connection = std::make_unique<HttpConnection>(port, receive_buffer_bytes);
  EXPECT_TRUE(connection->Send("GET /stream/overlay.mjpg HTTP/1.1\r\nHost: x\r\n\r\n"));
  const auto head = connection->ReadHead();
  EXPECT_TRUE(head);
  if (!head) return nullptr;
  EXPECT_EQ(head->status, 200);
  EXPECT_EQ(head->Header("content-type"), "multipart/x-mixed-replace;boundary=rovdepthframe");
  EXPECT_EQ(head->Header("content-length"), "");
  return connection;
}

uint64_t SequenceOf(const MultipartPart& part) {
  return std::strtoull(part.Header("x-frame-sequence").c_str(), nullptr, 10);
}

TEST_F(ServerTest, MjpegPartsAreDecodableJpegsWithIncreasingTimestamps) {
  StartServer();
  auto stream = OpenStream(port());
  ASSERT_TRUE(stream);
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 1; }));
  Publisher publisher(backend_, milliseconds(15));
  double previous_timestamp = 0;
  uint64_t previous_sequence = 0;
  for (int i = 0; i < 5; ++i) {
    SCOPED_TRACE(i);
    const auto part = stream->ReadPart();
    ASSERT_TRUE(part);
    EXPECT_EQ(part->Header("content-type"), "image/jpeg");
    EXPECT_EQ(part->Header("content-length"), std::to_string(part->payload.size()));
    const std::string timestamp = part->Header("x-timestamp");
    ASSERT_FALSE(timestamp.empty());
    // Seconds with 6 decimals, close to now.
    ASSERT_EQ(timestamp.size() - timestamp.find('.'), 7u) << timestamp;
    const double seconds = std::strtod(timestamp.c_str(), nullptr);
    EXPECT_NEAR(seconds, static_cast<double>(UnixMicrosecondsNow()) * 1e-6, 5.0);
    EXPECT_GT(seconds, previous_timestamp);
    EXPECT_GT(SequenceOf(*part), previous_sequence);
    previous_timestamp = seconds;
    previous_sequence = SequenceOf(*part);
    const std::vector<uint8_t> bytes(part->payload.begin(), part->payload.end());
    const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
    ASSERT_FALSE(image.empty());
    EXPECT_EQ(image.cols, kWidth);
    EXPECT_EQ(image.rows, kHeight);
  }
}

// The backend encodes only for viewers because the server tells it how many there are: one call
// per stream that opens or closes, with the new count, and none for requests that are not a
// stream (status, a static file, HEAD of the stream).
TEST_F(ServerTest, TellsTheBackendHowManyViewersThereAreAsTheyComeAndGo) {
  StartServer();
  EXPECT_EQ(Get(port(), "/api/v1/status")->status, 200);
  EXPECT_EQ(Request(port(), "HEAD", "/stream/overlay.mjpg")->status, 200);
  EXPECT_EQ(Get(port(), "/index.html")->status, 200);
  EXPECT_EQ(backend_.viewer_calls(), std::vector<int>{});

  auto first = OpenStream(port());
  ASSERT_TRUE(first);
  ASSERT_TRUE(WaitFor([&] { return backend_.viewer_calls().size() == 1; }));
  auto second = OpenStream(port());
  ASSERT_TRUE(second);
  ASSERT_TRUE(WaitFor([&] { return backend_.viewer_calls().size() == 2; }));
  EXPECT_EQ(backend_.viewer_calls(), (std::vector<int>{1, 2}));
  // Both get the frame the backend made for them.
  backend_.Publish();
  ASSERT_TRUE(first->ReadPart());
  ASSERT_TRUE(second->ReadPart());

  first.reset();  // the viewer goes away
  ASSERT_TRUE(WaitFor([&] { return backend_.viewer_calls().size() == 3; }));
  EXPECT_EQ(backend_.viewer_calls(), (std::vector<int>{1, 2, 1}));
  second.reset();
  ASSERT_TRUE(WaitFor([&] { return backend_.viewer_calls().size() == 4; }));
  EXPECT_EQ(backend_.viewer_calls(), (std::vector<int>{1, 2, 1, 0}));
  // Nothing else follows while nobody watches.
  for (int i = 0; i < 3; ++i) backend_.Publish();
  EXPECT_EQ(Get(port(), "/api/v1/status")->status, 200);
  EXPECT_EQ(backend_.viewer_calls(), (std::vector<int>{1, 2, 1, 0}));
}

// Reads `count` parts in a thread (fewer if the stream ends or stalls for the read timeout).
class PartCollector {
 public:
  PartCollector(HttpConnection& connection, size_t count)
      : thread_([this, &connection, count] {
          for (size_t i = 0; i < count; ++i) {
            auto part = connection.ReadPart();
            if (!part) return;
            std::lock_guard lock(mutex_);
            parts_.push_back(std::move(*part));
          }
        }) {}
  ~PartCollector() { thread_.join(); }
  std::vector<MultipartPart> parts() {
    std::lock_guard lock(mutex_);
    return parts_;
  }
  size_t count() {
    std::lock_guard lock(mutex_);
    return parts_.size();
  }

 private:
  std::mutex mutex_;
  std::vector<MultipartPart> parts_;
  std::thread thread_;
};

// The server sends the backend's own bytes, each frame once to each viewer: not a re-encode,
// not a copy of an older frame, not twice for extra wake-ups without a new frame.
TEST_F(ServerTest, EveryViewerGetsEachFrameOnceAsTheBackendsBytes) {
  StartServer();
  auto first = OpenStream(port());
  auto second = OpenStream(port());
  ASSERT_TRUE(first && second);
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 2; }));
  // Frame kFrames + 1 comes last: a duplicate of an earlier frame, sent at any time before it,
  // would take its place among the parts read.
  constexpr size_t kFrames = 8, kParts = kFrames + 1;
  std::vector<MultipartPart> received[2];
  {
    PartCollector first_parts(*first, kParts), second_parts(*second, kParts);
    for (size_t frame = 1; frame <= kParts; ++frame) {
      backend_.Publish();
      // Wake-ups without a new frame (a banner refresh, a spurious wake) send nothing new.
      if (frame < kParts)
        for (int i = 0; i < 3; ++i) backend_.Wake();
      // Both read fast: wait until both have this frame before making the next, so none is
      // skipped.
      ASSERT_TRUE(WaitFor([&] {
        return first_parts.count() >= frame && second_parts.count() >= frame;
      })) << "frame "
          << frame;
      if (frame < kParts) std::this_thread::sleep_for(milliseconds(10));  // time for a duplicate
    }
    received[0] = first_parts.parts();
    received[1] = second_parts.parts();
  }
  for (const std::vector<MultipartPart>& parts : received) {
    ASSERT_EQ(parts.size(), kParts);
    for (size_t i = 0; i < parts.size(); ++i) {
      SCOPED_TRACE(::testing::Message() << "part " << i);
      EXPECT_EQ(SequenceOf(parts[i]), i + 1);
      const auto published = backend_.PublishedOverlay(i + 1);
      ASSERT_NE(published, nullptr);
      EXPECT_TRUE(parts[i].payload == std::string(published->bytes.begin(), published->bytes.end()))
          << "the part is not the backend's JPEG of that frame";
      char stamp[32];
      std::snprintf(stamp, sizeof stamp, "%lld.%06lld",
                    static_cast<long long>(published->capture_unix_us / 1000000),
                    static_cast<long long>(published->capture_unix_us % 1000000));
      EXPECT_EQ(parts[i].Header("x-timestamp"), stamp);
    }
  }
}

TEST_F(ServerTest, SlowViewerGetsFewerFresherFramesAndDoesNotSlowTheFastOne) {
  StartServer();
  auto fast = OpenStream(port());
  auto slow = OpenStream(port(), /*receive_buffer_bytes=*/4096);
  ASSERT_TRUE(fast && slow);
  slow->Throttle(4096, milliseconds(4));  // ~1 MB/s at most
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 2; }));

  std::atomic<bool> stop{false};
  std::vector<uint64_t> fast_sequences;
  std::vector<std::pair<uint64_t, uint64_t>> slow_parts;  // (sequence, newest published then)
  std::thread fast_reader([&] {
    while (!stop.load()) {
      const auto part = fast->ReadPart();
      if (!part) return;
      fast_sequences.push_back(SequenceOf(*part));
    }
  });
  std::thread slow_reader([&] {
    while (!stop.load()) {
      const auto part = slow->ReadPart();
      if (!part) return;
      slow_parts.emplace_back(SequenceOf(*part), backend_.sequence());
    }
  });
  const uint64_t first_sequence = backend_.sequence() + 1;
  {
    // Noise frames of 320x240 are ~150 kB: the slow viewer needs ~0.15 s for each.
    Publisher publisher(backend_, milliseconds(20), /*noise=*/true);
    std::this_thread::sleep_for(milliseconds(2500));
  }
  const uint64_t published = backend_.sequence() - first_sequence + 1;
  std::this_thread::sleep_for(milliseconds(300));
  stop.store(true);
  fast_reader.join();
  slow_reader.join();

  ASSERT_GE(published, 40u);
  // The fast viewer sees (nearly) every frame although the slow one lags.
  EXPECT_GE(fast_sequences.size(), published * 8 / 10)
      << fast_sequences.size() << " of " << published;
  ASSERT_GE(slow_parts.size(), 3u);
  EXPECT_LT(slow_parts.size(), fast_sequences.size() / 2);
  // The slow one skips frames (latest wins) instead of falling behind: its lag stays small.
  int jumps = 0;
  for (size_t i = 1; i < slow_parts.size(); ++i) {
    EXPECT_GT(slow_parts[i].first, slow_parts[i - 1].first);
    if (slow_parts[i].first > slow_parts[i - 1].first + 1) ++jumps;
  }
  EXPECT_GE(jumps, 2);
  const auto& [last_sequence, newest_then] = slow_parts.back();
  EXPECT_LE(newest_then - last_sequence, 25u) << "the slow viewer got frame " << last_sequence
                                              << " when " << newest_then << " was the newest";
}

TEST_F(ServerTest, OverlaySnapshotWaitsForAFreshFrame) {
  StartServer();
  // An old frame exists, made while someone watched.
  {
    auto stream = OpenStream(port());
    ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 1; }));
    backend_.Publish();
    ASSERT_TRUE(stream->ReadPart());
  }
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 0; }));
  const uint64_t old_sequence = backend_.sequence();
  std::optional<HttpResponse> response;
  std::thread client([&] { response = Get(port(), "/api/v1/snapshot/overlay.jpg"); });
  ASSERT_TRUE(WaitFor([&] { return backend_.snapshot_wanted(); }));
  backend_.Publish();
  client.join();
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200);
  EXPECT_EQ(response->Header("content-type"), "image/jpeg");
  EXPECT_EQ(response->Header("cache-control"), "no-store");
  EXPECT_EQ(response->Header("access-control-allow-origin"), "*");
  EXPECT_FALSE(response->Header("x-timestamp").empty());
  EXPECT_GT(std::strtoull(response->Header("x-frame-sequence").c_str(), nullptr, 10), old_sequence);
  const std::vector<uint8_t> bytes(response->body.begin(), response->body.end());
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  EXPECT_EQ(image.size(), cv::Size(kWidth, kHeight));
}

TEST_F(ServerTest, DistanceSnapshotIsA16BitPngInMillimetres) {
  StartServer();
  Publisher publisher(backend_, milliseconds(20));
  const auto response = Get(port(), "/api/v1/snapshot/distance.png");
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200);
  EXPECT_EQ(response->Header("content-type"), "image/png");
  EXPECT_EQ(response->Header("cache-control"), "no-store");
  EXPECT_FALSE(response->Header("x-timestamp").empty());
  const std::vector<uint8_t> bytes(response->body.begin(), response->body.end());
  const cv::Mat distance = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(distance.empty());
  EXPECT_EQ(distance.type(), CV_16UC1);
  EXPECT_EQ(distance.size(), cv::Size(kWidth, kHeight));
  EXPECT_EQ(distance.at<uint16_t>(0, 0), 0);  // no data
  EXPECT_EQ(distance.at<uint16_t>(0, kWidth - 1), 100 + kWidth - 1);
  EXPECT_GE(backend_.snapshot_requests(), 1);
}

TEST_F(ServerTest, SnapshotBeforeAnyFrameIs503AfterTheTimeout) {
  options_.snapshot_timeout_ms = 150;
  StartServer();
  const auto start = std::chrono::steady_clock::now();
  const auto response = Get(port(), "/api/v1/snapshot/overlay.jpg");
  const auto waited = std::chrono::steady_clock::now() - start;
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 503);
  EXPECT_EQ(nlohmann::json::parse(response->body)["error"]["code"], "no_frame");
  EXPECT_GE(waited, milliseconds(140));
  EXPECT_LT(waited, milliseconds(2000));
}

TEST_F(ServerTest, SnapshotFallsBackToTheLatestFrameWhenNoNewOneComes) {
  options_.snapshot_timeout_ms = 100;
  StartServer();
  backend_.RequestSnapshot(SnapshotKind::kOverlay);
  backend_.Publish();  // frame 1, encoded for that request
  const auto response = Get(port(), "/api/v1/snapshot/overlay.jpg");
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200);
  EXPECT_EQ(response->Header("x-frame-sequence"), "1");
}

TEST_F(ServerTest, ViewerThatSendsMoreIsDropped) {
  StartServer();
  auto stream = OpenStream(port());
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 1; }));
  // lws would not read this while the stream is open; the server ends the stream instead.
  ASSERT_TRUE(stream->Send("GET /api/v1/status HTTP/1.1\r\nHost: x\r\n\r\n"));
  EXPECT_TRUE(WaitFor([&] { return backend_.viewers() == 0; }, milliseconds(2000)));
  EXPECT_TRUE(stream->ClosedByServer());
}

TEST_F(ServerTest, ClosingAViewerMidPartIsHarmless) {
  StartServer();
  {
    auto stream = OpenStream(port(), 4096);
    ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 1; }));
    backend_.Publish(/*noise=*/true);
    std::this_thread::sleep_for(milliseconds(20));
  }  // gone with most of the part unsent
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 0; }));
  EXPECT_EQ(Get(port(), "/api/v1/status")->status, 200);
}

}  // namespace
}  // namespace rovdepth::net::testing
