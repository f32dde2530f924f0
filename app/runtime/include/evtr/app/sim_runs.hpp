#pragma once
/// Teach and repeat in the simulator: the stepped runtime (DESIGN.md section 4). One thread and
/// a virtual clock: simulator step -> events -> framer -> matcher -> localiser -> controller ->
/// simulated base. The matcher's compute latency is modelled in virtual time (measured per match
/// or fixed), with a single newest-frame-wins slot as in the live runtime, so a slow matcher
/// shows in the results. Deterministic for a seed when the latency is fixed.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "evtr/app/config.hpp"
#include "evtr/app/repeat_matcher.hpp"
#include "evtr/app/repeat_pipeline.hpp"
#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/hw/sim/simulator.hpp"
#include "evtr/hw/sim/world.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/map/route_closure.hpp"
#include "evtr/metrics/summary.hpp"
#include "evtr/repeat/localiser.hpp"

namespace evtr::app {

/// Called with the fraction done (0..1) now and then.
using RunProgress = std::function<void(double)>;

/// What `evtr sim teach` does.
struct SimTeachOptions {
  std::string route;              ///< route name (empty: the world's first)
  std::uint64_t seed = 1;         ///< simulator seed of the teach run
  double speed_mps = 0.0;         ///< drive speed (0: the route's own speeds)
  TeachConfig teach;              ///< Delta_d, Delta_alpha
  double control_rate_hz = 50.0;  ///< operator and log rate
  bool overwrite = false;         ///< replace an existing map directory
  bool sync = true;               ///< fsync the map as it is written
};

/// What a simulated teach produced.
struct SimTeachSummary {
  std::uint32_t nodes = 0;         ///< map nodes
  std::uint32_t turning_nodes = 0; ///< of which turning
  double length_m = 0.0;           ///< ground-truth distance driven
  double duration_s = 0.0;         ///< simulated time
  double wall_s = 0.0;             ///< wall-clock time
  std::uint64_t events = 0;        ///< events simulated
  bool collided = false;           ///< the teach drive hit something (then it is an error)
};

/// Drives `route` of `world` with the scripted operator on ground truth and writes a map to `dir`:
/// the count-window map (map.yaml, nodes.csv, frames/), and for the baselines at the same nodes
/// the fixed-time-window frame (time/) and the conventional camera frame (gray/), plus
/// odometry.csv, groundtruth.csv, world.yaml and sim.yaml (docs/map-format.md).
Result<SimTeachSummary> sim_teach(const sim::World& world, const Config& config, const SimTeachOptions& options,
                                  const std::filesystem::path& dir, const RunProgress& progress = {});

/// sim.yaml of a map taught in the simulator: world, route, seed, speed and the simulator's
/// configuration (load_sim_map reads it back).
std::string teach_sim_yaml(const sim::World& world, const sim::Route& route, const sim::SimConfig& config, bool speed_overridden,
                           double control_rate_hz);

/// The route as a teach drives it: every step at `speed_mps` when it is > 0.
sim::Route with_speed(sim::Route route, double speed_mps);

/// How the matcher's compute time enters virtual time.
struct LatencyModel {
  bool measured = true;        ///< true: each match takes as long in virtual time as it took to compute
  double fixed_us = 300.0;     ///< otherwise every match takes this long (deterministic runs)
};

/// What `evtr sim repeat` does.
struct SimRepeatOptions {
  RepeatMethod method = RepeatMethod::event;  ///< what repeats
  std::string variant;             ///< a named variant of the method (variants.hpp), applied over the config; "" for none
  std::uint64_t seed = 2;          ///< simulator seed of the repeat (other odometry errors than the teach)
  double speed_mps = 0.0;          ///< repeat speed (0: the teach's speed)
  LatencyModel latency;            ///< match latency in virtual time
  double control_rate_hz = 50.0;   ///< controller and log rate
  double max_duration_s = 0.0;     ///< time budget (0: 3x the nominal time + 60 s)
  std::optional<Pose2> start;      ///< start pose in the world (default: the taught start)
  bool global_localisation = true; ///< localise at the start (off: start at node 0); the config's localise section says how
  StartPrior prior = StartPrior::at_start;  ///< where the robot is believed to be (--start-prior)
  std::size_t prior_node = 0;      ///< the node of StartPrior::near
  std::optional<std::size_t> start_node;  ///< start at this node without localising (--start-node)
  std::optional<double> odom_scale;  ///< overrides sim::RobotConfig::odom_scale (odometry scale error; default 1)
  double gray_rate_hz = 30.0;      ///< the conventional camera's frame rate (the NCC baselines; their gains are per image)
  double off_route_m = 1.0;        ///< fail ("off_route") once the robot is this far from the taught path (0: never)
  std::uint32_t laps = 1;          ///< times round the route (more than one: a map whose route closes, map_closure())
};

/// The simulator configuration of a repeat with these options (seed, cameras the method needs,
/// odometry scale error).
sim::SimConfig repeat_sim_config(const SimRepeatOptions& options);

struct SimMap;

/// The repeat pipeline's options for a simulated repeat of `map` at speed_mps (camera mount and
/// rates from the simulator's configuration `sc`; for laps, the map's closing step).
RepeatPipelineOptions pipeline_options(const SimMap& map, const SimRepeatOptions& options, double speed_mps,
                                       const sim::SimConfig& sc);

/// Errors for options sim_repeat() cannot run with (named by their command-line flags).
Result<void> check_repeat_options(const SimRepeatOptions& options);

/// Whether the map's route closes on itself: route_closure() on the ground truth at its nodes
/// (the teach's odometry drifts around a loop: 1.7 m over indoor-1's 65 m).
RouteClosure map_closure(const SimMap& map);

/// Errors for options `map` cannot be repeated with: --laps above 1 on a route that does not close.
Result<void> check_repeat_options(const SimRepeatOptions& options, const SimMap& map);

/// One row of trajectory.csv.
struct TrajectoryRow {
  TimeUs t_us = 0;            ///< virtual time
  Pose2 odom;                 ///< odometry pose
  Pose2 truth;                ///< ground-truth pose
  bool has_truth = true;      ///< false: the run has no ground truth (its columns are empty in trajectory.csv)
  std::int64_t goal = -1;     ///< current goal index (-1 before localisation)
  Pose2 goal_odom;            ///< the goal in the odometry frame
  std::int64_t nearest = -1;  ///< index of the teach node nearest the ground truth
  double v_mps = 0.0;         ///< commanded forward speed
  double w_radps = 0.0;       ///< commanded yaw rate
};

/// One candidate of a correction.
struct CandidateRow {
  std::uint32_t node = 0;  ///< map node
  double offset = 0.0;     ///< offset d_j (compressed columns, or NCC pixels)
  double score = 0.0;      ///< normalised score
  double rho = 0.0;        ///< raw correlation peak rho_j (paper Eq. 4; NCC baselines: the NCC)
};

/// One row of corrections.csv: a match that corrected the goal, and what it did.
struct CorrectionRow {
  TimeUs frame_us = 0;      ///< time of the frame
  TimeUs t_us = 0;          ///< time the match completed (frame + latency)
  double latency_us = 0.0;  ///< the latency used
  std::size_t goal = 0;     ///< goal index when the match completed
  Correction correction;    ///< what the localiser did
  std::vector<CandidateRow> candidates;  ///< the window's matches
};

/// Everything a repeat run produced. The rows themselves are in the run directory
/// (trajectory.csv, corrections.csv: RunRecorder); what is kept here is bounded.
struct SimRepeatResult {
  RunEvaluation evaluation;              ///< result.json, the XTE by distance and a decimated XTE series
  /// Every k-th trajectory row (every row while fewer than 4096; k doubles as the run grows),
  /// then the last: for plots.
  std::vector<TrajectoryRow> trajectory_series;
  /// The same for the applied corrections (without their candidates).
  std::vector<CorrectionRow> correction_series;
  std::vector<TrackSample> teach_truth;  ///< the teach's ground truth (for plots)
  std::string method;                    ///< method name
  std::string variant;                   ///< its variant (SimRepeatOptions::variant; empty: the defaults)
  std::string world;                     ///< world name
  std::string route;                     ///< route name
  double speed_mps = 0.0;                ///< repeat speed
  double teach_speed_mps = 0.0;          ///< teach speed
  std::uint64_t seed = 0;                ///< repeat seed
  std::string detail;                    ///< one line on how it ended ("reached the end", "lost at 42.1 m", ...)
  std::int64_t start_node = -1;          ///< node the repeat started from
  bool localisation_failed = false;      ///< global localisation refused to start
  std::string localisation;              ///< how global localisation decided (empty when it was not used)
  std::string start_prior;               ///< where the robot was believed to be (at-start, near:NODE, anywhere; empty: not localised)
  std::optional<GlobalFix> start_fix;    ///< global localisation's last decision at the start (none without it)
  std::int64_t start_truth_node = -1;    ///< the node the robot truly stood at when it started (ground truth; -1 without)
  std::optional<double> start_error_m;   ///< ground-truth distance from the robot to its start node then
  double duration_s = 0.0;               ///< simulated time
  double wall_s = 0.0;                   ///< wall-clock time
  std::uint64_t frames = 0;              ///< frames made (event or conventional)
  std::uint64_t matches = 0;             ///< matches computed
  std::uint64_t skipped_frames = 0;      ///< frames dropped because the matcher was busy (newest wins)
  double goal_index_error_max = 0.0;     ///< max |goal - 1 - nearest node| while repeating
  double goal_index_within_one = 0.0;    ///< fraction of control steps with |goal - 1 - nearest| <= 1
  /// Median over every match of the best candidate's (highest normalised score's) raw rho_j and
  /// normalised score: how the frames' statistics move with the repeat speed (the ablation). For
  /// the NCC baselines both are the NCC.
  double best_rho_p50 = 0.0;
  double best_score_p50 = 0.0;           ///< see best_rho_p50
  std::uint32_t laps = 1;                ///< laps asked for (--laps)
  std::uint32_t laps_completed = 0;      ///< laps completed (RepeatPipeline::laps_completed)
  /// False for a run without ground truth (the robot): no XTE (null in result.json), the verdict
  /// is the mission's and the progress its goals'.
  bool has_truth = true;
};

/// The start's fields of `res` (start_prior, start_fix) from a pipeline that has run.
void set_start_fields(const RepeatPipeline& pipe, SimRepeatResult& res);

/// A taught map with what the simulator needs to repeat it.
struct SimMap {
  TopometricMap map;                   ///< count-window map
  std::filesystem::path dir;           ///< where it lives
  sim::World world;                    ///< world.yaml from the map
  std::string route;                   ///< route taught
  double teach_speed_mps = 0.0;        ///< teach speed (route speed when 0 was asked)
  std::uint64_t teach_seed = 1;        ///< teach seed
  std::vector<TrackSample> truth;      ///< groundtruth.csv
  std::vector<Pose2> node_truth;       ///< the ground-truth pose at each node's time (groundtruth.csv)

