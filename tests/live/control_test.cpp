// Control arbitration on a ManualClock: every way control is given, kept, taken and refused.

#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "evtr/app/control.hpp"

namespace evtr::app {
namespace {

RuntimeCommand teleop() { return TeleopCommand{0.2, 0.0}; }
RuntimeCommand estop() { return EStopCommand{}; }

constexpr TimeUs kMs = 1000;

class Control : public ::testing::Test {
 protected:
  ManualClock clock_;
  ControlArbiter arbiter_{clock_};
};

TEST_F(Control, NobodyHoldsItAtFirstAndTheFirstTakerGetsIt) {
  EXPECT_FALSE(arbiter_.holder().has_value());
  auto g = arbiter_.take("a", false);
  ASSERT_TRUE(g.has_value()) << g.error().message;
  EXPECT_TRUE(g->previous.empty());
  EXPECT_FALSE(g->forced);
  ASSERT_TRUE(arbiter_.holder().has_value());
  EXPECT_EQ(arbiter_.holder()->client, "a");
  EXPECT_FALSE(arbiter_.take_notice("a").has_value());
}

TEST_F(Control, AHeardHolderKeepsItAgainstOthers) {
  ASSERT_TRUE(arbiter_.take("a", false));
  clock_.advance(1999 * kMs);
  auto b = arbiter_.take("b", false);
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().code, ErrorCode::state);
  EXPECT_NE(b.error().message.find("held by 'a'"), std::string::npos) << b.error().message;
  EXPECT_NE(b.error().message.find("2.0 s ago"), std::string::npos) << b.error().message;
  EXPECT_NE(b.error().message.find("force"), std::string::npos) << b.error().message;
  EXPECT_EQ(arbiter_.holder()->client, "a");
  EXPECT_FALSE(arbiter_.holder()->silent);
}

TEST_F(Control, SilenceOfTwoSecondsFreesIt) {
  ASSERT_TRUE(arbiter_.take("a", false));
  clock_.advance(2000 * kMs);
  EXPECT_TRUE(arbiter_.holder()->silent);
  EXPECT_EQ(arbiter_.holder()->client, "a") << "silence frees control, it does not end it";
  auto b = arbiter_.take("b", false);
  ASSERT_TRUE(b.has_value()) << b.error().message;
  EXPECT_EQ(b->previous, "a");
  EXPECT_FALSE(b->forced);
  EXPECT_EQ(arbiter_.holder()->client, "b");
  EXPECT_EQ(arbiter_.holder()->since_us, 2000 * kMs);
  const auto notice = arbiter_.take_notice("a");
  ASSERT_TRUE(notice.has_value());
  EXPECT_EQ(*notice, "control passed to 'b': you were silent for 2.0 s");
  EXPECT_FALSE(arbiter_.take_notice("a").has_value()) << "a notice is delivered once";
  EXPECT_FALSE(arbiter_.take_notice("b").has_value());
}

TEST_F(Control, EveryRequestFromTheHolderCountsAsHearingFromIt) {
  ASSERT_TRUE(arbiter_.take("a", false));
  for (int i = 0; i < 10; ++i) {
    clock_.advance(1500 * kMs);
    arbiter_.heard("a");
  }
  EXPECT_FALSE(arbiter_.take("b", false).has_value()) << "a was heard every 1.5 s";
  // A command is a request too.
  clock_.advance(1900 * kMs);
  ASSERT_TRUE(arbiter_.authorise("a", teleop()).has_value());
  clock_.advance(1900 * kMs);
  EXPECT_FALSE(arbiter_.take("b", false).has_value());
  // And so is a renewal.
  clock_.advance(1900 * kMs);
  ASSERT_TRUE(arbiter_.take("a", false).has_value());
  clock_.advance(1900 * kMs);
  EXPECT_FALSE(arbiter_.take("b", false).has_value());
  // Other clients' requests do not keep a's control alive.
  clock_.advance(1000 * kMs);
  arbiter_.heard("b");
  clock_.advance(1000 * kMs);
  EXPECT_TRUE(arbiter_.take("b", false).has_value());
}

TEST_F(Control, RenewalByTheHolderKeepsItsStart) {
  ASSERT_TRUE(arbiter_.take("a", false));
  clock_.advance(500 * kMs);
  auto again = arbiter_.take("a", false);
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(again->previous.empty());
  EXPECT_EQ(arbiter_.holder()->since_us, 0);
  EXPECT_EQ(arbiter_.holder()->heard_us, 500 * kMs);
  EXPECT_FALSE(arbiter_.take_notice("a").has_value());
}

TEST_F(Control, ForceTakesItAndTellsTheFormerHolder) {
  ASSERT_TRUE(arbiter_.take("a", false));
  clock_.advance(100 * kMs);
  auto b = arbiter_.take("b", true);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->previous, "a");
  EXPECT_TRUE(b->forced);
  EXPECT_EQ(arbiter_.holder()->client, "b");
  EXPECT_EQ(arbiter_.take_notice("a").value_or(""), "control taken by 'b' (forced)");
  // a has lost it: its moving commands are refused now, naming b.
  auto refused = arbiter_.authorise("a", teleop());
  ASSERT_FALSE(refused.has_value());
  EXPECT_NE(refused.error().message.find("'b' holds it"), std::string::npos) << refused.error().message;
  // Force on a free arbiter is a plain take.
  ASSERT_TRUE(arbiter_.release("b"));
  auto c = arbiter_.take("c", true);
  ASSERT_TRUE(c.has_value());
  EXPECT_FALSE(c->forced);
  EXPECT_TRUE(c->previous.empty());
}

