// The in-process fake CAN link: what one end sends the other receives, in order; timeouts are
// short and empty; a full queue drops and counts; a closed end is a clear error.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "evtr/hw/scout/codec.hpp"
#include "evtr/hw/scout/fake_can.hpp"
#include "scout_test_util.hpp"

namespace evtr::test {
namespace {

using namespace evtr::scout;
using Clock = std::chrono::steady_clock;

FakeCanPair make_pair() {
  auto pair = make_fake_can_pair();
  EXPECT_TRUE(pair) << (pair ? "" : pair.error().message);
  return pair ? std::move(*pair) : FakeCanPair{};
}

// The next thing the endpoint receives within 20 ms, which must be a data frame.
CanFrame next_frame(CanTransport& end) {
  auto got = end.receive(20);
  EXPECT_TRUE(got) << (got ? "" : got.error().message);
  if (!got || !*got) {
    ADD_FAILURE() << end.name() << ": nothing received";
    return {};
  }
  const auto* f = std::get_if<CanFrame>(&**got);
  EXPECT_NE(f, nullptr) << end.name() << ": got a bus error";
  return f ? *f : CanFrame{};
}

TEST(FakeCan, FramesTravelBothWays) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  const CanFrame command = encode(MotionCommand{0.5, 0.2});
  ASSERT_EQ(link.host->send(command), SendOutcome::sent);
  EXPECT_EQ(next_frame(*link.robot), command);

  const CanFrame state = frame(0x221, {0x01, 0xF4, 0xFF, 0x38, 0, 0, 0, 0});
  ASSERT_EQ(link.robot->send(state), SendOutcome::sent);
  auto decoded = decode_as<MotionState>(next_frame(*link.host));
  ASSERT_TRUE(decoded) << decoded.error().message;
  EXPECT_EQ(decoded->linear_mps, 0.5);

  EXPECT_EQ(link.host->stats().sent, 1u);
  EXPECT_EQ(link.host->stats().received, 1u);
  EXPECT_EQ(link.robot->stats().sent, 1u);
  EXPECT_EQ(link.robot->stats().received, 1u);
  EXPECT_EQ(link.host->name(), "fake-host");
  EXPECT_EQ(link.robot->name(), "fake-robot");
}

TEST(FakeCan, KeepsOrderAndFrameBoundaries) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  const std::vector<CanFrame> frames{frame(0x4A1, {0x01}), frame(0x123, {}), encode(ControlModeCommand{}),
                                     frame(0x7FF, {1, 2, 3, 4, 5, 6, 7, 8})};
  for (const auto& f : frames) ASSERT_EQ(link.host->send(f), SendOutcome::sent);
  for (const auto& f : frames) EXPECT_EQ(next_frame(*link.robot), f);
  auto none = link.robot->receive(0);
  ASSERT_TRUE(none);
  EXPECT_FALSE(*none);
}

TEST(FakeCan, ExtendedIdentifiersSurvive) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  CanFrame ext = frame(0x18FF1234, {0xAA});
  ext.extended = true;
  ASSERT_EQ(link.host->send(ext), SendOutcome::sent);
  EXPECT_EQ(next_frame(*link.robot), ext);
}

TEST(FakeCan, TimeoutReturnsNothingPromptly) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  const auto t0 = Clock::now();
  auto now = link.host->receive(0);
  ASSERT_TRUE(now);
  EXPECT_FALSE(*now);
  auto waited = link.host->receive(20);
  const auto elapsed = Clock::now() - t0;
  ASSERT_TRUE(waited);
  EXPECT_FALSE(*waited);
  EXPECT_GE(elapsed, std::chrono::milliseconds(19));
  EXPECT_LT(elapsed, std::chrono::milliseconds(500));
  auto negative = link.host->receive(-1);
  ASSERT_TRUE(negative);
  EXPECT_FALSE(*negative);
}

TEST(FakeCan, AFrameSentFromAnotherThreadArrives) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  std::thread robot([&] { (void)link.robot->send(frame(0x221, {0, 0, 0, 0, 0, 0, 0, 0})); });
  Result<std::optional<CanEvent>> got = std::optional<CanEvent>{};
  for (int tries = 0; tries < 250 && got && !*got; ++tries) got = link.host->receive(20);
  robot.join();
  ASSERT_TRUE(got) << got.error().message;
  ASSERT_TRUE(*got) << "nothing arrived in 5 s";
  EXPECT_EQ(std::get<CanFrame>(**got).id, 0x221u);
}

TEST(FakeCan, ClosedPeerIsAClearError) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  link.robot.reset();
  auto got = link.host->receive(20);
  ASSERT_FALSE(got);
  EXPECT_EQ(got.error().code, ErrorCode::state);
  EXPECT_EQ(got.error().message, "fake-host: the other end of the link is closed");
  auto sent = link.host->send(encode(MotionCommand{}));
  ASSERT_FALSE(sent);
  EXPECT_EQ(sent.error().code, ErrorCode::state);
  EXPECT_NE(sent.error().message.find("closed"), std::string::npos) << sent.error().message;
}

