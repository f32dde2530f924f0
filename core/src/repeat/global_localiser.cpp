#include "evtr/repeat/global_localiser.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

namespace evtr {

Result<void> validate(const GlobalLocaliserConfig& c) {
  auto bad = [](const char* key, const char* why) { return fail(ErrorCode::invalid_argument, fmt::format("{}: {}", key, why)); };
  if (!(c.node_spacing_m > 0.0 && std::isfinite(c.node_spacing_m))) return bad("node_spacing_m", "must be > 0");
  if (!(c.step_m >= 0.0 && std::isfinite(c.step_m))) return bad("step_m", "must be >= 0");
  if (!(c.min_creep_m >= 0.0 && std::isfinite(c.min_creep_m))) return bad("min_creep_m", "must be >= 0");
  if (!(c.min_score >= 0.0 && c.min_score <= 1.0)) return bad("min_score", "must be in [0, 1]");
  if (!(c.margin >= 0.0 && c.margin <= 1.0)) return bad("margin", "must be in [0, 1]");
  if (!(c.early_margin >= 0.0 && c.early_margin <= 1.0)) return bad("early_margin", "must be in [0, 1]");
  if (!(c.early_creep_m >= 0.0 && c.early_creep_m <= 100.0)) return bad("early_creep_m", "must be in [0, 100]");
  if (c.exclusion_nodes < 0 || c.exclusion_nodes > 1000) return bad("exclusion_nodes", "must be 0..1000");
  if (!(c.rival_distance_m >= 0.0 && c.rival_distance_m <= 100.0)) return bad("rival_distance_m", "must be in [0, 100]");
  if (!(c.rival_heading_deg >= 0.0 && c.rival_heading_deg <= 180.0)) return bad("rival_heading_deg", "must be in [0, 180]");
  if (!(c.end_of_route_m >= 0.0 && c.end_of_route_m <= 100.0)) return bad("end_of_route_m", "must be in [0, 100]");
  return {};
}

std::string_view to_string(StartPrior prior) noexcept {
  switch (prior) {
    case StartPrior::at_start: return "at-start";
    case StartPrior::near: return "near";
    case StartPrior::anywhere: return "anywhere";
  }
  return "?";
}

Result<void> parse_start_prior(std::string_view text, StartPrior& prior, std::size_t& node) {
  if (text == "at-start") return prior = StartPrior::at_start, node = 0, Result<void>{};
  if (text == "anywhere") return prior = StartPrior::anywhere, node = 0, Result<void>{};
  if (text.starts_with("near:")) {
    const std::string_view digits = text.substr(5);
    std::size_t v = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (!digits.empty() && ec == std::errc() && end == digits.data() + digits.size())
      return prior = StartPrior::near, node = v, Result<void>{};
  }
  return fail(ErrorCode::invalid_argument,
              fmt::format("start prior '{}': expected at-start, anywhere or near:NODE (a node number)", text));
}

Result<std::vector<std::uint32_t>> prior_hypotheses(std::span<const MapNode> nodes, StartPrior prior, std::size_t node,
                                                    double radius_m, bool circular, double closing_m) {
  const std::size_t n = nodes.size();
  if (n == 0) return fail(ErrorCode::invalid_argument, "start prior: the map has no nodes");
  if (prior == StartPrior::at_start) node = 0;
  if (node >= n) return fail(ErrorCode::invalid_argument, fmt::format("start prior: node {} is not in the map ({} nodes)", node, n));
  if (!(radius_m >= 0.0 && std::isfinite(radius_m))) return fail(ErrorCode::invalid_argument, "start prior: the radius must be >= 0");
  std::vector<std::uint32_t> out;
  if (prior == StartPrior::anywhere) {
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint32_t>(i);
    return out;
  }
  std::vector<double> s(n, 0.0);  // arc length from node 0
  for (std::size_t i = 1; i < n; ++i) s[i] = s[i - 1] + (nodes[i].T_odom_base.t() - nodes[i - 1].T_odom_base.t()).norm();
  const double loop_m = s[n - 1] + closing_m;
  for (std::size_t i = 0; i < n; ++i) {
    double along = std::abs(s[i] - s[node]);
    bool in = along <= radius_m;
    if (circular) {
      along = std::min(along, loop_m - along);
      in = along <= radius_m || (nodes[i].T_odom_base.t() - nodes[node].T_odom_base.t()).norm() <= radius_m;
    }
    if (in) out.push_back(static_cast<std::uint32_t>(i));
  }
  return out;
}

std::string_view to_string(FixStatus status) noexcept {
  switch (status) {
    case FixStatus::creeping: return "creeping";
    case FixStatus::below_min_score: return "below_min_score";
    case FixStatus::not_distinct: return "not_distinct";
    case FixStatus::end_of_route: return "end_of_route";
    case FixStatus::localised: return "localised";
    case FixStatus::turn_refuted: return "turn_refuted";
  }
  return "?";
}

std::string GlobalFix::describe() const {
  std::string s = turn_tested > 0 ? fmt::format("turned in place as the route turns at {} node{} (the best scored {:.3f} while turning); ",
                                                turn_tested, turn_tested == 1 ? "" : "s", turn_score)
                                  : std::string();
  s += has_rival ? fmt::format("best node {} (mean score {:.3f} over {} frames), runner-up node {} ({:.3f}): ", node,
                                          score, frames, runner_up_node, runner_up_score)
                            : fmt::format("best node {} (mean score {:.3f} over {} frames), no rival: ", node, score, frames);
  switch (status) {
    case FixStatus::creeping: return s + "still creeping";
    case FixStatus::below_min_score: return s + fmt::format("below global_min_score {:.2f}", min_score);
    case FixStatus::not_distinct: return s + fmt::format("not distinct (margin {:.3f} < {:.3f})", margin, margin_needed);
    case FixStatus::end_of_route: return s + "that is the end of the route: nothing to repeat";
    case FixStatus::localised: return s + "started";
    case FixStatus::turn_refuted:
      return s + fmt::format("the frames while turning deny it (below {:.0f} % of its mean before, or below global_min_score {:.2f})",
                             100.0 * GlobalLocaliser::kTurnPassFraction, min_score);
  }
  return s;
}

std::string GlobalFix::describe_top() const {
  std::string s;
  for (std::size_t i = 0; i < top_count; ++i)
    s += fmt::format("{}node {} ({:.3f})", i ? ", " : "", top[i].node, top[i].score);
  return s;
}

Result<GlobalLocaliser> GlobalLocaliser::make(std::vector<std::uint32_t> hypotheses, std::span<const MapNode> nodes,
                                              const GlobalLocaliserConfig& config) {
  if (auto ok = validate(config); !ok) return fail(ok.error().code, "global localisation: " + ok.error().message);
  if (hypotheses.empty()) return fail(ErrorCode::invalid_argument, "global localisation: no hypotheses");
  for (std::uint32_t h : hypotheses)
    if (h >= nodes.size())
      return fail(ErrorCode::invalid_argument, fmt::format("global localisation: node {} is not in the map ({} nodes)", h, nodes.size()));
  return GlobalLocaliser(std::move(hypotheses), nodes, config);
}

GlobalLocaliser::GlobalLocaliser(std::vector<std::uint32_t> hypotheses, std::span<const MapNode> nodes,
                                 const GlobalLocaliserConfig& config)
    : hypotheses_(std::move(hypotheses)),
      route_nodes_(nodes.size()),
      config_(config),
      sum_(hypotheses_.size(), 0.0),
      slot_(hypotheses_.size(), -1),
      ok_(hypotheses_.size(), 1),
      seen_(nodes.size(), 0) {
  poses_.reserve(nodes.size());
  turning_.reserve(nodes.size());
  for (const MapNode& m : nodes) poses_.push_back(m.T_odom_base), turning_.push_back(m.kind == NodeKind::turning ? 1 : 0);
  // The straight route ahead of each hypothesis's node: up to the first turning node, the
  // first node j whose chord from the hypothesis's node passes more than kStraightLateralM from
  // the route's node half way (the map's odometry drifts, so a straight hallway is a gentle arc
  // in it: the chord follows the arc where a line along the node's heading would not), a node
  // that goes back along the chord, or the end of an open route.
  const std::size_t n = nodes.size();
  straight_m_.assign(hypotheses_.size(), 0.0);
  bend_.assign(hypotheses_.size(), 0);
  for (std::size_t i = 0; i < hypotheses_.size(); ++i) {
    const std::size_t k = hypotheses_[i];
    const Pose2& a = poses_[k];
    double ahead = 0.0;
    std::size_t at = k;
    for (std::size_t step = 1; step < n; ++step) {
      const std::size_t j = k + step < n ? k + step : (config_.circular ? k + step - n : n);
      if (j == n) break;
      const Eigen::Vector2d d = poses_[j].t() - a.t();
      const double along = d.norm();
      const std::size_t mid = (k + step / 2) % n;
      const Eigen::Vector2d m = poses_[mid].t() - a.t();
      const double lateral = along > 1e-9 ? (d.x() * m.y() - d.y() * m.x()) / along : 0.0;
      if (std::abs(lateral) > kStraightLateralM || along < ahead) break;
      ahead = along, at = j;
      if (nodes[j].kind == NodeKind::turning || ahead >= kMaxRoomM) break;
    }
    straight_m_[i] = std::min(ahead, kMaxRoomM);
    bend_[i] = static_cast<std::uint32_t>(at);
  }
  wanted_.reserve(hypotheses_.size());
  last_.min_score = config_.min_score;
  last_.margin_needed = margin_at(0.0);
  last_.hypotheses = hypotheses_.size();
}

void GlobalLocaliser::reset() noexcept {
  std::fill(sum_.begin(), sum_.end(), 0.0);
  frames_ = 0;
  last_crept_m_ = -1.0;
  prepared_ = false;
  testing_ = false;
  tested_.clear();
  last_ = GlobalFix{};
  last_.min_score = config_.min_score;
  last_.margin_needed = margin_at(0.0);
  last_.hypotheses = hypotheses_.size();
}

double GlobalLocaliser::crept_m(const Pose2& T_odom_base) const noexcept {
  return frames_ > 0 ? (T_odom_base.t() - origin_.t()).norm() : 0.0;
}

bool GlobalLocaliser::wants(const Pose2& T_odom_base) const noexcept {
  return frames_ == 0 || crept_m(T_odom_base) - last_crept_m_ >= config_.step_m;
}

std::size_t GlobalLocaliser::shift(const Pose2& T_odom_base) const noexcept {
  return static_cast<std::size_t>(std::llround(crept_m(T_odom_base) / config_.node_spacing_m));
}

std::size_t GlobalLocaliser::node_after(std::size_t i, std::size_t n) const noexcept {
  const std::size_t at = hypotheses_[i] + n;
  if (config_.circular) return at % route_nodes_;
  return at < route_nodes_ ? at : route_nodes_;
}

std::size_t GlobalLocaliser::apart(std::size_t a, std::size_t b) const noexcept {
  const std::size_t ha = hypotheses_[a], hb = hypotheses_[b];
  const std::size_t d = ha > hb ? ha - hb : hb - ha;
  return config_.circular ? std::min(d, route_nodes_ - d) : d;
}

bool GlobalLocaliser::rivals(std::size_t a, std::size_t b, std::size_t n) const noexcept {
  if (apart(a, b) <= static_cast<std::size_t>(config_.exclusion_nodes)) return false;
  const Pose2& pa = poses_[std::min(node_after(a, n), route_nodes_ - 1)];
  const Pose2& pb = poses_[std::min(node_after(b, n), route_nodes_ - 1)];
  const double heading_deg = std::abs(wrap_angle(pa.yaw_rad - pb.yaw_rad)) * 180.0 / std::numbers::pi;
  return (pa.t() - pb.t()).norm() > config_.rival_distance_m || heading_deg > config_.rival_heading_deg;
}

bool GlobalLocaliser::at_end(std::size_t node) const noexcept {
  if (config_.circular) return false;
  double to_end = 0.0;
  for (std::size_t i = node; i + 1 < route_nodes_; ++i) {
    to_end += (poses_[i + 1].t() - poses_[i].t()).norm();
    if (to_end >= config_.end_of_route_m) return false;
  }
  return true;  // the last node, or within end_of_route_m of it
}

// The nodes to match: `wanted` gets the distinct node_of(i) below `limit` for i in [0, slots.size()),
// in route order, and slots[i] the index of node_of(i) in it (-1 at or past `limit`). `seen` is
// per-node scratch, left clear.
template <class NodeOf>
static void gather_nodes(NodeOf node_of, std::size_t limit, std::vector<std::uint32_t>& wanted, std::vector<char>& seen,
                         std::vector<std::int32_t>& slots) {
  wanted.clear();
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const std::size_t at = node_of(i);
    if (at < limit && !seen[at]) seen[at] = 1, wanted.push_back(static_cast<std::uint32_t>(at));
  }
  std::sort(wanted.begin(), wanted.end());
  for (std::uint32_t w : wanted) seen[w] = 0;
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const std::size_t at = node_of(i);
    slots[i] = at < limit ? static_cast<std::int32_t>(std::lower_bound(wanted.begin(), wanted.end(), at) - wanted.begin()) : -1;
  }
}

