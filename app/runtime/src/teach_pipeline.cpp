#include "evtr/app/teach_pipeline.hpp"

#include <algorithm>

#include "run_io.hpp"

namespace evtr::app {

Result<TeachPipeline> TeachPipeline::make(const MapParameters& p, const Binning& binning, const TeachPipelineOptions& options,
                                          TaughtNodeSink sink) {
  if (!sink) return fail(ErrorCode::invalid_argument, "teach pipeline: no node sink");
  auto framer = MapFramer::make(p, binning, p.window);
  if (!framer) return std::unexpected(framer.error());
  std::optional<TimeWindowFramer> timed;
  if (options.time_frames) {
    auto t = TimeWindowFramer::make(binning, p.time_window_us, p.time_stride_us);
    if (!t) return std::unexpected(t.error());
    timed.emplace(std::move(*t));
  }
  auto pending = std::make_shared<std::optional<TaughtNode>>();
  auto recorder = TeachRecorder::make({p.delta_d_m, p.delta_alpha_rad}, [pending](const MapNode& node, FrameView frame) -> Result<void> {
    pending->emplace(TaughtNode{node, BinaryFrame::from(frame), std::nullopt, std::nullopt});
    return {};
  });
  if (!recorder) return std::unexpected(recorder.error());
  return TeachPipeline(std::move(*framer), std::move(timed), std::move(*recorder), std::move(pending), std::move(sink),
                       p.frame.width, p.frame.height);
}

void TeachPipeline::feed_timed(std::span<const Event> events) {
  while (timed_ && !events.empty()) {
    events = events.subspan(timed_->push(events));
    if (timed_->frame_ready()) std::copy_n(timed_->frame().data, time_frame_.data.size(), time_frame_.data.begin());
  }
}

Result<void> TeachPipeline::push(std::span<const Event> events, const OdometrySpan& odometry, std::deque<GrayFrame>* grays) {
  events_ += events.size();
  std::span<const Event> rest = events;
  std::size_t timed_at = 0;  // events up to here went to the time window
  while (!rest.empty()) {
    const std::size_t used = framer_.push(rest);
    const std::size_t upto = static_cast<std::size_t>(rest.data() - events.data()) + used;
    rest = rest.subspan(used);
    if (!framer_.frame_ready()) continue;
    ++frames_;
    const TimeUs tf = framer_.frame_time_us();
    // The time window and the conventional camera up to the frame's time.
    feed_timed(events.subspan(timed_at, upto - timed_at));
    timed_at = upto;
    if (grays != nullptr) {
      while (!grays->empty() && grays->front().t_us <= tf) {
        gray_ = std::move(grays->front());
        grays->pop_front();
      }
      if (!gray_ && !grays->empty()) gray_ = grays->front();  // the very first frames: the first conventional frame
    }
    if (!odometry.known) {
      ++without_pose_;
      continue;
    }
    auto added = recorder_.add(framer_.frame(), detail::interpolate(odometry.before, odometry.after, tf), tf);
    if (!added) return std::unexpected(added.error());
    if (!*added) continue;
    TaughtNode node = std::move(**pending_);
    pending_->reset();
    if (timed_) node.time_frame = time_frame_;
    node.gray = gray_;
    if (auto ok = sink_(std::move(node)); !ok) return ok;
  }
  feed_timed(events.subspan(timed_at));
  if (grays != nullptr)
    while (!grays->empty()) {
      gray_ = std::move(grays->front());
      grays->pop_front();
    }
  return {};
}

}  // namespace evtr::app
