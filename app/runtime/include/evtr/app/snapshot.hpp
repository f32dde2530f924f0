#pragma once
/// The runtime's snapshot (DESIGN.md section 4, docs/runtime.md): everything a front-end shows,
/// published as an immutable value (shared_ptr<const>) at the control rate, so that readers on
/// any thread never touch the objects that make it.

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "evtr/app/queues.hpp"
#include "evtr/common/pose.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/match/matcher.hpp"
#include "evtr/repeat/global_localiser.hpp"
#include "evtr/repeat/localiser.hpp"
#include "evtr/repeat/mission.hpp"

namespace evtr::app {

/// The latest match, as the localiser used it.
struct MatchSnapshot {
  TimeUs frame_us = 0;                 ///< time of the frame
  TimeUs t_us = 0;                     ///< time the match was applied
  double latency_us = 0.0;             ///< compute time
  std::vector<std::uint32_t> nodes;    ///< the window's nodes
  std::vector<CandidateMatch> matches; ///< one per node: offset, rho, score, angle
  CorrelationCurves curves;            ///< one correlation curve per node, P_j(d) for d = -half .. +half (compressed columns)
  Correction correction;               ///< what the localiser did (u, dtheta, drho, ...)
  std::vector<double> weights;         ///< one per node: its along-path weight (Eq. 8), max(0, value - rho_bar)
};

/// Global localisation while a repeat starts (or relocalises): what the operator needs to help a
/// refused start (docs/repeat.md, "Starting").
struct LocalisationSnapshot {
  std::string prior;                 ///< "at-start", "near" or "anywhere" (a relocalisation: its window)
  std::size_t hypotheses = 0;        ///< hypotheses the prior allows
  int frames = 0;                    ///< frames scored so far
  double crept_m = 0.0;              ///< crept so far ...
  double max_creep_m = 0.0;          ///< ... of at most this (0: the NCC baselines, which do not creep)
  std::string status;                ///< "creeping", "below_min_score", "not_distinct", "end_of_route" or "localised"
  bool refused = false;              ///< gave up: waiting for the operator's localise_at or abort
  double margin = 0.0;               ///< best - runner-up mean score ...
  double margin_needed = 0.0;        ///< ... needed
  double min_score = 0.0;            ///< the best must reach this
  std::vector<Hypothesis> best;      ///< the best hypotheses, best first: node (its stored frame: the map's) and mean score
};

/// One line of the warnings ring.
struct LogLine {
  TimeUs t_us = 0;       ///< when
  std::string level;     ///< "warn", "error"
  std::string message;   ///< the message
};

/// Everything a front-end shows. Immutable once published.
struct RuntimeSnapshot {
  std::uint64_t seq = 0;                 ///< publish counter
  TimeUs t_us = 0;                       ///< runtime time (simulated time in the simulator)
  MissionState state = MissionState::idle;  ///< the mission
  std::string reason;                    ///< why it is in that state ("lost: ...", "paused by the operator")
  std::vector<std::string> allowed;      ///< commands allowed now
  OdometrySample odometry;               ///< newest odometry
  std::optional<Pose2> truth;            ///< ground truth (simulator only)
  std::optional<double> xte_m;           ///< a repeat's ground-truth distance from the taught path (simulator only)
  std::int64_t goal = -1;                ///< goal node (-1 before the start)
  std::size_t nodes = 0;                 ///< map nodes
  std::uint32_t laps = 1;                ///< laps asked for
  std::uint32_t laps_completed = 0;      ///< laps completed so far
  VelocityCommand command;               ///< the command sent to the base
  std::optional<MatchSnapshot> match;    ///< the latest applied match
  std::optional<LocalisationSnapshot> localisation;  ///< while localising: the hypotheses
  double event_rate_hz = 0.0;            ///< camera events per second (recent)
  double frame_rate_hz = 0.0;            ///< frames per second (recent)
  double correction_rate_hz = 0.0;       ///< applied corrections per second (recent)
  double match_latency_p50_us = 0.0;     ///< over the recent matches
  double match_latency_p99_us = 0.0;     ///< see match_latency_p50_us
  double realtime_factor = 1.0;          ///< simulated seconds per second (1 on devices)
  std::vector<QueueStats> queues;        ///< every queue's depth and drops
  std::string camera;                    ///< camera status ("sim: ok")
  std::string base;                      ///< base status
  bool teleop_active = false;            ///< a teleop command is in force
  std::shared_ptr<const BinaryFrame> frame;  ///< the newest live frame shown: a repeat's latest matched frame, a teach's newest node's
  TimeUs frame_us = 0;                   ///< its time
  std::string map;                       ///< the map being taught or repeated (Runtime; empty for a one-run driver)
  std::string run;                       ///< the repeat's run directory (Runtime), or the last one's when idle
  double match_age_s = 0.0;              ///< while repeating: devices' time since the newest match (the safety rule's view)
  std::string safety;                    ///< what the safety rules did to this tick's command ("slowed: no fresh match for 0.6 s"), or empty
  std::vector<LogLine> log;              ///< recent warnings and errors (newest last)
};

/// Holds the newest snapshot. Thread-safe: one publisher, any number of readers.
class SnapshotBoard {
 public:
  /// Replaces the snapshot.
  void publish(std::shared_ptr<const RuntimeSnapshot> s) {
    std::lock_guard lock(mutex_);
    current_ = std::move(s);
  }
  /// The newest snapshot (never null once the runtime has published).
  std::shared_ptr<const RuntimeSnapshot> get() const {
    std::lock_guard lock(mutex_);
    return current_;
  }

 private:
  mutable std::mutex mutex_;
  std::shared_ptr<const RuntimeSnapshot> current_ = std::make_shared<RuntimeSnapshot>();
};

}  // namespace evtr::app