std::span<const std::uint32_t> GlobalLocaliser::nodes_for(const Pose2& T_odom_base) {
  const std::size_t n = frames_ == 0 ? 0 : shift(T_odom_base);
  gather_nodes([&](std::size_t i) { return node_after(i, n); }, route_nodes_, wanted_, seen_, slot_);
  wanted_shift_ = n;
  prepared_ = true;
  return wanted_;
}

Result<GlobalFix> GlobalLocaliser::add(const Pose2& T_odom_base, std::span<const CandidateMatch> matches) {
  const std::size_t n_crept = frames_ == 0 ? 0 : shift(T_odom_base);
  if (!prepared_ || n_crept != wanted_shift_)
    return fail(ErrorCode::state, "global localisation: add() needs nodes_for() of the same pose first");
  if (matches.size() != wanted_.size())
    return fail(ErrorCode::invalid_argument,
                fmt::format("global localisation: {} nodes to match but {} matches", wanted_.size(), matches.size()));
  prepared_ = false;
  if (frames_ == 0) origin_ = T_odom_base;
  const double crept = crept_m(T_odom_base);
  last_crept_m_ = crept;
  // A hypothesis whose node is past an open route's end scores 0 for this frame.
  const std::size_t h = hypotheses_.size();
  for (std::size_t i = 0; i < h; ++i) sum_[i] += slot_[i] >= 0 ? matches[static_cast<std::size_t>(slot_[i])].score : 0.0;
  ++frames_;
  // The turn the odometry saw against each hypothesis's route over the same creep: a hypothesis
  // whose route turned (an in-place turn) while the robot did not cannot be where it is.
  const double odom_turn = wrap_angle(T_odom_base.yaw_rad - origin_.yaw_rad);
  std::size_t consistent = 0;
  for (std::size_t i = 0; i < h; ++i) {
    const std::size_t at = std::min(node_after(i, n_crept), route_nodes_ - 1);
    const double route_turn = wrap_angle(poses_[at].yaw_rad - poses_[hypotheses_[i]].yaw_rad);
    ok_[i] = std::abs(wrap_angle(route_turn - odom_turn)) <= kTurnMismatchDeg * std::numbers::pi / 180.0 ? 1 : 0;
    consistent += static_cast<std::size_t>(ok_[i]);
  }
  if (consistent == 0) std::fill(ok_.begin(), ok_.end(), char{1});
  std::size_t best = 0;
  while (!ok_[best]) ++best;
  for (std::size_t i = best + 1; i < h; ++i)
    if (ok_[i] && sum_[i] > sum_[best]) best = i;
  // A hypothesis at the first node of its turn (its bend) puts the robot at the corner, about to
  // turn. When it leads after kTurnMinCreepM of creeping it stays in the running, so that it
  // bounds the room and the turn test tries it; otherwise it is out like any other turn.
  if (crept >= kTurnMinCreepM) {
    std::size_t corner = h;
    for (std::size_t i = 0; i < h; ++i)
      if (!ok_[i] && node_after(i, n_crept) == bend_[i] && sum_[i] > sum_[best] && (corner == h || sum_[i] > sum_[corner])) corner = i;
    if (corner != h) ok_[corner] = 1, best = corner;
  }
  double second = -1e9;
  std::size_t second_at = best;
  for (std::size_t i = 0; i < h; ++i)
    if (ok_[i] && sum_[i] > second && rivals(i, best, n_crept)) second = sum_[i], second_at = i;
  const double frames = static_cast<double>(frames_);
  const double best_mean = sum_[best] / frames;
  const bool has_rival = second_at != best;
  const double margin = has_rival ? best_mean - second / frames : best_mean;
  auto now = [&](std::size_t i) { return std::min(node_after(i, n_crept), route_nodes_ - 1); };

  GlobalFix f;
  f.node = now(best);
  f.score = best_mean;
  f.has_rival = has_rival;
  f.runner_up_node = now(second_at);
  f.runner_up_score = best_mean - margin;
  f.margin = margin;
  f.frames = frames_;
  f.crept_m = crept;
  f.min_score = config_.min_score;
  const double needed = margin_at(crept);
  f.margin_needed = needed;
  f.hypotheses = h;
  // Room to creep on: the least straight route ahead among the hypotheses still in the running
  // (within half the margin of the best, the larger margin where there are two: those that
  // could yet lead; with the smaller one the creep went on past a rival's corner to a turn test
  // that started 136 m from the truth on outdoor-3).
  f.room_m = kMaxRoomM;
  f.room_node = now(best);
  const double plausible = sum_[best] - 0.5 * std::max(config_.margin, config_.early_margin) * frames;
  for (std::size_t i = 0; i < h; ++i) {
    if (!ok_[i] || sum_[i] < plausible) continue;
    const double room = straight_m_[i] - crept;
    if (room < f.room_m) f.room_m = room, f.room_node = bend_[i], room_hyp_ = i;
  }
  // The best few, each more than exclusion_nodes along the route from those before it.
  const auto ex = static_cast<std::size_t>(config_.exclusion_nodes);
  std::array<std::size_t, GlobalFix::kTop> picked{};
  while (f.top_count < GlobalFix::kTop) {
    std::size_t pick = h;
    for (std::size_t i = 0; i < h; ++i) {
      bool ok = ok_[i] != 0;
      for (std::size_t k = 0; k < f.top_count && ok; ++k) ok = apart(i, picked[k]) > ex;
      if (ok && (pick == h || sum_[i] > sum_[pick])) pick = i;
    }
    if (pick == h) break;
    picked[f.top_count] = pick;
    f.top[f.top_count++] = {static_cast<std::uint32_t>(now(pick)), sum_[pick] / frames};
  }
  if (crept < config_.min_creep_m) f.status = FixStatus::creeping;
  else if (best_mean < config_.min_score) f.status = FixStatus::below_min_score;
  else if (margin < needed) f.status = FixStatus::not_distinct;
  else if (at_end(f.node)) f.status = FixStatus::end_of_route;
  else f.status = FixStatus::localised;
  last_ = f;
  return f;
}

