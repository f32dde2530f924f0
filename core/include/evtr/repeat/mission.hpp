#pragma once
/// The mission state machine (DESIGN §4): which of teach / repeat the robot is doing, with
/// explicit allowed transitions. An e-stop latches until reset.

#include <cstdint>
#include <string_view>

#include "evtr/common/result.hpp"

namespace evtr {

/// Mission states.
enum class MissionState : std::uint8_t {
  idle,        ///< nothing running
  teaching,    ///< the operator drives, the map is recorded
  localising,  ///< global localisation before a repeat (or after a resume from lost)
  repeating,   ///< following the route
  paused,      ///< repeat paused by the operator (stopped, goal kept)
  lost,        ///< matches too weak for too long: stopped, waiting for the operator
  finished,    ///< the end of the route was reached
  estop,       ///< emergency stop: latched until reset
  fault,       ///< a device failed (camera stall, base link lost): stopped, latched until reset
};

/// Events that move the mission.
enum class MissionEvent : std::uint8_t {
  start_teach,   ///< operator: record a map
  stop_teach,    ///< operator: end the recording
  start_repeat,  ///< operator: repeat a map
  localised,     ///< localiser: global localisation succeeded
  not_localised, ///< localiser: refused (best score below threshold)
  pause,         ///< operator
  resume,        ///< operator: from paused, or from lost (re-localises)
  lost,          ///< localiser: lost detection fired
  reached_end,   ///< localiser: last goal reached
  abort,         ///< operator: stop what is running, back to idle
  estop,         ///< operator or safety: stop now
  reset,         ///< operator: clear an e-stop, a fault or a finished mission
  fault,         ///< safety: a device failed; stop now
};

/// Number of states and events, for exhaustive loops.
inline constexpr int kMissionStates = 9;
/// Number of events.
inline constexpr int kMissionEvents = 13;

/// The name of a state, as shown to users ("repeating").
std::string_view to_string(MissionState s) noexcept;
/// The name of an event ("start_repeat").
std::string_view to_string(MissionEvent e) noexcept;

/// The state an event leads to from `from`, or false when the transition is not allowed.
bool mission_transition(MissionState from, MissionEvent event, MissionState& to) noexcept;

/// The mission. Single-threaded: owned by the runtime's command loop.
class Mission {
 public:
  /// The current state.
  MissionState state() const noexcept { return state_; }
  /// Applies an event; an invalid transition is an ErrorCode::state error and changes nothing.
  Result<MissionState> handle(MissionEvent event);

 private:
  MissionState state_ = MissionState::idle;
};

}  // namespace evtr
