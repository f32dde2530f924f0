#pragma once
/// Global localisation by creeping (docs/repeat.md, "Starting"): the robot creeps forwards while
/// frames, one per `step_m` of odometry, are matched against the nodes each hypothesis puts the
/// robot at. Hypothesis h ("the first frame was taken at node h") collects the score of each later
/// frame against node h + n, n the nodes crept since (odometry / Delta_d). It decides once the
/// robot has crept `min_creep_m`, when the best hypothesis's mean score reaches `min_score` and
/// beats every rival by `margin` (`early_margin` until the robot has crept `early_creep_m`). A
/// rival is a hypothesis that puts the robot somewhere else: more than `exclusion_nodes` along the
/// route from the best, and more than `rival_distance_m` away from it or heading more than
/// `rival_heading_deg` differently (a closed route's end, beside its start, is the same place). A
/// hypothesis whose route turned over the creep by more than the odometry did is out of the running. Each decision says how much further the robot can creep straight and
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
  double margin = 0.02;            ///< ... and beat every rival by this (after early_creep_m)
  /// Until the robot has crept early_creep_m the best must beat every rival by early_margin
  /// instead: a whole-route search has so many rivals that over its first few frames one comes
  /// close by chance (0: `margin` from the start).
  double early_margin = 0.0;
  double early_creep_m = 0.0;      ///< see early_margin
  int exclusion_nodes = 3;         ///< hypotheses this close to the best along the route are not its rivals
  double rival_distance_m = 1.0;   ///< ... nor those whose node is this close in space,
  double rival_heading_deg = 45.0; ///< ... heading within this of the best's
  bool circular = false;           ///< the route closes: the last node is followed by node 0
  /// A best this close to an open route's end (along it) does not start (the last node never
  /// does): GlobalLocaliser::kEndOfRouteM for a whole-route search, 0 where the operator says
  /// where the robot is (a short taught route must still start).
  double end_of_route_m = 0.0;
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
  end_of_route,     ///< the best is an open route's last node, or within end_of_route_m of it: nothing to repeat
  localised,        ///< the robot is at `node`
  turn_refuted,     ///< the robot turned in place where the best's route turns, and the frames denied it
};

