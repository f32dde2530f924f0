// The runtime's three queue types, its clocks and its command rules.

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "evtr/app/clock.hpp"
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
  EXPECT_EQ(allowed_commands(S::repeating), (std::vector<std::string>{"pause", "abort", "estop"}));
  EXPECT_EQ(allowed_commands(S::paused), (std::vector<std::string>{"resume", "abort", "estop", "teleop"}));
  EXPECT_EQ(allowed_commands(S::estop), (std::vector<std::string>{"estop", "reset"}));
  EXPECT_EQ(allowed_commands(S::lost), (std::vector<std::string>{"resume", "abort", "estop", "teleop"}));
  EXPECT_EQ(allowed_commands(S::localising), (std::vector<std::string>{"abort", "estop"}));
  EXPECT_FALSE(command_allowed(TeleopCommand{0.5, 0.0}, S::repeating));  // the pipeline drives
  EXPECT_TRUE(command_allowed(EStopCommand{}, S::estop));
  EXPECT_EQ(command_name(TeleopCommand{}), "teleop");
}

}  // namespace
}  // namespace evtr::app
