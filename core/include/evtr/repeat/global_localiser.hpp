#pragma once
/// Global localisation by creeping (docs/repeat.md): the robot creeps forwards while frames, one
/// per `step_m` of odometry, are matched against every candidate node. Hypothesis j ("the first
/// frame was taken at candidate j") collects the score of each later frame against candidate
/// j + n, n the nodes crept since (odometry / Delta_d). It decides once the robot has crept
/// `min_creep_m`, when the best hypothesis's mean score reaches `min_score` and beats every
/// hypothesis more than `exclusion_nodes` away by `margin`. Pure and synchronous: the caller
/// matches, moves the robot and decides when to give up.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/match/matcher.hpp"

namespace evtr {

/// Parameters of global localisation.
struct GlobalLocaliserConfig {
  double node_spacing_m = 0.2;  ///< Delta_d of the map: odometry distance per node crept
  double step_m = 0.02;         ///< match one frame per this much creeping
  double min_creep_m = 0.3;     ///< decide only after creeping this far (0: on the first frame)
  double min_score = 0.3;       ///< the best mean score must reach this
  double margin = 0.02;         ///< ... and beat every hypothesis more than exclusion_nodes away by this
  int exclusion_nodes = 3;      ///< hypotheses this close to the best are not its rivals
  bool circular = false;        ///< the route closes: the last node is followed by node 0
};

/// Checks ranges; the message is "<field>: <why>".
Result<void> validate(const GlobalLocaliserConfig& config);

/// Where global localisation stands after a frame.
enum class FixStatus : std::uint8_t {
  creeping,         ///< not crept min_creep_m yet
  below_min_score,  ///< the best hypothesis is below min_score
  not_distinct,     ///< the best does not beat its rivals by the margin
  end_of_route,     ///< the best is the last node of an open route: nothing to repeat
  localised,        ///< the robot is at `node`
};

/// What global localisation concluded from the frames so far (a value: copy it freely).
struct GlobalFix {
  FixStatus status = FixStatus::creeping;  ///< the decision
  std::size_t node = 0;                    ///< the node the robot is at now, by the best hypothesis
  double score = 0.0;                      ///< the best hypothesis's mean score
  std::size_t runner_up_node = 0;          ///< the best rival's node now
  double runner_up_score = 0.0;            ///< its mean score
  double margin = 0.0;                     ///< score - runner_up_score (score when there are no rivals)
  int frames = 0;                          ///< frames scored
  double crept_m = 0.0;                    ///< odometry distance from the first frame
  double min_score = 0.0;                  ///< the thresholds it was held to (for the message)
  double margin_needed = 0.0;              ///< see min_score

  /// "best node 12 (mean score 0.612 over 16 frames), runner-up node 40 (0.544): " and the
  /// status: "still creeping", "below global_min_score 0.30", "not distinct (margin 0.015 <
  /// 0.020)", "that is the end of the route: nothing to repeat", or "started".
  std::string describe() const;
};

/// Accumulates hypotheses over candidate nodes (route order). Single-threaded: owned by the
/// repeat pipeline. add() allocates nothing after the first frame.
class GlobalLocaliser {
 public:
  /// A localiser for `candidates` (node ids of a map of `route_nodes` nodes, in route order, at
  /// least one; copied): every node for a start, a window around the last goal to relocalise.
  static Result<GlobalLocaliser> make(std::vector<std::uint32_t> candidates, std::size_t route_nodes,
                                      const GlobalLocaliserConfig& config);

  /// The nodes every frame must be matched against, in this order.
  std::span<const std::uint32_t> candidates() const noexcept { return candidates_; }
  /// True when a frame taken at odometry pose `T_odom_base` should be scored: the first frame,
  /// then one per step_m of creeping.
  bool wants(const Pose2& T_odom_base) const noexcept;
  /// Scores one frame: `matches` holds one match per candidates() node. Errors on a size mismatch.
  Result<GlobalFix> add(const Pose2& T_odom_base, std::span<const CandidateMatch> matches);
  /// The last decision (status creeping with frames 0 before any frame).
  const GlobalFix& last() const noexcept { return last_; }
  /// Odometry distance from the first scored frame to `T_odom_base` (0 before any frame).
  double crept_m(const Pose2& T_odom_base) const noexcept;
  /// Forgets every frame (a new attempt from here).
  void reset() noexcept;
  /// The parameters.
  const GlobalLocaliserConfig& config() const noexcept { return config_; }

 private:
  GlobalLocaliser(std::vector<std::uint32_t> candidates, std::size_t route_nodes, const GlobalLocaliserConfig& config);

  std::vector<std::uint32_t> candidates_;
  std::size_t route_nodes_ = 0;
  GlobalLocaliserConfig config_;
  std::vector<double> sum_;  // per hypothesis: the sum of its frames' scores
  int frames_ = 0;
  Pose2 origin_;             // odometry pose of the first frame
  double last_crept_m_ = -1.0;
  GlobalFix last_;
};

}  // namespace evtr
