#include "evtr/repeat/localiser.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <fmt/format.h>

namespace evtr {

Result<void> validate(const LocaliserConfig& c) {
  auto bad = [](const char* key, const char* why) {
    return fail(ErrorCode::invalid_argument, fmt::format("{}: {}", key, why));
  };
  if (c.search_half_width < 1 || c.search_half_width > 1000) return bad("search_half_width", "must be 1..1000");
  if (!(c.g_theta >= 0.0)) return bad("g_theta", "must be >= 0");
  if (!(c.g_rho >= 0.0)) return bad("g_rho", "must be >= 0");
  if (!(c.paper_rate_hz > 0.0)) return bad("paper_rate_hz", "must be > 0");
  if (!(c.max_correction_dt_s > 0.0)) return bad("max_correction_dt_s", "must be > 0");
  if (!(c.goal_spacing_m > 0.0)) return bad("goal_spacing_m", "must be > 0");
  if (!(c.lookahead_fraction > 0.0 && c.lookahead_fraction <= 10.0)) return bad("lookahead_fraction", "must be in (0, 10]");
  if (!(c.goal_heading_tolerance_rad > 0.0 && c.goal_heading_tolerance_rad < 3.2))
    return bad("goal_heading_tolerance", "must be in (0, pi]");
  if (!(c.turning_tolerance_m > 0.0)) return bad("turning_tolerance_m", "must be > 0");
  if (!(c.min_score >= 0.0 && c.min_score <= 1.0)) return bad("min_score", "must be in [0, 1]");
  if (!(c.rho_bar >= 0.0)) return bad("rho_bar", "must be >= 0");
  if (c.threshold_on != AlongPathThreshold::raw && c.rho_bar > 1.0)
    return bad("rho_bar", "must be in [0, 1] when applied to the normalised or relative score");
  if (!(c.global_min_score >= 0.0 && c.global_min_score <= 1.0)) return bad("global_min_score", "must be in [0, 1]");
  if (c.relocalise_half_width < c.search_half_width) return bad("relocalise_half_width", "must be >= search_half_width");
  if (!(c.lost_score >= 0.0 && c.lost_score <= 1.0)) return bad("lost_score", "must be in [0, 1]");
  if (!(c.lost_distance_m > 0.0)) return bad("lost_distance_m", "must be > 0");
  if (!(c.min_correction_speed_mps >= 0.0)) return bad("min_correction_speed_mps", "must be >= 0");
  if (!(c.waypoint_ahead_m >= 0.0 && c.waypoint_ahead_m <= 10.0)) return bad("waypoint_ahead_m", "must be in [0, 10]");
  return {};
}

Result<Localiser> Localiser::make(std::vector<MapNode> nodes, const LocaliserConfig& config) {
  if (auto ok = validate(config); !ok) return fail(ok.error().code, "localiser: " + ok.error().message);
  if (nodes.empty()) return fail(ErrorCode::invalid_argument, "localiser: the map has no nodes");
  if (nodes.size() > 0xffffffffu) return fail(ErrorCode::invalid_argument, "localiser: too many nodes");
  return Localiser(std::move(nodes), config);
}

Localiser::Localiser(std::vector<MapNode> nodes, const LocaliserConfig& config)
    : nodes_(std::move(nodes)), config_(config) {
  const auto w = static_cast<std::size_t>(2 * config_.search_half_width + 1);
  window_.reserve(w);
  window_offset_.reserve(w);
  weights_.reserve(w);
  offsets_.reserve(w);
  candidates_.reserve(std::max(nodes_.size(), static_cast<std::size_t>(2 * config_.relocalise_half_width + 1)));
  // Arc length of the taught route at each node: along-path offsets are distances, so the turning
  // nodes of an in-place turn (all at one place) are at the same offset.
  arc_m_.assign(nodes_.size(), 0.0);
  for (std::size_t i = 1; i < nodes_.size(); ++i)
    arc_m_[i] = arc_m_[i - 1] + (nodes_[i].T_odom_base.t() - nodes_[i - 1].T_odom_base.t()).norm();
  closing_m_ = nodes_.size() > 1 ? (nodes_.front().T_odom_base.t() - nodes_.back().T_odom_base.t()).norm() : 0.0;
}

std::vector<double> Localiser::along_path_weights() const {
  std::vector<double> w;
  w.reserve(weights_.size());
  for (double v : weights_) w.push_back(std::max(0.0, v - config_.rho_bar));
  return w;
}

Result<void> Localiser::set_config(const LocaliserConfig& c) {
  if (auto ok = validate(c); !ok) return fail(ok.error().code, "localiser: " + ok.error().message);
  if (c.goal_spacing_m != config_.goal_spacing_m || c.circular != config_.circular)
    return fail(ErrorCode::invalid_argument, "localiser: goal_spacing_m and circular belong to the map and cannot change");
  config_ = c;
  const auto w = static_cast<std::size_t>(2 * config_.search_half_width + 1);
  window_.reserve(w);
  window_offset_.reserve(w);
  weights_.reserve(w);
  offsets_.reserve(w);
  candidates_.reserve(std::max(nodes_.size(), static_cast<std::size_t>(2 * config_.relocalise_half_width + 1)));
  fill_window();
  return {};
}

Result<void> Localiser::set_closure(const Pose2& T_last_first) {
  if (!config_.circular) return fail(ErrorCode::invalid_argument, "localiser: a closing step needs a circular map");
  closure_ = T_last_first;
  closing_m_ = T_last_first.t().norm();
  return {};
}

Result<void> Localiser::set_end(std::optional<std::size_t> node) {
  if (!config_.circular) return fail(ErrorCode::invalid_argument, "localiser: an end node needs a circular map (an open route ends at its last node)");
  if (node && *node >= nodes_.size())
    return fail(ErrorCode::invalid_argument, fmt::format("localiser: end node {} is not in the map ({} nodes)", *node, nodes_.size()));
  end_ = node;
  // The goal being driven to may have become the end (or stopped being it).
  std::size_t next = 0;
  goal_.stop = nodes_[goal_.index].kind == NodeKind::turning || !next_index(goal_.index, next);
  return {};
}

double Localiser::progress(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) noexcept {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  return len2 > 0.0 ? ab.dot(p - a) / len2 : 0.0;
}

Pose2 Localiser::rotate_about(const Pose2& T_odom_base, const Pose2& T_odom_goal, double angle_rad) noexcept {
  // R(angle) applied to the goal expressed in the base frame (Eq. 7), then back to odometry.
  return T_odom_base * (Pose2{0.0, 0.0, angle_rad} * (T_odom_base.inverse() * T_odom_goal));
}

Pose2 Localiser::scale_towards(const Pose2& T_odom_base, const Pose2& T_odom_goal, double shift_m) noexcept {
  const Eigen::Vector2d d = T_odom_goal.t() - T_odom_base.t();
  const double len = d.norm();
  if (len <= 0.0) return T_odom_goal;
  const Eigen::Vector2d p = T_odom_base.t() + d * (std::max(0.0, len + shift_m) / len);
  return {p.x(), p.y(), T_odom_goal.yaw_rad};
}

bool Localiser::along_path_offset(std::span<const double> offsets, std::span<const double> values, double rho_bar,
                                  double u, double& drho) noexcept {
  double num = 0.0, den = 0.0;
  const std::size_t n = std::min(offsets.size(), values.size());
  for (std::size_t i = 0; i < n; ++i) {
    const double w = std::max(0.0, values[i] - rho_bar);
    num += offsets[i] * w;
    den += w;
  }
  if (!(den > 0.0)) return false;
  drho = num / den - u;
  return true;
}

double Localiser::arc_offset(std::uint32_t node, int index_offset) const noexcept {
  // Unwrapped node k-1 + index_offset; on a circular map the arc length continues past the end.
  const auto n = static_cast<std::int64_t>(nodes_.size());
  const std::int64_t prev = static_cast<std::int64_t>(prev_index_);
  const std::int64_t j = prev + index_offset;
  double s = arc_m_[node] - arc_m_[prev_index_];
  if (j >= n) s += arc_m_.back() + closing_m_;
  if (j < 0) s -= arc_m_.back() + closing_m_;
  return s / config_.goal_spacing_m;
}

bool Localiser::peak_offset(std::span<const double> offsets, std::span<const CandidateMatch> matches, std::size_t best,
                            double margin, double u, double& drho) noexcept {
  const std::size_t n = std::min(offsets.size(), matches.size());
  if (n < 3 || best >= n) return false;
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) mean += matches[i].score;
  mean /= static_cast<double>(n);
  if (!(matches[best].score - mean >= margin)) return false;  // a flat window says nothing about progress
  double at = offsets[best];
  // Parabolic refinement between window neighbours that are route neighbours (offsets one apart).
  if (best > 0 && best + 1 < n && offsets[best] - offsets[best - 1] == 1.0 && offsets[best + 1] - offsets[best] == 1.0) {
    const double a = matches[best - 1].score, b = matches[best].score, c = matches[best + 1].score;
    const double den = a - 2.0 * b + c;
    if (den < 0.0) at += std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
  }
  drho = at - u;
  return true;
}

