// POST /api/commands/<name>: every command's fields, and every way a request is refused.

#include <string>
#include <variant>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "evtr/web/command_request.hpp"

namespace evtr::web {
namespace {

using nlohmann::json;

template <class T>
T runtime_command(const std::expected<ApiCommand, RequestError>& r) {
  EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().message);
  if (!r) return T{};
  const auto* c = std::get_if<app::RuntimeCommand>(&*r);
  EXPECT_NE(c, nullptr);
  if (c == nullptr || !std::holds_alternative<T>(*c)) {
    ADD_FAILURE() << "parsed to another command";
    return T{};
  }
  return std::get<T>(*c);
}

// The error of a refused request; fails the test when it was accepted.
RequestError refused(std::string_view name, std::string_view body) {
  auto r = parse_command(name, body);
  EXPECT_FALSE(r.has_value()) << name << " " << body << " was accepted";
  return r ? RequestError{} : r.error();
}

void expect_400(std::string_view name, std::string_view body, std::string_view field, std::string_view in_message = {}) {
  const RequestError e = refused(name, body);
  EXPECT_EQ(e.status, 400) << body;
  EXPECT_EQ(e.field, field) << body << ": " << e.message;
  EXPECT_NE(e.message.find(name), std::string::npos) << "message does not name the command: " << e.message;
  if (!in_message.empty()) {
    EXPECT_NE(e.message.find(in_message), std::string::npos) << e.message;
  }
}

TEST(CommandRequest, EveryNameParsesToItsCommand) {
  const std::map<std::string_view, std::string_view> bodies = {
      {"teach_start", R"({"map": "smoke"})"}, {"repeat_start", R"({"map": "smoke"})"},
      {"teleop", R"({"v_mps": 0.1, "w_radps": 0})"}, {"set_param", R"({"key": "repeat.g_theta", "value": "0.004"})"},
      {"localise_at", R"({"node": 3})"}};
  ASSERT_EQ(api_command_names().size(), 13u);
  for (const std::string_view name : api_command_names()) {
    const auto it = bodies.find(name);
    auto r = parse_command(name, it == bodies.end() ? "" : it->second);
    ASSERT_TRUE(r.has_value()) << name << ": " << r.error().message;
    EXPECT_EQ(api_command_name(*r), name);
  }
}

TEST(CommandRequest, LocaliseAtNamesANode) {
  EXPECT_EQ(runtime_command<app::LocaliseAtCommand>(parse_command("localise_at", R"({"node": 17})")).node, 17u);
  expect_400("localise_at", "", "node", "missing field 'node'");
  expect_400("localise_at", R"({"node": -1})", "node", "must be an integer from 0");
  expect_400("localise_at", R"({"node": 1.5})", "node", "must be an integer from 0");
  expect_400("localise_at", R"({"node": 3, "x": 1})", "x", "unknown field 'x'");
}

TEST(CommandRequest, EmptyOrBlankBodyIsAnEmptyObject) {
  for (const std::string_view body : {"", "  \r\n\t", "{}", " { } "}) {
    auto r = parse_command("pause", body);
    ASSERT_TRUE(r.has_value()) << "'" << body << "': " << r.error().message;
    runtime_command<app::PauseCommand>(r);
  }
  // Commands with a required field still need it.
  expect_400("teleop", "", "v_mps", "missing field 'v_mps'");
  expect_400("teach_start", "", "map", "missing field 'map'");
}

TEST(CommandRequest, TeachStart) {
  auto c = runtime_command<app::TeachStartCommand>(parse_command("teach_start", R"({"map": "by-hand", "teleop": true})"));
  EXPECT_EQ(c.map, "by-hand");
  EXPECT_TRUE(c.teleop);
  EXPECT_FALSE(runtime_command<app::TeachStartCommand>(parse_command("teach_start", R"({"map":"m"})")).teleop);
  expect_400("teach_start", R"({"map": 3})", "map", "must be a string, not an integer");
  expect_400("teach_start", R"({"map": "m", "teleop": "yes"})", "teleop", "must be a boolean, not a string");
  expect_400("teach_start", R"({"map": "m", "telop": true})", "telop", "unknown field 'telop'");
}

TEST(CommandRequest, RepeatStartDefaultsAndEveryField) {
  auto d = runtime_command<app::RepeatStartCommand>(parse_command("repeat_start", R"({"map": "smoke"})"));
  const app::RepeatStartCommand defaults;
  EXPECT_EQ(d.map, "smoke");
  EXPECT_EQ(d.method, defaults.method);
  EXPECT_EQ(d.seed, defaults.seed);
  EXPECT_EQ(d.laps, defaults.laps);
  EXPECT_EQ(d.global_localisation, defaults.global_localisation);
  EXPECT_EQ(d.speed_mps, defaults.speed_mps);
  EXPECT_EQ(d.start, "at-start");
  EXPECT_EQ(runtime_command<app::RepeatStartCommand>(parse_command("repeat_start", R"({"map": "m", "start": "near:42"})")).start, "near:42");
  EXPECT_EQ(runtime_command<app::RepeatStartCommand>(parse_command("repeat_start", R"({"map": "m", "start": "anywhere"})")).start, "anywhere");
  expect_400("repeat_start", R"({"map": "m", "start": "near:x"})", "start", "at-start, anywhere or near:NODE");
  expect_400("repeat_start", R"({"map": "m", "start": 3})", "start", "must be a string");
  auto c = runtime_command<app::RepeatStartCommand>(parse_command(
      "repeat_start",
      R"({"map": "loop-20m", "method": "event-time", "seed": 18446744073709551615, "laps": 1000000, "global_localisation": false, "speed_mps": 0.75})"));
  EXPECT_EQ(c.map, "loop-20m");
  EXPECT_EQ(c.method, "event-time");
  EXPECT_EQ(c.seed, 18446744073709551615ULL);
  EXPECT_EQ(c.laps, 1'000'000u);
  EXPECT_FALSE(c.global_localisation);
  EXPECT_DOUBLE_EQ(c.speed_mps, 0.75);
  EXPECT_EQ(runtime_command<app::RepeatStartCommand>(parse_command("repeat_start", R"({"map":"m","method":"odom","seed":0,"laps":1})")).method,
            "odom");
}

TEST(CommandRequest, RepeatStartRefusals) {
  expect_400("repeat_start", R"({"method": "event"})", "map", "missing field 'map'");
  expect_400("repeat_start", R"({"map": "m", "method": "ncc"})", "method", "event, event-time or odom");
  expect_400("repeat_start", R"({"map": "m", "method": 1})", "method", "must be a string");
  expect_400("repeat_start", R"({"map": "m", "laps": 0})", "laps", "from 1 to 1000000");
  expect_400("repeat_start", R"({"map": "m", "laps": 1000001})", "laps", "from 1 to 1000000");
  expect_400("repeat_start", R"({"map": "m", "laps": -3})", "laps", "from 1 to 1000000");
  expect_400("repeat_start", R"({"map": "m", "laps": 2.5})", "laps", "from 1 to 1000000");
  expect_400("repeat_start", R"({"map": "m", "laps": "2"})", "laps", "must be an integer, not a string");
  expect_400("repeat_start", R"({"map": "m", "seed": -1})", "seed", "from 0 to");
  expect_400("repeat_start", R"({"map": "m", "seed": 18446744073709551616})", "seed", "from 0 to");  // one past 2^64-1
  expect_400("repeat_start", R"({"map": "m", "seed": true})", "seed", "must be an integer, not a boolean");
  expect_400("repeat_start", R"({"map": "m", "speed_mps": -0.1})", "speed_mps", "out of range");
  expect_400("repeat_start", R"({"map": "m", "speed_mps": 5.01})", "speed_mps", "out of range");
  expect_400("repeat_start", R"({"map": "m", "speed_mps": 1e400})", "speed_mps", "'speed_mps' must be finite");
  expect_400("repeat_start", R"({"map": "m", "global_localisation": 1})", "global_localisation", "must be a boolean");
  expect_400("repeat_start", R"({"map": "m", "lap": 2})", "lap", "unknown field 'lap'");
}

TEST(CommandRequest, MapNamesGoThroughCheckMapName) {
  for (const std::string_view body : {R"({"map": ".."})", R"({"map": "../etc"})", R"({"map": "/etc/passwd"})", R"({"map": "a/b"})",
                                      R"({"map": "%2e%2e"})", R"({"map": "%252e%252e"})", R"({"map": ""})", R"({"map": ".hidden"})",
                                      R"({"map": "a\\b"})", R"({"map": "m\u0000"})"}) {
    expect_400("repeat_start", body, "map", "map name");
    expect_400("teach_start", body, "map", "map name");
  }
  expect_400("teach_start", R"({"map": ")" + std::string(65, 'a') + R"("})", "map", "longer than 64");
  EXPECT_TRUE(parse_command("teach_start", R"({"map": ")" + std::string(64, 'a') + R"("})").has_value());
}

TEST(CommandRequest, Teleop) {
  auto c = runtime_command<app::TeleopCommand>(parse_command("teleop", R"({"v_mps": -0.25, "w_radps": 1.5})"));
  EXPECT_DOUBLE_EQ(c.v_mps, -0.25);
  EXPECT_DOUBLE_EQ(c.w_radps, 1.5);
  auto edge = runtime_command<app::TeleopCommand>(parse_command("teleop", R"({"v_mps": 5, "w_radps": -10})"));
  EXPECT_DOUBLE_EQ(edge.v_mps, 5.0);
  EXPECT_DOUBLE_EQ(edge.w_radps, -10.0);
  expect_400("teleop", R"({"w_radps": 0})", "v_mps", "missing field 'v_mps'");
  expect_400("teleop", R"({"v_mps": 0})", "w_radps", "missing field 'w_radps'");
  expect_400("teleop", R"({"v_mps": 5.000001, "w_radps": 0})", "v_mps", "out of range [-5, 5]");
  expect_400("teleop", R"({"v_mps": 0, "w_radps": -10.5})", "w_radps", "out of range [-10, 10]");
  // JSON has no infinity: a number too large for a double is the nearest a client comes to one.
  expect_400("teleop", R"({"v_mps": 1e999, "w_radps": 0})", "v_mps", "'v_mps' must be finite (number overflow");
  expect_400("teleop", R"({"w_radps": 0, "v_mps": -1e999})", "v_mps", "'v_mps' must be finite");
  expect_400("teleop", R"({"v_mps": 0, "w_radps": [1e999]})", "w_radps", "must be finite");
  expect_400("teleop", "[1e999]", "body", "malformed JSON: number overflow");
  expect_400("teleop", R"({"v_mps": null, "w_radps": 0})", "v_mps", "must be a number, not null");
  expect_400("teleop", R"({"v_mps": "0.2", "w_radps": 0})", "v_mps", "must be a number, not a string");
  expect_400("teleop", R"({"v_mps": [0.2], "w_radps": 0})", "v_mps", "must be a number, not an array");
  expect_400("teleop", R"({"v_mps": 0, "w_radps": 0, "v": 1})", "v", "unknown field 'v' (its fields: v_mps, w_radps)");
}

TEST(CommandRequest, SetParam) {
  auto s = runtime_command<app::SetParamCommand>(parse_command("set_param", R"({"key": "repeat.g_theta", "value": "0.004"})"));
  EXPECT_EQ(s.key, "repeat.g_theta");
  EXPECT_EQ(s.value, "0.004");
  EXPECT_EQ(runtime_command<app::SetParamCommand>(parse_command("set_param", R"({"key": "repeat.g_theta", "value": 0.004})")).value,
            "0.004");
  EXPECT_EQ(runtime_command<app::SetParamCommand>(parse_command("set_param", R"({"key": "control.x", "value": 12})")).value, "12");
  EXPECT_EQ(runtime_command<app::SetParamCommand>(parse_command("set_param", R"({"key": "control.x", "value": true})")).value, "true");
  expect_400("set_param", R"({"value": "1"})", "key", "missing field 'key'");
  expect_400("set_param", R"({"key": "repeat.g_theta"})", "value", "missing field 'value'");
  expect_400("set_param", R"({"key": "", "value": "1"})", "key", "is empty");
  expect_400("set_param", R"({"key": ".repeat", "value": "1"})", "key", "start or end");
  expect_400("set_param", R"({"key": "repeat g", "value": "1"})", "key", "dotted config key");
  expect_400("set_param", R"({"key": 7, "value": "1"})", "key", "must be a string");
  expect_400("set_param", R"({"key": "a.b", "value": ""})", "value", "is empty");
  expect_400("set_param", R"({"key": "a.b", "value": "1\n2: 3"})", "value", "control characters");
  expect_400("set_param", R"({"key": "a.b", "value": {"x": 1}})", "value", "a string, a number or a boolean");
  expect_400("set_param", R"({"key": "a.b", "value": null})", "value", "not null");
  expect_400("set_param", R"({"key": "a.b", "value": 1e400})", "value", "finite");
  expect_400("set_param", R"({"key": "a.b", "value": "1", "apply": true})", "apply", "unknown field");
}

TEST(CommandRequest, TakeAndReleaseControl) {
  auto t = parse_command("take_control", R"({"force": true})");
  ASSERT_TRUE(t.has_value());
  ASSERT_TRUE(std::holds_alternative<TakeControlRequest>(*t));
  EXPECT_TRUE(std::get<TakeControlRequest>(*t).force);
  auto plain = parse_command("take_control", "");
  ASSERT_TRUE(plain.has_value());
  EXPECT_FALSE(std::get<TakeControlRequest>(*plain).force);
  expect_400("take_control", R"({"force": "yes"})", "force", "must be a boolean");
  expect_400("take_control", R"({"forced": true})", "forced", "unknown field");
  auto r = parse_command("release_control", "{}");
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(std::holds_alternative<ReleaseControlRequest>(*r));
  expect_400("release_control", R"({"force": true})", "force", "it takes no fields");
}

TEST(CommandRequest, AnEmptyKeyIsAnUnknownFieldOfTheBody) {
  // Found by fuzz_request: a 400 must always name what is at fault.
  expect_400("repeat_start", R"({"map": "smoke", "": false})", "body", "unknown field ''");
  expect_400("pause", R"({"": 1})", "body", "unknown field ''");
}

TEST(CommandRequest, CommandsWithoutFieldsRefuseAny) {
  for (const std::string_view name : {"teach_stop", "pause", "resume", "abort", "estop", "reset"})
    expect_400(name, R"({"now": true})", "now", "it takes no fields");
}

TEST(CommandRequest, MalformedBodies) {
  expect_400("teleop", "{", "body", "malformed JSON");
  expect_400("teleop", R"({"v_mps": 0.1,})", "body", "malformed JSON");
  expect_400("teleop", R"({"v_mps": NaN, "w_radps": 0})", "body", "malformed JSON");
  expect_400("teleop", R"({"v_mps": Infinity, "w_radps": 0})", "body", "malformed JSON");
  expect_400("teleop", "{} {}", "body", "malformed JSON");
  expect_400("pause", "\"\xff\"", "body", "malformed JSON");  // invalid UTF-8
  expect_400("teleop", "[0.1, 0]", "body", "must be a JSON object, not an array");
  expect_400("pause", "null", "body", "not null");
  expect_400("pause", "3", "body", "not an integer");
  // The parser's own words say where: "line 1, column 2".
  EXPECT_NE(refused("teleop", "{x").message.find("column"), std::string::npos);
}

TEST(CommandRequest, UnknownNamesAre404) {
  for (const std::string_view name : {"fly", "", "Pause", "pause ", "estop/../reset", "teach-start"}) {
    const RequestError e = refused(name, "{}");
    EXPECT_EQ(e.status, 404) << name;
    EXPECT_TRUE(e.field.empty());
    EXPECT_NE(e.message.find("unknown command"), std::string::npos) << e.message;
    EXPECT_NE(e.message.find("teach_start"), std::string::npos) << "the message lists the commands: " << e.message;
  }
  // A long name is clipped in the message.
  EXPECT_LT(refused(std::string(10000, 'x'), "{}").message.size(), 400u);
}

TEST(CommandRequest, OversizedBodiesAre413) {
  const std::string big = R"({"v_mps": 0, "w_radps": 0, "pad": ")" + std::string(kMaxCommandBodyBytes, ' ') + R"("})";
  const RequestError e = refused("teleop", big);
  EXPECT_EQ(e.status, 413);
  EXPECT_EQ(e.field, "body");
  EXPECT_NE(e.message.find("over the limit of 65536 bytes"), std::string::npos) << e.message;
  // At the limit exactly it is parsed (and then refused for its unknown field, a 400).
  std::string at_limit = R"({"pad": ")";
  at_limit += std::string(kMaxCommandBodyBytes - at_limit.size() - 2, 'x') + "\"}";
  ASSERT_EQ(at_limit.size(), kMaxCommandBodyBytes);
  EXPECT_EQ(refused("pause", at_limit).status, 400);
}

