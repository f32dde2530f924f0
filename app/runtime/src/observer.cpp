#include "evtr/app/observer.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "evtr/app/logs.hpp"

namespace evtr::app {

std::int64_t NodeTracker::nearest(const Eigen::Vector2d& p) {
  const auto n = static_cast<std::int64_t>(nodes_.size());
  if (last_ < 0) {  // first query: the whole route
    double best = 1e300;
    for (std::int64_t i = 0; i < n; ++i)
      if (const double d = (nodes_[static_cast<std::size_t>(i)] - p).squaredNorm(); d < best) best = d, last_ = i;
    return last_;
  }
  double best = 1e300;
  std::int64_t arg = last_;
  if (circular_) {  // the window wraps: node 0 follows the last node
    const std::int64_t half = std::min(kWindow, (n - 1) / 2);
    for (std::int64_t off = -half; off <= half; ++off) {
      const std::int64_t i = ((last_ + off) % n + n) % n;
      if (const double d = (nodes_[static_cast<std::size_t>(i)] - p).squaredNorm(); d < best) best = d, arg = i;
    }
    last_ = arg;
    return arg;
  }
  const std::int64_t lo = std::max<std::int64_t>(0, last_ - kWindow), hi = std::min<std::int64_t>(n - 1, last_ + kWindow);
  for (std::int64_t i = lo; i <= hi; ++i)
    if (const double d = (nodes_[static_cast<std::size_t>(i)] - p).squaredNorm(); d < best) best = d, arg = i;
  last_ = arg;
  return arg;
}

Result<RepeatObserver> RepeatObserver::make(const SimMap& m, double off_route_m, double budget_s, std::uint32_t laps) {
  // The taught path (ground truth), for the off-route bound: a robot that wanders this far from
  // it, even in the open and even if it later comes back, would have needed an operator.
  const auto nodes = static_cast<std::int64_t>(m.map.nodes.size());
  if (m.truth.empty()) return RepeatObserver(std::nullopt, NodeTracker({}, laps > 1), off_route_m, budget_s, laps, nodes);
  auto teach_index = NearestPointIndex::make(positions(m.truth));
  if (!teach_index) return std::unexpected(teach_index.error());
  // Teach node positions in the world (ground truth at each node's time), for the goal-index check.
  std::vector<Eigen::Vector2d> node_truth;
  node_truth.reserve(m.map.nodes.size());
  for (const MapNode& n : m.map.nodes) node_truth.push_back(position_at(m.truth, n.t_us));
  RepeatObserver o(std::move(*teach_index), NodeTracker(std::move(node_truth), laps > 1), off_route_m, budget_s, laps, nodes);
  if (m.node_truth.size() == m.map.nodes.size()) o.node_truth_ = m.node_truth;
  return o;
}

bool RepeatObserver::step(const ObservedStep& s, const RepeatPipeline& pipe, RunRecorder& recorder, SimRepeatResult& res) {
  TrajectoryRow row;
  row.t_us = s.t_us;
  row.odom = s.odom.T_odom_base;
  // Ground truth counts only against the teach's: a run without either is judged by its mission.
  const bool truth = s.truth.has_value() && teach_index_.has_value();
  row.has_truth = truth;
  if (truth) row.truth = *s.truth;
  row.v_mps = s.command.v_mps;
  row.w_radps = s.command.w_radps;
  if (pipe.start_node()) {
    row.goal = static_cast<std::int64_t>(pipe.localiser().goal().index);
    row.goal_odom = pipe.localiser().goal().T_odom_goal;
    if (truth) row.nearest = tracker_.nearest(row.truth.t());
    if (truth && pipe.repeating()) {
      // The robot is on the segment from goal k-1 to goal k: k-1 is its current node. Round a
      // circular route the error is the shorter way (node n-1 is one before node 0).
      std::int64_t diff = row.goal - 1 - row.nearest;
      if (laps_ > 1) {
        diff = ((diff % nodes_) + nodes_) % nodes_;
        diff = std::min(diff, nodes_ - diff);
      }
      const double err = std::fabs(static_cast<double>(diff));
      goal_err_max_ = std::max(goal_err_max_, err);
      ++goal_err_n_;
      if (err <= 1.0) ++goal_err_ok_;
    }
  }
  if (start_pending_ && truth && pipe.start_node() && !node_truth_.empty()) {
    start_pending_ = false;
    start_checked_ = true;
    StartCheck c;
    double best = 1e300;
    for (std::size_t i = 0; i < node_truth_.size(); ++i) {
      const Pose2& n = node_truth_[i];
      if (std::abs(wrap_angle(n.yaw_rad - row.truth.yaw_rad)) > std::numbers::pi / 4) continue;
      if (const double d = (n.t() - row.truth.t()).squaredNorm(); d < best) best = d, c.truth_node = static_cast<std::int64_t>(i);
    }
    c.error_m = (node_truth_[std::min(*pipe.start_node(), node_truth_.size() - 1)].t() - row.truth.t()).norm();
    start_check_ = c;
  }
  recorder.trajectory(row);
  laps_completed_ = pipe.laps_completed();
  if (pipe.repeating()) furthest_goal_ = std::max(furthest_goal_, static_cast<std::int64_t>(laps_completed_) * nodes_ + row.goal);
  if (truth) xte_m_ = teach_index_->nearest(row.truth.t()).distance_m;

  if (s.collided) {
    outcome_.collided = true;
    res.detail = fmt::format("collision at t = {:.1f} s", to_seconds(s.collision_us));
    return true;
  }
  if (truth && pipe.repeating() && off_route_m_ > 0.0) {
    const double off = *xte_m_;
    if (off > off_route_m_) {
      outcome_.off_route = true;
      res.detail = fmt::format("left the taught path at t = {:.1f} s: {:.2f} m from it (bound {:.2f} m)", to_seconds(s.t_us), off,
                               off_route_m_);
      return true;
    }
  }
  if (pipe.state() == MissionState::finished) {
    outcome_.reached_end = true;
    res.detail = laps_ > 1 ? fmt::format("reached the end of the route after {} laps", laps_completed_) : "reached the end of the route";
    return true;
  }
  if (pipe.state() == MissionState::lost) {
    outcome_.lost = true;
    res.detail = fmt::format("lost at t = {:.1f} s (best score below {:.2f} for {:.1f} m)", to_seconds(s.t_us),
                             pipe.localiser().config().lost_score, pipe.localiser().config().lost_distance_m);
    return true;
  }
  if (s.t_us >= from_seconds(budget_s_)) {
    outcome_.timed_out = true;
    res.detail = fmt::format("timed out after {:.0f} s", budget_s_);
    return true;
  }
  return false;
}

void RepeatObserver::summarise(SimRepeatResult& res) const {
  if (start_check_) res.start_truth_node = start_check_->truth_node, res.start_error_m = start_check_->error_m;
  res.goal_index_error_max = goal_err_max_;
  res.goal_index_within_one = goal_err_n_ > 0 ? static_cast<double>(goal_err_ok_) / static_cast<double>(goal_err_n_) : 0.0;
  res.laps = laps_;
  res.laps_completed = laps_completed_;
  if (!res.has_truth && !res.evaluation.summary.success && nodes_ > 1) {
    // The goal k is being driven to: node k-1 is passed.
    const double passed = static_cast<double>(std::max<std::int64_t>(0, furthest_goal_ - 1));
    const double fraction = std::clamp(passed / (static_cast<double>(laps_) * static_cast<double>(nodes_ - 1)), 0.0, 1.0);
    res.evaluation.summary.length_fraction = fraction;
    res.evaluation.progress_m = fraction * static_cast<double>(laps_) * res.evaluation.teach_length_m;
  }
}

double localise_budget_s(const LocaliseSection& l) noexcept {
  // The longest creep and a turn test (at most a full turn).
  return (l.speed_mps > 0.0 ? l.max_creep_m / l.speed_mps : 0.0) + (l.turn_test ? 2.0 * std::numbers::pi / l.turn_radps : 0.0);
}

double repeat_budget_s(double max_duration_s, const sim::Route& route, double route_len_m, double speed_mps, std::uint32_t laps,
                       double localise_s) {
  if (max_duration_s > 0) return max_duration_s;
  double turns = 0.0;
  for (const auto& st : route.steps) turns += st.is_turn ? std::fabs(st.turn_rad) : std::numbers::pi / 2;
  const double lap_s = route_len_m / speed_mps + turns / std::max(0.1, route.turn_radps);
  return 3.0 * (laps == 1 ? lap_s : static_cast<double>(laps) * lap_s) + 60.0 + localise_s;
}

double repeat_budget_s(double max_duration_s, const TopometricMap& map, double speed_mps, std::uint32_t laps, double localise_s) {
  if (max_duration_s > 0) return max_duration_s;
  double turns = 0.0;
  for (std::size_t i = 1; i < map.nodes.size(); ++i)
    turns += std::fabs(wrap_angle(map.nodes[i].T_odom_base.yaw_rad - map.nodes[i - 1].T_odom_base.yaw_rad));
  const double lap_s = std::max(0.2, map.length_m()) / speed_mps + turns / 0.5;
  return 3.0 * static_cast<double>(laps) * lap_s + 60.0 + localise_s;
}

}  // namespace evtr::app