TEST(FakeCan, FramesSentBeforeCloseStillArrive) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  ASSERT_EQ(link.robot->send(frame(0x211, {0, 1, 1, 0x0A, 0, 5, 0, 0x2A})), SendOutcome::sent);
  link.robot.reset();
  EXPECT_EQ(next_frame(*link.host).id, 0x211u);
  auto after = link.host->receive(0);
  ASSERT_FALSE(after);
  EXPECT_EQ(after.error().code, ErrorCode::state);
}

TEST(FakeCan, FullQueueDropsAndCounts) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  std::uint64_t sent = 0;
  bool dropped = false;
  for (int i = 0; i < 100000 && !dropped; ++i) {
    auto r = link.host->send(encode(MotionCommand{0.001 * (i % 1000), 0.0}));
    ASSERT_TRUE(r) << r.error().message;
    if (*r == SendOutcome::sent) ++sent;
    else dropped = true;
  }
  ASSERT_TRUE(dropped) << "the queue never filled";
  EXPECT_EQ(link.host->stats().dropped, 1u);
  EXPECT_EQ(link.host->stats().sent, sent);
  // Everything that was queued arrives, nothing that was dropped does.
  std::uint64_t received = 0;
  while (true) {
    auto got = link.robot->receive(0);
    ASSERT_TRUE(got) << got.error().message;
    if (!*got) break;
    ++received;
  }
  EXPECT_EQ(received, sent);
  EXPECT_EQ(link.robot->stats().received, sent);
  // With room again, sending works.
  EXPECT_EQ(link.host->send(encode(MotionCommand{})), SendOutcome::sent);
}

TEST(FakeCan, InvalidFramesAreRefusedBeforeSending) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  CanFrame long_dlc = frame(0x111, {0, 0, 0, 0, 0, 0, 0, 0});
  long_dlc.dlc = 9;
  auto r = link.host->send(long_dlc);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);
  auto big_id = link.host->send(frame(0x800, {}));
  ASSERT_FALSE(big_id);
  EXPECT_EQ(big_id.error().code, ErrorCode::invalid_argument);
  EXPECT_NE(big_id.error().message.find("0x800"), std::string::npos) << big_id.error().message;
  CanFrame big_ext = frame(0x20000000, {});
  big_ext.extended = true;
  EXPECT_FALSE(link.host->send(big_ext));
  EXPECT_EQ(link.host->stats().sent, 0u);
  auto nothing = link.robot->receive(0);
  ASSERT_TRUE(nothing);
  EXPECT_FALSE(*nothing);
}

TEST(FakeCan, BusErrorsAreReportedAndCounted) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  const BusError e{bus_error::bus_off | bus_error::no_ack, {0, 0x20, 0, 0, 0, 0, 0x7F, 0x80}};
  ASSERT_EQ(link.robot->send_bus_error(e), SendOutcome::sent);
  auto got = link.host->receive(20);
  ASSERT_TRUE(got) << got.error().message;
  ASSERT_TRUE(*got);
  const auto* bus = std::get_if<BusError>(&**got);
  ASSERT_NE(bus, nullptr);
  EXPECT_EQ(*bus, e);
  EXPECT_EQ(bus_error_names(bus->classes), (std::vector<std::string>{"no_ack", "bus_off"}));
  EXPECT_EQ(link.host->stats().bus_errors, 1u);
  EXPECT_EQ(link.host->stats().received, 0u);
}

TEST(FakeCan, SendAndReceiveOnTwoThreads) {
  auto link = make_pair();
  ASSERT_TRUE(link.host && link.robot);
  constexpr int kFrames = 500;
  std::thread tx([&] {
    for (int i = 0; i < kFrames; ++i) {
      const auto b = static_cast<std::uint8_t>(i & 0xFF);
      // A full queue drops; retry so that the receiver sees every frame in order.
      while (true) {
        auto r = link.robot->send(frame(0x311, {static_cast<std::uint8_t>(i >> 8), b}));
        if (!r || *r == SendOutcome::sent) break;
        std::this_thread::yield();
      }
    }
  });
  int next = 0;
  for (int misses = 0; next < kFrames && misses < 250;) {
    auto got = link.host->receive(20);
    ASSERT_TRUE(got) << got.error().message;
    if (!*got) {
      ++misses;
      continue;
    }
    const CanFrame& f = std::get<CanFrame>(**got);
    ASSERT_EQ(f.data[0] << 8 | f.data[1], next);
    ++next;
  }
  tx.join();
  EXPECT_EQ(next, kFrames);
}

}  // namespace
}  // namespace evtr::test
