#include "evtr/repeat/mission.hpp"

#include <fmt/format.h>

namespace evtr {

std::string_view to_string(MissionState s) noexcept {
  switch (s) {
    case MissionState::idle: return "idle";
    case MissionState::teaching: return "teaching";
    case MissionState::localising: return "localising";
    case MissionState::repeating: return "repeating";
    case MissionState::paused: return "paused";
    case MissionState::lost: return "lost";
    case MissionState::finished: return "finished";
    case MissionState::estop: return "estop";
    case MissionState::fault: return "fault";
  }
  return "?";
}

std::string_view to_string(MissionEvent e) noexcept {
  switch (e) {
    case MissionEvent::start_teach: return "start_teach";
    case MissionEvent::stop_teach: return "stop_teach";
    case MissionEvent::start_repeat: return "start_repeat";
    case MissionEvent::localised: return "localised";
    case MissionEvent::not_localised: return "not_localised";
    case MissionEvent::pause: return "pause";
    case MissionEvent::resume: return "resume";
    case MissionEvent::lost: return "lost";
    case MissionEvent::reached_end: return "reached_end";
    case MissionEvent::abort: return "abort";
    case MissionEvent::estop: return "estop";
    case MissionEvent::reset: return "reset";
    case MissionEvent::fault: return "fault";
  }
  return "?";
}

bool mission_transition(MissionState from, MissionEvent e, MissionState& to) noexcept {
  using S = MissionState;
  using E = MissionEvent;
  // An e-stop is accepted everywhere (repeating it is harmless); only reset leaves it.
  if (e == E::estop) {
    to = S::estop;
    return true;
  }
  // A device fault stops whatever runs; an e-stop, already a stop, stays as it is.
  if (e == E::fault) {
    if (from == S::estop) return false;
    to = S::fault;
    return true;
  }
  switch (from) {
    case S::idle:
      if (e == E::start_teach) { to = S::teaching; return true; }
      if (e == E::start_repeat) { to = S::localising; return true; }
      return false;
    case S::teaching:
      if (e == E::stop_teach || e == E::abort) { to = S::idle; return true; }
      return false;
    case S::localising:
      if (e == E::localised) { to = S::repeating; return true; }
      if (e == E::not_localised || e == E::abort) { to = S::idle; return true; }
      return false;
    case S::repeating:
      if (e == E::pause) { to = S::paused; return true; }
      if (e == E::lost) { to = S::lost; return true; }
      if (e == E::reached_end) { to = S::finished; return true; }
      if (e == E::abort) { to = S::idle; return true; }
      return false;
    case S::paused:
      if (e == E::resume) { to = S::repeating; return true; }
      if (e == E::abort) { to = S::idle; return true; }
      return false;
    case S::lost:
      // Resuming re-runs localisation in a window around the last goal.
      if (e == E::resume) { to = S::localising; return true; }
      if (e == E::abort) { to = S::idle; return true; }
      return false;
    case S::finished:
      if (e == E::reset || e == E::abort) { to = S::idle; return true; }
      if (e == E::start_repeat) { to = S::localising; return true; }
      if (e == E::start_teach) { to = S::teaching; return true; }
      return false;
    case S::estop:
    case S::fault:
      if (e == E::reset) { to = S::idle; return true; }
      return false;
  }
  return false;
}

Result<MissionState> Mission::handle(MissionEvent event) {
  MissionState to{};
  if (!mission_transition(state_, event, to))
    return fail(ErrorCode::state, fmt::format("mission: {} is not allowed while {}", to_string(event), to_string(state_)));
  state_ = to;
  return state_;
}

}  // namespace evtr
