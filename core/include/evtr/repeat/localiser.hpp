#pragma once
/// The repeat localiser (paper III-C, Dall'Osto et al.'s goal chain): keeps the goal the
/// controller drives to, tells the caller which map nodes to match each frame, and corrects the
/// goal from those matches (lateral, Eq. 4-7; along-path, Eq. 8-9). Pure and synchronous.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"
#include "evtr/map/map_node.hpp"
#include "evtr/match/matcher.hpp"

namespace evtr {

/// What the along-path threshold rho_bar is compared with.
enum class AlongPathThreshold : std::uint8_t {
  score,  ///< the normalised score (does not depend on N or C_k; the default)
  raw,    ///< the raw correlation maximum rho_j, as in the paper's Eq. 8
  relative,  ///< the score divided by the window's best score (rho_bar in [0, 1]: a fraction of the best)
  peak,      ///< not Eq. 8: the best node, refined by a parabola through its neighbours' scores, when its score exceeds the window's mean by rho_bar
};

/// Localiser parameters (defaults: the paper's Table III; gains in the paper's per-correction form).
struct LocaliserConfig {
  int search_half_width = 4;            ///< s: nodes matched on either side of the goal
  double g_theta = 1.5e-3;              ///< lateral gain per correction (paper)
  double g_rho = 1.5e-5;                ///< along-path gain per correction (paper)
  double paper_rate_hz = 300.0;         ///< correction rate the paper's gains were tuned at: k = g * rate
  double max_correction_dt_s = 0.1;     ///< longest time one correction integrates over
  double goal_spacing_m = 0.2;          ///< Delta_d of the map
  double lookahead_fraction = 0.65;     ///< a normal goal is reached within this times Delta_d
  double goal_heading_tolerance_rad = 0.08726646259971647;  ///< and with heading within this (5 deg)
  double turning_tolerance_m = 0.1;     ///< a turning goal is reached within this distance
  Pose2 T_base_camera{0.2, 0.0, 0.0};   ///< camera on the base (its position enters u, Eq. 5)
  double min_score = 0.1;               ///< no correction when the best normalised score is lower
  AlongPathThreshold threshold_on = AlongPathThreshold::score;  ///< what rho_bar applies to
  double rho_bar = 0.1;                 ///< noise threshold of the along-path weights (Eq. 8)
  double global_min_score = 0.3;        ///< global localisation refuses below this best score (GlobalLocaliser)
  int relocalise_half_width = 20;       ///< nodes searched on either side when resuming from Lost
  double lost_score = 0.08;             ///< below this best score the robot may be lost ...
  double lost_distance_m = 1.0;         ///< ... once it has travelled this far without a better one
  bool circular = false;                ///< after the last node continue with node 0
  bool turn_correction = false;         ///< at turning goals, correct the goal heading from the goal node's offset (our addition)
  double min_correction_speed_mps = 0.1;  ///< below this speed lateral and along-path corrections integrate proportionally less time
  bool driven_past = true;              ///< a goal the base drove past counts as reached, whatever the heading (our addition)
  double waypoint_ahead_m = 0.0;        ///< non-stop goals are driven to the point this far ahead of them along their heading, and are reached by it (Dall'Osto's virtual waypoint); 0: the goal itself
};

/// Checks ranges; the message is "<field>: <why>" so callers can prefix where the field came from.
Result<void> validate(const LocaliserConfig& config);

/// The localiser's state.
enum class LocaliserState : std::uint8_t {
  idle,        ///< not started: needs global localisation
  repeating,   ///< following the goal chain
  lost,        ///< matches too weak for too long: stop, resume with relocalise
  finished,    ///< the last goal was reached
};

/// The goal the controller drives to.
struct Goal {
  std::size_t index = 0;  ///< map node k
  Pose2 T_odom_goal;      ///< corrected goal in the odometry frame
  bool stop = false;      ///< stop at it (turning node or the end of the route) instead of driving on
};

/// What one frame's correction did, for snapshots, plots and tests.
struct Correction {
  bool applied = false;       ///< any correction was applied
  double u = 0.0;             ///< progress between goal k-1 and k (Eq. 5)
  double best_score = 0.0;    ///< best normalised score in the window
  std::size_t best_node = 0;  ///< node with that score
  double dtheta_rad = 0.0;    ///< interpolated lateral offset (Eq. 6)
  double drho = 0.0;          ///< along-path offset in nodes (Eq. 8), 0 when no weight passed rho_bar
  double dt_s = 0.0;          ///< time the correction integrated over
  double rotation_rad = 0.0;  ///< rotation applied to the goal about the robot
  double shift_m = 0.0;       ///< change of the robot -> goal distance
  bool turning = false;       ///< a heading correction at a turning goal (turn_correction)
};

/// The localiser. Single-threaded: owned by the repeat loop. Per-frame calls (window(), update(),
/// advance()) are noexcept and allocation-free; buffers are sized at construction.
class Localiser {
 public:
  /// A localiser over the map's nodes (route order; copied). Errors on an empty map or bad config.
  static Result<Localiser> make(std::vector<MapNode> nodes, const LocaliserConfig& config);

