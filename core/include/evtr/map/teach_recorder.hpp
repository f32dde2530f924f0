#pragma once
/// The teach recorder (paper III-B): decides which frames become map nodes as the robot is driven.

#include <cstdint>
#include <functional>
#include <numbers>
#include <optional>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/map/map_node.hpp"

namespace evtr {

/// When the recorder stores a node (defaults: the paper's Table III).
struct TeachConfig {
  double delta_d_m = 0.2;                                ///< Delta_d: distance since the last node
  double delta_alpha_rad = 15.0 * std::numbers::pi / 180.0;  ///< Delta_alpha: heading change since the last node
};

/// Receives each complete node with its frame (the view is valid only during the call); an
/// error from the sink (e.g. a failed write) is returned by TeachRecorder::add().
using NodeSink = std::function<Result<void>(const MapNode& node, FrameView frame)>;

/// Turns (frame, odometry pose, time) samples into map nodes: the first frame is node 0, then a
/// node whenever the robot moved Delta_d or turned Delta_alpha since the last node. A node closer
/// than Delta_d / 2 to the previous one is a turning node (Dall'Osto's rule: it was stored for
/// the heading change, so its position says little about progress along the route).
/// Pure and single-threaded: no I/O, no clock; the sink does the storing.
class TeachRecorder {
 public:
  /// Errors when Delta_d or Delta_alpha is not positive and finite, or the sink is empty.
  static Result<TeachRecorder> make(const TeachConfig& config, NodeSink sink);

  /// Offers one frame; returns true when it became a node. Errors (nothing stored) for an empty
  /// frame, a frame size differing from the first frame's, time going back, or the sink's error.
  Result<bool> add(FrameView frame, const Pose2& T_odom_base, TimeUs t_us);

  /// Nodes stored so far.
  std::uint32_t nodes() const noexcept { return next_id_; }
  /// The last stored node, if any.
  const std::optional<MapNode>& last_node() const noexcept { return last_; }
  /// The configuration.
  const TeachConfig& config() const noexcept { return config_; }
  /// Forgets all nodes, so the next frame is node 0 again.
  void reset() noexcept;

 private:
  TeachRecorder(const TeachConfig& config, NodeSink sink) : config_(config), sink_(std::move(sink)) {}
  TeachConfig config_;
  NodeSink sink_;
  std::optional<MapNode> last_;
  std::uint32_t next_id_ = 0;
  int width_ = 0, height_ = 0;  // of the first frame; every later frame must match
  TimeUs last_t_us_ = 0;
  bool started_ = false;        // a frame was offered since make()/reset()
};

}  // namespace evtr
