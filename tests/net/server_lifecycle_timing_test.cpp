// Prompt shutdown of the server, in wall-clock time (label "timing": run alone, see
// rovdepth_test() in the top CMakeLists.txt).

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "net/http_client.h"
#include "net/server_fixture.h"

namespace rovdepth::net::testing {
namespace {

using std::chrono::milliseconds;

TEST_F(ServerTest, RunReturnsPromptlyAfterRequestStop) {
  StartServer();
  // With a viewer connected and a keep-alive connection open.
  HttpConnection viewer(port());
  ASSERT_TRUE(viewer.Send("GET /stream/overlay.mjpg HTTP/1.1\r\nHost: x\r\n\r\n"));
  ASSERT_TRUE(viewer.ReadHead());
  HttpConnection idle(port());
  ASSERT_TRUE(idle.Send("GET /api/v1/status HTTP/1.1\r\nHost: x\r\n\r\n"));
  ASSERT_TRUE(idle.ReadResponse());
  ASSERT_TRUE(WaitFor([&] { return backend_.viewers() == 1; }));

  const auto start = std::chrono::steady_clock::now();
  server_->RequestStop();
  thread_.join();
  const auto took = std::chrono::steady_clock::now() - start;
  EXPECT_LT(took, milliseconds(100));
  server_.reset();  // closes the connections
  EXPECT_EQ(backend_.viewers(), 0);
  EXPECT_TRUE(viewer.ClosedByServer());
}

TEST_F(ServerTest, RequestStopBeforeRunMakesRunReturnAtOnce) {
  HttpServer server(options_, backend_);
  ASSERT_FALSE(server.Start());
  server.RequestStop();
  const auto start = std::chrono::steady_clock::now();
  server.Run();
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(100));
}

}  // namespace
}  // namespace rovdepth::net::testing
