#pragma once
/// Global localisation by creeping (docs/repeat.md, "Starting"): the robot creeps forwards while
/// frames, one per `step_m` of odometry, are matched against the nodes each hypothesis puts the
/// robot at. Hypothesis h ("the first frame was taken at node h") collects the score of each later
/// frame against node h + n, n the nodes crept since (odometry / Delta_d). It decides once the
/// robot has crept `min_creep_m`, when the best hypothesis's mean score reaches `min_score` and
/// beats every rival by `margin`. A rival is a hypothesis that puts the robot somewhere else: more
/// than `exclusion_nodes` along the route from the best, and more than `rival_distance_m` away from
/// it or heading more than `rival_heading_deg` differently (a closed route's end, beside its start,
/// is the same place). A hypothesis whose route turned over the creep by more than the odometry did
/// is out of the running. Each decision says how much further the robot can creep straight and
/// stay on the route by every hypothesis still in the running (GlobalFix::room_m). Which nodes are
/// hypotheses is the start prior (prior_hypotheses()). Pure and synchronous: the caller matches,
/// moves the robot and decides when to give up.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/map/map_node.hpp"
#include "evtr/match/matcher.hpp"

namespace evtr {

/// Parameters of global localisation.
struct GlobalLocaliserConfig {
  double node_spacing_m = 0.2;     ///< Delta_d of the map: odometry distance per node crept
  double step_m = 0.02;            ///< match one frame per this much creeping
  double min_creep_m = 0.3;        ///< decide only after creeping this far (0: on the first frame)
  double min_score = 0.3;          ///< the best mean score must reach this
  double margin = 0.02;            ///< ... and beat every rival by this
  int exclusion_nodes = 3;         ///< hypotheses this close to the best along the route are not its rivals
  double rival_distance_m = 1.0;   ///< ... nor those whose node is this close in space,
  double rival_heading_deg = 45.0; ///< ... heading within this of the best's
  bool circular = false;           ///< the route closes: the last node is followed by node 0
};

/// Checks ranges; the message is "<field>: <why>".
Result<void> validate(const GlobalLocaliserConfig& config);

/// Where the robot is believed to be when a repeat starts (docs/repeat.md, "Starting").
enum class StartPrior : std::uint8_t {
  at_start,  ///< near the route's start (the paper's protocol: repeats start where the teach started)
  near,      ///< near a node the operator names
  anywhere,  ///< anywhere on the route
};

/// "at-start", "near", "anywhere".
std::string_view to_string(StartPrior prior) noexcept;

/// Parses a start prior: "at-start", "anywhere" or "near:NODE" (the CLI's --start-prior, the
/// API's "start"); `node` is NODE (0 for the others). Errors name the text.
Result<void> parse_start_prior(std::string_view text, StartPrior& prior, std::size_t& node);

/// The hypotheses a prior allows, in route order: every node for `anywhere`; otherwise the nodes
/// within `radius_m` of `node` (node 0 for `at_start`) along the route, and on a circular route
/// around the loop (`closing_m` from the last node to node 0) and in space as well.
Result<std::vector<std::uint32_t>> prior_hypotheses(std::span<const MapNode> nodes, StartPrior prior, std::size_t node,
                                                    double radius_m, bool circular, double closing_m);

/// What the operator sees of one hypothesis: the node it puts the robot at now, and its mean score.
struct Hypothesis {
  std::uint32_t node = 0;  ///< the node the robot is at now, by this hypothesis
  double score = 0.0;      ///< its mean score over the frames so far
};

/// Where global localisation stands after a frame.
enum class FixStatus : std::uint8_t {
  creeping,         ///< not crept min_creep_m yet
  below_min_score,  ///< the best hypothesis is below min_score
  not_distinct,     ///< the best does not beat its rivals by the margin
  end_of_route,     ///< the best is the last node of an open route: nothing to repeat
  localised,        ///< the robot is at `node`
};

/// "creeping", "below_min_score", "not_distinct", "end_of_route", "localised".
std::string_view to_string(FixStatus status) noexcept;

/// What global localisation concluded from the frames so far (a value: copy it freely).
struct GlobalFix {
  static constexpr std::size_t kTop = 5;   ///< hypotheses kept in `top`
  FixStatus status = FixStatus::creeping;  ///< the decision
  std::size_t node = 0;                    ///< the node the robot is at now, by the best hypothesis
  double score = 0.0;                      ///< the best hypothesis's mean score
  std::size_t runner_up_node = 0;          ///< the best rival's node now
  double runner_up_score = 0.0;            ///< its mean score
  double margin = 0.0;                     ///< score - runner_up_score (score when there are no rivals)
  bool has_rival = false;                  ///< some hypothesis is a rival of the best
  int frames = 0;                          ///< frames scored
  double crept_m = 0.0;                    ///< odometry distance from the first frame
  double min_score = 0.0;                  ///< the thresholds it was held to (for the message)
  double margin_needed = 0.0;              ///< see min_score
  std::size_t hypotheses = 0;              ///< hypotheses the prior allowed
  /// How much further the robot can creep straight on and stay on the taught route by every
  /// hypothesis still in the running (within half of margin_needed of the best): the distance from the start
  /// node each puts the robot at to where its route turns, leaves the straight line by more than
  /// kStraightLateralM, or ends, less the distance crept. At most kMaxRoomM.
  double room_m = 0.0;
  std::size_t room_node = 0;               ///< the node, by the hypothesis that bounds room_m, where the route turns
  /// The best hypotheses, best first, each more than exclusion_nodes from those before it
  /// (`top_count` of them): what an operator chooses from after a refusal.
  std::array<Hypothesis, kTop> top{};
  std::size_t top_count = 0;               ///< see top