TEST(CommandRequest, DeepNestingIsRefusedNotACrash) {
  const std::string deep = R"({"v_mps": )" + std::string(30000, '[') + std::string(30000, ']') + R"(, "w_radps": 0})";
  expect_400("teleop", deep, "v_mps", "must be a number, not an array");
}

TEST(CommandRequest, CommandJsonParsesBackToTheSameCommand) {
  const std::vector<std::pair<std::string_view, std::string_view>> requests = {
      {"teach_start", R"({"map": "by-hand", "teleop": true})"},
      {"repeat_start", R"({"map": "m", "method": "odom", "seed": 18446744073709551615, "laps": 7, "global_localisation": false, "speed_mps": 0.3})"},
      {"teleop", R"({"v_mps": -0.1, "w_radps": 0.7})"},
      {"set_param", R"({"key": "repeat.g_theta", "value": 0.004})"},
      {"take_control", R"({"force": true})"},
      {"release_control", ""},
      {"estop", ""}};
  for (const auto& [name, body] : requests) {
    auto first = parse_command(name, body);
    ASSERT_TRUE(first.has_value()) << name << ": " << first.error().message;
    const std::string canonical = command_json(*first);
    auto second = parse_command(name, canonical);
    ASSERT_TRUE(second.has_value()) << canonical << ": " << second.error().message;
    EXPECT_EQ(command_json(*second), canonical);
  }
  EXPECT_EQ(json::parse(command_json(*parse_command("teleop", R"({"v_mps": -0.1, "w_radps": 0.7})"))),
            json({{"v_mps", -0.1}, {"w_radps", 0.7}}));
}

