#pragma once
/// Event windows that turn a stream of events into binary frames:
/// a sliding fixed-count window (the method) and a fixed-time window (the ablation).

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/events/event.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/frames/frame.hpp"

namespace evtr {

namespace detail {
/// Sensor pixel -> frame pixel lookup for the framers' per-event loops: unlike Binning::map() it
/// has no branches (out-of-sensor coordinates are clamped onto a sentinel entry, and any sentinel
/// makes the sum negative).
struct PixelLut {
  std::vector<std::int32_t> col;  ///< sensor x (clamped to width) -> frame column, or a large negative
  std::vector<std::int32_t> row;  ///< sensor y (clamped to height) -> row * frame width, or a large negative
  std::uint32_t max_x = 0;        ///< sensor width: the sentinel entry of `col`
  std::uint32_t max_y = 0;        ///< sensor height: the sentinel entry of `row`

  /// The same lookup as `binning`, as tables.
  static PixelLut from(const Binning& binning);
  /// Frame pixel index of a sensor pixel, or a negative number when it is cropped.
  std::int32_t operator()(std::uint16_t x, std::uint16_t y) const noexcept {
    const std::uint32_t xi = x < max_x ? x : max_x;
    const std::uint32_t yi = y < max_y ? y : max_y;
    return row[yi] + col[xi];
  }
};
}  // namespace detail

/// Sliding window of the last N events, advancing by M events (paper III-A). Keeps per-pixel
/// counts incrementally, so a frame costs O(M). Frame k covers in-frame events [kM, kM + N); no
/// frame is produced before N events have arrived. Cropped events (see Binning) are not counted.
/// Single-threaded; allocation-free after construction.
class CountWindowFramer {
 public:
  /// Errors when N < 1, M < 1, M > N, or a frame of 2^30 pixels or more.
  static Result<CountWindowFramer> make(const Binning& binning, std::size_t n_events, std::size_t stride);

  /// Consumes events until one completes a frame (then frame_ready() is true) or all are used;
  /// returns how many were consumed.
  std::size_t push(std::span<const Event> events) noexcept;

  /// True right after push() completed a frame; cleared by the next push().
  bool frame_ready() const noexcept { return ready_; }
  /// The current window as a binary frame; valid until the next push().
  FrameView frame() const noexcept { return {binning_.frame().width, binning_.frame().height, mask_.data()}; }
  /// Timestamp of the newest event in the window.
  TimeUs frame_time_us() const noexcept { return last_t_us_; }
  /// Frames completed so far.
  std::uint64_t frames() const noexcept { return frames_; }
  /// Events cropped by the binning so far.
  std::uint64_t cropped() const noexcept { return cropped_; }
  /// Events currently in the window (N once full).
  std::size_t size() const noexcept { return filled_; }
  /// Forgets all events and zeroes the counters (frames, cropped), as if just made.
  void reset() noexcept;

  /// Window size N.
  std::size_t n_events() const noexcept { return ring_.size(); }
  /// Stride M.
  std::size_t stride() const noexcept { return stride_; }

 private:
  CountWindowFramer(const Binning& binning, std::size_t n, std::size_t m);
  Binning binning_;
  detail::PixelLut lut_;
  std::size_t stride_ = 1;
  std::vector<std::int32_t> ring_;    // pixel index of each event in the window, oldest at head_
  std::vector<std::uint32_t> counts_; // events per frame pixel in the window
  std::vector<std::uint8_t> mask_;    // counts_ > 0
  std::size_t head_ = 0;              // ring position of the oldest event (next to overwrite)
  std::size_t filled_ = 0;
  std::size_t since_frame_ = 0;       // events since the last frame
  std::uint64_t frames_ = 0;
  std::uint64_t cropped_ = 0;
  TimeUs last_t_us_ = 0;
  bool ready_ = false;
};

/// Fixed-time window for the ablation: frame k covers [t0 + k*stride, t0 + k*stride + duration)
/// where t0 is the first event's time; it completes when an event at or after its end arrives
/// (that event is not consumed: it belongs to a later window). Every window is produced, also
/// empty ones during a gap in the stream. Events are expected in time order; one older than the
/// window being filled is dropped. Cropped events are not counted. Memory grows with the number
/// of events in one window (push() then allocates; an allocation failure terminates).
/// Single-threaded.
class TimeWindowFramer {
 public:
  /// Errors when duration < 1 us, stride < 1 us, or stride > duration.
  static Result<TimeWindowFramer> make(const Binning& binning, TimeUs duration_us, TimeUs stride_us);

  /// Consumes events until a frame completes or all are used; returns how many were consumed.
  std::size_t push(std::span<const Event> events) noexcept;

  /// True right after push() completed a frame; cleared by the next push().
  bool frame_ready() const noexcept { return ready_; }
  /// The completed window as a binary frame; valid until the next push().
  FrameView frame() const noexcept { return {binning_.frame().width, binning_.frame().height, mask_.data()}; }
  /// End time (exclusive) of the completed window.
  TimeUs frame_time_us() const noexcept { return frame_end_us_; }
  /// Frames completed so far.
  std::uint64_t frames() const noexcept { return frames_; }
  /// Events in the completed window.
  std::size_t size() const noexcept { return window_count_; }
  /// Events cropped by the binning so far.
  std::uint64_t cropped() const noexcept { return cropped_; }
  /// Forgets all events and zeroes the counters, as if just made.
  void reset() noexcept;

 private:
  TimeWindowFramer(const Binning& binning, TimeUs duration, TimeUs stride);
  struct Entry { TimeUs t_us; std::int32_t pixel; };
  void expire(TimeUs start_us) noexcept;
  void enqueue(Entry e) noexcept;
  Binning binning_;
  detail::PixelLut lut_;
  TimeUs duration_us_ = 1;
  TimeUs stride_us_ = 1;
  std::vector<Entry> queue_;          // ring of events not yet expired, grows as needed
  std::size_t q_head_ = 0, q_size_ = 0;
  std::vector<std::uint32_t> counts_;
  std::vector<std::uint8_t> mask_;
  bool started_ = false;
  TimeUs next_end_us_ = 0;            // end of the window being filled
  TimeUs frame_end_us_ = 0;
  std::size_t window_count_ = 0;
  std::uint64_t frames_ = 0;
  std::uint64_t cropped_ = 0;
  bool ready_ = false;
};

}  // namespace evtr
