#include "evtr/frames/window.hpp"

#include <algorithm>

#include <fmt/format.h>

namespace evtr {

namespace {

// Any sum involving it stays negative and cannot overflow: two of them make exactly INT32_MIN.
constexpr std::int32_t kSentinel = -(std::int32_t{1} << 30);
// Pixel indices must stay below the sentinel's magnitude so that valid sums are never negative.
constexpr std::size_t kMaxFramePixels = std::size_t{1} << 30;

}  // namespace

namespace detail {

PixelLut PixelLut::from(const Binning& binning) {
  const Geometry s = binning.sensor();
  PixelLut lut;
  lut.max_x = static_cast<std::uint32_t>(s.width);
  lut.max_y = static_cast<std::uint32_t>(s.height);
  lut.col.assign(static_cast<std::size_t>(s.width) + 1, kSentinel);
  lut.row.assign(static_cast<std::size_t>(s.height) + 1, kSentinel);
  // Row 0 and column 0 always exist (the factor is at most the sensor size), so map() along the
  // first row / column yields the column index / row offset alone.
  for (int x = 0; x < s.width; ++x) {
    const std::int32_t c = binning.map(static_cast<std::uint16_t>(x), 0);
    if (c != Binning::kCropped) lut.col[static_cast<std::size_t>(x)] = c;
  }
  for (int y = 0; y < s.height; ++y) {
    const std::int32_t r = binning.map(0, static_cast<std::uint16_t>(y));
    if (r != Binning::kCropped) lut.row[static_cast<std::size_t>(y)] = r;
  }
  return lut;
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// CountWindowFramer

Result<CountWindowFramer> CountWindowFramer::make(const Binning& binning, std::size_t n_events, std::size_t stride) {
  if (n_events < 1) return fail(ErrorCode::invalid_argument, "count window: N (events per frame) must be at least 1");
  if (stride < 1) return fail(ErrorCode::invalid_argument, "count window: stride M must be at least 1");
  if (stride > n_events)
    return fail(ErrorCode::invalid_argument,
                fmt::format("count window: stride M = {} is larger than the window N = {}", stride, n_events));
  const Geometry f = binning.frame();
  if (static_cast<std::size_t>(f.width) * static_cast<std::size_t>(f.height) >= kMaxFramePixels)
    return fail(ErrorCode::invalid_argument, fmt::format("count window: frame {}x{} is too large", f.width, f.height));
  return CountWindowFramer(binning, n_events, stride);
}

CountWindowFramer::CountWindowFramer(const Binning& binning, std::size_t n, std::size_t m)
    : binning_(binning),
      lut_(detail::PixelLut::from(binning)),
      stride_(m),
      ring_(n, 0),
      counts_(static_cast<std::size_t>(binning.frame().width) * static_cast<std::size_t>(binning.frame().height), 0),
      mask_(counts_.size(), 0) {}

void CountWindowFramer::reset() noexcept {
  std::fill(counts_.begin(), counts_.end(), 0u);
  std::fill(mask_.begin(), mask_.end(), std::uint8_t{0});
  head_ = 0;
  filled_ = 0;
  since_frame_ = 0;
  frames_ = 0;
  cropped_ = 0;
  last_t_us_ = 0;
  ready_ = false;
}

std::size_t CountWindowFramer::push(std::span<const Event> events) noexcept {
  ready_ = false;
  // Everything the loops touch lives in locals: the mask stores are byte stores, which may alias
  // any member, so member state would be reloaded and stored on every event.
  const Event* const begin = events.data();
  const Event* const end = begin + events.size();
  const Event* p = begin;
  const detail::PixelLut& lut = lut_;
  std::int32_t* const ring = ring_.data();
  std::uint32_t* const counts = counts_.data();
  std::uint8_t* const mask = mask_.data();
  const std::size_t n = ring_.size();
  std::size_t head = head_;
  std::uint64_t cropped = cropped_;
  TimeUs last_t = last_t_us_;
  bool completed = false;

  // Filling: nothing leaves the window until it holds N events; the N-th completes frame 0.
  if (filled_ < n) {
    std::size_t filled = filled_;
    while (p != end) {
      const Event& e = *p++;
      const std::int32_t px = lut(e.x, e.y);
      if (px < 0) {
        ++cropped;
        continue;
      }
      const auto upx = static_cast<std::size_t>(px);
      ring[head] = px;
      if (++head == n) head = 0;
      ++counts[upx];
      mask[upx] = 1;
      last_t = e.t_us;
      if (++filled == n) {
        completed = true;
        break;
      }
    }
    filled_ = filled;
    since_frame_ = 0;
  } else {
    // Full: each in-frame event replaces the oldest; the M-th since the last frame completes one.
    std::size_t remaining = stride_ - since_frame_;
    while (p != end) {
      const Event& e = *p++;
      const std::int32_t px = lut(e.x, e.y);
      if (px < 0) {
        ++cropped;
        continue;
      }
      const auto old = static_cast<std::size_t>(ring[head]);
      const auto upx = static_cast<std::size_t>(px);
      ring[head] = px;
      if (++head == n) head = 0;
      // Remove before adding, so that old == px leaves the pixel active. Stores without branches:
      // the 0 <-> 1 transitions are unpredictable.
      mask[old] = static_cast<std::uint8_t>(--counts[old] != 0);
      ++counts[upx];
      mask[upx] = 1;
      last_t = e.t_us;
      if (--remaining == 0) {
        completed = true;
        break;
      }
    }
    since_frame_ = completed ? 0 : stride_ - remaining;
  }

  head_ = head;
  cropped_ = cropped;
  last_t_us_ = last_t;
  if (completed) {
    ++frames_;
    ready_ = true;
  }
  return static_cast<std::size_t>(p - begin);
}

// ---------------------------------------------------------------------------------------------
// TimeWindowFramer

Result<TimeWindowFramer> TimeWindowFramer::make(const Binning& binning, TimeUs duration_us, TimeUs stride_us) {
  if (duration_us < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("time window: duration {} us must be at least 1 us", duration_us));
  if (stride_us < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("time window: stride {} us must be at least 1 us", stride_us));
  if (stride_us > duration_us)
    return fail(ErrorCode::invalid_argument,
                fmt::format("time window: stride {} us is longer than the duration {} us", stride_us, duration_us));
  const Geometry f = binning.frame();
  if (static_cast<std::size_t>(f.width) * static_cast<std::size_t>(f.height) >= kMaxFramePixels)
    return fail(ErrorCode::invalid_argument, fmt::format("time window: frame {}x{} is too large", f.width, f.height));
  return TimeWindowFramer(binning, duration_us, stride_us);
}

TimeWindowFramer::TimeWindowFramer(const Binning& binning, TimeUs duration, TimeUs stride)
    : binning_(binning),
      lut_(detail::PixelLut::from(binning)),
      duration_us_(duration),
      stride_us_(stride),
      queue_(1024),
      counts_(static_cast<std::size_t>(binning.frame().width) * static_cast<std::size_t>(binning.frame().height), 0),
      mask_(counts_.size(), 0) {}

void TimeWindowFramer::reset() noexcept {
  std::fill(counts_.begin(), counts_.end(), 0u);
  std::fill(mask_.begin(), mask_.end(), std::uint8_t{0});
  q_head_ = 0;
  q_size_ = 0;
  started_ = false;
  next_end_us_ = 0;
  frame_end_us_ = 0;
  window_count_ = 0;
  frames_ = 0;
  cropped_ = 0;
  ready_ = false;
}

void TimeWindowFramer::expire(TimeUs start_us) noexcept {
  const std::size_t cap = queue_.size();  // a power of two
  while (q_size_ > 0 && queue_[q_head_].t_us < start_us) {
    const auto px = static_cast<std::size_t>(queue_[q_head_].pixel);
    mask_[px] = static_cast<std::uint8_t>(--counts_[px] != 0);
    q_head_ = (q_head_ + 1) & (cap - 1);
    --q_size_;
  }
}

void TimeWindowFramer::enqueue(Entry e) noexcept {
  if (q_size_ == queue_.size()) {
    // Grow in order (oldest first) to twice the size; the only allocation, and it stops once the
    // ring holds the busiest window so far.
    std::vector<Entry> grown(queue_.size() * 2);
    for (std::size_t i = 0; i < q_size_; ++i) grown[i] = queue_[(q_head_ + i) & (queue_.size() - 1)];
    queue_.swap(grown);
    q_head_ = 0;
  }
  queue_[(q_head_ + q_size_) & (queue_.size() - 1)] = e;
  ++q_size_;
}

std::size_t TimeWindowFramer::push(std::span<const Event> events) noexcept {
  // The window completed by the previous push() stayed intact for frame(); only now does the
  // next window drop the events before its start.
  if (ready_) {
    expire(next_end_us_ - duration_us_);
    ready_ = false;
  }
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    if (!started_) {
      started_ = true;
      next_end_us_ = e.t_us + duration_us_;
    }
    if (e.t_us >= next_end_us_) {
      frame_end_us_ = next_end_us_;
      window_count_ = q_size_;
      next_end_us_ += stride_us_;
      ++frames_;
      ready_ = true;
      return i;  // e belongs to a later window
    }
    const std::int32_t px = lut_(e.x, e.y);
    if (px < 0) {
      ++cropped_;
      continue;
    }
    if (e.t_us < next_end_us_ - duration_us_) continue;  // out of order, older than the window
    enqueue({e.t_us, px});
    const auto upx = static_cast<std::size_t>(px);
    ++counts_[upx];
    mask_[upx] = 1;
  }
  return events.size();
}

}  // namespace evtr
