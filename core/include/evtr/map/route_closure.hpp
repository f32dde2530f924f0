#pragma once
/// Whether a taught route closes on itself (a loop that can be repeated lap after lap), decided
/// from the poses of its nodes in one consistent frame. The one rule every lap-repeating caller
/// uses (docs/repeat.md, "Laps").

#include <span>
#include <string>

#include "evtr/common/pose.hpp"

namespace evtr {

/// The tolerances of the rule, in the map's own steps.
struct ClosureRule {
  double distance_steps = 1.5;  ///< the last node is within this many Delta_d of node 0 ...
  double heading_steps = 1.0;   ///< ... its heading within this many Delta_alpha of node 0's ...
  double min_length_steps = 10.0;  ///< ... and the route is at least this many Delta_d long
};

/// What the rule found.
struct RouteClosure {
  bool closed = false;     ///< the route closes on itself
  double gap_m = 0.0;      ///< distance from the last node to node 0
  double heading_rad = 0.0;  ///< heading of node 0 minus that of the last node (wrapped)
  double length_m = 0.0;   ///< the route's length through its nodes
  Pose2 T_last_first;      ///< the step from the last node to node 0 (meaningful when closed)
  std::string why;         ///< one line on the decision ("ends 3.21 m from node 0, more than ...")
};

/// The rule: a route closes when its last node is within `distance_steps` Delta_d of node 0, with
/// a heading within `heading_steps` Delta_alpha of node 0's (a wider gap means a turn the teach
/// would have stored as nodes), and the route is at least `min_length_steps` Delta_d long (a
/// shorter one is a manoeuvre, not a loop). Then node 0 follows the last node by the step
/// T_last_first. `poses` are the nodes' poses in route order, in a frame where the loop is
/// consistent: teach odometry drifts over a loop (1.7 m over indoor-1's 65 m), so callers pass
/// ground truth where the map has it. Fewer than three nodes never close.
RouteClosure route_closure(std::span<const Pose2> poses, double delta_d_m, double delta_alpha_rad,
                           const ClosureRule& rule = {});

}  // namespace evtr
