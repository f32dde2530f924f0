#include "evtr/map/teach_recorder.hpp"

#include <cmath>

#include <fmt/format.h>

namespace evtr {

Result<TeachRecorder> TeachRecorder::make(const TeachConfig& config, NodeSink sink) {
  if (!(config.delta_d_m > 0.0) || !std::isfinite(config.delta_d_m))
    return fail(ErrorCode::invalid_argument, fmt::format("teach: Delta_d must be > 0 m (got {})", config.delta_d_m));
  if (!(config.delta_alpha_rad > 0.0) || !std::isfinite(config.delta_alpha_rad))
    return fail(ErrorCode::invalid_argument,
                fmt::format("teach: Delta_alpha must be > 0 rad (got {})", config.delta_alpha_rad));
  if (!sink) return fail(ErrorCode::invalid_argument, "teach: no node sink");
  return TeachRecorder(config, std::move(sink));
}

void TeachRecorder::reset() noexcept {
  last_.reset();
  next_id_ = 0;
  width_ = height_ = 0;
  last_t_us_ = 0;
  started_ = false;
}

Result<bool> TeachRecorder::add(FrameView frame, const Pose2& T_odom_base, TimeUs t_us) {
  if (frame.width < 1 || frame.height < 1 || frame.data == nullptr)
    return fail(ErrorCode::invalid_argument, "teach: empty frame");
  if (started_) {
    if (frame.width != width_ || frame.height != height_)
      return fail(ErrorCode::invalid_argument, fmt::format("teach: frame is {}x{} but the teach's frames are {}x{}",
                                                           frame.width, frame.height, width_, height_));
    if (t_us < last_t_us_)
      return fail(ErrorCode::invalid_argument,
                  fmt::format("teach: frame time {} us goes back (previous {} us)", t_us, last_t_us_));
  }
  MapNode node{next_id_, t_us, T_odom_base, NodeKind::normal};
  if (last_) {
    const double moved_m = (T_odom_base.t() - last_->T_odom_base.t()).norm();
    const double turned_rad = std::fabs(wrap_angle(T_odom_base.yaw_rad - last_->T_odom_base.yaw_rad));
    // The tolerances let a trajectory sampled right at a step (0.2 m = 20 x 1 cm) land on it
    // despite rounding, instead of one sample later.
    if (moved_m < config_.delta_d_m - 1e-9 && turned_rad < config_.delta_alpha_rad - 1e-9) {
      started_ = true;
      last_t_us_ = t_us;
      return false;
    }
    if (moved_m < 0.5 * config_.delta_d_m) node.kind = NodeKind::turning;
  }
  // The sink runs before the recorder advances: if storing fails, the same node can be offered again.
  if (auto ok = sink_(node, frame); !ok) return std::unexpected(ok.error());
  started_ = true;
  width_ = frame.width;
  height_ = frame.height;
  last_t_us_ = t_us;
  last_ = node;
  ++next_id_;
  return true;
}

}  // namespace evtr
