// The CAN channel (issue 9 §3): struct can_frame records from a descriptor with the kernel's
// receive time, fed here through socketpair(AF_UNIX, SOCK_SEQPACKET) as the tests of everything
// CAN do (this machine's kernel has no AF_CAN); bad records, a closed peer, and the messages for
// interfaces that cannot be opened.

#include "sources/can_channel.h"

#include <fcntl.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "sources/can_testing.h"

namespace rovdepth::sources {
namespace {

using namespace std::chrono_literals;
using testing::Frame;
using Clock = std::chrono::steady_clock;

struct SocketPair {
  int ours = -1, theirs = -1;
  SocketPair() {
    int fds[2];
    EXPECT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fds), 0);
    ours = fds[0];
    theirs = fds[1];
  }
  ~SocketPair() {
    if (theirs >= 0) close(theirs);
  }
};

TEST(CanChannel, ReadsFramesWithTheKernelsReceiveTime) {
  SocketPair pair;
  auto channel = CanChannel::FromDescriptor(pair.ours, "test bus");
  const can_frame sent = Frame(0x185, {0x2A, 0x36, 0x6C, 0x2B});
  const auto before = Clock::now();
  ASSERT_EQ(write(pair.theirs, &sent, sizeof sent), static_cast<ssize_t>(sizeof sent));
  const auto after = Clock::now();
  std::this_thread::sleep_for(80ms);  // a busy reader: the frame waits in the socket
  ReceivedCanFrame got;
  std::string error;
  ASSERT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kFrame) << error;
  EXPECT_EQ(got.frame.can_id, 0x185u);
  EXPECT_EQ(got.frame.len, 4);
  EXPECT_EQ(got.frame.data[3], 0x2B);
  EXPECT_TRUE(got.kernel_time);
  // The time it arrived, not the time it was read 80 ms later (a few ms for the two clocks'
  // reading).
  EXPECT_GE(got.receive_time, before - 5ms);
  EXPECT_LE(got.receive_time, after + 5ms);
}

TEST(CanChannel, TimesOutClosesAndRefusesRecordsOfTheWrongSize) {
  SocketPair pair;
  auto channel = CanChannel::FromDescriptor(pair.ours, "test bus");
  ReceivedCanFrame got;
  std::string error;
  const auto start = Clock::now();
  EXPECT_EQ(channel->Read(got, start + 50ms, error), CanRead::kTimeout);
  EXPECT_GE(Clock::now() - start, 45ms);

  const char five[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(write(pair.theirs, five, sizeof five), 5);
  EXPECT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kMalformed);
  EXPECT_EQ(error, "test bus: a record of 5 bytes; expected 16 (struct can_frame)");
  canfd_frame fd_frame{};
  ASSERT_EQ(write(pair.theirs, &fd_frame, sizeof fd_frame), static_cast<ssize_t>(sizeof fd_frame));
  EXPECT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kMalformed);
  EXPECT_EQ(error,
            "test bus: a record of 72 bytes; expected 16 (struct can_frame; CAN FD frames are not "
            "read)");
  // A good frame after the bad ones is read.
  const can_frame sent = Frame(0x701, {0x05});
  ASSERT_EQ(write(pair.theirs, &sent, sizeof sent), static_cast<ssize_t>(sizeof sent));
  EXPECT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kFrame);

  close(pair.theirs);
  pair.theirs = -1;
  EXPECT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kClosed);
}

TEST(CanChannel, WritesFramesTheOtherEndReads) {
  SocketPair pair;
  auto channel = CanChannel::FromDescriptor(pair.ours, "test bus");
  std::string error;
  ASSERT_TRUE(channel->Write(Frame(0x000, {0x01, 0x00}), error)) << error;
  can_frame got{};
  ASSERT_EQ(read(pair.theirs, &got, sizeof got), static_cast<ssize_t>(sizeof got));
  EXPECT_EQ(got.can_id, 0u);
  EXPECT_EQ(got.len, 2);
  EXPECT_EQ(got.data[0], 0x01);
}

