#include "sources/can_channel.h"

#include <fcntl.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>

namespace rovdepth::sources {

namespace {

std::string ErrnoText(int error) { return std::strerror(error); }

// A CLOCK_REALTIME instant from the kernel, moved into the steady clock by the two clocks' offset
// now. Never later than now: a wall clock stepped backwards must not put a frame in the future.
SteadyTime SteadyFromRealtime(const timeval& tv) {
  const auto steady_now = std::chrono::steady_clock::now();
  const auto system_now = std::chrono::system_clock::now();
  const auto stamp = std::chrono::system_clock::time_point(std::chrono::seconds(tv.tv_sec) +
                                                           std::chrono::microseconds(tv.tv_usec));
  const auto age = std::chrono::duration_cast<SteadyTime::duration>(system_now - stamp);
  return steady_now - std::max(age, SteadyTime::duration::zero());
}

}  // namespace

std::variant<std::unique_ptr<CanChannel>, std::string> CanChannel::Open(
    const std::string& interface) {
  if (interface.rfind("fd:", 0) == 0) {
    const std::string digits = interface.substr(3);
    int fd = -1;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), fd);
    if (digits.empty() || ec != std::errc() || end != digits.data() + digits.size() || fd < 0)
      return "CAN interface \"" + interface + "\": expected fd:N with N a descriptor number";
    if (fcntl(fd, F_GETFD) < 0)
      return "CAN interface \"" + interface + "\": descriptor " + digits +
             " is not open in this process (" + ErrnoText(errno) + ")";
    // A duplicate, so that reopening after an error (or a second Open) never closes the
    // descriptor the process was given.
    const int own = fcntl(fd, F_DUPFD_CLOEXEC, 3);
    if (own < 0) return "CAN interface \"" + interface + "\": " + ErrnoText(errno);
    return FromDescriptor(own, interface);
  }
  if (interface.empty() || interface.size() >= IFNAMSIZ)
    return "CAN interface \"" + interface +
           "\": expected a network interface name (can0) of 1 to " + std::to_string(IFNAMSIZ - 1) +
           " characters, or fd:N";
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int error = errno;
    if (error == EAFNOSUPPORT)
      return "CAN interface \"" + interface +
             "\": this kernel has no SocketCAN (socket(AF_CAN) failed: " + ErrnoText(error) +
             "); on the vehicle load the can and can_raw modules; here use \"fd:N\" or a "
             "candump log (joints.type \"candump\")";
    return "CAN interface \"" + interface + "\": socket(AF_CAN): " + ErrnoText(error);
  }
  ifreq request{};
  std::memcpy(request.ifr_name, interface.c_str(), interface.size());
  if (ioctl(fd, SIOCGIFINDEX, &request) < 0) {
    const int error = errno;
    close(fd);
    return "CAN interface \"" + interface + "\": no such interface (" + ErrnoText(error) +
           "); `ip link show type can` lists the machine's CAN interfaces";
  }
  // Error frames too: bus-off and controller problems must reach the status.
  const can_err_mask_t errors = CAN_ERR_MASK;
  setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors);
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = request.ifr_ifindex;
  if (bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) < 0) {
    const int error = errno;
    close(fd);
    return "CAN interface \"" + interface + "\": bind: " + ErrnoText(error);
  }
  return FromDescriptor(fd, interface);
}

std::unique_ptr<CanChannel> CanChannel::FromDescriptor(int fd, std::string name) {
  std::unique_ptr<CanChannel> channel(new CanChannel(fd, std::move(name)));
  // A datagram socket (SocketCAN, SOCK_SEQPACKET) keeps records apart and has kernel receive
  // times; a pipe, a file or a stream socket (what node hands a child as a "pipe") is a byte
  // stream, read a record at a time.
  struct stat info {};
  int type = 0;
  socklen_t type_size = sizeof type;
  channel->is_socket_ = fstat(fd, &info) == 0 && S_ISSOCK(info.st_mode) &&
                        getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &type_size) == 0 &&
                        type != SOCK_STREAM;
  if (channel->is_socket_) {
    const int on = 1;
    setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on);
  }
  return channel;
}

CanChannel::~CanChannel() {
  if (fd_ >= 0) close(fd_);
}

