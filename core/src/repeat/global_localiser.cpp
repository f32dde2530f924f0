#include "evtr/repeat/global_localiser.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace evtr {

Result<void> validate(const GlobalLocaliserConfig& c) {
  auto bad = [](const char* key, const char* why) { return fail(ErrorCode::invalid_argument, fmt::format("{}: {}", key, why)); };
  if (!(c.node_spacing_m > 0.0 && std::isfinite(c.node_spacing_m))) return bad("node_spacing_m", "must be > 0");
  if (!(c.step_m >= 0.0 && std::isfinite(c.step_m))) return bad("step_m", "must be >= 0");
  if (!(c.min_creep_m >= 0.0 && std::isfinite(c.min_creep_m))) return bad("min_creep_m", "must be >= 0");
  if (!(c.min_score >= 0.0 && c.min_score <= 1.0)) return bad("min_score", "must be in [0, 1]");
  if (!(c.margin >= 0.0 && c.margin <= 1.0)) return bad("margin", "must be in [0, 1]");
  if (c.exclusion_nodes < 0 || c.exclusion_nodes > 1000) return bad("exclusion_nodes", "must be 0..1000");
  return {};
}

std::string GlobalFix::describe() const {
  std::string s = fmt::format("best node {} (mean score {:.3f} over {} frames), runner-up node {} ({:.3f}): ", node, score,
                              frames, runner_up_node, runner_up_score);
  switch (status) {
    case FixStatus::creeping: return s + "still creeping";
    case FixStatus::below_min_score: return s + fmt::format("below global_min_score {:.2f}", min_score);
    case FixStatus::not_distinct: return s + fmt::format("not distinct (margin {:.3f} < {:.3f})", margin, margin_needed);
    case FixStatus::end_of_route: return s + "that is the end of the route: nothing to repeat";
    case FixStatus::localised: return s + "started";
  }
  return s;
}

Result<GlobalLocaliser> GlobalLocaliser::make(std::vector<std::uint32_t> candidates, std::size_t route_nodes,
                                              const GlobalLocaliserConfig& config) {
  if (auto ok = validate(config); !ok) return fail(ok.error().code, "global localisation: " + ok.error().message);
  if (candidates.empty()) return fail(ErrorCode::invalid_argument, "global localisation: no candidate nodes");
  for (std::uint32_t c : candidates)
    if (c >= route_nodes)
      return fail(ErrorCode::invalid_argument, fmt::format("global localisation: node {} is not in the map ({} nodes)", c, route_nodes));
  return GlobalLocaliser(std::move(candidates), route_nodes, config);
}

GlobalLocaliser::GlobalLocaliser(std::vector<std::uint32_t> candidates, std::size_t route_nodes,
                                 const GlobalLocaliserConfig& config)
    : candidates_(std::move(candidates)), route_nodes_(route_nodes), config_(config), sum_(candidates_.size(), 0.0) {
  last_.min_score = config_.min_score;
  last_.margin_needed = config_.margin;
}

void GlobalLocaliser::reset() noexcept {
  std::fill(sum_.begin(), sum_.end(), 0.0);
  frames_ = 0;
  last_crept_m_ = -1.0;
  last_ = GlobalFix{};
  last_.min_score = config_.min_score;
  last_.margin_needed = config_.margin;
}

double GlobalLocaliser::crept_m(const Pose2& T_odom_base) const noexcept {
  return frames_ > 0 ? (T_odom_base.t() - origin_.t()).norm() : 0.0;
}

bool GlobalLocaliser::wants(const Pose2& T_odom_base) const noexcept {
  return frames_ == 0 || crept_m(T_odom_base) - last_crept_m_ >= config_.step_m;
}

Result<GlobalFix> GlobalLocaliser::add(const Pose2& T_odom_base, std::span<const CandidateMatch> matches) {
  const std::size_t n = candidates_.size();
  if (matches.size() != n)
    return fail(ErrorCode::invalid_argument, fmt::format("global localisation: {} candidates but {} matches", n, matches.size()));
  if (frames_ == 0) origin_ = T_odom_base;
  const double crept = crept_m(T_odom_base);
  last_crept_m_ = crept;
  const auto n_crept = static_cast<std::size_t>(std::llround(crept / config_.node_spacing_m));
  // Hypothesis j now stands at candidate j + n_crept; past the end of an open route it scores 0.
  for (std::size_t j = 0; j < n; ++j) {
    if (config_.circular) sum_[j] += matches[(j + n_crept) % n].score;
    else sum_[j] += j + n_crept < n ? matches[j + n_crept].score : 0.0;
  }
  ++frames_;
  std::size_t best = 0;
  for (std::size_t j = 1; j < n; ++j)
    if (sum_[j] > sum_[best]) best = j;
  const auto ex = static_cast<std::size_t>(config_.exclusion_nodes);
  double second = -1e9;
  std::size_t second_at = 0;
  for (std::size_t j = 0; j < n; ++j) {
    // Rivals are more than `ex` candidates away (around the loop on a circular route).
    const std::size_t d = j > best ? j - best : best - j;
    const bool rival = config_.circular ? std::min(d, n - d) > ex : (j + ex < best || j > best + ex);
    if (rival && sum_[j] > second) second = sum_[j], second_at = j;
  }
  const double frames = static_cast<double>(frames_);
  const double best_mean = sum_[best] / frames;
  const double margin = n > 2 * ex + 1 ? best_mean - second / frames : best_mean;
  auto now = [&](std::size_t j) { return config_.circular ? (j + n_crept) % n : std::min(n - 1, j + n_crept); };

  GlobalFix f;
  f.node = candidates_[now(best)];
  f.score = best_mean;
  f.runner_up_node = candidates_[now(second_at)];
  f.runner_up_score = best_mean - margin;
  f.margin = margin;
  f.frames = frames_;
  f.crept_m = crept;
  f.min_score = config_.min_score;
  f.margin_needed = config_.margin;
  if (crept < config_.min_creep_m) f.status = FixStatus::creeping;
  else if (best_mean < config_.min_score) f.status = FixStatus::below_min_score;
  else if (margin < config_.margin) f.status = FixStatus::not_distinct;
  else if (f.node + 1 >= route_nodes_ && !config_.circular) f.status = FixStatus::end_of_route;
  else f.status = FixStatus::localised;
  last_ = f;
  return f;
}

}  // namespace evtr
