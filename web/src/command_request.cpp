#include "evtr/web/command_request.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "evtr/repeat/global_localiser.hpp"

namespace evtr::web {
namespace {

using Json = nlohmann::json;

constexpr std::array<std::string_view, 13> kNames = {"teach_start", "teach_stop", "repeat_start", "pause",
                                                     "resume",      "abort",      "estop",        "reset",
                                                     "teleop",      "set_param",  "take_control", "release_control",
                                                     "localise_at"};

std::unexpected<RequestError> bad(std::string field, std::string message) {
  return std::unexpected(RequestError{400, std::move(field), std::move(message)});
}

// At most this much of a client's text goes into a message.
std::string clip(std::string_view s, std::size_t n = 64) {
  return s.size() <= n ? std::string(s) : std::string(s.substr(0, n)) + "...";
}

std::string_view type_name(const Json& v) {
  if (v.is_number_integer()) return "an integer";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_null()) return "null";
  if (v.is_array()) return "an array";
  return "an object";
}

// The body's fields: each read marks its key, and done() refuses any key nobody read. Keys are
// checked before values, so an unknown field is reported even beside a wrong one.
class Fields {
 public:
  Fields(std::string_view command, const Json& body) : command_(command), body_(body) {}

  /// Refuses fields the command does not have (call before reading).
  std::expected<void, RequestError> only(std::initializer_list<std::string_view> known) const {
    for (const auto& [key, value] : body_.items()) {
      bool ok = false;
      for (const std::string_view k : known) ok = ok || key == k;
      if (!ok) {
        std::string list;
        for (const std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
        // An empty key names no field a client could look for: the body is at fault then.
        return bad(key.empty() ? "body" : clip(key), fmt::format("{}: unknown field '{}' ({})", command_, clip(key),
                                          list.empty() ? "it takes no fields" : "its fields: " + list));
      }
    }
    return {};
  }

  const Json* find(std::string_view key) const {
    const auto it = body_.find(key);
    return it == body_.end() ? nullptr : &*it;
  }

  std::expected<const Json*, RequestError> required(std::string_view key) const {
    const Json* v = find(key);
    if (v == nullptr) return bad(std::string(key), fmt::format("{}: missing field '{}'", command_, key));
    return v;
  }

  std::unexpected<RequestError> wrong_type(std::string_view key, const Json& v, std::string_view want) const {
    return bad(std::string(key), fmt::format("{}: '{}' must be {}, not {}", command_, key, want, type_name(v)));
  }

  std::expected<bool, RequestError> boolean(std::string_view key, bool fallback) const {
    const Json* v = find(key);
    if (v == nullptr) return fallback;
    if (!v->is_boolean()) return wrong_type(key, *v, "a boolean");
    return v->get<bool>();
  }

  std::expected<double, RequestError> number(const Json& v, std::string_view key, double lo, double hi,
                                             std::string_view unit) const {
    if (!v.is_number()) return wrong_type(key, v, "a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) return bad(std::string(key), fmt::format("{}: '{}' must be finite", command_, key));
    if (x < lo || x > hi)
      return bad(std::string(key), fmt::format("{}: '{}' = {} {} is out of range [{}, {}]", command_, key, x, unit, lo, hi));
    return x;
  }

  /// A non-negative integer up to `hi`.
  std::expected<std::uint64_t, RequestError> count(const Json& v, std::string_view key, std::uint64_t lo,
                                                   std::uint64_t hi) const {
    const auto range = [&] {
      return bad(std::string(key), fmt::format("{}: '{}' must be an integer from {} to {}", command_, key, lo, hi));
    };
    if (!v.is_number_integer()) return v.is_number() ? range() : wrong_type(key, v, "an integer");
    if (v.is_number_unsigned()) {
      const std::uint64_t x = v.get<std::uint64_t>();
      if (x < lo || x > hi) return range();
      return x;
    }
    const std::int64_t x = v.get<std::int64_t>();
    if (x < 0 || static_cast<std::uint64_t>(x) < lo || static_cast<std::uint64_t>(x) > hi) return range();
    return static_cast<std::uint64_t>(x);
  }

  std::expected<std::string, RequestError> string(const Json& v, std::string_view key) const {
    if (!v.is_string()) return wrong_type(key, v, "a string");
    return v.get<std::string>();
  }

  std::expected<std::string, RequestError> map_name(std::string_view key) const {
    auto v = required(key);
    if (!v) return std::unexpected(v.error());
    auto name = string(**v, key);
    if (!name) return name;
    if (auto ok = app::check_map_name(*name); !ok) return bad(std::string(key), fmt::format("{}: {}", command_, ok.error().message));
    return name;
  }

 private:
  std::string_view command_;
  const Json& body_;
};

// Tries `e` (an expected): on error returns it from the enclosing function, else yields the value.
#define EVTR_TRY(var, e)                                \
  auto var##_r = (e);                                   \
  if (!var##_r) return std::unexpected(var##_r.error()); \
  auto var = std::move(*var##_r)

std::expected<ApiCommand, RequestError> teach_start(const Fields& f) {
  if (auto ok = f.only({"map", "teleop"}); !ok) return std::unexpected(ok.error());
  app::TeachStartCommand c;
  EVTR_TRY(map, f.map_name("map"));
  EVTR_TRY(teleop, f.boolean("teleop", c.teleop));
  c.map = std::move(map);
  c.teleop = teleop;
  return app::RuntimeCommand{std::move(c)};
}

std::expected<ApiCommand, RequestError> repeat_start(const Fields& f) {
  if (auto ok = f.only({"map", "method", "seed", "laps", "global_localisation", "speed_mps", "start"}); !ok)
    return std::unexpected(ok.error());
  app::RepeatStartCommand c;
  EVTR_TRY(map, f.map_name("map"));
  c.map = std::move(map);
  if (const Json* v = f.find("method")) {
    EVTR_TRY(method, f.string(*v, "method"));
    if (method != "event" && method != "event-time" && method != "odom")
      return bad("method", fmt::format("repeat_start: 'method' must be event, event-time or odom, not '{}'", clip(method)));
    c.method = std::move(method);
  }
  if (const Json* v = f.find("seed")) {
    EVTR_TRY(seed, f.count(*v, "seed", 0, std::numeric_limits<std::uint64_t>::max()));
    c.seed = seed;
  }
  if (const Json* v = f.find("laps")) {
    EVTR_TRY(laps, f.count(*v, "laps", 1, kMaxLaps));
    c.laps = static_cast<std::uint32_t>(laps);
  }
  EVTR_TRY(global, f.boolean("global_localisation", c.global_localisation));
  c.global_localisation = global;
  if (const Json* v = f.find("speed_mps")) {
    EVTR_TRY(speed, f.number(*v, "speed_mps", 0.0, kMaxRepeatSpeedMps, "m/s"));
    c.speed_mps = speed;
  }
  if (const Json* v = f.find("start")) {
    EVTR_TRY(start, f.string(*v, "start"));
    StartPrior prior{};
    std::size_t node = 0;
    if (auto ok = parse_start_prior(start, prior, node); !ok)
      return bad("start", fmt::format("repeat_start: 'start' must be at-start, anywhere or near:NODE, not '{}'", clip(start)));
    c.start = std::move(start);
  }
  return app::RuntimeCommand{std::move(c)};
}

std::expected<ApiCommand, RequestError> localise_at(const Fields& f) {
  if (auto ok = f.only({"node"}); !ok) return std::unexpected(ok.error());
  EVTR_TRY(node_json, f.required("node"));
  EVTR_TRY(node, f.count(*node_json, "node", 0, std::numeric_limits<std::uint32_t>::max()));
  return app::RuntimeCommand{app::LocaliseAtCommand{static_cast<std::uint32_t>(node)}};
}

std::expected<ApiCommand, RequestError> teleop(const Fields& f) {
  if (auto ok = f.only({"v_mps", "w_radps"}); !ok) return std::unexpected(ok.error());
  EVTR_TRY(v_json, f.required("v_mps"));
  EVTR_TRY(v, f.number(*v_json, "v_mps", -kMaxTeleopSpeedMps, kMaxTeleopSpeedMps, "m/s"));
  EVTR_TRY(w_json, f.required("w_radps"));
  EVTR_TRY(w, f.number(*w_json, "w_radps", -kMaxTeleopYawRateRadps, kMaxTeleopYawRateRadps, "rad/s"));
  return app::RuntimeCommand{app::TeleopCommand{v, w}};
}

// A dotted config key: "repeat.g_theta". Whether it exists and may change live is the runtime's
// question (with_setting); this only keeps garbage out of its messages.
std::expected<void, RequestError> check_key(std::string_view key) {
  const auto refuse = [&](std::string_view why) {
    return bad("key", fmt::format("set_param: 'key' '{}' {}", clip(key), why));
  };
  if (key.empty()) return refuse("is empty");
  if (key.size() > 128) return refuse("is longer than 128 characters");
  if (key.front() == '.' || key.back() == '.') return refuse("may not start or end with '.'");
  for (const char ch : key) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' || ch == '.';
    if (!ok) return refuse("may hold only letters, digits, '_' and '.' (a dotted config key: repeat.g_theta)");
  }
  return {};
}

std::expected<ApiCommand, RequestError> set_param(const Fields& f) {
  if (auto ok = f.only({"key", "value"}); !ok) return std::unexpected(ok.error());
  EVTR_TRY(key_json, f.required("key"));
  EVTR_TRY(key, f.string(*key_json, "key"));
  if (auto ok = check_key(key); !ok) return std::unexpected(ok.error());
  EVTR_TRY(value_json, f.required("value"));
  std::string value;
  if (value_json->is_string()) {
    value = value_json->get<std::string>();
    if (value.empty()) return bad("value", "set_param: 'value' is empty");
    if (value.size() > 1024) return bad("value", "set_param: 'value' is longer than 1024 characters");
    for (const char ch : value)
      if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f)
        return bad("value", "set_param: 'value' may not hold control characters (one YAML scalar)");
  } else if (value_json->is_boolean()) {
    value = value_json->get<bool>() ? "true" : "false";
  } else if (value_json->is_number()) {
    EVTR_TRY(x, f.number(*value_json, "value", -std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), ""));
    static_cast<void>(x);
    value = value_json->dump();
  } else {
    return f.wrong_type("value", *value_json, "a string, a number or a boolean");
  }
  return app::RuntimeCommand{app::SetParamCommand{std::move(key), std::move(value)}};
}

std::expected<ApiCommand, RequestError> no_fields(const Fields& f, ApiCommand c) {
  if (auto ok = f.only({}); !ok) return std::unexpected(ok.error());
  return c;
}

bool blank(std::string_view s) {
  for (const char ch : s)
    if (ch != ' ' && ch != '\t' && ch != '\r' && ch != '\n') return false;
  return true;
}

}  // namespace

std::span<const std::string_view> api_command_names() noexcept { return kNames; }

std::expected<ApiCommand, RequestError> parse_command(std::string_view name, std::string_view body) {
  bool known = false;
  for (const std::string_view n : kNames) known = known || n == name;
  if (!known)
    return std::unexpected(RequestError{404, "", fmt::format("unknown command '{}' (commands: {})", clip(name),
                                                             fmt::join(kNames, ", "))});
  if (body.size() > kMaxCommandBodyBytes)
    return std::unexpected(RequestError{413, "body", fmt::format("{}: body of {} bytes is over the limit of {} bytes",
                                                                 name, body.size(), kMaxCommandBodyBytes)});
  Json json = Json::object();
  if (!blank(body)) {
    // The top-level key being read, so that a number too large for a double (which the parser
    // refuses, JSON having no infinity) is reported against its field.
    std::string key;
    const Json::parser_callback_t track = [&key](int depth, Json::parse_event_t event, Json& parsed) {
      if (event == Json::parse_event_t::key && depth == 1) key = parsed.get<std::string>();
      return true;
    };
    try {
      json = Json::parse(body, track);
    } catch (const Json::exception& e) {
      std::string what = e.what();
      if (const auto at = what.find("] "); what.rfind("[json.exception", 0) == 0 && at != std::string::npos) what.erase(0, at + 2);
      if (e.id == 406 && !key.empty())  // out_of_range.406: number overflow
        return bad(clip(key), fmt::format("{}: '{}' must be finite ({})", name, clip(key), what));
      return bad("body", fmt::format("{}: malformed JSON: {}", name, what));
    }
    if (!json.is_object()) return bad("body", fmt::format("{}: the body must be a JSON object, not {}", name, type_name(json)));
  }
  const Fields f(name, json);
  if (name == "teach_start") return teach_start(f);
  if (name == "repeat_start") return repeat_start(f);
  if (name == "teleop") return teleop(f);
  if (name == "set_param") return set_param(f);
  if (name == "localise_at") return localise_at(f);
  if (name == "take_control") {
    if (auto ok = f.only({"force"}); !ok) return std::unexpected(ok.error());
    EVTR_TRY(force, f.boolean("force", false));
    return TakeControlRequest{force};
  }
  if (name == "release_control") return no_fields(f, ReleaseControlRequest{});
  if (name == "teach_stop") return no_fields(f, app::RuntimeCommand{app::TeachStopCommand{}});
  if (name == "pause") return no_fields(f, app::RuntimeCommand{app::PauseCommand{}});
  if (name == "resume") return no_fields(f, app::RuntimeCommand{app::ResumeCommand{}});
  if (name == "abort") return no_fields(f, app::RuntimeCommand{app::AbortCommand{}});
  if (name == "estop") return no_fields(f, app::RuntimeCommand{app::EStopCommand{}});
  return no_fields(f, app::RuntimeCommand{app::ResetCommand{}});  // "reset", the last known name
}

#undef EVTR_TRY

std::string_view api_command_name(const ApiCommand& command) noexcept {
  if (const auto* c = std::get_if<app::RuntimeCommand>(&command)) return app::command_name(*c);
  if (std::holds_alternative<TakeControlRequest>(command)) return "take_control";
  return "release_control";
}

std::string command_json(const ApiCommand& command) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  if (const auto* t = std::get_if<TakeControlRequest>(&command)) {
    j["force"] = t->force;
  } else if (const auto* c = std::get_if<app::RuntimeCommand>(&command)) {
    if (const auto* x = std::get_if<app::TeachStartCommand>(c)) {
      j["map"] = x->map;
      j["teleop"] = x->teleop;
    } else if (const auto* r = std::get_if<app::RepeatStartCommand>(c)) {
      j["map"] = r->map;
      j["method"] = r->method;
      j["seed"] = r->seed;
      j["laps"] = r->laps;
      j["global_localisation"] = r->global_localisation;
      j["speed_mps"] = r->speed_mps;
      j["start"] = r->start;
    } else if (const auto* l = std::get_if<app::LocaliseAtCommand>(c)) {
      j["node"] = l->node;
    } else if (const auto* t2 = std::get_if<app::TeleopCommand>(c)) {
      j["v_mps"] = t2->v_mps;
      j["w_radps"] = t2->w_radps;
    } else if (const auto* s = std::get_if<app::SetParamCommand>(c)) {
      j["key"] = s->key;
      j["value"] = s->value;
    }
  }
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

bool needs_control(const ApiCommand& command) noexcept {
  const auto* c = std::get_if<app::RuntimeCommand>(&command);
  return c != nullptr && app::needs_control(*c);
}

std::string error_json(const RequestError& error) {
  nlohmann::ordered_json j;
  j["error"] = error.message;
  j["status"] = error.status;
  if (!error.field.empty()) j["field"] = error.field;
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

RequestError request_error(const Error& error, std::string field) {
  int status = 400;
  if (error.code == ErrorCode::state) status = 409;
  if (error.code == ErrorCode::not_found) status = 404;
  if (error.code == ErrorCode::io) status = 500;
  return RequestError{status, std::move(field), error.message};
}

}  // namespace evtr::web
