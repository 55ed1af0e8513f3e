// Starting, stopping and refusing to start: options, taken ports, prompt shutdown.

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "net/http_client.h"
#include "net/server_fixture.h"

namespace rovdepth::net::testing {
namespace {

TEST_F(ServerTest, PortZeroGivesARealPortThatAnswers) {
  StartServer();
  EXPECT_GT(port(), 1024);
  EXPECT_EQ(Get(port(), "/api/v1/status")->status, 200);
}

TEST_F(ServerTest, TakenPortGivesAClearError) {
  StartServer();
  ServerOptions second = options_;
  second.port = port();
  HttpServer other(second, backend_);
  const auto error = other.Start();
  ASSERT_TRUE(error.has_value());
  EXPECT_NE(error->find("127.0.0.1:" + std::to_string(port())), std::string::npos) << *error;
  EXPECT_NE(error->find("in use"), std::string::npos) << *error;
  EXPECT_EQ(other.port(), 0);
  other.Run();  // returns at once: it never started
  // The first server is unharmed.
  EXPECT_EQ(Get(port(), "/api/v1/status")->status, 200);
}

TEST_F(ServerTest, AddressNotOnThisMachineGivesAClearError) {
  options_.bind_address = "192.0.2.1";  // TEST-NET-1: never local; bind only, no traffic
  HttpServer server(options_, backend_);
  const auto error = server.Start();
  ASSERT_TRUE(error.has_value());
  EXPECT_NE(error->find("192.0.2.1"), std::string::npos) << *error;
}

TEST_F(ServerTest, BadOptionsAreRefusedByStart) {
  options_.web_root = base_ / "missing";
  HttpServer server(options_, backend_);
  const auto error = server.Start();
  ASSERT_TRUE(error.has_value());
  EXPECT_NE(error->find("web_root"), std::string::npos) << *error;
}

TEST(ServerOptionsTest, CheckNamesTheFieldAndTheRange) {
  EXPECT_FALSE(ServerOptions{}.Check());
  const struct {
    void (*change)(ServerOptions&);
    const char* field;
  } cases[] = {
      {[](ServerOptions& o) { o.bind_address = "localhost"; }, "bind_address"},
      {[](ServerOptions& o) { o.bind_address = ""; }, "bind_address"},
      {[](ServerOptions& o) { o.port = -1; }, "port = -1"},
      {[](ServerOptions& o) { o.port = 70000; }, "port = 70000"},
      {[](ServerOptions& o) { o.shared_root = "/nonexistent/rovdepth"; }, "shared_root"},
      {[](ServerOptions& o) { o.max_header_bytes = 100; }, "max_header_bytes"},
      {[](ServerOptions& o) { o.max_url_bytes = 8000; }, "max_url_bytes"},
      {[](ServerOptions& o) { o.snapshot_timeout_ms = 0; }, "snapshot_timeout_ms"},
      {[](ServerOptions& o) { o.stream_stall_timeout_s = 0; }, "stream_stall_timeout_s"},
      {[](ServerOptions& o) { o.write_chunk_bytes = 10; }, "write_chunk_bytes"},
      {[](ServerOptions& o) { o.stream_unsent_limit_bytes = 1; }, "stream_unsent_limit_bytes"},
  };
  for (const auto& c : cases) {
    ServerOptions options;
    c.change(options);
    const auto why = options.Check();
    ASSERT_TRUE(why.has_value()) << c.field;
    EXPECT_NE(why->find(c.field), std::string::npos) << *why;
  }
  ServerOptions v6;
  v6.bind_address = "::1";
  EXPECT_FALSE(v6.Check());
}

}  // namespace
}  // namespace rovdepth::net::testing