/// "creeping", "below_min_score", "not_distinct", "end_of_route", "localised", "turn_refuted".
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
  /// hypothesis still in the running (within half the margin of the best, early_margin if larger):
  /// the distance from the start node each puts the robot at to where its route turns, leaves the
  /// straight line by more than kStraightLateralM, or ends, less the distance crept. At most kMaxRoomM.
  double room_m = 0.0;
  std::size_t room_node = 0;               ///< the node, by the hypothesis that bounds room_m, where the route turns
  /// After a turn test (GlobalLocaliser::begin_turn_test()): the nodes it tested (0 before one), and
  /// the mean score of the best one's frames while the robot turned.
  std::size_t turn_tested = 0;
  double turn_score = 0.0;                 ///< see turn_tested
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
  static constexpr double kStraightLateralM = 0.3;
  /// room_m is not measured beyond this.
  static constexpr double kMaxRoomM = 100.0;
  /// A whole-route search's end_of_route_m: the teach's last frames, taken as it slowed to a
  /// stop, look like the creep's slow frames anywhere (outdoor-2: a random start 43.8 m away
  /// started at node 1138 of 1140 after 0.3 m, margin 0.050).
  static constexpr double kEndOfRouteM = 1.0;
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
  /// The margin the best must beat its rivals by after creeping `crept_m` (early_margin before
  /// early_creep_m, then margin).
  double margin_at(double crept_m) const noexcept {
    return crept_m < config_.early_creep_m ? config_.early_margin : config_.margin;
  }

  /// The turn test (docs/repeat.md, "Starting"). When the creep has no room left because a
  /// hypothesis still in the running has reached an in-place turn of its route, the robot turns
  /// in place as that route does (safe wherever it is) and its frames are matched against the
  /// turning nodes of every hypothesis in the running that turns there the same way. A
  /// hypothesis whose route does not turn there cannot be where the robot is once it has turned;
  /// one that does is confirmed by its frames or refuted by them. begin_turn_test() starts a test
  /// at the last decision and returns the signed angle to turn by (radians, left positive); it
  /// fails when the room is not bounded by such a turn of the best hypothesis, or when the turn
  /// ends facing the way it began (a full rotation: every straight hypothesis would agree).
  Result<double> begin_turn_test(const Pose2& T_odom_base);
  /// True while a turn test runs.
  bool turn_testing() const noexcept { return testing_; }
  /// During a test: the signed angle it turns by (begin_turn_test()'s value; 0 outside a test).
  double turn_rad() const noexcept { return testing_ ? test_turn_ : 0.0; }
  /// During a test: follows the odometry heading to `T_odom_base` and returns how far the robot
  /// has turned since the test began (radians, signed as the turn; 0 outside a test).
  double track_turn(const Pose2& T_odom_base) noexcept;
  /// During a test: true when a frame at `T_odom_base` should be scored (one per kTurnStepRad).
  bool turn_wants(const Pose2& T_odom_base) noexcept;
  /// During a test: the nodes a frame at `T_odom_base` must be matched against (each tested
  /// hypothesis's turning node nearest the robot's turn so far), in route order.
  std::span<const std::uint32_t> turn_nodes_for(const Pose2& T_odom_base);
  /// During a test: scores one frame (one match per turn_nodes_for() node of the same pose).
  Result<void> add_turn(const Pose2& T_odom_base, std::span<const CandidateMatch> matches);
  /// Ends the test once the robot has turned: localised at the node after the turn of the best
  /// tested hypothesis when its frames while turning scored at least kTurnPassFraction of its
  /// mean before and min_score, and its whole mean beats the other tested hypotheses that are
  /// its rivals by the margin; turn_refuted when its frames denied the turn; not_distinct otherwise.
  GlobalFix finish_turn_test();
  /// A leader at its corner stays in the running (and can be tested) after this much creeping.
  static constexpr double kTurnMinCreepM = 1.0;
  /// A test's frames while turning must score this fraction of the hypothesis's mean before.
  static constexpr double kTurnPassFraction = 0.8;
  /// Hypotheses whose turn begins within this of where the robot stopped are tested too.
  static constexpr double kTurnReachM = 0.3;
  /// ... when their turn is within this of the turn the robot makes.
  static constexpr double kTurnAngleToleranceDeg = 30.0;
  /// A turn tests only when it changes the heading by at least this (not a full rotation).
  static constexpr double kTurnMinNetDeg = 45.0;
  /// One frame is scored per this much turning.
  static constexpr double kTurnStepRad = 0.02;

 private:
  GlobalLocaliser(std::vector<std::uint32_t> hypotheses, std::span<const MapNode> nodes, const GlobalLocaliserConfig& config);
  std::size_t shift(const Pose2& T_odom_base) const noexcept;
  // The node hypothesis i puts the robot at after `n` nodes of creeping; route_nodes_ when an
  // open route has ended before it.
  std::size_t node_after(std::size_t i, std::size_t n) const noexcept;
  // Nodes between hypotheses a and b along the route (around the loop on a circular one).
  std::size_t apart(std::size_t a, std::size_t b) const noexcept;
  bool rivals(std::size_t a, std::size_t b, std::size_t n) const noexcept;
  // True when `node` is an open route's last node or within end_of_route_m of it along the route.
  bool at_end(std::size_t node) const noexcept;

  std::vector<std::uint32_t> hypotheses_;
  std::vector<Pose2> poses_;           // every map node's teach odometry pose
  std::vector<double> straight_m_;     // per hypothesis: straight route ahead of its node (room_m)
  std::vector<std::uint32_t> bend_;    // per hypothesis: the node where that straight route ends
  std::vector<char> turning_;          // per map node: a turning node
  std::size_t room_hyp_ = 0;           // the hypothesis that bounds the last decision's room_m
  // The turn test.
  struct Tested {
    std::size_t hyp = 0;               // hypothesis index
    std::size_t first = 0, after = 0;  // its last straight node and the first node after its turn
    std::vector<double> rel_yaw;       // per node first..after: its route's turn from `first`
    double sum = 0.0;                  // its frames' scores while turning
  };
  std::vector<Tested> tested_;
  bool testing_ = false;
  double test_yaw_ = 0.0;              // odometry heading at the last track_turn()
  double test_acc_ = 0.0;              // the turn since the test began (unwrapped)
  double test_turn_ = 0.0;             // the signed turn
  double test_last_ = -1.0;            // |turn| at the last scored frame
  int test_frames_ = 0;
  std::vector<std::int32_t> test_slot_;  // per tested hypothesis: its node's index in wanted_
  std::size_t nearest_turn_node(const Tested& t, double turned) const noexcept;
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
