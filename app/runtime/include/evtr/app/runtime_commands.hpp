#pragma once
/// The runtime's typed commands (DESIGN.md section 4, docs/runtime.md): front-ends (the CLI, and
/// later the web server and the GUI) send these into one queue; the control thread carries them
/// out in order. Which are allowed depends on the mission state.

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/repeat/mission.hpp"

namespace evtr::app {

/// Pause the repeat: the robot stops, the goal is kept.
struct PauseCommand {};
/// Resume a paused repeat, or a lost one (which relocalises first).
struct ResumeCommand {};
/// Stop what is running; the mission goes back to idle (a repeat ends as "aborted").
struct AbortCommand {};
/// Emergency stop: the robot stops at once; latched until reset.
struct EStopCommand {};
/// Clear an e-stop or a finished mission.
struct ResetCommand {};
/// End a teach: the map is finished, complete, with every node recorded.
struct TeachStopCommand {};
/// Drive by hand (when no repeat drives): expires after the teleop timeout unless repeated.
struct TeleopCommand {
  double v_mps = 0.0;    ///< forward speed
  double w_radps = 0.0;  ///< yaw rate
};

/// Change a repeat or control setting live ("repeat.g_theta", "0.004"): checked by the config's
/// own rules; any other setting is refused with the reason.
struct SetParamCommand {
  std::string key;    ///< dotted config key
  std::string value;  ///< its YAML text
};

/// Start a teach with the long-lived runtime (Runtime): the map goes to <maps folder>/<map>.
struct TeachStartCommand {
  std::string map;      ///< map name (check_map_name)
  bool teleop = false;  ///< teleop commands drive (else the world's scripted operator in the simulator)
};

/// Start a repeat of a map in the maps folder with the long-lived runtime (Runtime).
struct RepeatStartCommand {
  std::string map;                   ///< map name (check_map_name)
  std::string method = "event";      ///< event, event-time or odom
  std::uint64_t seed = 2;            ///< simulator seed (other odometry errors than the teach's)
  std::uint32_t laps = 1;            ///< times round a closed route
  bool global_localisation = true;   ///< false: start at node 0
  double speed_mps = 0.0;            ///< repeat speed (0: the teach's)
  std::string start = "at-start";    ///< where the robot is believed to be: at-start, anywhere or near:NODE (parse_start_prior)
};

/// The operator says where the robot is: a repeat that is localising, or whose start was refused,
/// starts at `node` at once (docs/repeat.md, "Starting").
struct LocaliseAtCommand {
  std::uint32_t node = 0;  ///< map node
};

/// One command.
using RuntimeCommand =
    std::variant<PauseCommand, ResumeCommand, AbortCommand, EStopCommand, ResetCommand, TeleopCommand, SetParamCommand,
                 TeachStopCommand, TeachStartCommand, RepeatStartCommand, LocaliseAtCommand>;

/// "pause", "resume", "abort", "estop", "reset", "teleop", "set_param", "teach_stop", "teach_start",
/// "repeat_start", "localise_at".
std::string_view command_name(const RuntimeCommand& command) noexcept;

/// True for the commands that can move the robot or change what it does, which only the holder of
/// control may send (ControlArbiter, control.hpp): all but estop, pause, abort and teach_stop,
/// which stop it.
bool needs_control(const RuntimeCommand& command) noexcept;

/// The commands the runtime accepts in `state`, by name (front-ends grey out the others).
std::vector<std::string> allowed_commands(MissionState state);

/// True when `command` is allowed in `state`.
bool command_allowed(const RuntimeCommand& command, MissionState state);

/// A map name is one path component of the maps folder: 1 to 64 characters of letters, digits,
/// '.', '_' and '-', not starting with '.' (so never "..", never a path). The error names it.
Result<void> check_map_name(std::string_view name);

}  // namespace evtr::app
