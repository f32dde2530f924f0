// The input script's text form (gui.hpp, ScriptStep).
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "evtr/ui/gui.hpp"

namespace evtr::ui {

namespace {

bool known_key(const std::string& k) {
  for (const char* x : {"up", "down", "left", "right", "w", "a", "s", "d", "space", "enter"})
    if (k == x) return true;
  return false;
}

bool known_state(const std::string& s) {
  for (const char* x : {"idle", "teaching", "localising", "repeating", "paused", "lost", "finished", "estop", "fault"})
    if (s == x) return true;
  return false;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace

Result<std::vector<ScriptStep>> parse_script(const std::string& text, const std::string& name) {
  std::vector<ScriptStep> steps;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  while (std::getline(in, raw)) {
    ++line;
    if (const auto hash = raw.find('#'); hash != std::string::npos) raw.erase(hash);
    const std::string l = trim(raw);
    if (l.empty()) continue;
    const auto fail = [&](const std::string& what) {
      return std::unexpected(Error{ErrorCode::invalid_argument, fmt::format("{}:{}: {}", name, line, what)});
    };
    std::istringstream words(l);
    std::string verb;
    words >> verb;
    ScriptStep s;
    s.line = line;
    const std::string rest = trim(l.substr(verb.size()));
    const auto number = [&](const std::string& w, double& out) {
      try {
        std::size_t used = 0;
        out = std::stod(w, &used);
        return used == w.size() && out >= 0.0;
      } catch (const std::exception&) {
        return false;
      }
    };
    if (verb == "click") {
      if (rest.empty()) return fail("click: which label?");
      s.kind = ScriptStep::Kind::click;
      s.arg = rest;
    } else if (verb == "press" || verb == "release") {
      if (!known_key(rest)) return fail(fmt::format("unknown key '{}' (up down left right w a s d space enter)", rest));
      s.kind = verb == "press" ? ScriptStep::Kind::press : ScriptStep::Kind::release;
      s.arg = rest;
    } else if (verb == "type") {
      if (rest.empty()) return fail("type: what text?");
      s.kind = ScriptStep::Kind::type;
      s.arg = rest;
    } else if (verb == "wait" || verb == "frames") {
      if (!number(rest, s.value)) return fail(fmt::format("{}: expected a number, got '{}'", verb, rest));
      s.kind = verb == "wait" ? ScriptStep::Kind::wait : ScriptStep::Kind::frames;
    } else if (verb == "until") {
      std::string what, a, b;
      words >> what >> a >> b;
      std::string timeout = what == "teleop" || what == "refused" ? a : b;
      if (!timeout.empty() && !number(timeout, s.timeout_s)) return fail(fmt::format("until: bad timeout '{}'", timeout));
      if (what == "state") {
        if (!known_state(a)) return fail(fmt::format("until state: unknown state '{}'", a));
        s.kind = ScriptStep::Kind::until_state;
        s.arg = a;
      } else if (what == "nodes") {
        if (!number(a, s.value)) return fail(fmt::format("until nodes: expected a count, got '{}'", a));
        s.kind = ScriptStep::Kind::until_nodes;
      } else if (what == "teleop") {
        s.kind = ScriptStep::Kind::until_teleop;
      } else if (what == "refused") {
        s.kind = ScriptStep::Kind::until_refused;
      } else {
        return fail(fmt::format("until: expected state, nodes, teleop or refused, got '{}'", what));
      }
    } else if (verb == "screenshot") {
      if (rest.empty()) return fail("screenshot: which file?");
      s.kind = ScriptStep::Kind::screenshot;
      s.arg = rest;
    } else {
      return fail(fmt::format("unknown step '{}'", verb));
    }
    steps.push_back(std::move(s));
  }
  return steps;
}

}  // namespace evtr::ui