  /// True for a map taught in the simulator (it has its world); false for one taught on the robot
  /// or from a recording (load_repeat_map), which the live repeat runs on devices alone.
  bool simulated() const noexcept { return !world.name.empty(); }
};

/// Loads a map made by sim_teach (errors name the file when it is not one).
Result<SimMap> load_sim_map(const std::filesystem::path& dir);

/// Loads a map for the live repeat: a simulator's map as load_sim_map does, or one taught on the
/// robot or from a recording (no sim.yaml): its nodes and frames, no world, and ground truth only
/// when its map.yaml names a groundtruth.csv (a recording's). Errors name the file.
Result<SimMap> load_repeat_map(const std::filesystem::path& dir);

/// Repeats a simulated teach with one method. The run directory `out` (created) gets
/// trajectory.csv and corrections.csv streamed while the run goes (RunRecorder), and result.json
/// at the end; the plots are the caller's (write_run_plots).
Result<SimRepeatResult> sim_repeat(const SimMap& map, const Config& config, const SimRepeatOptions& options,
                                   const std::filesystem::path& out, const RunProgress& progress = {});

/// Writes result.json into `dir`, atomically.
Result<void> write_result_json(const SimRepeatResult& result, const std::filesystem::path& dir);

/// result.json's text (the RunSummary fields first, then the run's context).
std::string result_json(const SimRepeatResult& result);

}  // namespace evtr::app