// The in-place turn of hypothesis i's route at its bend: its last straight node, the first node
// after the turn and the route's turn at each node between (accumulated, so 360 degrees stays 360).
// False when its straight route does not end in an in-place turn.
static bool corner_turn(std::span<const Pose2> poses, std::span<const char> turning, std::size_t bend, bool circular,
                        std::size_t& first, std::size_t& after, std::vector<double>& rel_yaw) {
  const std::size_t n = poses.size();
  // The straight route may end a node or two before the first turning node (a node that moved
  // and turned a little).
  for (int k = 0; k < 2 && !turning[bend] && (bend + 1 < n || circular); ++k) bend = (bend + 1) % n;
  if (!turning[bend] || (bend == 0 && !circular)) return false;
  first = bend == 0 ? n - 1 : bend - 1;
  rel_yaw.assign(1, 0.0);
  std::size_t j = first;
  for (std::size_t step = 0; step < n; ++step) {
    const std::size_t next = j + 1 < n ? j + 1 : (circular ? 0 : n);
    if (next == n) return false;  // an open route that ends in its turn
    rel_yaw.push_back(rel_yaw.back() + wrap_angle(poses[next].yaw_rad - poses[j].yaw_rad));
    j = next;
    if (!turning[j]) break;
  }
  after = j;
  return !turning[after];
}

