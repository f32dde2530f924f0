#pragma once
/// The repeat pipeline (DESIGN.md section 4, docs/runtime.md): one object per repeat that owns the
/// method's matcher, the localiser, global localisation, the controller and the mission, for every
/// method (event, event-time, odom, dallosto, nourizadeh) and every driver (stepped, replay, live).
/// It takes frames, matches (with the time the driver measured they completed), odometry and
/// commands, and returns velocity commands. It never sleeps, reads a clock or touches a file;
/// ground-truth checks (collision, off_route, XTE) are the driver's observer, outside it.

#include <algorithm>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "evtr/app/config.hpp"
#include "evtr/app/repeat_matcher.hpp"
#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/control/polar_controller.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/control/sliding_mode_controller.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/repeat/global_localiser.hpp"
#include "evtr/repeat/localiser.hpp"
#include "evtr/repeat/mission.hpp"

namespace evtr::app {

/// How a repeat starts and localises (the CLI's --start-prior, --no-global). How global
/// localisation creeps and decides is the config's `localise` section.
struct RepeatPipelineOptions {
  RepeatMethod method = RepeatMethod::event;  ///< what repeats
  double speed_mps = 0.5;             ///< repeat speed (> 0, at most the velocity limit)
  bool global_localisation = true;    ///< localise at the start (off: start at `start_node`, or node 0)
  StartPrior prior = StartPrior::at_start;  ///< where the robot is believed to be (docs/repeat.md, "Starting")
  std::size_t prior_node = 0;         ///< the node of StartPrior::near
  std::optional<std::size_t> start_node;  ///< start here without localising (localise_at; global_localisation off: node 0 unless set)
  std::optional<Pose2> T_base_camera; ///< camera on the base (default: repeat.camera_x_m, camera_y_m)
  double gray_rate_hz = 30.0;         ///< conventional camera rate (the baselines' per-image gains)
  bool circular = false;              ///< the route closes on itself: after the last node comes node 0
  std::optional<Pose2> T_last_first;  ///< circular: the step from the last node to node 0 (route_closure; default: the odometry's)
  std::uint32_t laps = 1;             ///< times round: more than one needs `circular`; the repeat ends after them
  bool measure_plans = true;          ///< FFTW plans by timing (false: bit-identical runs; MatchConfig)
  /// A refused start stays localising, the robot stopped, until the operator sends localise_at
  /// or aborts (a front-end's operator); false: it ends the mission (headless: nobody to ask).
  bool wait_on_refusal = false;
};

/// Errors for options a pipeline cannot run with, named by their command-line flags.
Result<void> check(const RepeatPipelineOptions& options, const Config& config);

/// What applying one completed match did.
struct AppliedMatch {
  std::size_t goal = 0;                      ///< goal index when the match completed (before the update)
  bool used = false;                         ///< the localiser got a match for every node of its window
  Correction correction;                     ///< what the localiser did
  std::vector<std::uint32_t> window;         ///< the window the matches were used for
  std::span<const CandidateMatch> matches;   ///< the matches used, one per window node (valid until the next apply)
};

/// The repeat pipeline. Single-threaded: owned by the driver's control loop; matcher() may be
/// handed to one other thread (the live matcher thread) as long as the control loop does not use it.
class RepeatPipeline {
 public:
  /// A pipeline for `map` with its method's teach frames (load_method_frames). Errors name the
  /// option or config key.
  static Result<RepeatPipeline> make(const TopometricMap& map, const MethodFrames& frames, const Config& config,
                                     const RepeatPipelineOptions& options);
  RepeatPipeline(RepeatPipeline&&) noexcept = default;
  RepeatPipeline& operator=(RepeatPipeline&&) noexcept = default;

