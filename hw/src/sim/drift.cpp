#include "evtr/hw/sim/drift.hpp"

#include <algorithm>
#include <cmath>

#include "evtr/hw/sim/simulator.hpp"

namespace evtr::sim {

Result<DriftResult> odometry_only_repeat(const World& world, const Route& route, std::uint64_t teach_seed,
                                         std::uint64_t repeat_seed, const RobotConfig& robot) {
  SimConfig cfg;
  cfg.events = false;
  cfg.gray = false;
  cfg.robot = robot;
  constexpr TimeUs kPeriod = 20'000;
  const TimeUs limit = from_seconds(10.0 * route.length_m() / route.speed_mps + 600.0);

  // Teach on ground truth; the map keeps what the odometry said at the end of every step.
  cfg.seed = teach_seed;
  auto teach = Simulator::make(world, cfg, route.start);
  if (!teach) return std::unexpected(teach.error());
  Simulator& ts = **teach;
  ScriptedOperator op(route);
  // The taught path as the teach's odometry saw it: a point every 0.2 m (the paper's node
  // spacing) and at the end of every step; in-place turns by the angle the odometry measured.
  Route taught = route;
  taught.steps.clear();
  double odom_turn = 0.0, last_yaw = ts.odometry().T_odom_base.yaw_rad;
  Eigen::Vector2d last_point = ts.odometry().T_odom_base.t();
  std::size_t step = 0;
  for (TimeUs t = 0; !op.done() && !ts.collided() && t < limit;) {
    ts.command(op.update(ts.truth()));
    t += kPeriod;
    ts.advance_to(t);
    const Pose2& o = ts.odometry().T_odom_base;
    odom_turn += wrap_angle(o.yaw_rad - last_yaw);
    last_yaw = o.yaw_rad;
    if (step < route.steps.size() && !route.steps[step].is_turn && (o.t() - last_point).norm() >= 0.2) {
      taught.steps.push_back(RouteStep{false, o.t(), 0.0, route.steps[step].speed_mps});
      last_point = o.t();
    }
    while (step < op.steps_done()) {
      if (route.steps[step].is_turn) {
        taught.steps.push_back(RouteStep{true, {0, 0}, odom_turn, 0.0});
      } else if ((o.t() - last_point).norm() > 0.01) {
        taught.steps.push_back(RouteStep{false, o.t(), 0.0, route.steps[step].speed_mps});
        last_point = o.t();
      }
      odom_turn = 0.0;
      ++step;
    }
  }
  if (!op.done()) return fail(ErrorCode::state, world.name + "/" + route.name + ": the teach run did not finish");
  const Eigen::Vector2d taught_end_gt = ts.truth().t();

  // Repeat from odometry: same start pose, another run of errors.
  cfg.seed = repeat_seed;
  auto rep = Simulator::make(world, cfg, route.start);
  if (!rep) return std::unexpected(rep.error());
  Simulator& rs = **rep;
  ScriptedOperator rop(taught);
  for (TimeUs t = 0; !rop.done() && !rs.collided() && t < limit;) {
    rs.command(rop.update(rs.odometry().T_odom_base));
    t += kPeriod;
    rs.advance_to(t);
  }
  DriftResult r;
  r.route_m = route.length_m();
  r.travelled_m = rs.robot().distance_m();
  r.collided = rs.collided();
  r.fraction = r.collided ? std::min(1.0, r.travelled_m / std::max(1e-9, r.route_m)) : 1.0;
  r.final_error_m = (rs.truth().t() - taught_end_gt).norm();
  return r;
}

}  // namespace evtr::sim