bool Localiser::next_index(std::size_t k, std::size_t& next) const noexcept {
  if (end_ && k == *end_) return false;
  if (k + 1 < nodes_.size()) {
    next = k + 1;
    return true;
  }
  if (config_.circular && nodes_.size() > 1) {
    next = 0;
    return true;
  }
  return false;
}

void Localiser::set_goal(std::size_t k) noexcept {
  std::size_t next = 0;
  goal_.index = k;
  pushed_m_ = 0.0;
  goal_.stop = nodes_[k].kind == NodeKind::turning || !next_index(k, next);
  fill_window();
}

void Localiser::fill_window() noexcept {
  window_.clear();
  window_offset_.clear();
  const auto n = static_cast<std::int64_t>(nodes_.size());
  const std::int64_t s = config_.search_half_width;
  const auto k = static_cast<std::int64_t>(goal_.index);
  // A circular map shorter than the window is searched without wrapping, so no node appears twice.
  const bool wrap = config_.circular && 2 * s + 1 <= n;
  for (std::int64_t off = -s; off <= s; ++off) {
    std::int64_t j = k + off;
    if (wrap) j = ((j % n) + n) % n;
    else if (j < 0 || j >= n) continue;
    window_.push_back(static_cast<std::uint32_t>(j));
    window_offset_.push_back(static_cast<int>(off + 1));  // j - (k - 1)
  }
}

