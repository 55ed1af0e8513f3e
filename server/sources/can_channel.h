#pragma once
// A CAN bus as a file descriptor of 16-byte `struct can_frame` records: a SocketCAN raw socket
// bound to an interface (can0 on the vehicle), or a descriptor handed to the server ("fd:N":
// a SOCK_SEQPACKET socketpair in the tests, a gateway's pipe or stream socket). Receive times come
// from the kernel (SO_TIMESTAMP) where the descriptor is a socket, mapped into the steady clock, so
// that the joint sample nearest a frame's capture is chosen on the time the frame reached the
// machine, not the time a busy thread got to it.

#include <linux/can.h>

#include <cstdint>
#include <memory>
#include <string>
#include <variant>

#include "sources/stereo_source.h"

namespace rovdepth::sources {

struct ReceivedCanFrame {
  can_frame frame{};
  SteadyTime receive_time;  // the kernel's receive time where it gives one, else when read
  bool kernel_time = false;
};

enum class CanRead {
  kFrame,      // `out` holds a frame
  kTimeout,    // nothing before the deadline
  kClosed,     // the other end closed (a socketpair or pipe; SocketCAN never does)
  kMalformed,  // a record that is not a struct can_frame (`error` says what): skipped
  kError,      // reading failed (`error` says why); the channel should be reopened
};

class CanChannel {
 public:
  // "can0" (any SocketCAN interface name) or "fd:N". Errors name the interface and what to do:
  // on a kernel without SocketCAN (AF_CAN unsupported, as on the build machines) the message says
  // so and points at fd:N and candump logs.
  static std::variant<std::unique_ptr<CanChannel>, std::string> Open(const std::string& interface);
  // Takes ownership of `fd` (closed by the destructor) and asks for kernel receive times.
  static std::unique_ptr<CanChannel> FromDescriptor(int fd, std::string name);

  ~CanChannel();
  CanChannel(const CanChannel&) = delete;
  CanChannel& operator=(const CanChannel&) = delete;

  // Waits until a record arrives or `deadline`.
  CanRead Read(ReceivedCanFrame& out, SteadyTime deadline, std::string& error);
  // Sends one frame (NMT, SDO requests); false and `error` when it could not.
  bool Write(const can_frame& frame, std::string& error);

  const std::string& name() const { return name_; }
  int descriptor() const { return fd_; }

 private:
  CanChannel(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  int fd_;
  std::string name_;
  bool is_socket_ = true;
};

// A frame as can-utils write it (ID#DATA), for logs and messages: "185#2A366C2B",
// "12345678#00" (extended: eight hex digits), "185#R" (remote request); error frames carry
// CAN_ERR_FLAG in the id ("20000040#...").
std::string FormatCanFrame(const can_frame& frame);

}  // namespace rovdepth::sources
