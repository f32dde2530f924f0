// The runtime's three queue types, its clocks and its command rules.

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <tuple>
#include <vector>

#include "evtr/hw/clock.hpp"
#include "evtr/app/config.hpp"
#include "evtr/app/queues.hpp"
#include "evtr/app/runtime_commands.hpp"

namespace evtr::app {
namespace {

using namespace std::chrono_literals;

TEST(Queue, NewestSlotKeepsTheNewestAndCountsTheReplaced) {
  NewestSlot<std::vector<int>> slot("frames", std::vector<int>(4, 0));
  std::vector<int> a{1}, b{2}, out;
  slot.put_swap(a);
  EXPECT_EQ(a.size(), 4u);  // the producer got the slot's old buffer back
  slot.put_swap(b);
  QueueStats s = slot.stats();
  EXPECT_EQ(s.policy, "newest-wins");
  EXPECT_EQ(s.depth, 1u);
  EXPECT_EQ(s.pushed, 2u);
  EXPECT_EQ(s.dropped, 1u);
  ASSERT_TRUE(slot.take_swap(out, 0us));
  EXPECT_EQ(out, std::vector<int>{2});
  EXPECT_FALSE(slot.take_swap(out, 0us));  // empty: no wait beyond the timeout
  EXPECT_EQ(slot.stats().depth, 0u);
}

TEST(Queue, DropRingRefusesWhenFullAndCounts) {
  DropRing<int> ring("events", 2);
  EXPECT_TRUE(ring.push(1));
  EXPECT_TRUE(ring.push(2));
  EXPECT_FALSE(ring.push(3));
  EXPECT_EQ(ring.stats().dropped, 1u);
  EXPECT_EQ(ring.stats().depth, 2u);
  EXPECT_EQ(ring.pop(0us), 1);
  EXPECT_EQ(ring.pop(0us), 2);
  EXPECT_FALSE(ring.pop(0us));
  ring.close();
  EXPECT_FALSE(ring.pop(1s));  // closed and empty: returns at once
}

TEST(Queue, MustKeepBlocksTheProducerAndNeverDrops) {
  MustKeepQueue<int> q("nodes", 2);
  std::atomic<int> pushed{0};
  std::thread producer([&] {
    for (int i = 0; i < 100; ++i) {
      ASSERT_TRUE(q.push(i));
      ++pushed;
    }
  });
  std::vector<int> got;
  while (got.size() < 100)
    if (auto v = q.pop(1s)) got.push_back(*v);
  producer.join();
  ASSERT_EQ(got.size(), 100u);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)], i);
  EXPECT_EQ(q.stats().dropped, 0u);
  EXPECT_EQ(q.stats().pushed, 100u);
  q.close();
  EXPECT_FALSE(q.push(7));  // a closed queue refuses: the caller must fail loudly
}

TEST(Queue, MustKeepCloseWakesABlockedProducer) {
  MustKeepQueue<int> q("nodes", 1);
  ASSERT_TRUE(q.push(1));
  std::atomic<bool> refused{false};
  std::thread producer([&] { refused = !q.push(2); });  // blocks: the queue is full
  q.close();
  producer.join();
  EXPECT_TRUE(refused);
  EXPECT_EQ(q.pop(0us), 1);  // what was queued is still there
}