Result<double> GlobalLocaliser::begin_turn_test(const Pose2& T_odom_base) {
  if (testing_) return fail(ErrorCode::state, "global localisation: a turn test is already running");
  if (last_.frames == 0 || last_.room_m > 0.0) return fail(ErrorCode::state, "global localisation: the creep still has room");
  // The test confirms or refutes the leader: the hypothesis that stopped the creep must be the best.
  std::size_t best = hypotheses_.size();
  for (std::size_t i = 0; i < hypotheses_.size(); ++i)
    if (ok_[i] && (best == hypotheses_.size() || sum_[i] > sum_[best])) best = i;
  if (room_hyp_ != best)
    return fail(ErrorCode::state, fmt::format("global localisation: the route turns at node {} by a hypothesis that is not the best",
                                              bend_[room_hyp_]));
  Tested primary;
  primary.hyp = room_hyp_;
  if (!corner_turn(poses_, turning_, bend_[room_hyp_], config_.circular, primary.first, primary.after, primary.rel_yaw))
    return fail(ErrorCode::state, fmt::format("global localisation: the route does not turn in place at node {}", bend_[room_hyp_]));
  const double turn = primary.rel_yaw.back();
  // A turn that ends facing the way the robot came (a full rotation) leaves every hypothesis
  // that does not turn consistent with the odometry: it tells nothing.
  if (std::abs(wrap_angle(turn)) < kTurnMinNetDeg * std::numbers::pi / 180.0)
    return fail(ErrorCode::state, fmt::format("global localisation: the route's turn at node {} ends where it began ({:.0f} degrees)",
                                              bend_[room_hyp_], turn * 180.0 / std::numbers::pi));
  tested_.clear();
  tested_.push_back(std::move(primary));
  // Every other hypothesis whose route turns the same way within reach: once the robot has
  // turned, these are the ones that can still be where it is.
  const double tolerance = kTurnAngleToleranceDeg * std::numbers::pi / 180.0;
  for (std::size_t i = 0; i < hypotheses_.size(); ++i) {
    if (i == room_hyp_ || !ok_[i] || straight_m_[i] - last_.crept_m > kTurnReachM) continue;
    Tested t;
    t.hyp = i;
    if (!corner_turn(poses_, turning_, bend_[i], config_.circular, t.first, t.after, t.rel_yaw)) continue;
    if (t.rel_yaw.back() * turn <= 0.0 || std::abs(t.rel_yaw.back() - turn) > tolerance) continue;
    tested_.push_back(std::move(t));
  }
  testing_ = true;
  test_yaw_ = T_odom_base.yaw_rad;
  test_acc_ = 0.0;
  test_turn_ = turn;
  test_last_ = -1.0;
  test_frames_ = 0;
  test_slot_.assign(tested_.size(), -1);
  return turn;
}

