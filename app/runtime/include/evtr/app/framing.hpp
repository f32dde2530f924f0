#pragma once
/// The event window a map was made with, for commands that replay events against a map or build
/// one (`evtr map build`, `evtr eval`).

#include <cstddef>
#include <optional>
#include <span>

#include "evtr/common/result.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/map/map_store.hpp"

namespace evtr::app {

/// Makes the framer of `p` (count or time window) on `binning` and calls `run(framer)`, which
/// returns Result<void>; errors from making the framer are returned as they are.
template <class Run>
Result<void> with_map_framer(const MapParameters& p, const Binning& binning, Run&& run) {
  if (p.window == FrameWindow::count) {
    auto framer = CountWindowFramer::make(binning, static_cast<std::size_t>(p.n_events),
                                          static_cast<std::size_t>(p.stride_events));
    if (!framer) return std::unexpected(framer.error());
    return run(*framer);
  }
  auto framer = TimeWindowFramer::make(binning, p.time_window_us, p.time_stride_us);
  if (!framer) return std::unexpected(framer.error());
  return run(*framer);
}

/// The odometry around a span of events: a frame made in it gets the pose interpolated between the
/// two (clamped to them), or none when `known` is false (a recording's events before its
/// odometry log starts: framed, so the windows slide as they would, but given no pose).
struct OdometrySpan {
  OdometrySample before;  ///< at or before the first event
  OdometrySample after;   ///< at or after the last event
  bool known = true;      ///< false: no odometry for these events
};

/// The framer of a map's window kind, or of the other kind (the time-window ablation repeats a
/// count-window map with time windows): one type for drivers that do not care which.
/// Single-threaded: owned by the thread that frames (the repeat loop, or the live source thread).
class MapFramer {
 public:
  /// The framer for `window` with the map's window parameters, on `binning`.
  static Result<MapFramer> make(const MapParameters& p, const Binning& binning, FrameWindow window) {
    MapFramer f;
    if (window == FrameWindow::count) {
      auto c = CountWindowFramer::make(binning, static_cast<std::size_t>(p.n_events), static_cast<std::size_t>(p.stride_events));
      if (!c) return std::unexpected(c.error());
      f.count_.emplace(std::move(*c));
    } else {
      auto t = TimeWindowFramer::make(binning, p.time_window_us, p.time_stride_us);
      if (!t) return std::unexpected(t.error());
      f.time_.emplace(std::move(*t));
    }
    return f;
  }
  /// Consumes events until one completes a frame or all are used; returns how many were consumed.
  std::size_t push(std::span<const Event> events) noexcept { return count_ ? count_->push(events) : time_->push(events); }
  /// True right after push() completed a frame.
  bool frame_ready() const noexcept { return count_ ? count_->frame_ready() : time_->frame_ready(); }
  /// The current frame; valid until the next push().
  FrameView frame() const noexcept { return count_ ? count_->frame() : time_->frame(); }
  /// Its time: the newest event of the window.
  TimeUs frame_time_us() const noexcept { return count_ ? count_->frame_time_us() : time_->frame_time_us(); }
  /// Frames completed so far.
  std::uint64_t frames() const noexcept { return count_ ? count_->frames() : time_->frames(); }

 private:
  MapFramer() = default;
  std::optional<CountWindowFramer> count_;
  std::optional<TimeWindowFramer> time_;
};

}  // namespace evtr::app
