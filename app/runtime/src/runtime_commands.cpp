#include "evtr/app/runtime_commands.hpp"

namespace evtr::app {

std::string_view command_name(const RuntimeCommand& c) noexcept {
  struct Name {
    std::string_view operator()(const PauseCommand&) const { return "pause"; }
    std::string_view operator()(const ResumeCommand&) const { return "resume"; }
    std::string_view operator()(const AbortCommand&) const { return "abort"; }
    std::string_view operator()(const EStopCommand&) const { return "estop"; }
    std::string_view operator()(const ResetCommand&) const { return "reset"; }
    std::string_view operator()(const TeleopCommand&) const { return "teleop"; }
    std::string_view operator()(const SetParamCommand&) const { return "set_param"; }
    std::string_view operator()(const TeachStopCommand&) const { return "teach_stop"; }
    std::string_view operator()(const TeachStartCommand&) const { return "teach_start"; }
    std::string_view operator()(const RepeatStartCommand&) const { return "repeat_start"; }
    std::string_view operator()(const LocaliseAtCommand&) const { return "localise_at"; }
  };
  return std::visit(Name{}, c);
}

bool command_allowed(const RuntimeCommand& c, MissionState s) {
  MissionState to{};
  if (std::holds_alternative<EStopCommand>(c)) return true;  // from anywhere
  if (std::holds_alternative<PauseCommand>(c)) return mission_transition(s, MissionEvent::pause, to);
  if (std::holds_alternative<ResumeCommand>(c)) return mission_transition(s, MissionEvent::resume, to);
  if (std::holds_alternative<AbortCommand>(c)) return mission_transition(s, MissionEvent::abort, to);
  if (std::holds_alternative<ResetCommand>(c)) return mission_transition(s, MissionEvent::reset, to);
  if (std::holds_alternative<TeachStopCommand>(c)) return mission_transition(s, MissionEvent::stop_teach, to);
  if (std::holds_alternative<TeachStartCommand>(c)) return mission_transition(s, MissionEvent::start_teach, to);
  if (std::holds_alternative<RepeatStartCommand>(c)) return mission_transition(s, MissionEvent::start_repeat, to);
  // While localising (a refused start waits there for the operator when a front-end runs it).
  if (std::holds_alternative<LocaliseAtCommand>(c)) return s == MissionState::localising;
  if (std::holds_alternative<SetParamCommand>(c)) return true;  // whether the setting may change is the setting's question
  // Teleop drives only while nothing else does (a teach driven by hand is the operator's).
  return s == MissionState::idle || s == MissionState::teaching || s == MissionState::paused || s == MissionState::lost ||
         s == MissionState::finished;
}

std::vector<std::string> allowed_commands(MissionState s) {
  std::vector<std::string> out;
  for (const RuntimeCommand& c : {RuntimeCommand{PauseCommand{}}, RuntimeCommand{ResumeCommand{}}, RuntimeCommand{AbortCommand{}},
                                  RuntimeCommand{EStopCommand{}}, RuntimeCommand{ResetCommand{}}, RuntimeCommand{TeleopCommand{}},
                                  RuntimeCommand{SetParamCommand{}}, RuntimeCommand{TeachStopCommand{}},
                                  RuntimeCommand{TeachStartCommand{}}, RuntimeCommand{RepeatStartCommand{}},
                                  RuntimeCommand{LocaliseAtCommand{}}})
    if (command_allowed(c, s)) out.emplace_back(command_name(c));
  return out;
}

Result<void> check_map_name(std::string_view name) {
  const auto bad = [&](std::string_view why) {
    return fail(ErrorCode::invalid_argument, "map name '" + std::string(name.substr(0, 80)) + "': " + std::string(why));
  };
  if (name.empty()) return bad("empty");
  if (name.size() > 64) return bad("longer than 64 characters");
  if (name.front() == '.') return bad("may not start with '.'");
  for (const char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '.' || ch == '_' || ch == '-';
    if (!ok) return bad("only letters, digits, '.', '_' and '-' (one folder of the maps folder, never a path)");
  }
  return {};
}

bool needs_control(const RuntimeCommand& command) noexcept {
  return !(std::holds_alternative<EStopCommand>(command) || std::holds_alternative<PauseCommand>(command) ||
           std::holds_alternative<AbortCommand>(command) || std::holds_alternative<TeachStopCommand>(command));
}

}  // namespace evtr::app