double GlobalLocaliser::track_turn(const Pose2& T_odom_base) noexcept {
  if (!testing_) return 0.0;
  test_acc_ += wrap_angle(T_odom_base.yaw_rad - test_yaw_);
  test_yaw_ = T_odom_base.yaw_rad;
  return test_acc_;
}

bool GlobalLocaliser::turn_wants(const Pose2& T_odom_base) noexcept {
  return testing_ && (test_frames_ == 0 || std::abs(track_turn(T_odom_base)) - test_last_ >= kTurnStepRad);
}

std::size_t GlobalLocaliser::nearest_turn_node(const Tested& t, double turned) const noexcept {
  std::size_t best = 0;
  for (std::size_t k = 1; k < t.rel_yaw.size(); ++k)
    if (std::abs(t.rel_yaw[k] - turned) < std::abs(t.rel_yaw[best] - turned)) best = k;
  return (t.first + best) % route_nodes_;
}

std::span<const std::uint32_t> GlobalLocaliser::turn_nodes_for(const Pose2& T_odom_base) {
  const double turned = track_turn(T_odom_base);
  gather_nodes([&](std::size_t i) { return nearest_turn_node(tested_[i], turned); }, route_nodes_, wanted_, seen_, test_slot_);
  prepared_ = true;
  return wanted_;
}

