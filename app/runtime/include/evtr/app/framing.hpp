#pragma once
/// The event window a map was made with, for commands that replay events against a map or build
/// one (`evtr map build`, `evtr eval`).

#include <cstddef>

#include "evtr/common/result.hpp"
#include "evtr/frames/binning.hpp"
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

}  // namespace evtr::app