TEST(CanChannel, OpensAnInheritedDescriptorByNumberAndKeepsTheOriginal) {
  SocketPair pair;
  const std::string name = "fd:" + std::to_string(pair.ours);
  {
    auto opened = CanChannel::Open(name);
    ASSERT_TRUE(std::holds_alternative<std::unique_ptr<CanChannel>>(opened))
        << std::get<std::string>(opened);
    auto& channel = std::get<std::unique_ptr<CanChannel>>(opened);
    EXPECT_EQ(channel->name(), name);
    EXPECT_NE(channel->descriptor(), pair.ours);  // a duplicate
    const can_frame sent = Frame(0x181, {1, 2, 3, 4});
    ASSERT_EQ(write(pair.theirs, &sent, sizeof sent), static_cast<ssize_t>(sizeof sent));
    ReceivedCanFrame got;
    std::string error;
    EXPECT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kFrame);
  }
  // The channel closed its duplicate; the descriptor it was given is still open (a reopen
  // after a failure finds it again).
  EXPECT_GE(fcntl(pair.ours, F_GETFD), 0);
  close(pair.ours);
}

TEST(CanChannel, APipeIsReadAsAStreamOfRecords) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  auto channel = CanChannel::FromDescriptor(fds[0], "pipe");
  const can_frame sent = Frame(0x182, {9, 8, 7, 6});
  ASSERT_EQ(write(fds[1], &sent, sizeof sent), static_cast<ssize_t>(sizeof sent));
  ASSERT_EQ(write(fds[1], &sent, 7), 7);  // then half a record and the end
  close(fds[1]);
  ReceivedCanFrame got;
  std::string error;
  ASSERT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kFrame) << error;
  EXPECT_FALSE(got.kernel_time);
  EXPECT_EQ(got.frame.data[0], 9);
  EXPECT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kClosed);
  EXPECT_EQ(error, "pipe: the stream ended inside a record (a struct can_frame is 16 bytes)");
}

TEST(CanChannel, AStreamSocketIsReadAsRecordsToo) {
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  auto channel = CanChannel::FromDescriptor(fds[0], "stream");
  const can_frame a = Frame(0x181, {1}), b = Frame(0x182, {2});
  can_frame both[2] = {a, b};
  ASSERT_EQ(write(fds[1], both, sizeof both), static_cast<ssize_t>(sizeof both));  // one write
  ReceivedCanFrame got;
  std::string error;
  ASSERT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kFrame) << error;
  EXPECT_EQ(got.frame.can_id, 0x181u);
  ASSERT_EQ(channel->Read(got, Clock::now() + 1s, error), CanRead::kFrame) << error;
  EXPECT_EQ(got.frame.can_id, 0x182u);
  close(fds[1]);
}

TEST(CanChannel, InterfacesThatCannotBeOpenedSaySoClearly) {
  auto message = [](const std::string& interface) {
    auto opened = CanChannel::Open(interface);
    EXPECT_TRUE(std::holds_alternative<std::string>(opened)) << interface << " opened";
    return std::holds_alternative<std::string>(opened) ? std::get<std::string>(opened) : "";
  };
  EXPECT_EQ(message("fd:x1"), "CAN interface \"fd:x1\": expected fd:N with N a descriptor number");
  EXPECT_EQ(message("fd:"), "CAN interface \"fd:\": expected fd:N with N a descriptor number");
  EXPECT_EQ(message("fd:987").rfind("CAN interface \"fd:987\": descriptor 987 is not open", 0), 0u);
  EXPECT_EQ(message("").rfind("CAN interface \"\": expected a network interface name", 0), 0u);
  // can0: on this kernel (no AF_CAN) the message says so and what to use instead; on one with
  // SocketCAN but no can0, that there is no such interface.
  const std::string can0 = message("can0");
  EXPECT_EQ(can0.rfind("CAN interface \"can0\": ", 0), 0u) << can0;
  EXPECT_TRUE(can0.find("this kernel has no SocketCAN") != std::string::npos ||
              can0.find("no such interface") != std::string::npos)
      << can0;
}

TEST(CanChannel, FramesAreWrittenAsCanUtilsWriteThem) {
  EXPECT_EQ(FormatCanFrame(Frame(0x185, {0x2A, 0x36, 0x6C, 0x2B})), "185#2A366C2B");
  EXPECT_EQ(FormatCanFrame(Frame(0x12345678 | CAN_EFF_FLAG, {0x00})), "12345678#00");
  can_frame rtr = Frame(0x181, {});
  rtr.can_id |= CAN_RTR_FLAG;
  EXPECT_EQ(FormatCanFrame(rtr), "181#R");
  EXPECT_EQ(FormatCanFrame(Frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0})), "20000040#0000");
  EXPECT_EQ(FormatCanFrame(Frame(0x080, {})), "080#");
}

}  // namespace
}  // namespace rovdepth::sources