Result<void> GlobalLocaliser::add_turn(const Pose2& T_odom_base, std::span<const CandidateMatch> matches) {
  if (!testing_ || !prepared_) return fail(ErrorCode::state, "global localisation: add_turn() needs turn_nodes_for() first");
  if (matches.size() != wanted_.size())
    return fail(ErrorCode::invalid_argument,
                fmt::format("global localisation: {} nodes to match but {} matches", wanted_.size(), matches.size()));
  prepared_ = false;
  for (std::size_t i = 0; i < tested_.size(); ++i) tested_[i].sum += matches[static_cast<std::size_t>(test_slot_[i])].score;
  ++test_frames_;
  test_last_ = std::abs(track_turn(T_odom_base));
  return {};
}

GlobalFix GlobalLocaliser::finish_turn_test() {
  GlobalFix f = last_;
  if (!testing_) return f;
  testing_ = false;
  const double frames = static_cast<double>(frames_), turning = static_cast<double>(std::max(test_frames_, 1));
  auto whole = [&](const Tested& t) { return (sum_[t.hyp] + t.sum) / (frames + static_cast<double>(test_frames_)); };
  std::size_t best = 0;
  for (std::size_t i = 1; i < tested_.size(); ++i)
    if (whole(tested_[i]) > whole(tested_[best])) best = i;
  const Tested& b = tested_[best];
  const double turn_mean = b.sum / turning, before = sum_[b.hyp] / frames;
  f.turn_tested = tested_.size();
  f.turn_score = test_frames_ > 0 ? turn_mean : 0.0;
  f.node = b.after;
  f.score = whole(b);
  f.has_rival = false;
  f.top_count = 0;
  double second = -1.0;
  for (std::size_t i = 0; i < tested_.size(); ++i) {
    if (f.top_count < GlobalFix::kTop) f.top[f.top_count++] = {static_cast<std::uint32_t>(tested_[i].after), whole(tested_[i])};
    if (i == best || apart(tested_[i].hyp, b.hyp) <= static_cast<std::size_t>(config_.exclusion_nodes)) continue;
    if (whole(tested_[i]) > second) second = whole(tested_[i]), f.runner_up_node = tested_[i].after, f.has_rival = true;
  }
  std::sort(f.top.begin(), f.top.begin() + static_cast<std::ptrdiff_t>(f.top_count),
            [](const Hypothesis& x, const Hypothesis& y) { return x.score > y.score; });
  f.runner_up_score = f.has_rival ? second : 0.0;
  f.margin = f.has_rival ? f.score - second : f.score;
  if (test_frames_ == 0 || turn_mean < config_.min_score || turn_mean < kTurnPassFraction * before) f.status = FixStatus::turn_refuted;
  else if (f.margin < f.margin_needed) f.status = FixStatus::not_distinct;
  else f.status = FixStatus::localised;
  last_ = f;
  return f;
}

}  // namespace evtr