  /// Starts (or resumes) at `node`: the robot is known to be there (global localisation found it,
  /// the odometry-only baseline starts at node 0, or an operator chose it). Errors for a node not
  /// in the map.
  Result<void> start(std::size_t node, const Pose2& T_odom_base, TimeUs t_us);
  /// Nodes to match when resuming from Lost: a wider window around the last goal (global
  /// localisation over them finds where to start() again).
  std::span<const std::uint32_t> relocalise_candidates() noexcept;

  /// Nodes to match for the current frame: [k - s, k + s] clamped to the map (wrapped if circular).
  std::span<const std::uint32_t> window() const noexcept { return {window_.data(), window_.size()}; }

  /// One frame: applies the corrections from `matches` (one per window() node, in that order),
  /// runs lost detection, then advances the goal. A size mismatch skips the correction.
  LocaliserState update(const Pose2& T_odom_base, TimeUs t_us, std::span<const CandidateMatch> matches) noexcept;

  /// Odometry only (between frames, or the odometry-only baseline): advances the goal.
  LocaliserState advance(const Pose2& T_odom_base) noexcept;

  /// The state.
  LocaliserState state() const noexcept { return state_; }
  /// The goal (meaningful while repeating).
  const Goal& goal() const noexcept { return goal_; }
  /// The pose the controller drives to: the goal, or for a non-stop goal with waypoint_ahead_m
  /// the point that far ahead of it along its heading (Dall'Osto's virtual waypoint, which keeps
  /// the polar law's target at least that far from the robot).
  Pose2 target() const noexcept;
  /// The previous goal k-1 in the odometry frame.
  const Pose2& previous_goal() const noexcept { return prev_goal_; }
  /// What the last update() did.
  const Correction& last_correction() const noexcept { return last_; }
  /// The map nodes.
  std::span<const MapNode> nodes() const noexcept { return nodes_; }
  /// The parameters.
  const LocaliserConfig& config() const noexcept { return config_; }
  /// The along-path weights of the last update (Eq. 8), one per window node then matched:
  /// max(0, value_j - rho_bar), the value being the score, rho or relative score as
  /// `threshold_on` says. Empty before the first update.
  std::vector<double> along_path_weights() const;
  /// Changes the parameters while running (an operator's set_param): the goal and the chain are
  /// kept, the search window follows the new half width. Errors (nothing changed) for a config
  /// validate() refuses, or one that changes goal_spacing_m or circular (properties of the map).
  Result<void> set_config(const LocaliserConfig& config);
  /// Circular maps: the taught step from the last node to node 0. By default it comes from the
  /// nodes' odometry poses (T_last^-1 T_0), which carry the teach's odometry drift around the
  /// whole loop (1.7 m on indoor-1); route_closure() on consistent poses gives the true step.
  /// Errors on a map that is not circular.
  Result<void> set_closure(const Pose2& T_last_first);
  /// Circular maps: makes `node` the end of the route (the last lap of a repeat of several):
  /// it becomes a stop goal and reaching it finishes; none (the default) goes round for ever.
  /// Errors on a map that is not circular or for a node not in the map.
  Result<void> set_end(std::optional<std::size_t> node);
  /// The end set_end() made, if any.
  std::optional<std::size_t> end() const noexcept { return end_; }

