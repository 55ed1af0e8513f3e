#pragma once
// arv-fake-gv-camera-0.8 as a test's camera: started on an address of the test's network
// namespace (tests/support/in_gige_namespace.sh gives loopback 127.0.0.1 and 127.0.0.2), killed
// to unplug it, started again to plug it back.

#include <arv.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "sources/gige_stereo.h"

extern char** environ;

namespace rovdepth::test_support {

class FakeGigeCamera {
 public:
  FakeGigeCamera(std::string address, std::string serial)
      : address_(std::move(address)), serial_(std::move(serial)) {}
  ~FakeGigeCamera() { Kill(); }
  FakeGigeCamera(const FakeGigeCamera&) = delete;
  FakeGigeCamera& operator=(const FakeGigeCamera&) = delete;

  const std::string& address() const { return address_; }
  const std::string& serial() const { return serial_; }

  // Starts the camera and waits until it answers on its address; false (and why) if it does not
  // within `timeout`. `wait_answering` false: returns once started (asking the camera takes its
  // control for a moment, in the way of a source that is opening it meanwhile).
  bool Start(std::string& why, std::chrono::milliseconds timeout = std::chrono::seconds(10),
             bool wait_answering = true) {
    Kill();
    std::vector<std::string> args = {"arv-fake-gv-camera-0.8", "-i", address_, "-s", serial_};
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    const int failed = posix_spawnp(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (failed) {
      pid_ = -1;
      why = "cannot start arv-fake-gv-camera-0.8: " + std::string(strerror(failed));
      return false;
    }
    if (!wait_answering) return true;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      // Opening takes control of the camera and unref gives it back.
      if (ArvCamera* camera = arv_camera_new(address_.c_str(), nullptr)) {
        g_object_unref(camera);
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    why = "arv-fake-gv-camera-0.8 at " + address_ + " does not answer";
    return false;
  }
  // Unplugs it: SIGKILL, as a cable pulled gives no warning.
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  bool running() const { return pid_ > 0; }

 private:
  std::string address_, serial_;
  pid_t pid_ = -1;
};

// Whether this process has the namespace's second loopback address (else the test was not run
// through in_gige_namespace.sh).
inline bool HasSecondLoopbackAddress() {
  return system("ip -4 addr show dev lo | grep -q 127.0.0.2") == 0;
}

}  // namespace rovdepth::test_support
