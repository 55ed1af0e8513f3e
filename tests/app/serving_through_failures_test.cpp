// The whole server side with a matcher that throws: the real HTTP server on loopback keeps
// answering, /api/v1/status counts and names the failure, and the overlay a client fetches
// carries the banner. Then the matcher recovers and frames flow again.

#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/pipeline_backend.h"
#include "net/http_client.h"
#include "net/http_server.h"
#include "pipeline/pipeline_harness.h"

namespace rovdepth::app {
namespace {
using namespace std::chrono_literals;
using nlohmann::json;

json StatusOf(int port) {
  const auto response = net::testing::Get(port, "/api/v1/status");
  if (!response || response->status != 200) return json();
  return json::parse(response->body, nullptr, false);
}

// Polls the status until `condition` holds or 20 s pass; returns the last document.
template <typename Condition>
json WaitForStatus(int port, Condition condition) {
  const auto end = std::chrono::steady_clock::now() + 20s;
  json status = StatusOf(port);
  while (!(status.is_object() && condition(status)) && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(50ms);
    status = StatusOf(port);
  }
  return status;
}

TEST(ServingThroughFailures, StatusAndOverlayReportAFailingMatcherAndTheServerGoesOn) {
  pipeline::testing::Harness rig;
  PipelineBackend backend(rig.pipeline);
  net::ServerOptions options;
  options.port = 0;
  net::HttpServer server(options, backend);
  ASSERT_EQ(server.Start(), std::nullopt);
  std::thread serving([&] { server.Run(); });
  // However the test ends (a failed ASSERT returns early), the threads are stopped and joined.
  struct StopAll {
    pipeline::Pipeline& pipeline;
    net::HttpServer& server;
    std::thread& serving;
    ~StopAll() {
      pipeline.Stop();
      server.RequestStop();
      if (serving.joinable()) serving.join();
    }
  } stop_all{rig.pipeline, server, serving};
  rig.pipeline.Start();
  const int port = server.port();

  json status = WaitForStatus(port, [](const json& s) { return s["frame"]["sequence"] >= 3; });
  ASSERT_GE(status["frame"]["sequence"].get<int>(), 3) << status.dump();
  EXPECT_EQ(status["errors"]["match"], 0);
  EXPECT_EQ(status["stage_failures"], json::array());

  rig.matcher->fail = true;
  status = WaitForStatus(port, [](const json& s) { return s["errors"]["match"] >= 3; });
  ASSERT_GE(status["errors"]["match"].get<int>(), 3) << status.dump();
  ASSERT_EQ(status["stage_failures"].size(), 1u) << status.dump();
  const json& failure = status["stage_failures"][0];
  EXPECT_EQ(failure["stage"], "match");
  EXPECT_TRUE(failure["state"] == "failing" || failure["state"] == "down") << failure.dump();
  EXPECT_NE(failure["last_error"].get<std::string>().find("matcher broke (test)"),
            std::string::npos);

  // A client that asks for the overlay now sees the banner.
  const auto snapshot = net::testing::Get(port, "/api/v1/snapshot/overlay.jpg");
  ASSERT_TRUE(snapshot.has_value());
  ASSERT_EQ(snapshot->status, 200);
  const std::vector<uint8_t> bytes(snapshot->body.begin(), snapshot->body.end());
  EXPECT_TRUE(pipeline::testing::HasRedBanner(cv::imdecode(bytes, cv::IMREAD_COLOR)))
      << "no banner on the overlay of a failing matcher";

  rig.matcher->fail = false;
  const int frozen_at = status["frame"]["sequence"];
  status = WaitForStatus(port, [&](const json& s) {
    return s["frame"]["sequence"] >= frozen_at + 3 && s["stage_failures"].size() == 1 &&
           s["stage_failures"][0]["state"] == "recovered";
  });
  EXPECT_GE(status["frame"]["sequence"].get<int>(), frozen_at + 3) << status.dump();
  ASSERT_EQ(status["stage_failures"].size(), 1u) << status.dump();
  EXPECT_EQ(status["stage_failures"][0]["state"], "recovered") << status.dump();
}

}  // namespace
}  // namespace rovdepth::app