  /// repeat_start: the robot is at `T_odom_base` at t_us. Localises first, or (odometry only, or
  /// global localisation off) starts at node 0 at once.
  Result<void> start(const Pose2& T_odom_base, TimeUs t_us);
  /// Resumes from lost: global localisation over a window around the last goal, then repeating.
  Result<void> resume(const Pose2& T_odom_base, TimeUs t_us);
  /// localise_at: the operator says the robot is at `node` now. While localising (a refused
  /// start waits there with wait_on_refusal), the repeat starts there at once. Errors name a node
  /// outside the map or another state.
  Result<void> localise_at(std::size_t node, const Pose2& T_odom_base, TimeUs t_us);

  /// An operator's command (pause, resume from paused, or from lost: relocalises, abort, estop,
  /// reset), the runtime's fault, or a pause the base asked for (RC override), with `why` for
  /// the reason. An event not allowed in the current state is an ErrorCode::state error naming
  /// both.
  Result<void> operate(MissionEvent event, const Pose2& T_odom_base, TimeUs t_us, const std::string& why = {});

  /// set_param: takes the repeat and control settings of `config` (gains, thresholds, limits)
  /// from now on. Errors, changing nothing, for settings the localiser refuses.
  Result<void> set_config(const Config& config);

  /// The mission state (localising, repeating, lost, finished, idle after a refused start).
  MissionState state() const noexcept { return mission_.state(); }
  /// True while frames go to global localisation (localise()).
  bool localising() const noexcept { return mission_.state() == MissionState::localising; }
  /// True while frames are matched against window() and applied.
  bool repeating() const noexcept { return mission_.state() == MissionState::repeating; }
  /// The start was refused: global localisation gave up (reason() says why). With
  /// wait_on_refusal the mission stays localising (the robot stopped) until localise_at or abort.
  bool refused() const noexcept { return refused_; }
  /// One line on why the mission is in its state (a refusal, lost), empty otherwise.
  const std::string& reason() const noexcept { return reason_; }

  /// One frame while localising, taken at odometry pose `T_odom_base`: matched against every
  /// candidate (synchronously) when global localisation wants it.
  Result<void> localise(const RepeatFrame& frame, const Pose2& T_odom_base);
  /// The start's global localisation, as it decided (localised or refused); none before, or
  /// when the start did not localise.
  const std::optional<GlobalFix>& start_fix() const noexcept { return start_fix_; }
  /// True while localising after lost (a window around the last goal), false for a start.
  bool relocalising() const noexcept { return relocalising_; }
  /// Global localisation's last decision.
  const GlobalFix& global_fix() const noexcept { return global_.last(); }
  /// How far the robot has crept since localising began, and the most it may creep.
  double crept_m(const Pose2& T_odom_base) const noexcept { return (T_odom_base.t() - localise_from_.t()).norm(); }
  double max_creep_m() const noexcept {
    if (!creeps_) return 0.0;
    const GlobalFix& f = global_.last();
    return f.frames > 0 ? std::min(localise_.max_creep_m, std::max(f.crept_m + f.room_m, global_.config().min_creep_m))
                        : localise_.max_creep_m;
  }
  /// The node the last (re)localisation started at.
  std::optional<std::size_t> start_node() const noexcept { return start_node_; }
  /// Laps completed: times the robot reached the node before the one it started from (on an
  /// open route, and for one lap: 1 once it reached the end, 0 before). docs/repeat.md, "Laps".
  std::uint32_t laps_completed() const noexcept;
  /// How far along the whole run (every lap) the goal is, 0..1.
  double run_fraction() const noexcept;
  /// How the last global localisation decided ("best node 3 (...): started"); empty when none ran.
  const std::string& localisation() const noexcept { return localisation_; }