CanRead CanChannel::Read(ReceivedCanFrame& out, SteadyTime deadline, std::string& error) {
  for (;;) {
    const auto left =
        std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    pollfd wait{fd_, POLLIN, 0};
    const int ready = poll(&wait, 1, static_cast<int>(std::max<int64_t>(left.count(), 0)));
    if (ready < 0) {
      if (errno == EINTR) continue;
      error = name_ + ": poll: " + ErrnoText(errno);
      return CanRead::kError;
    }
    if (ready == 0) return CanRead::kTimeout;
    break;
  }
  // Room for a CAN FD frame, so that one is recognised and refused rather than split.
  alignas(can_frame) unsigned char record[sizeof(canfd_frame)];
  ssize_t got;
  bool kernel_time = false;
  timeval stamp{};
  if (is_socket_) {
    iovec part{record, sizeof record};
    alignas(cmsghdr) unsigned char control[CMSG_SPACE(sizeof(timeval))];
    msghdr message{};
    message.msg_iov = &part;
    message.msg_iovlen = 1;
    message.msg_control = control;
    message.msg_controllen = sizeof control;
    got = recvmsg(fd_, &message, MSG_TRUNC | MSG_DONTWAIT);
    if (got >= 0) {
      for (cmsghdr* c = CMSG_FIRSTHDR(&message); c != nullptr; c = CMSG_NXTHDR(&message, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMP &&
            c->cmsg_len >= CMSG_LEN(sizeof(timeval))) {
          std::memcpy(&stamp, CMSG_DATA(c), sizeof stamp);
          kernel_time = true;
        }
      }
    }
  } else {
    // A byte stream: one record at a time.
    size_t have = 0;
    got = 0;
    while (have < sizeof(can_frame)) {
      const ssize_t n = read(fd_, record + have, sizeof(can_frame) - have);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        got = have == 0 ? n : -2;
        break;
      }
      have += static_cast<size_t>(n);
      got = static_cast<ssize_t>(have);
    }
  }
  if (got == -2) {
    error = name_ + ": the stream ended inside a record (a struct can_frame is " +
            std::to_string(sizeof(can_frame)) + " bytes)";
    return CanRead::kClosed;
  }
  if (got < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return CanRead::kTimeout;
    error = name_ + ": read: " + ErrnoText(errno);
    return CanRead::kError;
  }
  if (got == 0) return CanRead::kClosed;
  if (static_cast<size_t>(got) != sizeof(can_frame)) {
    error =
        name_ + ": a record of " + std::to_string(got) + " bytes; expected " +
        std::to_string(sizeof(can_frame)) + " (struct can_frame" +
        (static_cast<size_t>(got) == sizeof(canfd_frame) ? "; CAN FD frames are not read)" : ")");
    return CanRead::kMalformed;
  }
  std::memcpy(&out.frame, record, sizeof(can_frame));
  out.kernel_time = kernel_time;
  out.receive_time = kernel_time ? SteadyFromRealtime(stamp) : std::chrono::steady_clock::now();
  return CanRead::kFrame;
}

bool CanChannel::Write(const can_frame& frame, std::string& error) {
  for (;;) {
    const ssize_t sent = write(fd_, &frame, sizeof frame);
    if (sent == static_cast<ssize_t>(sizeof frame)) return true;
    if (sent < 0 && errno == EINTR) continue;
    error = name_ + ": sending " + FormatCanFrame(frame) + ": " +
            (sent < 0 ? ErrnoText(errno) : "short write");
    return false;
  }
}

std::string FormatCanFrame(const can_frame& frame) {
  char text[64];
  const bool extended = (frame.can_id & CAN_EFF_FLAG) != 0 || (frame.can_id & CAN_ERR_FLAG) != 0;
  const canid_t id = frame.can_id & (extended ? (CAN_EFF_MASK | CAN_ERR_FLAG) : CAN_SFF_MASK);
  int n = std::snprintf(text, sizeof text, extended ? "%08X#" : "%03X#", id);
  if (frame.can_id & CAN_RTR_FLAG) {
    std::snprintf(text + n, sizeof text - static_cast<size_t>(n), "R");
    return text;
  }
  const int length = std::min<int>(frame.len, CAN_MAX_DLEN);
  for (int i = 0; i < length; ++i)
    n += std::snprintf(text + n, sizeof text - static_cast<size_t>(n), "%02X", frame.data[i]);
  return text;
}

}  // namespace rovdepth::sources
