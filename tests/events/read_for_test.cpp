// EventSource::read_for() on a source with its data at hand (a file): it returns at once, with
// data or the end, whatever the timeout and the cancel flag.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <sstream>
#include <vector>

#include "evtr/events/file_reader.hpp"

namespace evtr {
namespace {

std::unique_ptr<EventSource> csv_source(const std::string& text) {
  auto src = open_event_stream(std::make_unique<std::istringstream>(text), "test.csv", FileKind::csv);
  EXPECT_TRUE(src) << src.error().message;
  return src ? std::move(*src) : nullptr;
}

TEST(EventSourceReadFor, AFileReturnsAtOnceWithDataThenTheEnd) {
  auto src = csv_source("t,x,y,p\n10,1,2,1\n20,3,4,0\n30,5,6,1\n");
  ASSERT_TRUE(src);
  std::vector<Event> out(2);
  std::atomic<bool> cancel{false};
  const auto t0 = std::chrono::steady_clock::now();
  auto a = src->read_for(out, std::chrono::seconds(60), &cancel);  // a file never waits
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->status, ReadStatus::data);
  ASSERT_EQ(a->events, 2u);
  EXPECT_EQ(out[0].t_us, 10);
  EXPECT_EQ(out[1].x, 3);
  cancel.store(true);  // nothing to wait for: the data is still delivered
  auto b = src->read_for(out, std::chrono::seconds(60), &cancel);
  ASSERT_TRUE(b);
  EXPECT_EQ(b->status, ReadStatus::data);
  ASSERT_EQ(b->events, 1u);
  EXPECT_EQ(out[0].t_us, 30);
  auto c = src->read_for(out, std::chrono::seconds(60), nullptr);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->status, ReadStatus::end);
  EXPECT_EQ(c->events, 0u);
  EXPECT_TRUE(src->at_end());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(30)) << "it waited";
  auto d = src->read_for(std::span<Event>{}, std::chrono::seconds(60), nullptr);  // empty out, after the end
  ASSERT_TRUE(d);
  EXPECT_EQ(d->status, ReadStatus::end);
}

TEST(EventSourceReadFor, AnEmptyBufferChangesNothing) {
  auto src = csv_source("t,x,y,p\n10,1,2,1\n");
  ASSERT_TRUE(src);
  auto a = src->read_for(std::span<Event>{}, std::chrono::microseconds(0), nullptr);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->status, ReadStatus::no_data);
  EXPECT_FALSE(src->at_end());
  std::vector<Event> out(4);
  auto b = src->read_for(out, std::chrono::microseconds(0), nullptr);
  ASSERT_TRUE(b);
  EXPECT_EQ(b->status, ReadStatus::data);
  EXPECT_EQ(b->events, 1u);
}

TEST(EventSourceReadFor, AnErrorComesAsFromRead) {
  auto src = csv_source("t,x,y,p\n10,1,2,1\nnot a line\n");
  ASSERT_TRUE(src);
  std::vector<Event> out(4);
  Result<TimedRead> r = src->read_for(out, std::chrono::microseconds(0), nullptr);
  for (int i = 0; i < 4 && r && r->status == ReadStatus::data; ++i) r = src->read_for(out, std::chrono::microseconds(0), nullptr);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("test.csv"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace evtr
