// The SocketCAN transport. Kernels without PF_CAN (this development machine) get a clear error
// at open time and the tests that need a CAN socket skip, saying why.
#include <gtest/gtest.h>

#include <net/if.h>

#include "evtr/hw/scout/can_transport.hpp"
#include "evtr/hw/scout/codec.hpp"
#include "scout_test_util.hpp"

namespace evtr::test {
namespace {

using namespace evtr::scout;

// An interface name no machine has.
constexpr const char* kMissing = "evtr-nocan0";

// Why CAN sockets cannot be tested here, or empty when they can.
std::string no_socketcan_reason() {
  auto link = open_socketcan(SocketCanOptions{kMissing, {}, true});
  if (!link && link.error().code == ErrorCode::unsupported) return link.error().message;
  return {};
}

TEST(SocketCan, BadInterfaceNamesAreRefused) {
  for (const std::string& name : {std::string(), std::string(IFNAMSIZ, 'c')}) {
    auto link = open_socketcan(SocketCanOptions{name, {}, true});
    ASSERT_FALSE(link) << name;
    EXPECT_EQ(link.error().code, ErrorCode::invalid_argument);
    EXPECT_NE(link.error().message.find("CAN interface name"), std::string::npos) << link.error().message;
  }
}

TEST(SocketCan, KernelWithoutCanSaysSo) {
  const std::string reason = no_socketcan_reason();
  if (reason.empty()) GTEST_SKIP() << "this kernel supports PF_CAN";
  EXPECT_NE(reason.find(kMissing), std::string::npos) << reason;
  EXPECT_NE(reason.find("no SocketCAN support"), std::string::npos) << reason;
  EXPECT_NE(reason.find("PF_CAN"), std::string::npos) << reason;
}

TEST(SocketCan, MissingInterfaceIsNotFound) {
  if (auto reason = no_socketcan_reason(); !reason.empty()) GTEST_SKIP() << reason;
  auto link = open_socketcan(SocketCanOptions{kMissing, {}, true});
  ASSERT_FALSE(link);
  EXPECT_EQ(link.error().code, ErrorCode::not_found);
  EXPECT_NE(link.error().message.find(kMissing), std::string::npos) << link.error().message;
}

TEST(SocketCan, FiltersMustBeStandardIds) {
  if (auto reason = no_socketcan_reason(); !reason.empty()) GTEST_SKIP() << reason;
  if (::if_nametoindex("vcan0") == 0) GTEST_SKIP() << "no vcan0 (ip link add dev vcan0 type vcan)";
  auto link = open_socketcan(SocketCanOptions{"vcan0", {{0x800, 0x7FF}}, true});
  ASSERT_FALSE(link);
  EXPECT_EQ(link.error().code, ErrorCode::invalid_argument);
}

// Two sockets on one virtual CAN interface see each other's frames (vcan loops back).
TEST(SocketCan, VcanLoopbackWithScoutFilters) {
  if (auto reason = no_socketcan_reason(); !reason.empty()) GTEST_SKIP() << reason;
  if (::if_nametoindex("vcan0") == 0) GTEST_SKIP() << "no vcan0 (ip link add dev vcan0 type vcan)";
  auto host = open_socketcan(SocketCanOptions{"vcan0", scout_receive_filters(), true});
  auto robot = open_socketcan(SocketCanOptions{"vcan0", {}, true});
  ASSERT_TRUE(host) << host.error().message;
  ASSERT_TRUE(robot) << robot.error().message;

  const CanFrame command = encode(MotionCommand{0.5, 0.2});
  ASSERT_EQ((*host)->send(command), SendOutcome::sent);
  auto at_robot = (*robot)->receive(20);
  ASSERT_TRUE(at_robot && *at_robot);
  EXPECT_EQ(std::get<CanFrame>(**at_robot), command);

  // The host's filters pass 0x221 and hold back 0x111 and 0x4A0.
  ASSERT_EQ((*robot)->send(frame(0x111, {0, 0, 0, 0, 0, 0, 0, 0})), SendOutcome::sent);
  ASSERT_EQ((*robot)->send(frame(0x4A0, {1})), SendOutcome::sent);
  const CanFrame state = frame(0x221, {0x01, 0xF4, 0xFF, 0x38, 0, 0, 0, 0});
  ASSERT_EQ((*robot)->send(state), SendOutcome::sent);
  auto at_host = (*host)->receive(20);
  ASSERT_TRUE(at_host && *at_host);
  EXPECT_EQ(std::get<CanFrame>(**at_host), state);
  auto nothing = (*host)->receive(0);
  ASSERT_TRUE(nothing);
  EXPECT_FALSE(*nothing);
}

TEST(SocketCan, ScoutFiltersCoverTheRobotsFrames) {
  auto passes = [](std::uint32_t id) {
    for (const auto& f : scout_receive_filters())
      if ((id & f.mask) == (f.id & f.mask)) return true;
    return false;
  };
  for (std::uint32_t id : {0x211u, 0x221u, 0x231u, 0x241u, 0x251u, 0x254u, 0x261u, 0x264u, 0x311u, 0x361u, 0x362u,
                           0x4A1u, 0x151u})
    EXPECT_TRUE(passes(id)) << std::hex << id;
  for (std::uint32_t id : {0x111u, 0x121u, 0x421u, 0x441u, 0x4A0u, 0x152u}) EXPECT_FALSE(passes(id)) << std::hex << id;
}

}  // namespace
}  // namespace evtr::test