TEST_F(Control, ReleaseFreesItAndOnlyTheHolderMayRelease) {
  auto nobody = arbiter_.release("a");
  ASSERT_FALSE(nobody.has_value());
  EXPECT_EQ(nobody.error().message, "release_control: nobody holds control");
  ASSERT_TRUE(arbiter_.take("a", false));
  auto other = arbiter_.release("b");
  ASSERT_FALSE(other.has_value());
  EXPECT_EQ(other.error().code, ErrorCode::state);
  EXPECT_NE(other.error().message.find("held by 'a'"), std::string::npos);
  EXPECT_EQ(arbiter_.holder()->client, "a");
  ASSERT_TRUE(arbiter_.release("a"));
  EXPECT_FALSE(arbiter_.holder().has_value());
  auto b = arbiter_.take("b", false);
  ASSERT_TRUE(b.has_value());
  EXPECT_TRUE(b->previous.empty()) << "a released it: nobody to tell";
  EXPECT_FALSE(arbiter_.take_notice("a").has_value());
}

TEST_F(Control, CommandsThatMoveTheRobotNeedControl) {
  const std::vector<RuntimeCommand> moving = {TeachStartCommand{.map = "m"}, RepeatStartCommand{.map = "m"}, ResumeCommand{},
                                              ResetCommand{}, teleop(), SetParamCommand{"repeat.g_theta", "0.004"}};
  const std::vector<RuntimeCommand> stopping = {EStopCommand{}, PauseCommand{}, AbortCommand{}, TeachStopCommand{}};
  // Nobody holds control: every moving command is refused, every stopping one accepted.
  for (const RuntimeCommand& c : moving) {
    auto r = arbiter_.authorise("a", c);
    ASSERT_FALSE(r.has_value()) << command_name(c);
    EXPECT_EQ(r.error().code, ErrorCode::state);
    EXPECT_EQ(r.error().message, std::string(command_name(c)) + " needs control: nobody holds it, send take_control first");
  }
  for (const RuntimeCommand& c : stopping) EXPECT_TRUE(arbiter_.authorise("a", c).has_value()) << command_name(c);
  // a holds it: a may move the robot, b may not, and both may stop it.
  ASSERT_TRUE(arbiter_.take("a", false));
  for (const RuntimeCommand& c : moving) {
    EXPECT_TRUE(arbiter_.authorise("a", c).has_value()) << command_name(c);
    auto r = arbiter_.authorise("b", c);
    ASSERT_FALSE(r.has_value()) << command_name(c);
    EXPECT_NE(r.error().message.find("'a' holds it"), std::string::npos) << r.error().message;
  }
  for (const RuntimeCommand& c : stopping) {
    EXPECT_TRUE(arbiter_.authorise("a", c).has_value());
    EXPECT_TRUE(arbiter_.authorise("b", c).has_value()) << command_name(c) << " from a client without control";
    EXPECT_TRUE(arbiter_.authorise("", c).has_value()) << command_name(c) << " from a client with no id";
  }
}

