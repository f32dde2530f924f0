#include "evtr/app/repeat_pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

namespace evtr::app {

namespace {

// The localiser parameters of a method: the event methods use the config's repeat section; the
// NCC baselines Dall'Osto et al.'s per-image gains at the conventional camera's rate.
LocaliserConfig method_localiser(const Config& config, const RepeatPipelineOptions& o, double delta_d_m) {
  LocaliserConfig lc = config.localiser_config(delta_d_m, o.circular);
  if (o.T_base_camera) lc.T_base_camera = *o.T_base_camera;
  if (uses_gray(o.method)) {
    const BaselineSection& b = config.baseline;
    lc.search_half_width = b.search_half_width;
    lc.g_theta = b.k_theta_per_image;
    lc.g_rho = b.k_rho_per_image;
    lc.paper_rate_hz = o.gray_rate_hz;
    lc.min_score = b.min_score;
    lc.threshold_on = AlongPathThreshold::score;
    lc.rho_bar = b.rho_bar;
    lc.global_min_score = b.global_min_score;
    lc.lost_score = b.lost_score;
    lc.relocalise_half_width = std::max(lc.relocalise_half_width, lc.search_half_width);
    lc.max_correction_dt_s = std::max(lc.max_correction_dt_s, 2.0 / o.gray_rate_hz);
    lc.lookahead_fraction = b.lookahead_m / delta_d_m;
    lc.goal_heading_tolerance_rad = b.goal_heading_tolerance_deg * std::numbers::pi / 180.0;
    // Dall'Osto's localiser publishes each non-stop goal moved ahead by the lookahead
    // (localiser.py, publish_goal): the goal either controller drives to, the polar law or
    // Nourizadeh's SMC on the same localiser.
    lc.waypoint_ahead_m = b.lookahead_m;
  }
  return lc;
}

// Arc length from each node to the next stop node (a turning node, or `end`) going round a
// circular route, `closing_m` from the last node to node 0; far (1e9 m) when there is none.
std::vector<double> circular_stops(std::span<const MapNode> nodes, double closing_m, std::optional<std::size_t> end) {
  const std::size_t n = nodes.size();
  std::vector<double> to(n, 1e9);
  const auto stops = [&](std::size_t j) { return nodes[j].kind == NodeKind::turning || (end && j == *end); };
  for (int pass = 0; pass < 2; ++pass)  // the second pass carries the distances across the closing step
    for (std::size_t i = n; i-- > 0;) {
      const std::size_t j = (i + 1) % n;
      const double step = j == 0 ? closing_m : (nodes[j].T_odom_base.t() - nodes[i].T_odom_base.t()).norm();
      to[i] = step + (stops(j) ? 0.0 : to[j]);
    }
  return to;
}

// The controller a method drives with: the baselines their own (Dall'Osto polar, Nourizadeh
// SMC), event VT&R and odometry only control.controller.
bool polar_for(RepeatMethod m, const Config& config) {
  if (m == RepeatMethod::dallosto) return true;
  if (m == RepeatMethod::nourizadeh) return false;
  return config.control.controller == ControllerKind::polar;
}

}  // namespace

Result<void> check(const RepeatPipelineOptions& o, const Config& config) {
  if (!(o.speed_mps > 0.0 && o.speed_mps <= config.control.limits.v_max_mps))
    return fail(ErrorCode::invalid_argument,
                fmt::format("--speed: {} m/s is outside (0, {}] m/s", o.speed_mps, config.control.limits.v_max_mps));
  if (!(o.gray_rate_hz > 0.0)) return fail(ErrorCode::invalid_argument, "gray_rate_hz: must be > 0");
  if (o.laps < 1) return fail(ErrorCode::invalid_argument, "--laps: must be at least 1");
  if (o.laps > 1 && !o.circular)
    return fail(ErrorCode::invalid_argument, fmt::format("--laps {}: more than one lap needs a route that closes on itself", o.laps));
  if (o.T_last_first && !o.circular) return fail(ErrorCode::invalid_argument, "T_last_first: a closing step needs a circular map");
  return {};
}

Result<RepeatPipeline> RepeatPipeline::make(const TopometricMap& map, const MethodFrames& frames, const Config& config,
                                            const RepeatPipelineOptions& options) {
  if (auto ok = validate(config, "config"); !ok) return std::unexpected(ok.error());
  if (auto ok = check(options, config); !ok) return std::unexpected(ok.error());
  const LocaliserConfig lc = method_localiser(config, options, map.parameters.delta_d_m);
  auto localiser = Localiser::make(map.nodes, lc);
  if (!localiser) return std::unexpected(localiser.error());
  if (options.T_last_first)
    if (auto ok = localiser->set_closure(*options.T_last_first); !ok) return std::unexpected(ok.error());
  if (options.start_node && *options.start_node >= map.nodes.size())
    return fail(ErrorCode::invalid_argument, fmt::format("start node {}: the map has {} nodes", *options.start_node, map.nodes.size()));
  if (options.prior == StartPrior::near && options.prior_node >= map.nodes.size())
    return fail(ErrorCode::invalid_argument, fmt::format("start prior near:{}: the map has {} nodes", options.prior_node, map.nodes.size()));
  const bool creeps = uses_events(options.method);
  auto global = GlobalLocaliser::make({0}, map.nodes,
                                      config.global_config(lc.goal_spacing_m, lc.global_min_score, creeps, lc.circular));
  if (!global) return std::unexpected(global.error());
  auto matcher = RepeatMatcher::make(map.parameters, frames, config, options.method, options.measure_plans);
  if (!matcher) return std::unexpected(matcher.error());
  if (options.method != RepeatMethod::odom && matcher->nodes() != map.nodes.size())
    return fail(ErrorCode::invalid_argument,
                fmt::format("map: {} teach frames for {} nodes", matcher->nodes(), map.nodes.size()));
  PolarConfig pc = config.polar_config();
  pc.speed_mps = options.speed_mps;
  SmcConfig sc = config.smc_config();
  sc.speed_mps = options.speed_mps;
  RepeatPipeline p(std::move(*matcher), std::move(*localiser), std::move(*global),
                   PolarController(pc, config.control.limits), SlidingModeController(sc, config.control.limits), config,
                   options);
  // Braking for stop goals: the arc length from each node to the next stop node (a turning node
  // or the end), so the speed can be capped to what stops the base there. Without it a repeat
  // faster than the teach overran the corners by the braking distance (v^2 / 2a: 0.33 m at
  // 1 m/s) and hit the wall after the turn.
  const std::size_t n = map.nodes.size();
  if (options.circular) {
    p.to_stop_m_ = circular_stops(p.localiser_.nodes(), p.closing_m(), std::nullopt);
    return p;
  }
  p.to_stop_m_.assign(n, 0.0);
  for (std::size_t i = n - 1; i-- > 0;) {
    const bool next_stops = map.nodes[i + 1].kind == NodeKind::turning || i + 1 == n - 1;
    const double step = (map.nodes[i + 1].T_odom_base.t() - map.nodes[i].T_odom_base.t()).norm();
    p.to_stop_m_[i] = step + (next_stops ? 0.0 : p.to_stop_m_[i + 1]);
  }
  return p;
}

RepeatPipeline::RepeatPipeline(RepeatMatcher matcher, Localiser localiser, GlobalLocaliser global, PolarController polar,
                               SlidingModeController smc, const Config& config, const RepeatPipelineOptions& options)
    : matcher_(std::move(matcher)),
      localiser_(std::move(localiser)),
      global_(std::move(global)),
      polar_(polar),
      smc_(smc),
      use_polar_(polar_for(options.method, config)),
      options_(options),
      brake_mps2_(0.5 * config.control.limits.a_max_mps2),
      brake_for_stops_(config.control.brake_for_stops),
      localise_(config.localise),
      global_config_(global_.config()),
      creeps_(uses_events(options.method)) {
  window_copy_.reserve(localiser_.window().size() + 2 * static_cast<std::size_t>(localiser_.config().search_half_width) + 1);
}

Result<void> RepeatPipeline::start(const Pose2& T_odom_base, TimeUs t_us) {
  if (auto ok = mission_.handle(MissionEvent::start_repeat); !ok) return std::unexpected(ok.error());
  refused_ = false;
  reason_.clear();
  localisation_.clear();
  start_node_.reset();
  start_fix_.reset();
  relocalising_ = false;
  laps_started_ = false;
  reached_end_ = false;
  if (last_lap_) set_last_lap(false);
  if (options_.start_node) return start_at(*options_.start_node, T_odom_base, t_us);
  if (options_.method == RepeatMethod::odom || !options_.global_localisation) return start_at(0, T_odom_base, t_us);
  const auto nodes = localiser_.nodes();
  auto hypotheses = prior_hypotheses(nodes, options_.prior, options_.prior_node, localise_.start_radius_m, options_.circular,
                                     options_.circular ? closing_m() : 0.0);
  if (!hypotheses) return std::unexpected(hypotheses.error());
  return begin_localising(std::move(*hypotheses), T_odom_base, t_us);
}

Result<void> RepeatPipeline::start_at(std::size_t node, const Pose2& T_odom_base, TimeUs t_us) {
  if (auto ok = localiser_.start(node, T_odom_base, t_us); !ok) return ok;
  start_node_ = node;
  (void)mission_.handle(MissionEvent::localised);
  follow_localiser();
  return {};
}

Result<void> RepeatPipeline::localise_at(std::size_t node, const Pose2& T_odom_base, TimeUs t_us) {
  if (node >= localiser_.nodes().size())
    return fail(ErrorCode::invalid_argument, fmt::format("localise_at: node {} is not in the map ({} nodes)", node, localiser_.nodes().size()));
  if (!localising())
    return fail(ErrorCode::state, fmt::format("localise_at: the repeat is {}, not localising", to_string(mission_.state())));
  refused_ = false;
  reason_.clear();
  localisation_ = fmt::format("started at node {} by the operator (localise_at)", node);
  return start_at(node, T_odom_base, t_us);
}

Result<void> RepeatPipeline::resume(const Pose2& T_odom_base, TimeUs t_us) {
  if (mission_.state() != MissionState::lost)
    return fail(ErrorCode::state, fmt::format("resume: the repeat is {}, not lost", to_string(mission_.state())));
  if (auto ok = mission_.handle(MissionEvent::resume); !ok) return std::unexpected(ok.error());
  const auto around = localiser_.relocalise_candidates();
  relocalising_ = true;
  return begin_localising({around.begin(), around.end()}, T_odom_base, t_us);
}

Result<void> RepeatPipeline::operate(MissionEvent event, const Pose2& T_odom_base, TimeUs t_us, const std::string& why) {
  if (event == MissionEvent::resume && mission_.state() == MissionState::lost) return resume(T_odom_base, t_us);
  const bool resuming = event == MissionEvent::resume;
  if (auto ok = mission_.handle(event); !ok) return std::unexpected(ok.error());
  // The controllers start again from rest (the base stood still while paused or stopped).
  polar_.reset();
  smc_.reset();
  if (event == MissionEvent::estop) reason_ = "e-stop: latched until reset";
  else if (event == MissionEvent::fault) reason_ = "fault: " + why + " (latched until reset)";
  else if (event == MissionEvent::pause) reason_ = why.empty() ? "paused by the operator" : "paused: " + why;
  else if (event == MissionEvent::abort) reason_ = "aborted by the operator";
  else if (resuming || event == MissionEvent::reset) reason_.clear();
  return {};
}

Result<void> RepeatPipeline::set_config(const Config& config) {
  LocaliserConfig lc = method_localiser(config, options_, localiser_.config().goal_spacing_m);
  if (auto ok = localiser_.set_config(lc); !ok) return ok;
  localise_ = config.localise;
  global_config_ = config.global_config(lc.goal_spacing_m, lc.global_min_score, creeps_, lc.circular);
  PolarConfig pc = config.polar_config();
  pc.speed_mps = options_.speed_mps;
  SmcConfig sc = config.smc_config();
  sc.speed_mps = options_.speed_mps;
  polar_ = PolarController(pc, config.control.limits);
  smc_ = SlidingModeController(sc, config.control.limits);
  polar_.reset(last_cmd_);  // the base is moving: the acceleration limits count from its command
  smc_.reset(last_cmd_);
  brake_mps2_ = 0.5 * config.control.limits.a_max_mps2;
  brake_for_stops_ = config.control.brake_for_stops;
  return {};
}

Result<void> RepeatPipeline::begin_localising(std::vector<std::uint32_t> hypotheses, const Pose2& T_odom_base, TimeUs t_us) {
  GlobalLocaliserConfig g = global_config_;
  if (!relocalising_ && options_.prior == StartPrior::anywhere) {
    g.early_margin = localise_.anywhere_margin;
    g.early_creep_m = localise_.anywhere_margin_m;
    g.margin = localise_.anywhere_late_margin;
    g.end_of_route_m = GlobalLocaliser::kEndOfRouteM;
  }
  auto global = GlobalLocaliser::make(std::move(hypotheses), localiser_.nodes(), g);
  if (!global) return std::unexpected(global.error());
  global_ = std::move(*global);
  turn_tested_ = false;
  localise_from_ = T_odom_base;
  localise_from_us_ = t_us;
  return {};
}

Result<void> RepeatPipeline::localise(const RepeatFrame& frame, const Pose2& T_odom_base) {
  if (!localising() || refused_) return {};
  if (global_.turn_testing()) {
    if (!global_.turn_wants(T_odom_base)) return {};
    if (auto ok = matcher_.match(frame, global_.turn_nodes_for(T_odom_base), global_matches_); !ok) return ok;
    return global_.add_turn(T_odom_base, global_matches_);
  }
  if (!global_.wants(T_odom_base)) return {};
  if (auto ok = matcher_.match(frame, global_.nodes_for(T_odom_base), global_matches_); !ok) return ok;
  auto fix = global_.add(T_odom_base, global_matches_);
  if (!fix) return std::unexpected(fix.error());
  if (fix->status != FixStatus::localised) return {};
  if (!relocalising_) start_fix_ = *fix;
  localisation_ = fix->describe();
  return start_at(fix->node, T_odom_base, frame.t_us);
}

AppliedMatch RepeatPipeline::apply(std::span<const std::uint32_t> matched, std::span<const CandidateMatch> matches,
                                   const Pose2& T_odom_base, TimeUs t_us) {
  AppliedMatch a;
  a.goal = localiser_.goal().index;
  if (!repeating()) return a;
  const auto win = localiser_.window();
  a.window.assign(win.begin(), win.end());
  std::span<const CandidateMatch> use = matches;
  if (!std::equal(win.begin(), win.end(), matched.begin(), matched.end())) {
    scratch_.clear();
    for (std::uint32_t node : win) {
      auto it = std::find(matched.begin(), matched.end(), node);
      if (it == matched.end()) break;
      scratch_.push_back(matches[static_cast<std::size_t>(it - matched.begin())]);
    }
    use = scratch_.size() == win.size() ? std::span<const CandidateMatch>(scratch_) : std::span<const CandidateMatch>();
  }
  if (use.empty()) return a;
  localiser_.update(T_odom_base, t_us, use);
  a.used = true;
  a.correction = localiser_.last_correction();
  a.matches = use;
  follow_localiser();
  return a;
}

void RepeatPipeline::advance(const Pose2& T_odom_base) noexcept {
  if (!repeating()) return;
  localiser_.advance(T_odom_base);
  follow_localiser();
}

void RepeatPipeline::advance_passed(const Pose2& base) noexcept {
  const LocaliserConfig& cfg = localiser_.config();
  for (std::size_t i = 0; i < localiser_.nodes().size() && localiser_.state() == LocaliserState::repeating; ++i) {
    const Goal& g = localiser_.goal();
    const Pose2& a = localiser_.previous_goal();
    const Eigen::Vector2d seg = g.T_odom_goal.t() - a.t();
    const double length_m = seg.norm();
    bool passed = false;
    if (localiser_.nodes()[g.index].kind != NodeKind::turning && length_m > 1e-6) {
      const double along_m = seg.dot(base.t() - a.t()) / length_m;
      const double radius_m = g.stop ? cfg.turning_tolerance_m : cfg.lookahead_fraction * cfg.goal_spacing_m;
      const double ahead_m = g.stop ? 0.0 : cfg.waypoint_ahead_m;  // the virtual waypoint lies that far beyond the goal
      passed = along_m >= length_m + ahead_m - radius_m;
    } else {
      passed = std::abs(wrap_angle(base.yaw_rad - g.T_odom_goal.yaw_rad)) < std::abs(wrap_angle(base.yaw_rad - a.yaw_rad));
    }
    if (!passed) break;
    const std::size_t before = g.index;
    localiser_.advance(g.T_odom_goal);  // at the goal itself: the chain moves on by one goal
    if (localiser_.state() == LocaliserState::repeating && localiser_.goal().index == before) break;
  }
  follow_localiser();
}

double RepeatPipeline::closing_m() const noexcept {
  const auto nodes = localiser_.nodes();
  return options_.T_last_first ? options_.T_last_first->t().norm() : (nodes.front().T_odom_base.t() - nodes.back().T_odom_base.t()).norm();
}

void RepeatPipeline::set_last_lap(bool last) {
  last_lap_ = last;
  const auto n = static_cast<std::int64_t>(localiser_.nodes().size());
  // The route ends at the node before the one the repeat started from.
  const std::optional<std::size_t> end =
      last ? std::optional<std::size_t>(static_cast<std::size_t>(((start_u_ - 1) % n + n) % n)) : std::nullopt;
  (void)localiser_.set_end(end);  // a circular map and a node of it: it cannot fail
  to_stop_m_ = circular_stops(localiser_.nodes(), closing_m(), end);
}

void RepeatPipeline::track_laps() {
  if (localiser_.state() == LocaliserState::finished) reached_end_ = true;
  if (!options_.circular || !start_node_) return;
  const auto n = static_cast<std::int64_t>(localiser_.nodes().size());
  const auto index = static_cast<std::int64_t>(localiser_.goal().index);
  if (!laps_started_) {
    laps_started_ = true;
    start_u_ = static_cast<std::int64_t>(*start_node_);
    goal_u_ = start_u_ + ((index - start_u_) % n + n) % n;
  } else {
    // The goal moves on a node at a time; a relocalisation may move it either way.
    std::int64_t d = ((index - goal_u_) % n + n) % n;
    if (d > n / 2) d -= n;
    goal_u_ += d;
  }
  const bool last = goal_u_ >= start_u_ + static_cast<std::int64_t>(options_.laps - 1) * n;
  if (last != last_lap_) set_last_lap(last);
}

std::uint32_t RepeatPipeline::laps_completed() const noexcept {
  if (reached_end_) return options_.laps;
  if (!options_.circular || !laps_started_) return 0;
  const auto n = static_cast<std::int64_t>(localiser_.nodes().size());
  return static_cast<std::uint32_t>(std::clamp<std::int64_t>((goal_u_ - start_u_) / n, 0, options_.laps - 1));
}

double RepeatPipeline::run_fraction() const noexcept {
  const auto n = static_cast<double>(localiser_.nodes().size());
  if (reached_end_) return 1.0;
  if (!options_.circular) return start_node_ ? static_cast<double>(localiser_.goal().index) / n : 0.0;
  if (!laps_started_) return 0.0;
  return std::clamp(static_cast<double>(goal_u_ - start_u_) / (n * options_.laps), 0.0, 1.0);
}

void RepeatPipeline::follow_localiser() {
  if (mission_.state() != MissionState::repeating) return;
  track_laps();
  switch (localiser_.state()) {
    case LocaliserState::lost:
      (void)mission_.handle(MissionEvent::lost);
      reason_ = fmt::format("lost: best score below {:.2f} for {:.1f} m", localiser_.config().lost_score,
                            localiser_.config().lost_distance_m);
      break;
    case LocaliserState::finished:
      (void)mission_.handle(MissionEvent::reached_end);
      reason_ = "reached the end of the route";
      break;
    case LocaliserState::idle:
    case LocaliserState::repeating: break;
  }
}

void RepeatPipeline::refuse(const GlobalFix& f, double crept, bool no_room) {
  const std::string why = f.frames > 0 ? f.describe() : std::string("no frame yet");
  reason_ = fmt::format("not localised after creeping {:.2f} m ({} hypotheses, {} start{}): {}", crept, f.hypotheses,
                        to_string(options_.prior),
                        no_room ? fmt::format("; the route turns at node {} by a hypothesis still in the running", f.room_node)
                                : std::string(),
                        why);
  if (f.top_count > 0)
    reason_ += fmt::format("; the best hypotheses: {}. If you know where the robot is, start there (localise_at NODE)",
                           f.describe_top());
  localisation_ = why;
  refused_ = true;
  if (!relocalising_ && f.frames > 0) start_fix_ = f;
  if (options_.wait_on_refusal) reason_ += " (waiting for the operator: localise_at NODE, or abort)";
  else (void)mission_.handle(MissionEvent::not_localised);
}

VelocityCommand RepeatPipeline::turn_test_command() const {
  return VelocityCommand{0.0, std::copysign(localise_.turn_radps, global_.turn_rad())};
}

VelocityCommand RepeatPipeline::command(const OdometrySample& o, TimeUs t_us, double dt_s) {
  if (localising() && refused_) return {};  // refused, waiting for the operator (wait_on_refusal)
  if (localising()) {
    const double crept = crept_m(o.T_odom_base);
    if (global_.turn_testing()) {
      if (std::abs(global_.track_turn(o.T_odom_base)) < std::abs(global_.turn_rad())) return turn_test_command();
      const GlobalFix f = global_.finish_turn_test();
      if (f.status == FixStatus::localised) {
        if (!relocalising_) start_fix_ = f;
        localisation_ = f.describe();
        if (auto ok = start_at(f.node, o.T_odom_base, t_us); ok) return {};
      }
      refuse(f, crept, false);
      return {};
    }
    const GlobalFix& f = global_.last();
    // Creeping stops where the route turns by a hypothesis still in the running (past min_creep_m).
    const bool no_room = creeps_ && f.frames > 0 && f.crept_m >= global_.config().min_creep_m && f.room_m <= 0.0;
    if (no_room && localise_.turn_test && !turn_tested_ && crept <= localise_.max_creep_m) {
      // Turn in place as the route of the hypothesis that stopped the creep does: its frames decide.
      if (global_.begin_turn_test(o.T_odom_base)) {
        turn_tested_ = true;
        return turn_test_command();
      }
    }
    const bool give_up =
        creeps_ ? crept > localise_.max_creep_m || no_room : t_us - localise_from_us_ > from_seconds(localise_.gray_timeout_s);
    if (give_up) {
      refuse(f, crept, no_room);
      return {};
    }
    return creeps_ ? VelocityCommand{localise_.speed_mps, 0.0} : VelocityCommand{};
  }
  if (!repeating()) return {};
  const Goal& g = localiser_.goal();
  const Pose2 target = localiser_.target();
  VelocityCommand cmd = use_polar_ ? polar_.update(o.T_odom_base, target, g.stop, dt_s)
                                   : smc_.update(o.T_odom_base, target, g.stop, o.v_mps, o.w_radps, dt_s);
  constexpr double kArriveMps = 0.1;  // speed allowed at the stop goal itself (the controller ramps down from there)
  const double d_stop = (g.T_odom_goal.t() - o.T_odom_base.t()).norm() + (g.stop ? 0.0 : to_stop_m_[g.index]);
  const double v_cap = std::sqrt(kArriveMps * kArriveMps + 2.0 * brake_mps2_ * d_stop);
  if (brake_for_stops_ && cmd.v_mps > v_cap) {
    // Keep the turn rate in proportion (the path's curvature), and the controllers' memory of
    // the command actually sent.
    cmd.w_radps *= v_cap / cmd.v_mps;
    cmd.v_mps = v_cap;
    if (use_polar_) polar_.reset(cmd);
    else smc_.reset(cmd);
  }
  last_cmd_ = cmd;
  return cmd;
}

}  // namespace evtr::app
