#pragma once
/// The ground-truth observer of a simulated repeat (DESIGN.md section 4): outside the pipeline,
/// it records every control step (trajectory.csv, through the RunRecorder), the goal-index
/// error, and ends the run on
/// collision, off_route, the pipeline's end states and the time budget. The stepped and the live
/// drivers use the same one, so a run ends by the same rules whichever drives it.

#include <cstdint>
#include <optional>
#include <vector>

#include "evtr/app/repeat_pipeline.hpp"
#include "evtr/app/run_recorder.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/metrics/nearest.hpp"

namespace evtr::app {

/// The teach node nearest a position, searched around the previous answer (routes that pass
/// close to themselves must not jump to another stretch).
class NodeTracker {
 public:
  /// Over the teach nodes' ground-truth positions; on a circular route the window around the
  /// last answer wraps from the last node to node 0.
  explicit NodeTracker(std::vector<Eigen::Vector2d> nodes, bool circular = false)
      : nodes_(std::move(nodes)), circular_(circular) {}
  /// The nearest node (the whole route on the first query, a window around the last after).
  std::int64_t nearest(const Eigen::Vector2d& p);
  /// Nodes searched on either side of the last answer.
  static constexpr std::int64_t kWindow = 25;
  /// Searches the whole route again at the next query (after a relocalisation).
  void reset() { last_ = -1; }

 private:
  std::vector<Eigen::Vector2d> nodes_;
  bool circular_ = false;
  std::int64_t last_ = -1;
};

/// What the observer sees at one control step.
struct ObservedStep {
  TimeUs t_us = 0;            ///< time of the step
  OdometrySample odom;        ///< odometry now
  std::optional<Pose2> truth; ///< ground truth now (none on the robot, or a recording without it)
  bool collided = false;      ///< the simulator saw a collision
  TimeUs collision_us = 0;    ///< when
  VelocityCommand command;    ///< the command in force since the last step
};

/// The observer. Single-threaded: owned by the driver's control loop.
class RepeatObserver {
 public:
  /// For a map, with the off-route bound (0: none) and the time budget, repeated `laps` times
  /// (more than one: a circular route, whose node tracking and goal-index error wrap). A map
  /// without ground truth gives an observer that checks the mission and the budget only.
  static Result<RepeatObserver> make(const SimMap& map, double off_route_m, double budget_s, std::uint32_t laps = 1);

  /// Records a step (a trajectory row, into `recorder`) and checks whether the run ends here;
  /// true when it does (outcome() and res.detail say why).
  bool step(const ObservedStep& s, const RepeatPipeline& pipe, RunRecorder& recorder, SimRepeatResult& res);
  /// Global localisation (re)started the repeat: the node tracker searches the whole route again;
  /// after the first, the next step with ground truth checks the start (start_check()).
  void on_localised() {
    tracker_.reset();
    if (!start_checked_) start_pending_ = true;
  }
  /// How the first (re)localisation compares with the ground truth at that moment: the node the
  /// robot truly stood at (the nearest taught node heading within 45 degrees of it) and the
  /// distance from it to where the chosen start node truly is. Nothing without ground truth or
  /// before a start.
  struct StartCheck {
    std::int64_t truth_node = -1;  ///< the node the robot truly stood at
    double error_m = 0.0;          ///< ground-truth distance from the robot to the start node
  };
  const std::optional<StartCheck>& start_check() const noexcept { return start_check_; }
  /// The run ends now for a reason of the driver's (refused start, aborted): sets the outcome.
  void end(const RunOutcome& outcome) { outcome_ = outcome; }
  /// How the run ended.
  const RunOutcome& outcome() const noexcept { return outcome_; }
  /// The ground-truth distance from the taught path at the last step (the live cross-track
  /// error a front-end shows), or nullopt before the first step.
  std::optional<double> xte_m() const noexcept { return xte_m_; }
  /// Fills res's goal-index error figures and the laps completed; without ground truth, the
  /// progress (the furthest goal reached over the route's nodes).
  void summarise(SimRepeatResult& res) const;

 private:
  RepeatObserver(std::optional<NearestPointIndex> teach_index, NodeTracker tracker, double off_route_m, double budget_s,
                 std::uint32_t laps, std::int64_t nodes)
      : teach_index_(std::move(teach_index)), tracker_(std::move(tracker)), off_route_m_(off_route_m), budget_s_(budget_s),
        laps_(laps), nodes_(nodes) {}
  std::optional<NearestPointIndex> teach_index_;  // none without the teach's ground truth
  NodeTracker tracker_;
  double off_route_m_ = 1.0;
  double budget_s_ = 0.0;
  std::uint32_t laps_ = 1;
  std::int64_t nodes_ = 0;
  std::uint32_t laps_completed_ = 0;
  std::optional<double> xte_m_;
  RunOutcome outcome_;
  double goal_err_max_ = 0.0;
  std::uint64_t goal_err_n_ = 0, goal_err_ok_ = 0;
  std::int64_t furthest_goal_ = 0;  // the furthest goal while repeating, laps counted on (the progress without ground truth)
  std::vector<Pose2> node_truth_;   // ground truth at each node (for the start check)
  bool start_pending_ = false, start_checked_ = false;
  std::optional<StartCheck> start_check_;
};

/// The longest start-up localisation `l` allows: the longest creep and a turn test.
double localise_budget_s(const LocaliseSection& l) noexcept;
/// The default time budget of a repeat: three times the nominal drive and turn time of `laps`
/// laps, plus a minute and `localise_s` (localise_budget_s()), or max_duration_s when it is set.
double repeat_budget_s(double max_duration_s, const sim::Route& route, double route_len_m, double speed_mps,
                       std::uint32_t laps = 1, double localise_s = 0.0);
/// The same for a map without a route (taught on the robot): its length, and its turns at 0.5 rad/s.
double repeat_budget_s(double max_duration_s, const TopometricMap& map, double speed_mps, std::uint32_t laps = 1,
                       double localise_s = 0.0);

}  // namespace evtr::app