TEST_F(Control, EStopIsAcceptedFromEveryoneWhateverTheHolder) {
  ASSERT_TRUE(arbiter_.take("a", false));
  for (const std::string_view client : {"a", "b", "", "someone-else"})
    EXPECT_TRUE(arbiter_.authorise(client, estop()).has_value()) << client;
  EXPECT_EQ(arbiter_.holder()->client, "a") << "an e-stop does not move control";
}

TEST_F(Control, ASilentHolderStillDrivesUntilSomeoneTakesIt) {
  ASSERT_TRUE(arbiter_.take("a", false));
  clock_.advance(10'000 * kMs);
  EXPECT_TRUE(arbiter_.holder()->silent);
  ASSERT_TRUE(arbiter_.authorise("a", teleop()).has_value());
  EXPECT_FALSE(arbiter_.holder()->silent) << "the command was heard";
  EXPECT_FALSE(arbiter_.take("b", false).has_value());
}

TEST(ClientId, Format) {
  EXPECT_TRUE(check_client_id("tab-3f9c_1").has_value());
  EXPECT_TRUE(check_client_id(std::string(64, 'a')).has_value());
  for (const std::string& id : {std::string(), std::string(65, 'a'), std::string("a b"), std::string("a/b"), std::string("é"),
                               std::string("a\nb")})
    EXPECT_FALSE(check_client_id(id).has_value()) << id;
  EXPECT_NE(check_client_id("a b").error().message.find("client id 'a b'"), std::string::npos);
}

TEST_F(Control, BadClientIdsCannotTakeControl) {
  for (const std::string_view id : {"", "a b", "../x"}) {
    auto r = arbiter_.take(id, true);
    ASSERT_FALSE(r.has_value()) << id;
    EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);
  }
  EXPECT_FALSE(arbiter_.holder().has_value());
}

TEST_F(Control, NoticesAreBoundedAndPerClient) {
  ManualClock clock;
  ControlArbiter arbiter(clock, ControlOptions{2'000'000, 3});
  // c0 .. c4 each take by force from the one before: four notices, the oldest dropped past three.
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(arbiter.take("c" + std::to_string(i), true));
  EXPECT_FALSE(arbiter.take_notice("c0").has_value()) << "the oldest notice was dropped";
  EXPECT_EQ(arbiter.take_notice("c1").value_or(""), "control taken by 'c2' (forced)");
  EXPECT_EQ(arbiter.take_notice("c2").value_or(""), "control taken by 'c3' (forced)");
  EXPECT_EQ(arbiter.take_notice("c3").value_or(""), "control taken by 'c4' (forced)");
  EXPECT_FALSE(arbiter.take_notice("c4").has_value());
  // Two notices for one client come in order.
  ASSERT_TRUE(arbiter.take("x", true));   // from c4
  ASSERT_TRUE(arbiter.take("c4", true));  // back
  ASSERT_TRUE(arbiter.take("y", true));   // from c4 again
  EXPECT_EQ(arbiter.take_notice("c4").value_or(""), "control taken by 'x' (forced)");
  EXPECT_EQ(arbiter.take_notice("c4").value_or(""), "control taken by 'y' (forced)");
}

TEST_F(Control, TheSilenceIsConfigurable) {
  ManualClock clock;
  ControlArbiter arbiter(clock, ControlOptions{500'000, 64});
  ASSERT_TRUE(arbiter.take("a", false));
  clock.advance(499 * kMs);
  EXPECT_FALSE(arbiter.take("b", false).has_value());
  clock.advance(1 * kMs);
  EXPECT_TRUE(arbiter.take("b", false).has_value());
}

TEST_F(Control, ConcurrentTakersGetOneHolder) {
  std::vector<std::thread> threads;
  std::atomic<int> granted{0};
  for (int i = 0; i < 8; ++i)
    threads.emplace_back([&, i] {
      if (arbiter_.take("t" + std::to_string(i), false)) ++granted;
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(granted.load(), 1) << "the clock did not move: exactly one taker may win";
  ASSERT_TRUE(arbiter_.holder().has_value());
}

}  // namespace
}  // namespace evtr::app