void Localiser::fill_around(std::vector<std::uint32_t>& out, std::size_t center, int half_width) const noexcept {
  out.clear();
  const auto n = static_cast<std::int64_t>(nodes_.size());
  const std::int64_t h = half_width;
  if (2 * h + 1 >= n) {
    for (std::int64_t j = 0; j < n; ++j) out.push_back(static_cast<std::uint32_t>(j));
    return;
  }
  for (std::int64_t off = -h; off <= h; ++off) {
    std::int64_t j = static_cast<std::int64_t>(center) + off;
    if (config_.circular) j = ((j % n) + n) % n;
    else if (j < 0 || j >= n) continue;
    out.push_back(static_cast<std::uint32_t>(j));
  }
}

std::span<const std::uint32_t> Localiser::relocalise_candidates() noexcept {
  fill_around(candidates_, goal_.index, config_.relocalise_half_width);
  return {candidates_.data(), candidates_.size()};
}

Result<void> Localiser::start(std::size_t node, const Pose2& T_odom_base, TimeUs t_us) {
  if (node >= nodes_.size())
    return fail(ErrorCode::invalid_argument, fmt::format("start: node {} is not in the map ({} nodes)", node, nodes_.size()));
  start_at(node, T_odom_base, t_us);
  return {};
}

void Localiser::start_at(std::size_t node, const Pose2& T_odom_base, TimeUs t_us) noexcept {
  // The robot is taken to be at `node`: that is goal k-1, and goal k is one taught increment on.
  prev_index_ = node;
  prev_goal_ = T_odom_base;
  last_correction_us_ = t_us;
  last_update_us_ = t_us;
  last_pose_ = T_odom_base;
  weak_distance_m_ = 0.0;
  last_ = {};
  std::size_t k = 0;
  if (!next_index(node, k)) {
    goal_ = {node, T_odom_base, true};
    fill_window();
    state_ = LocaliserState::finished;
    return;
  }
  if (closes(node, k)) goal_.T_odom_goal = prev_goal_ * *closure_;
  else goal_.T_odom_goal = prev_goal_ * (nodes_[node].T_odom_base.inverse() * nodes_[k].T_odom_base);
  set_goal(k);
  state_ = LocaliserState::repeating;
}

