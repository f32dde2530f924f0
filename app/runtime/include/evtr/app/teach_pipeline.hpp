#pragma once
/// The teach pipeline (DESIGN.md section 4, docs/runtime.md): events with the odometry around
/// them in, map nodes out. It frames the events with the map's window, lets the TeachRecorder
/// (paper III-B) pick the nodes, and hands each node with its frames to a sink: the map writer
/// directly (stepped drivers: `sim teach`, `map build`) or a must-keep queue to the writer thread
/// (the live driver). For the baselines it can also keep, per node, the fixed-time-window frame
/// and the newest conventional camera frame. Pure: no clock, no thread, no file.

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <span>

#include "evtr/app/framing.hpp"
#include "evtr/common/result.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/events/event.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/frames/gray_source.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/map/teach_recorder.hpp"

namespace evtr::app {

/// One node of a teach with everything the map stores for it.
struct TaughtNode {
  MapNode node;                 ///< id, pose, time, turning
  BinaryFrame frame;            ///< the map's frame (its window kind)
  std::optional<BinaryFrame> time_frame;  ///< the fixed-time-window frame at the node (TeachPipelineOptions::time_frames)
  std::optional<GrayFrame> gray;          ///< the newest conventional frame at the node (when conventional frames come)
};

/// Takes each node (moved in); an error stops the teach with it.
using TaughtNodeSink = std::function<Result<void>(TaughtNode&& node)>;

/// What the pipeline keeps beside the map's own frames.
struct TeachPipelineOptions {
  bool time_frames = false;  ///< also frame with the map's fixed time window (the event-time baseline)
};

/// Single-threaded: owned by the thread that frames (the stepped loop, or the live source thread).
class TeachPipeline {
 public:
  /// Frames with `p`'s window on `binning`; nodes by `p`'s Delta_d and Delta_alpha.
  static Result<TeachPipeline> make(const MapParameters& p, const Binning& binning, const TeachPipelineOptions& options,
                                    TaughtNodeSink sink);

  /// Events in time order with the odometry around them: a frame's pose is interpolated in it, and
  /// a frame made where the odometry is not known has no pose and is not offered. `grays`, when
  /// given, are the conventional frames of the same span in time order; those used are removed.
  Result<void> push(std::span<const Event> events, const OdometrySpan& odometry, std::deque<GrayFrame>* grays = nullptr);

  /// Nodes made so far.
  std::uint32_t nodes() const noexcept { return recorder_.nodes(); }
  /// Frames made so far, and of them those without a pose.
  std::uint64_t frames() const noexcept { return frames_; }
  std::uint64_t frames_without_pose() const noexcept { return without_pose_; }
  /// Events pushed so far.
  std::uint64_t events() const noexcept { return events_; }

 private:
  TeachPipeline(MapFramer framer, std::optional<TimeWindowFramer> timed, TeachRecorder recorder,
                std::shared_ptr<std::optional<TaughtNode>> pending, TaughtNodeSink sink, int width, int height)
      : framer_(std::move(framer)), timed_(std::move(timed)), recorder_(std::move(recorder)), pending_(std::move(pending)),
        sink_(std::move(sink)),
        time_frame_{width, height, std::vector<std::uint8_t>(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0)} {}
  void feed_timed(std::span<const Event> events);

  MapFramer framer_;
  std::optional<TimeWindowFramer> timed_;
  TeachRecorder recorder_;
  // The node the recorder just stored (its sink fills it; shared so that the pipeline can move).
  std::shared_ptr<std::optional<TaughtNode>> pending_;
  TaughtNodeSink sink_;
  BinaryFrame time_frame_;  // the newest time-window frame (all zero before the first)
  std::optional<GrayFrame> gray_;
  std::uint64_t frames_ = 0, without_pose_ = 0, events_ = 0;
};

}  // namespace evtr::app
