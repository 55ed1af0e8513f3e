// The overlay MJPEG stream and the snapshots, with frames the TestBackend really encodes.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <map>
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

TEST_F(ServerTest, NothingIsEncodedWithoutViewers) {
  StartServer();
  for (int i = 0; i < 5; ++i) backend_.Publish();
  EXPECT_EQ(backend_.encodes(), 0);
  {
    auto stream = OpenStream(port());
    ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 1; }));
    backend_.Publish();
    ASSERT_TRUE(stream->ReadPart());
  }
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 0; }));
  const int encodes = backend_.encodes();
  for (int i = 0; i < 5; ++i) backend_.Publish();
  EXPECT_EQ(backend_.encodes(), encodes);
}

TEST_F(ServerTest, TwoViewersShareOneEncodePerFrame) {
  StartServer();
  auto first = OpenStream(port());
  auto second = OpenStream(port());
  ASSERT_TRUE(first && second);
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 2; }));
  constexpr int kFrames = 8;
  std::map<uint64_t, std::string> seen_by_first, seen_by_second;
  std::thread reader([&] {
    while (seen_by_second.empty() || seen_by_second.rbegin()->first < kFrames) {
      const auto part = second->ReadPart();
      if (!part) return;
      seen_by_second[SequenceOf(*part)] = part->payload;
    }
  });
  for (int frame = 1; frame <= kFrames; ++frame) {
    backend_.Publish();
    // Wait until the first viewer has it, so that frames are not skipped (both read fast).
    while (seen_by_first.empty() || seen_by_first.rbegin()->first < static_cast<uint64_t>(frame)) {
      const auto part = first->ReadPart();
      ASSERT_TRUE(part);
      seen_by_first[SequenceOf(*part)] = part->payload;
    }
  }
  reader.join();
  EXPECT_EQ(backend_.encodes(), kFrames);
  int common = 0;
  for (const auto& [sequence, payload] : seen_by_first) {
    auto it = seen_by_second.find(sequence);
    if (it == seen_by_second.end()) continue;
    ++common;
    EXPECT_EQ(it->second, payload) << "frame " << sequence;
  }
  EXPECT_GE(common, kFrames / 2);
  EXPECT_EQ(seen_by_first.size(), static_cast<size_t>(kFrames));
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
  backend_.RequestSnapshot();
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
