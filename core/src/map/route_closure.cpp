#include "evtr/map/route_closure.hpp"

#include <cmath>

#include <fmt/format.h>

namespace evtr {

RouteClosure route_closure(std::span<const Pose2> poses, double delta_d_m, double delta_alpha_rad, const ClosureRule& rule) {
  RouteClosure c;
  if (poses.size() < 3) {
    c.why = fmt::format("the route has {} node{}: a loop needs at least three", poses.size(), poses.size() == 1 ? "" : "s");
    return c;
  }
  for (std::size_t i = 1; i < poses.size(); ++i) c.length_m += (poses[i].t() - poses[i - 1].t()).norm();
  const Pose2& first = poses.front();
  const Pose2& last = poses.back();
  c.gap_m = (first.t() - last.t()).norm();
  c.heading_rad = wrap_angle(first.yaw_rad - last.yaw_rad);
  c.T_last_first = last.inverse() * first;
  const double max_gap_m = rule.distance_steps * delta_d_m;
  const double max_heading_rad = rule.heading_steps * delta_alpha_rad;
  const double min_length_m = rule.min_length_steps * delta_d_m;
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  if (c.gap_m > max_gap_m)
    c.why = fmt::format("its last node is {:.2f} m from node 0, more than {} Delta_d = {:.2f} m", c.gap_m, rule.distance_steps,
                        max_gap_m);
  else if (std::fabs(c.heading_rad) > max_heading_rad)
    c.why = fmt::format("its last node ends {:.2f} m from node 0 but heads {:.0f} deg away from it, more than {} Delta_alpha = {:.0f} deg",
                        c.gap_m, c.heading_rad * kDeg, rule.heading_steps, max_heading_rad * kDeg);
  else if (c.length_m < min_length_m)
    c.why = fmt::format("it is {:.2f} m long, less than {} Delta_d = {:.2f} m", c.length_m, rule.min_length_steps, min_length_m);
  else {
    c.closed = true;
    c.why = fmt::format("its last node is {:.2f} m from node 0, heading {:.1f} deg apart, over {:.1f} m", c.gap_m,
                        c.heading_rad * kDeg, c.length_m);
  }
  return c;
}

}  // namespace evtr
