#pragma once
// Drives a framer with randomly sized chunks and compares every frame it completes with a
// from-scratch recomputation from the whole stream.

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <span>
#include <vector>

#include "evtr/frames/window.hpp"
#include "stream_util.hpp"

namespace evtr::test {

/// What a run produced.
struct WindowRun {
  std::uint64_t frames = 0;
};

/// Count window: frame k must be the pixels hit by in-frame events [kM, kM + N), completed by
/// the (kM + N)-th in-frame event, for every k the stream allows.
inline WindowRun check_count_window(const std::vector<Event>& events, const Binning& binning, std::size_t n,
                                    std::size_t m, std::uint32_t seed, std::size_t max_chunk) {
  WindowRun run;
  auto framer = CountWindowFramer::make(binning, n, m);
  EXPECT_TRUE(framer.has_value());
  if (!framer) return run;
  const std::size_t pixels = static_cast<std::size_t>(binning.frame().width) * static_cast<std::size_t>(binning.frame().height);
  std::vector<std::int32_t> in_frame;  // pixel of every in-frame event, in order
  std::vector<TimeUs> times;
  std::vector<std::uint8_t> is_in(events.size(), 0);
  std::uint64_t cropped = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    const std::int32_t p = binning.map(events[i].x, events[i].y);
    if (p == Binning::kCropped) {
      ++cropped;
    } else {
      in_frame.push_back(p);
      times.push_back(events[i].t_us);
      is_in[i] = 1;
    }
  }
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> chunk(0, max_chunk);
  std::size_t pos = 0, consumed_in = 0;
  std::size_t mismatches = 0;
  while (pos < events.size()) {
    const std::size_t len = std::min(chunk(rng), events.size() - pos);
    const std::size_t used = framer->push(std::span<const Event>(events).subspan(pos, len));
    EXPECT_LE(used, len);
    for (std::size_t i = pos; i < pos + used; ++i) consumed_in += is_in[i];
    pos += used;
    if (!framer->frame_ready()) {
      EXPECT_EQ(used, len) << "push() stopped without completing a frame";
      continue;
    }
    EXPECT_GT(used, 0u);
    EXPECT_TRUE(is_in[pos - 1]) << "the completing event must be an in-frame one";
    EXPECT_GE(consumed_in, n);
    EXPECT_EQ((consumed_in - n) % m, 0u) << "frame completed off the stride";
    const std::size_t k = (consumed_in - n) / m;
    EXPECT_EQ(k, run.frames);
    ++run.frames;
    EXPECT_EQ(framer->frames(), run.frames);
    EXPECT_EQ(framer->size(), n);
    EXPECT_EQ(framer->frame_time_us(), times[k * m + n - 1]);
    if (!same(framer->frame(), mask_of(in_frame, k * m, k * m + n, pixels)) && ++mismatches <= 5)
      ADD_FAILURE() << "frame " << k << " differs from the recomputation";
  }
  const std::uint64_t expected = in_frame.size() >= n ? (in_frame.size() - n) / m + 1 : 0;
  EXPECT_EQ(run.frames, expected);
  EXPECT_EQ(framer->cropped(), cropped);
  EXPECT_EQ(mismatches, 0u);
  return run;
}

/// Time window: frame k must be the pixels hit by in-frame events with t in
/// [t0 + kS, t0 + kS + D), completed by the first event at or after its end (not consumed).
inline WindowRun check_time_window(const std::vector<Event>& events, const Binning& binning, TimeUs duration,
                                   TimeUs stride, std::uint32_t seed, std::size_t max_chunk) {
  WindowRun run;
  auto framer = TimeWindowFramer::make(binning, duration, stride);
  EXPECT_TRUE(framer.has_value());
  if (!framer || events.empty()) return run;
  const std::size_t pixels = static_cast<std::size_t>(binning.frame().width) * static_cast<std::size_t>(binning.frame().height);
  std::vector<TimeUs> all_times;
  for (const auto& e : events) all_times.push_back(e.t_us);
  const TimeUs t0 = events.front().t_us;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> chunk(0, max_chunk);
  std::size_t pos = 0, mismatches = 0;
  while (pos < events.size()) {
    const std::size_t len = std::min(chunk(rng), events.size() - pos);
    const std::size_t used = framer->push(std::span<const Event>(events).subspan(pos, len));
    pos += used;
    if (!framer->frame_ready()) {
      EXPECT_EQ(used, len);
      continue;
    }
    const TimeUs start = t0 + static_cast<TimeUs>(run.frames) * stride, end = start + duration;
    ++run.frames;
    EXPECT_EQ(framer->frames(), run.frames);
    EXPECT_EQ(framer->frame_time_us(), end);
    EXPECT_LT(pos, events.size());
    if (pos < events.size()) {
      EXPECT_GE(events[pos].t_us, end) << "completed before its end";
    }
    if (pos > 0) {
      EXPECT_LT(events[pos - 1].t_us, end) << "consumed an event of a later window";
    }
    const auto lo = static_cast<std::size_t>(std::lower_bound(all_times.begin(), all_times.end(), start) - all_times.begin());
    const auto hi = static_cast<std::size_t>(std::lower_bound(all_times.begin(), all_times.end(), end) - all_times.begin());
    std::vector<std::uint8_t> mask(pixels, 0);
    std::size_t count = 0;
    for (std::size_t i = lo; i < hi; ++i) {
      const std::int32_t p = binning.map(events[i].x, events[i].y);
      if (p == Binning::kCropped) continue;
      mask[static_cast<std::size_t>(p)] = 1;
      ++count;
    }
    EXPECT_EQ(framer->size(), count);
    if (!same(framer->frame(), mask) && ++mismatches <= 5)
      ADD_FAILURE() << "window [" << start << ", " << end << ") differs from the recomputation";
  }
  // Every window whose end the stream reached has been produced.
  const TimeUs last = events.back().t_us;
  const std::uint64_t expected = last - t0 >= duration ? static_cast<std::uint64_t>((last - t0 - duration) / stride) + 1 : 0;
  EXPECT_EQ(run.frames, expected);
  EXPECT_EQ(mismatches, 0u);
  return run;
}

}  // namespace evtr::test