  /// Eq. 5: progress of point p along the segment a -> b (0 at a, 1 at b); 0 for a degenerate segment.
  static double progress(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) noexcept;
  /// Eq. 7: the goal rotated about the robot (both position and heading) by angle_rad.
  static Pose2 rotate_about(const Pose2& T_odom_base, const Pose2& T_odom_goal, double angle_rad) noexcept;
  /// Eq. 9 is applied only while the goal bears at most this much from the robot's heading (30
  /// degrees): beyond, scaling the robot -> goal vector moves the goal sideways, not along the path.
  static constexpr double kAlongMaxBearingRad = 0.5235987755982988;
  /// Eq. 9 pushes one goal further away by at most this many node spacings in all: the next goal
  /// inherits the correction through the chain, so a steady along-path error needs far less per
  /// goal (a 10 % odometry scale error: 0.1), while frames that keep matching nodes behind the
  /// goal can no longer push it on as fast as the robot drives (past the end of the route).
  static constexpr double kMaxPushPerGoal = 1.0;
  /// Eq. 9: the goal moved along the robot -> goal direction so that the distance changes by
  /// shift_m (never past the robot). Heading unchanged.
  static Pose2 scale_towards(const Pose2& T_odom_base, const Pose2& T_odom_goal, double shift_m) noexcept;
  /// Eq. 8: weighted mean of (offset_j) with weights max(0, value_j - rho_bar), minus u; returns
  /// false (no along-path correction) when no weight is positive.
  static bool along_path_offset(std::span<const double> offsets, std::span<const double> values, double rho_bar,
                                double u, double& drho) noexcept;
  /// The `peak` alternative to Eq. 8: the offset of the best-scoring node (index `best`), moved by
  /// a parabola through its neighbours' scores, minus u; false (no correction) unless its score
  /// exceeds the window's mean score by `margin` (a flat window carries no along-path information,
  /// while Eq. 8's weighted mean would then return the window's centre).
  static bool peak_offset(std::span<const double> offsets, std::span<const CandidateMatch> matches, std::size_t best,
                          double margin, double u, double& drho) noexcept;

 private:
  Localiser(std::vector<MapNode> nodes, const LocaliserConfig& config);
  void start_at(std::size_t node, const Pose2& T_odom_base, TimeUs t_us) noexcept;
  bool next_index(std::size_t k, std::size_t& next) const noexcept;
  // The step k -> next is the closing one, given by set_closure().
  bool closes(std::size_t k, std::size_t next) const noexcept { return closure_ && next == 0 && k + 1 == nodes_.size(); }
  void set_goal(std::size_t k) noexcept;
  void fill_window() noexcept;
  void fill_around(std::vector<std::uint32_t>& out, std::size_t center, int half_width) const noexcept;
  double arc_offset(std::uint32_t node, int index_offset) const noexcept;
  bool reached(const Pose2& T_odom_base) const noexcept;

  std::vector<MapNode> nodes_;
  LocaliserConfig config_;
  LocaliserState state_ = LocaliserState::idle;
  Goal goal_;
  Pose2 prev_goal_;
  std::size_t prev_index_ = 0;
  std::vector<std::uint32_t> window_;
  std::vector<int> window_offset_;   // j - (k - 1) per window node, unwrapped
  std::vector<double> weights_;      // scratch: along-path values per window node
  std::vector<double> offsets_;      // scratch: window_offset_ as doubles
  std::vector<std::uint32_t> candidates_;
  TimeUs last_correction_us_ = 0;
  TimeUs last_update_us_ = 0;
  std::vector<double> arc_m_;        // arc length of the route at each node
  double closing_m_ = 0.0;           // last node -> node 0 (circular maps)
  std::optional<Pose2> closure_;     // set_closure(): the step from the last node to node 0
  std::optional<std::size_t> end_;   // set_end(): the node the route ends at (circular maps)
  Pose2 last_pose_;
  double weak_distance_m_ = 0.0;
  double pushed_m_ = 0.0;  // Eq. 9 push applied to the current goal so far (kMaxPushPerGoal)
  Correction last_;
};

}  // namespace evtr
