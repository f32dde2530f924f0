#include "evtr/hw/sim/live_sim.hpp"

#include <algorithm>

namespace evtr::sim {

LiveSim::LiveSim(std::unique_ptr<Simulator> sim, TimeUs step_us)
    : sim_(std::move(sim)), step_us_(std::max<TimeUs>(1, step_us)), base_(*this) {
  SimBase probe(*sim_);
  limits_ = probe.limits();
  odometry_ = sim_->odometry();
  truth_ = {sim_->now_us(), sim_->truth(), sim_->collided(), sim_->collision_us()};
  now_us_.store(sim_->now_us());
}

void LiveSim::step_to(TimeUs t_us, const EventSink& sink) {
  while (sim_->now_us() < t_us) {
    VelocityCommand cmd;
    {
      std::lock_guard lock(mutex_);
      cmd = command_;
    }
    if (!link_cut_.load()) cut_since_us_ = -1;
    else if (cut_since_us_ < 0) cut_since_us_ = sim_->now_us();
    if (cut_since_us_ >= 0 && sim_->now_us() - cut_since_us_ >= 500'000) cmd = {};  // the base's own watchdog
    sim_->command(cmd);
    const OdometrySample before = sim_->odometry();
    sim_->advance_to(std::min(t_us, sim_->now_us() + step_us_));
    const OdometrySample after = sim_->odometry();
    {
      std::lock_guard lock(mutex_);
      if (!link_cut_.load()) odometry_ = after;
      truth_ = {sim_->now_us(), sim_->truth(), sim_->collided(), sim_->collision_us()};
    }
    now_us_.store(sim_->now_us(), std::memory_order_release);
    auto& events = sim_->pending_events();
    if (sink && !camera_unplugged_.load()) sink(events, before, after);
    events.clear();
    sim_->pending_gray().clear();
  }
}

SimTruth LiveSim::truth() const {
  std::lock_guard lock(mutex_);
  return truth_;
}

Result<void> LiveSim::Base::command(const VelocityCommand& cmd) {
  std::lock_guard lock(owner_.mutex_);
  if (owner_.link_cut_.load()) return fail(ErrorCode::io, "sim: the base link is down");
  if (owner_.truth_.collided) return fail(ErrorCode::state, "sim: the robot has collided and cannot move");
  owner_.command_ = cmd;
  return {};
}

Result<OdometrySample> LiveSim::Base::odometry() {
  std::lock_guard lock(owner_.mutex_);
  if (owner_.link_cut_.load()) return fail(ErrorCode::io, "sim: the base link is down");
  return owner_.odometry_;
}

BaseLimits LiveSim::Base::limits() const noexcept { return owner_.limits_; }

}  // namespace evtr::sim