  /// The nodes a match started now must cover, in order.
  std::span<const std::uint32_t> window() const noexcept { return localiser_.window(); }
  /// The method's matcher (see the class comment for which thread may use it).
  RepeatMatcher& matcher() noexcept { return matcher_; }
  /// A match of `matched` (the window() when it started) completed at t_us, when the odometry
  /// pose was `T_odom_base`. The goal may have moved on while it ran: the localiser gets the
  /// matches of its current window, or none when a node of it was not matched.
  AppliedMatch apply(std::span<const std::uint32_t> matched, std::span<const CandidateMatch> matches,
                     const Pose2& T_odom_base, TimeUs t_us);
  /// Odometry between frames: moves the goal on when it is reached.
  void advance(const Pose2& T_odom_base) noexcept;
  /// The same for an open-loop replay, where nothing steers the recorded robot to its goals, so
  /// "reached" (within the lookahead and with the goal's heading) may never hold although the
  /// robot drives on along the route: a goal also counts as reached once the robot has passed it
  /// along the segment from the previous goal (heading and lateral offset ignored), and a turning
  /// goal once the robot has turned more than half way to it.
  void advance_passed(const Pose2& T_odom_base) noexcept;

  /// The command for the next control period of dt_s, from the odometry now: creeping while
  /// localising (or a refusal once it gave up), the controller while repeating (capped so the
  /// base can brake for the next stop goal), zero otherwise.
  VelocityCommand command(const OdometrySample& odom, TimeUs t_us, double dt_s);

  /// The localiser (goal, window, last correction).
  const Localiser& localiser() const noexcept { return localiser_; }
  /// The method.
  RepeatMethod method() const noexcept { return options_.method; }
  /// The options.
  const RepeatPipelineOptions& options() const noexcept { return options_; }

 private:
  RepeatPipeline(RepeatMatcher matcher, Localiser localiser, GlobalLocaliser global, PolarController polar,
                 SlidingModeController smc, const Config& config, const RepeatPipelineOptions& options);
  Result<void> begin_localising(std::vector<std::uint32_t> hypotheses, const Pose2& T_odom_base, TimeUs t_us);
  // Gives up localising with `f` (the decision that did not start) after creeping `crept` m.
  void refuse(const GlobalFix& f, double crept, bool no_room);
  // Turning in place the way the running turn test turns, at localise.turn_radps.
  VelocityCommand turn_test_command() const;
  Result<void> start_at(std::size_t node, const Pose2& T_odom_base, TimeUs t_us);
  void follow_localiser();
  void track_laps();
  void set_last_lap(bool last);
  double closing_m() const noexcept;

  RepeatMatcher matcher_;
  Localiser localiser_;
  GlobalLocaliser global_;
  PolarController polar_;
  SlidingModeController smc_;
  bool use_polar_ = false;
  RepeatPipelineOptions options_;
  double brake_mps2_ = 0.0;
  bool brake_for_stops_ = true;    // control.brake_for_stops
  LocaliseSection localise_;       // the config's localise section
  GlobalLocaliserConfig global_config_;  // how every (re)localisation decides
  bool creeps_ = true;             // the event methods creep; the NCC baselines decide on the first frame
  VelocityCommand last_cmd_{};     // the controller's last command (set_config keeps the ramp from it)
  std::vector<double> to_stop_m_;  // arc length from each node to the next stop node
  // Laps (circular maps): the goal's index unwrapped over laps, and where the first localisation
  // started; the end of the route is set once the goal is on the last lap.
  bool laps_started_ = false;
  bool reached_end_ = false;
  bool last_lap_ = false;
  std::int64_t start_u_ = 0, goal_u_ = 0;
  Mission mission_;
  bool refused_ = false;
  bool relocalising_ = false;
  bool turn_tested_ = false;       // this localisation has run its turn test
  std::optional<GlobalFix> start_fix_;
  std::string reason_;
  std::string localisation_;
  std::optional<std::size_t> start_node_;
  Pose2 localise_from_;            // odometry pose where localising began
  TimeUs localise_from_us_ = 0;
  std::vector<CandidateMatch> global_matches_;
  std::vector<CandidateMatch> scratch_;
  std::vector<std::uint32_t> window_copy_;
};

}  // namespace evtr::app