  /// "best node 12 (mean score 0.612 over 16 frames), runner-up node 40 (0.544): " and the
  /// status: "still creeping", "below global_min_score 0.30", "not distinct (margin 0.015 <
  /// 0.020)", "that is the end of the route: nothing to repeat", or "started".
  std::string describe() const;
  /// The best hypotheses as "node 12 (0.612), node 40 (0.544), ...".
  std::string describe_top() const;
};

/// Accumulates hypotheses over the map's nodes. Single-threaded: owned by the repeat pipeline.
/// nodes_for() and add() allocate nothing.
class GlobalLocaliser {
 public:
  /// A route that leaves the creep's straight line by more than this has turned (GlobalFix::room_m).
  static constexpr double kStraightLateralM = 0.15;
  /// room_m is not measured beyond this.
  static constexpr double kMaxRoomM = 100.0;
  /// A hypothesis whose route turned more than this differently from the odometry over the
  /// creep (an in-place turn of the teach where the robot crept straight) is out of the running:
  /// neither best, rival, listed, nor bounding room_m. Below the teach's Delta_alpha (15 deg).
  static constexpr double kTurnMismatchDeg = 10.0;

  /// A localiser over `hypotheses` (node ids of `nodes`, the map's nodes in route order; at least
  /// one): a start prior's, or a window around the last goal to relocalise. Both are copied.
  static Result<GlobalLocaliser> make(std::vector<std::uint32_t> hypotheses, std::span<const MapNode> nodes,
                                      const GlobalLocaliserConfig& config);

  /// True when a frame taken at odometry pose `T_odom_base` should be scored: the first frame,
  /// then one per step_m of creeping.
  bool wants(const Pose2& T_odom_base) const noexcept;
  /// The nodes a frame taken at `T_odom_base` must be matched against, in route order (valid
  /// until the next call): where each hypothesis puts the robot then.
  std::span<const std::uint32_t> nodes_for(const Pose2& T_odom_base);
  /// Scores one frame taken at `T_odom_base`: `matches` holds one match per nodes_for() node of
  /// the same pose. Errors on a size mismatch.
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
  GlobalLocaliser(std::vector<std::uint32_t> hypotheses, std::span<const MapNode> nodes, const GlobalLocaliserConfig& config);
  std::size_t shift(const Pose2& T_odom_base) const noexcept;
  // The node hypothesis i puts the robot at after `n` nodes of creeping; route_nodes_ when an
  // open route has ended before it.
  std::size_t node_after(std::size_t i, std::size_t n) const noexcept;
  // Nodes between hypotheses a and b along the route (around the loop on a circular one).
  std::size_t apart(std::size_t a, std::size_t b) const noexcept;
  bool rivals(std::size_t a, std::size_t b, std::size_t n) const noexcept;

  std::vector<std::uint32_t> hypotheses_;
  std::vector<Pose2> poses_;           // every map node's teach odometry pose
  std::vector<double> straight_m_;     // per hypothesis: straight route ahead of its node (room_m)
  std::vector<std::uint32_t> bend_;    // per hypothesis: the node where that straight route ends
  std::size_t route_nodes_ = 0;
  GlobalLocaliserConfig config_;
  std::vector<double> sum_;            // per hypothesis: the sum of its frames' scores
  std::vector<std::uint32_t> wanted_;  // nodes_for()'s nodes
  std::vector<std::int32_t> slot_;     // per hypothesis: its node's index in wanted_, -1 past an open route's end
  std::vector<char> ok_;               // per hypothesis: its route turned as the odometry did (add())
  std::vector<char> seen_;             // per map node: in wanted_ (scratch)
  std::size_t wanted_shift_ = 0;
  bool prepared_ = false;
  int frames_ = 0;
  Pose2 origin_;                       // odometry pose of the first frame
  double last_crept_m_ = -1.0;
  GlobalFix last_;
};

}  // namespace evtr