Pose2 Localiser::target() const noexcept {
  if (goal_.stop || config_.waypoint_ahead_m <= 0.0) return goal_.T_odom_goal;
  return goal_.T_odom_goal * Pose2{config_.waypoint_ahead_m, 0.0, 0.0};
}

bool Localiser::reached(const Pose2& T_odom_base) const noexcept {
  // Measured from the target: with a virtual waypoint ahead (Dall'Osto's localiser.py) the goal
  // is reached when the robot is within the lookahead of the point it drives to.
  const double d = (target().t() - T_odom_base.t()).norm();
  const double heading = std::abs(wrap_angle(goal_.T_odom_goal.yaw_rad - T_odom_base.yaw_rad));
  // Stop goals (turning nodes, the end) are driven to; others count as reached at the lookahead
  // so the robot does not slow down at each of them.
  const double radius =
      goal_.stop ? config_.turning_tolerance_m : config_.lookahead_fraction * config_.goal_spacing_m;
  if (d < radius && heading < config_.goal_heading_tolerance_rad) return true;
  // A goal the base has driven past (beyond it along the segment from the previous goal, and not
  // far off to the side) is reached too, whatever the heading: otherwise a heading error of a few
  // degrees as the robot passes a goal would make the controller turn back for it.
  return config_.driven_past && !goal_.stop && d < 2.0 * config_.goal_spacing_m && progress(prev_goal_.t(), goal_.T_odom_goal.t(), T_odom_base.t()) >= 1.0;
}

LocaliserState Localiser::advance(const Pose2& T_odom_base_in) noexcept {
  const Pose2 T_odom_base = T_odom_base_in;  // the caller may pass goal() itself, which changes below
  // Bounded: a single pose can reach at most every goal once.
  for (std::size_t i = 0; state_ == LocaliserState::repeating && i < nodes_.size() && reached(T_odom_base); ++i) {
    std::size_t next = 0;
    if (!next_index(goal_.index, next)) {
      state_ = LocaliserState::finished;
      break;
    }
    const std::size_t k = goal_.index;
    prev_goal_ = goal_.T_odom_goal;
    prev_index_ = k;
    // The ordinary step stays written out in place: with FMA contraction the last bits of a goal
    // depend on how the expression is shaped, and a repeat must stay bit-identical run to run.
    if (closes(k, next)) goal_.T_odom_goal = goal_.T_odom_goal * *closure_;
    else goal_.T_odom_goal = goal_.T_odom_goal * (nodes_[k].T_odom_base.inverse() * nodes_[next].T_odom_base);
    set_goal(next);
  }
  return state_;
}

