// PushedEventSource: a camera whose driver delivers events on its own thread. read_for() waits at
// most its timeout and stops waiting when cancelled, with "no data yet" (not the end); the end
// comes after close(), an error after the events queued before it; a full ring refuses and counts.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "evtr/hw/pushed_event_source.hpp"

namespace evtr::hw {
namespace {

using namespace std::chrono_literals;

std::vector<Event> events(TimeUs t0, int n) {
  std::vector<Event> v;
  for (int i = 0; i < n; ++i) v.push_back(Event{t0 + i, static_cast<std::uint16_t>(i % 640), 7, 1});
  return v;
}

TEST(PushedEventSource, NoDataYetIsNotTheEnd) {
  PushedEventSource src("test", {640, 480}, Encoding::evt3, 64);
  std::vector<Event> out(16);
  auto a = src.read_for(out, 2ms, nullptr);  // nothing pushed: the timeout passes
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->status, ReadStatus::no_data);
  EXPECT_EQ(a->events, 0u);
  EXPECT_FALSE(src.at_end());
  ASSERT_TRUE(src.push(events(100, 3)));
  auto b = src.read_for(out, 2ms, nullptr);
  ASSERT_TRUE(b);
  EXPECT_EQ(b->status, ReadStatus::data);
  ASSERT_EQ(b->events, 3u);
  EXPECT_EQ(out[0].t_us, 100);
  EXPECT_EQ(out[2].t_us, 102);
  EXPECT_EQ(out[2].x, 2);
  EXPECT_EQ(src.stats().events, 3u);
  src.close();
  EXPECT_FALSE(src.push(events(200, 1))) << "closed";
  auto c = src.read_for(out, 60s, nullptr);  // the end does not wait
  ASSERT_TRUE(c);
  EXPECT_EQ(c->status, ReadStatus::end);
  EXPECT_TRUE(src.at_end());
  auto d = src.read(out);
  ASSERT_TRUE(d);
  EXPECT_EQ(*d, 0u);
}

TEST(PushedEventSource, CancelStopsTheWait) {
  PushedEventSource src("test", {640, 480}, Encoding::evt3, 64);
  std::vector<Event> out(16);
  std::atomic<bool> cancel{true};
  const auto t0 = std::chrono::steady_clock::now();
  auto a = src.read_for(out, 120s, &cancel);  // cancelled before it waits
  ASSERT_TRUE(a);
  EXPECT_EQ(a->status, ReadStatus::no_data);
  cancel.store(false);
  // Cancelled from another thread, before or while the reader waits: either way it returns.
  std::jthread canceller([&] { cancel.store(true); });
  auto b = src.read_for(out, 120s, &cancel);
  ASSERT_TRUE(b);
  EXPECT_EQ(b->status, ReadStatus::no_data);
  EXPECT_FALSE(src.at_end());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 60s) << "the cancel was not seen";
}

TEST(PushedEventSource, AReaderWaitingWakesForEveryBatchInOrder) {
  PushedEventSource src("test", {640, 480}, Encoding::evt3, 1 << 16);
  constexpr int kBatches = 200, kPerBatch = 50;
  std::jthread device([&] {
    for (int b = 0; b < kBatches; ++b) EXPECT_TRUE(src.push(events(b * kPerBatch, kPerBatch)));
    src.close();
  });
  std::vector<Event> out(37);
  TimeUs expect = 0;
  bool ended = false;
  for (int i = 0; i < 100'000 && !ended; ++i) {
    auto r = src.read_for(out, 60s, nullptr);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_NE(r->status, ReadStatus::no_data) << "a 60 s timeout passed";
    ended = r->status == ReadStatus::end;
    for (std::size_t k = 0; k < r->events; ++k) ASSERT_EQ(out[k].t_us, expect++);
  }
  EXPECT_TRUE(ended);
  EXPECT_EQ(expect, kBatches * kPerBatch);
  EXPECT_EQ(src.dropped(), 0u);
}

TEST(PushedEventSource, ReadBlocksUntilDataComes) {
  PushedEventSource src("test", {640, 480}, Encoding::evt3, 64);
  std::jthread device([&] { EXPECT_TRUE(src.push(events(5, 4))); });
  std::vector<Event> out(16);
  auto n = src.read(out);
  ASSERT_TRUE(n);
  EXPECT_GT(*n, 0u);
  EXPECT_EQ(out[0].t_us, 5);
}

TEST(PushedEventSource, AFullRingRefusesTheBatchAndCountsIt) {
  PushedEventSource src("test", {640, 480}, Encoding::evt3, 4);
  EXPECT_TRUE(src.push(events(0, 3)));
  EXPECT_FALSE(src.push(events(3, 2)));  // 2 do not fit in the 1 left: refused whole
  EXPECT_EQ(src.dropped(), 2u);
  EXPECT_TRUE(src.push(events(3, 1)));
  std::vector<Event> out(16);
  auto r = src.read_for(out, 0us, nullptr);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->events, 4u);
  EXPECT_EQ(out[3].t_us, 3);
  EXPECT_TRUE(src.push(events(10, 4)));  // room again (the ring wraps)
  r = src.read_for(out, 0us, nullptr);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->events, 4u);
  EXPECT_EQ(out[0].t_us, 10);
  EXPECT_EQ(out[3].t_us, 13);
}

TEST(PushedEventSource, AFailureComesAfterTheEventsBeforeIt) {
  PushedEventSource src("evk4:test", {640, 480}, Encoding::evt3, 64);
  ASSERT_TRUE(src.push(events(0, 2)));
  src.fail(Error{ErrorCode::io, "evk4:test: the camera was unplugged"});
  EXPECT_FALSE(src.push(events(2, 1)));
  std::vector<Event> out(16);
  auto a = src.read_for(out, 0us, nullptr);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->events, 2u);
  auto b = src.read_for(out, 60s, nullptr);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().message, "evk4:test: the camera was unplugged");
  EXPECT_TRUE(src.at_end());
  auto c = src.read_for(out, 60s, nullptr);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->status, ReadStatus::end);
}

}  // namespace
}  // namespace evtr::hw
