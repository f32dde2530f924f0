// libFuzzer target: POST /api/commands/<name> parsing (web/, parse_command). The input is the
// command name, a newline, then the body. Checks that no input throws or crashes, that every
// refusal is a well-formed 400/404/413, and that an accepted command is in bounds and parses
// back from its canonical JSON to the same command.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "evtr/web/command_request.hpp"
#include "fuzz_common.hpp"

namespace {

using evtr::fuzz::violated;
namespace app = evtr::app;
namespace web = evtr::web;

bool known(std::string_view name) {
  for (const std::string_view n : web::api_command_names())
    if (n == name) return true;
  return false;
}

void check_bounds(const web::ApiCommand& command) {
  const auto* c = std::get_if<app::RuntimeCommand>(&command);
  if (c == nullptr) return;
  if (const auto* t = std::get_if<app::TeleopCommand>(c)) {
    if (!std::isfinite(t->v_mps) || std::abs(t->v_mps) > web::kMaxTeleopSpeedMps) violated("teleop v_mps out of bounds");
    if (!std::isfinite(t->w_radps) || std::abs(t->w_radps) > web::kMaxTeleopYawRateRadps) violated("teleop w_radps out of bounds");
  } else if (const auto* r = std::get_if<app::RepeatStartCommand>(c)) {
    if (!app::check_map_name(r->map)) violated("repeat_start with a bad map name", r->map);
    if (r->method != "event" && r->method != "event-time" && r->method != "odom") violated("repeat_start method", r->method);
    if (r->laps < 1 || r->laps > web::kMaxLaps) violated("repeat_start laps out of range");
    if (!std::isfinite(r->speed_mps) || r->speed_mps < 0 || r->speed_mps > web::kMaxRepeatSpeedMps) violated("repeat_start speed");
  } else if (const auto* s = std::get_if<app::TeachStartCommand>(c)) {
    if (!app::check_map_name(s->map)) violated("teach_start with a bad map name", s->map);
  } else if (const auto* p = std::get_if<app::SetParamCommand>(c)) {
    if (p->key.empty() || p->value.empty()) violated("set_param with an empty key or value");
    for (const char ch : p->value)
      if (static_cast<unsigned char>(ch) < 0x20) violated("set_param value with a control character");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const auto newline = input.find('\n');
  const std::string name = newline == std::string::npos ? input : input.substr(0, newline);
  const std::string body = newline == std::string::npos ? std::string() : input.substr(newline + 1);

  const auto parsed = web::parse_command(name, body);
  if (!parsed) {
    const web::RequestError& e = parsed.error();
    if (e.message.empty()) violated("refusal without a message");
    if (!known(name) && e.status != 404) violated("unknown name not 404", name);
    if (known(name) && e.status == 404) violated("known name 404", name);
    if (e.status == 413 && body.size() <= web::kMaxCommandBodyBytes) violated("413 for a body within the limit");
    if (e.status == 400 && e.field.empty()) violated("400 without a field", e.message);
    if (e.status != 400 && e.status != 404 && e.status != 413) violated("unexpected status", std::to_string(e.status));
    // The error body is JSON whatever the input held (invalid UTF-8 among it).
    const auto j = nlohmann::json::parse(web::error_json(e), nullptr, false);
    if (j.is_discarded() || j["status"] != e.status) violated("error_json is not the error as JSON", web::error_json(e));
    return 0;
  }
  if (web::api_command_name(*parsed) != name) violated("parsed to another command", name);
  check_bounds(*parsed);
  const std::string canonical = web::command_json(*parsed);
  const auto again = web::parse_command(name, canonical);
  if (!again) violated("canonical JSON refused", canonical + ": " + again.error().message);
  if (web::command_json(*again) != canonical) violated("canonical JSON does not round-trip", canonical);
  return 0;
}