LocaliserState Localiser::update(const Pose2& T_odom_base_in, TimeUs t_us,
                                 std::span<const CandidateMatch> matches) noexcept {
  const Pose2 T_odom_base = T_odom_base_in;  // may alias goal(), which changes below
  last_ = {};
  if (state_ != LocaliserState::repeating) return state_;
  const double travelled_m = (T_odom_base.t() - last_pose_.t()).norm();
  last_pose_ = T_odom_base;
  struct UpdateTime {  // last_update_us_ is the time of the previous update(), whatever it did
    TimeUs& at;
    TimeUs now;
    ~UpdateTime() { at = now; }
  } stamp{last_update_us_, t_us};
  if (matches.size() != window_.size() || matches.empty()) return advance(T_odom_base);

  std::size_t best = 0;
  int i_prev = -1, i_goal = -1;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (matches[i].score > matches[best].score) best = i;
    if (window_offset_[i] == 0) i_prev = static_cast<int>(i);
    if (window_offset_[i] == 1) i_goal = static_cast<int>(i);
  }
  last_.best_score = matches[best].score;
  last_.best_node = window_[best];

  if (last_.best_score < config_.lost_score) {
    weak_distance_m_ += travelled_m;
    if (weak_distance_m_ >= config_.lost_distance_m) {
      state_ = LocaliserState::lost;
      return state_;
    }
  } else {
    weak_distance_m_ = 0.0;
  }

  // At a turning goal the robot turns on the spot towards the goal's heading. The goal node's
  // offset says how far the robot is turned from the taught heading there; odometry says how far
  // it is from the goal heading. The difference is the odometry's heading error, which in-place
  // turns of a skid-steer base make large: rotate the goal by it (our addition to the paper).
  if (config_.turn_correction && nodes_[goal_.index].kind == NodeKind::turning && i_goal >= 0 &&
      matches[static_cast<std::size_t>(i_goal)].score >= config_.min_score &&
      (goal_.T_odom_goal.t() - T_odom_base.t()).norm() < config_.turning_tolerance_m) {
    const double dt_s = std::clamp(to_seconds(t_us - last_correction_us_), 0.0, config_.max_correction_dt_s);
    last_correction_us_ = t_us;
    const double odom_rad = wrap_angle(T_odom_base.yaw_rad - goal_.T_odom_goal.yaw_rad);
    const double err = matches[static_cast<std::size_t>(i_goal)].theta_rad - odom_rad;
    last_.dt_s = dt_s;
    last_.dtheta_rad = err;
    last_.rotation_rad = -config_.g_theta * config_.paper_rate_hz * err * dt_s;
    goal_.T_odom_goal.yaw_rad = wrap_angle(goal_.T_odom_goal.yaw_rad + last_.rotation_rad);
    last_.applied = true;
    last_.turning = true;
    return advance(T_odom_base);
  }

  // Like with like: the camera now against where the camera was at goals k-1 and k (the goals
  // are base poses; comparing the camera with them would put u a camera offset ahead).
  const Pose2& T_bc = config_.T_base_camera;
  const Eigen::Vector2d camera = (T_odom_base * T_bc).t();
  last_.u = progress((prev_goal_ * T_bc).t(), (goal_.T_odom_goal * T_bc).t(), camera);
  const double u = last_.u;
  const bool usable = i_prev >= 0 && i_goal >= 0 && nodes_[goal_.index].kind != NodeKind::turning && u >= 0.0 &&
                      u <= 1.0 &&
                      std::max(matches[static_cast<std::size_t>(i_prev)].score,
                               matches[static_cast<std::size_t>(i_goal)].score) >= config_.min_score;
  if (usable) {
    // Per-second gains times the time since the last applied correction: the total correction
    // over a stretch of route does not depend on the frame rate (docs/repeat.md).
    const double dt_raw_s = std::clamp(to_seconds(t_us - last_correction_us_), 0.0, config_.max_correction_dt_s);
    last_correction_us_ = t_us;
    // Corrections integrate over time only while the base drives: a robot stopped (or creeping)
    // with a persistent offset, e.g. just after an in-place turn, would otherwise turn its goal
    // without bound. Below min_correction_speed the time counts in proportion to the speed.
    const double elapsed_s = to_seconds(t_us - last_update_us_);
    const double speed = elapsed_s > 0.0 ? travelled_m / elapsed_s : 0.0;
    const double dt_s =
        config_.min_correction_speed_mps > 0.0 ? dt_raw_s * std::min(1.0, speed / config_.min_correction_speed_mps) : dt_raw_s;
    last_.dt_s = dt_s;
    last_.dtheta_rad = (1.0 - u) * matches[static_cast<std::size_t>(i_prev)].theta_rad +
                       u * matches[static_cast<std::size_t>(i_goal)].theta_rad;
    last_.rotation_rad = -config_.g_theta * config_.paper_rate_hz * last_.dtheta_rad * dt_s;
    goal_.T_odom_goal = rotate_about(T_odom_base, goal_.T_odom_goal, last_.rotation_rad);

    weights_.clear();
    offsets_.clear();
    for (std::size_t i = 0; i < matches.size(); ++i) {
      const double best_score = matches[best].score > 0.0 ? matches[best].score : 1.0;
      weights_.push_back(config_.threshold_on == AlongPathThreshold::score  ? matches[i].score
                         : config_.threshold_on == AlongPathThreshold::raw ? matches[i].rho
                                                                            : matches[i].score / best_score);
      offsets_.push_back(arc_offset(window_[i], window_offset_[i]));
    }
    double drho = 0.0;
    // Peak mode skips windows with turning nodes: their frames, taught while turning on the spot,
    // look unlike any frame of the leg, and a best score there says nothing about progress.
    bool window_turns = false;
    for (std::uint32_t j : window_) window_turns = window_turns || nodes_[j].kind == NodeKind::turning;
    // Eq. 9 scales the robot->goal vector, which moves the goal along the path only while the
    // goal is ahead of the robot. With the goal well off to the side (after an in-place turn and
    // a strong lateral correction) it pushes the goal sideways, away from the robot, until the
    // controller cannot reach it: on outdoor-3 the robot stopped 0.4 m beside its goal and never
    // moved again. So it is skipped while the goal bears more than kAlongMaxBearingRad.
    const Pose2 T_base_goal = T_odom_base.inverse() * goal_.T_odom_goal;
    const double bearing = std::atan2(T_base_goal.y_m, T_base_goal.x_m);
    // Nor towards a stop goal (the end of an open route; turning goals take no correction at
    // all): the robot brakes for it, frames taken while braking can look like earlier nodes
    // (time windows hold fewer events), and pushing the goal on made it run away from the robot,
    // which then drove past the end of the route (time windows on outdoor-1 and outdoor-2).
    const bool ahead = std::abs(bearing) <= kAlongMaxBearingRad && !goal_.stop;
    const bool along = ahead && (config_.threshold_on == AlongPathThreshold::peak
                                     ? !window_turns && peak_offset(offsets_, matches, best, config_.rho_bar, u, drho)
                                     : along_path_offset(offsets_, weights_, config_.rho_bar, u, drho));
    if (along) {
      last_.drho = drho;
      last_.shift_m = -config_.g_rho * config_.paper_rate_hz * drho * config_.goal_spacing_m * dt_s;
      // A goal pushed faster than the robot drives would run away from it (seen right after
      // in-place turns with large gains, and near the end of outdoor-2 with time windows): never
      // push it beyond two steps ahead of the robot, nor by more than kMaxPushPerGoal in all.
      const double len = (goal_.T_odom_goal.t() - T_odom_base.t()).norm();
      const double push_room_m = std::min(2.0 * config_.goal_spacing_m - len, kMaxPushPerGoal * config_.goal_spacing_m - pushed_m_);
      last_.shift_m = std::min(last_.shift_m, std::max(0.0, push_room_m));
      pushed_m_ += std::max(0.0, last_.shift_m);
      goal_.T_odom_goal = scale_towards(T_odom_base, goal_.T_odom_goal, last_.shift_m);
    }
    last_.applied = true;
  }
  return advance(T_odom_base);
}

}  // namespace evtr