TEST(CommandRequest, WhichCommandsNeedControl) {
  const std::map<std::string_view, bool> expected = {
      {"teach_start", true}, {"teach_stop", false}, {"repeat_start", true}, {"pause", false},
      {"resume", true},      {"abort", false},      {"estop", false},       {"reset", true},
      {"teleop", true},      {"set_param", true},   {"take_control", false}, {"release_control", false},
      {"localise_at", true}};
  const std::map<std::string_view, std::string_view> bodies = {
      {"teach_start", R"({"map": "m"})"}, {"repeat_start", R"({"map": "m"})"},
      {"teleop", R"({"v_mps": 0, "w_radps": 0})"}, {"set_param", R"({"key": "a.b", "value": 1})"},
      {"localise_at", R"({"node": 4})"}};
  for (const std::string_view name : api_command_names()) {
    const auto body = bodies.find(name);
    auto c = parse_command(name, body == bodies.end() ? "" : body->second);
    ASSERT_TRUE(c.has_value()) << name;
    EXPECT_EQ(needs_control(*c), expected.at(name)) << name;
  }
}

TEST(CommandRequest, ErrorJson) {
  const json j = json::parse(error_json(RequestError{400, "v_mps", "teleop: 'v_mps' must be finite"}));
  EXPECT_EQ(j, json({{"error", "teleop: 'v_mps' must be finite"}, {"status", 400}, {"field", "v_mps"}}));
  const json k = json::parse(error_json(RequestError{404, "", "unknown command '\xff'"}));
  EXPECT_FALSE(k.contains("field"));
  EXPECT_EQ(k["status"], 404);
  EXPECT_EQ(request_error(Error{ErrorCode::state, "resume refused: not allowed while idle"}).status, 409);
  EXPECT_EQ(request_error(Error{ErrorCode::not_found, "map 'x': no such map"}).status, 404);
  EXPECT_EQ(request_error(Error{ErrorCode::invalid_argument, "repeat.g_theta: out of range"}, "value").status, 400);
  EXPECT_EQ(request_error(Error{ErrorCode::invalid_argument, "x"}, "value").field, "value");
}

}  // namespace
}  // namespace evtr::web