TEST(Clock, ManualClockMovesOnlyWhenToldAndWakesWaiters) {
  ManualClock clock;
  EXPECT_EQ(clock.now_us(), 0);
  std::atomic<bool> cancel{false}, woke{false};
  std::thread waiter([&] {
    clock.wait_until(5'000, cancel);
    woke = true;
  });
  clock.advance(2'000);
  EXPECT_EQ(clock.now_us(), 2'000);
  clock.set(1'000);  // never backwards
  EXPECT_EQ(clock.now_us(), 2'000);
  clock.advance(3'000);
  waiter.join();
  EXPECT_TRUE(woke);
  // Cancelling ends a wait that the clock would never end.
  std::thread stuck([&] { clock.wait_until(1'000'000'000, cancel); });
  cancel = true;
  stuck.join();
}

TEST(Commands, AllowedFollowTheMission) {
  using S = MissionState;
  EXPECT_EQ(allowed_commands(S::repeating), (std::vector<std::string>{"pause", "abort", "estop", "set_param"}));
  EXPECT_EQ(allowed_commands(S::paused), (std::vector<std::string>{"resume", "abort", "estop", "teleop", "set_param"}));
  EXPECT_EQ(allowed_commands(S::estop), (std::vector<std::string>{"estop", "reset", "set_param"}));
  EXPECT_EQ(allowed_commands(S::lost), (std::vector<std::string>{"resume", "abort", "estop", "teleop", "set_param"}));
  EXPECT_EQ(allowed_commands(S::localising), (std::vector<std::string>{"abort", "estop", "set_param", "localise_at"}));
  EXPECT_EQ(allowed_commands(S::fault), (std::vector<std::string>{"estop", "reset", "set_param"}));
  EXPECT_EQ(allowed_commands(S::teaching), (std::vector<std::string>{"abort", "estop", "teleop", "set_param", "teach_stop"}));
  EXPECT_EQ(allowed_commands(S::idle), (std::vector<std::string>{"estop", "teleop", "set_param", "teach_start", "repeat_start"}));
  EXPECT_EQ(allowed_commands(S::finished),
            (std::vector<std::string>{"abort", "estop", "reset", "teleop", "set_param", "teach_start", "repeat_start"}));
  EXPECT_FALSE(command_allowed(TeleopCommand{0.5, 0.0}, S::repeating));  // the pipeline drives
  EXPECT_TRUE(command_allowed(EStopCommand{}, S::estop));
  EXPECT_EQ(command_name(TeleopCommand{}), "teleop");
}

TEST(Commands, MapNamesAreOneFolderOfTheMapsFolder) {
  EXPECT_TRUE(check_map_name("smoke"));
  EXPECT_TRUE(check_map_name("indoor-1_day.2"));
  for (const char* bad : {"", "..", ".hidden", "a/b", "../x", "/etc", "a b", "%2e%2e", "x\\y", "caf\xc3\xa9"}) {
    auto r = check_map_name(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("map name"), std::string::npos) << r.error().message;
  }
  EXPECT_FALSE(check_map_name(std::string(65, 'a')));
  EXPECT_TRUE(check_map_name(std::string(64, 'a')));
}

TEST(SetParam, ChangesOneSettingByTheConfigsRules) {
  const Config base;
  auto c = with_setting(base, "repeat.g_theta", "0.004");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->repeat.g_theta, 0.004);
  EXPECT_EQ(c->repeat.g_rho, base.repeat.g_rho);  // nothing else moved
  auto l = with_setting(base, "control.limits.v_max_mps", "1.2");
  ASSERT_TRUE(l) << l.error().message;
  EXPECT_EQ(l->control.limits.v_max_mps, 1.2);
  EXPECT_TRUE(live_setting("repeat.g_theta"));
  EXPECT_TRUE(live_setting("control.limits.v_max_mps"));
  EXPECT_FALSE(live_setting("frames.n_events"));  // the map's frames were made with it
  // Errors name the key and the problem.
  for (const auto& [key, value, what] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"repeat.g_thta", "0.1", "unknown key 'repeat.g_thta'"},
           {"repeat.g_theta", "abc", "repeat.g_theta"},
           {"repeat.g_theta", "-1", "g_theta"},
           {"repeat.min_score", "[1, 2]", "not a single value"},
           {"repeat", "3", "expected a map"},
           {"", "3", "not a setting"},
           {"repeat..g_theta", "3", "not a setting"}}) {
    auto bad = with_setting(base, key, value);
    ASSERT_FALSE(bad) << key << " = " << value;
    EXPECT_NE(bad.error().message.find(what), std::string::npos) << key << " = " << value << ": " << bad.error().message;
  }
}

}  // namespace
}  // namespace evtr::app
