#pragma once
// An HttpServer on 127.0.0.1, port 0, serving in its own thread, with a TestBackend and a
// temporary web root and shared root.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "net/http_server.h"
#include "net/test_backend.h"

namespace rovdepth::net::testing {

inline void WriteFile(const std::filesystem::path& path, const std::string& content) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << content;
}

// Polls `condition` every 2 ms until it holds or `timeout` passes.
template <typename Condition>
bool WaitFor(Condition condition, std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

class ServerTest : public ::testing::Test {
 protected:
  static constexpr int kWidth = 320, kHeight = 240;

  // Layout: <tmp>/outside/secret.txt beside <tmp>/outside/root/{web,shared}.
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    base_ = std::filesystem::temp_directory_path() /
            ("rovdepth_net_" + std::to_string(::getpid()) + "_" + info->name());
    std::filesystem::remove_all(base_);
    web_ = base_ / "root" / "web";
    shared_ = base_ / "root" / "shared";
    WriteFile(base_ / "secret.txt", kSecret);
    WriteFile(web_ / "index.html", kIndex);
    WriteFile(web_ / "app.js", "export const x = 1;\n");
    WriteFile(web_ / "style.css", "body{}\n");
    WriteFile(shared_ / "status.example.json", "{\"source\": \"example\"}\n");
    options_.port = 0;
    options_.web_root = web_;
    options_.shared_root = shared_;
  }

  void TearDown() override {
    StopServer();
    std::filesystem::remove_all(base_);
  }

  // Starts the server (after the test adjusted options_) and runs it in a thread.
  void StartServer() {
    server_ = std::make_unique<HttpServer>(options_, backend_, parameters_, layouts_);
    const auto error = server_->Start();
    ASSERT_FALSE(error.has_value()) << *error;
    ASSERT_GT(server_->port(), 0);
    thread_ = std::thread([this] { server_->Run(); });
  }

  void StopServer() {
    if (!server_) return;
    server_->RequestStop();
    if (thread_.joinable()) thread_.join();
    server_.reset();
  }

  int port() const { return server_->port(); }

  static constexpr const char* kSecret = "SECRET-OUTSIDE-THE-ROOT\n";
  static constexpr const char* kIndex = "<!doctype html><title>rovdepth test page</title>\n";

  std::filesystem::path base_, web_, shared_;
  ServerOptions options_;
  TestBackend backend_{kWidth, kHeight};
  ParameterApi* parameters_ = nullptr;  // a test may set it before StartServer
  LayoutApi* layouts_ = nullptr;        // ... and this
  std::unique_ptr<HttpServer> server_;
  std::thread thread_;
};

}  // namespace rovdepth::net::testing
