// The snapshot's JSON against the schema table of docs/http-api.md, and its values against the
// snapshot they came from.

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "evtr/web/status_json.hpp"

namespace evtr::web {
namespace {

using nlohmann::json;

// Every optional part filled, every array non-empty, and no two numbers alike where a mix-up could hide.
app::RuntimeSnapshot full_snapshot() {
  app::RuntimeSnapshot s;
  s.seq = 1812;
  s.t_us = 36'240'000;
  s.state = MissionState::repeating;
  s.reason = "resumed by the operator";
  s.allowed = {"pause", "abort", "estop", "set_param"};
  s.odometry = {36'239'000, Pose2{4.02, 1.37, 0.41}, 0.5, 0.02};
  s.truth = Pose2{4.0, 1.4, 0.42};
  s.xte_m = 0.021;
  s.goal = 23;
  s.nodes = 88;
  s.laps = 3;
  s.laps_completed = 1;
  s.command = {0.45, 0.03};
  app::MatchSnapshot m;
  m.frame_us = 36'231'000;
  m.t_us = 36'238'000;
  m.latency_us = 412.5;
  m.nodes = {22, 23};
  m.matches = {CandidateMatch{1, 0.8, 2011.0, 0.61, 0.041}, CandidateMatch{-2, -1.75, 1764.0, 0.55, -0.083}};
  m.curves.half = 2;
  m.curves.candidates = 2;
  m.curves.values = {1, 2, 3, 4, 5, 10, 20, 30, 40, 50};
  m.correction.applied = true;
  m.correction.u = 0.42;
  m.correction.best_score = 0.61;
  m.correction.best_node = 22;
  m.correction.dtheta_rad = 0.025;
  m.correction.drho = -0.1;
  m.correction.dt_s = 0.0012;
  m.correction.rotation_rad = -1.1e-7;
  m.correction.shift_m = 2.0e-8;
  m.correction.turning = true;
  m.weights = {212.0, 0.0};
  s.match = m;
  app::LocalisationSnapshot l;
  l.prior = "anywhere";
  l.hypotheses = 1803;
  l.frames = 120;
  l.crept_m = 2.4;
  l.max_creep_m = 4.0;
  l.status = "not_distinct";
  l.refused = true;
  l.margin = 0.031;
  l.margin_needed = 0.04;
  l.min_score = 0.3;
  l.best = {{120, 0.712}, {144, 0.681}};
  s.localisation = l;
  s.event_rate_hz = 2.1e6;
  s.frame_rate_hz = 2100.0;
  s.correction_rate_hz = 1050.0;
  s.match_latency_p50_us = 405.0;
  s.match_latency_p99_us = 690.0;
  s.realtime_factor = 0.98;
  s.queues = {app::QueueStats{"frames", "newest-wins", 0, 1, 76230, 38100},
              app::QueueStats{"commands", "drop-counted", 2, 64, 17, 0}};
  s.camera = "sim: ok";
  s.base = "sim: link ok";
  s.teleop_active = true;
  s.frame = std::make_shared<const BinaryFrame>(BinaryFrame{320, 180, std::vector<std::uint8_t>(320 * 180, 0)});
  s.frame_us = 36'231'000;
  s.map = "smoke";
  s.run = "runs/smoke-3";
  s.log = {app::LogLine{1'200'000, "warn", "resume refused: not allowed while repeating"}};
  return s;
}

// The rows of the schema table: field path -> type.
std::map<std::string, std::string> documented_schema() {
  std::ifstream in(std::string(EVTR_SOURCE_DIR) + "/docs/http-api.md");
  EXPECT_TRUE(in) << "docs/http-api.md not found";
  std::map<std::string, std::string> rows;
  std::string line;
  bool inside = false;
  while (std::getline(in, line)) {
    if (line.find("<!-- status-schema:begin -->") != std::string::npos) inside = true;
    else if (line.find("<!-- status-schema:end -->") != std::string::npos) inside = false;
    else if (inside && line.rfind("| `", 0) == 0) {
      const auto close = line.find('`', 3);
      const std::string path = line.substr(3, close - 3);
      const auto type_from = line.find('|', close) + 1;
      const auto type_to = line.find('|', type_from);
      std::string type = line.substr(type_from, type_to - type_from);
      type.erase(0, type.find_first_not_of(' '));
      type.erase(type.find_last_not_of(' ') + 1);
      EXPECT_FALSE(rows.contains(path)) << "documented twice: " << path;
      rows[path] = type;
    }
  }
  return rows;
}

bool has_type(const json& v, const std::string& type) {
  constexpr std::string_view kOrNull = " or null";
  if (type.size() > kOrNull.size() && type.ends_with(kOrNull)) return v.is_null() || has_type(v, type.substr(0, type.size() - kOrNull.size()));
  if (type == "integer") return v.is_number_integer();
  if (type == "number") return v.is_number();
  if (type == "string") return v.is_string();
  if (type == "boolean") return v.is_boolean();
  if (type == "array") return v.is_array();
  if (type == "object") return v.is_object();
  ADD_FAILURE() << "unknown type in the schema table: " << type;
  return false;
}

// Every value's path ("match.matches[].rho"), checked against the table on the way.
void walk(const json& v, const std::string& path, const std::map<std::string, std::string>& schema, std::set<std::string>& seen,
          std::set<std::string>& seen_non_null) {
  if (!path.empty()) {
    seen.insert(path);
    if (!v.is_null()) seen_non_null.insert(path);
    const auto row = schema.find(path);
    if (row == schema.end()) {
      ADD_FAILURE() << "the JSON has '" << path << "', the schema table in docs/http-api.md does not";
      return;
    }
    EXPECT_TRUE(has_type(v, row->second)) << path << " is " << v.type_name() << ", documented as " << row->second;
  }
  if (v.is_object())
    for (const auto& [key, child] : v.items()) walk(child, path.empty() ? key : path + "." + key, schema, seen, seen_non_null);
  if (v.is_array())
    for (const auto& child : v) walk(child, path + "[]", schema, seen, seen_non_null);
}

TEST(StatusJson, MatchesTheDocumentedSchema) {
  const auto schema = documented_schema();
  ASSERT_GT(schema.size(), 60u) << "the schema table was not found or not read";
  std::set<std::string> seen, seen_non_null;
  walk(json::parse(status_json(full_snapshot())), "", schema, seen, seen_non_null);
  for (const auto& [path, type] : schema) {
    EXPECT_TRUE(seen_non_null.contains(path)) << "documented field '" << path << "' is not in the JSON of a full snapshot";
  }
}

TEST(StatusJson, AnEmptySnapshotHasEveryTopLevelFieldAndNulls) {
  const auto schema = documented_schema();
  const json j = json::parse(status_json(app::RuntimeSnapshot{}));
  std::set<std::string> seen, seen_non_null;
  walk(j, "", schema, seen, seen_non_null);
  for (const auto& [path, type] : schema)
    if (path.find('.') == std::string::npos && path.find('[') == std::string::npos) {
      EXPECT_TRUE(j.contains(path)) << "top-level field '" << path << "' missing from an empty snapshot";
    }
  EXPECT_TRUE(j["truth"].is_null());
  EXPECT_TRUE(j["match"].is_null());
  EXPECT_TRUE(j["frame"].is_null());
  EXPECT_EQ(j["state"], "idle");
  EXPECT_EQ(j["goal"], -1);
  EXPECT_TRUE(j["queues"].is_array() && j["queues"].empty());
}

TEST(StatusJson, CarriesTheSnapshotsValues) {
  const app::RuntimeSnapshot s = full_snapshot();
  const json j = json::parse(status_json(s));
  EXPECT_EQ(j["seq"].get<std::uint64_t>(), 1812u);
  EXPECT_EQ(j["t_us"].get<std::int64_t>(), 36'240'000);
  EXPECT_EQ(j["state"], "repeating");
  EXPECT_EQ(j["reason"], "resumed by the operator");
  EXPECT_EQ(j["allowed"], json({"pause", "abort", "estop", "set_param"}));
  EXPECT_EQ(j["odometry"]["t_us"].get<std::int64_t>(), 36'239'000);
  EXPECT_DOUBLE_EQ(j["odometry"]["T_odom_base"]["y_m"].get<double>(), 1.37);
  EXPECT_DOUBLE_EQ(j["odometry"]["T_odom_base"]["yaw_rad"].get<double>(), 0.41);
  EXPECT_DOUBLE_EQ(j["odometry"]["w_radps"].get<double>(), 0.02);
  EXPECT_DOUBLE_EQ(j["truth"]["x_m"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(j["truth"]["yaw_rad"].get<double>(), 0.42);
  EXPECT_EQ(j["goal"], 23);
  EXPECT_EQ(j["nodes"], 88);
  EXPECT_EQ(j["laps"], 3);
  EXPECT_EQ(j["laps_completed"], 1);
  EXPECT_DOUBLE_EQ(j["command"]["v_mps"].get<double>(), 0.45);
  const json& m = j["match"];
  EXPECT_EQ(m["nodes"], json({22, 23}));
  EXPECT_DOUBLE_EQ(m["latency_us"].get<double>(), 412.5);
  ASSERT_EQ(m["matches"].size(), 2u);
  EXPECT_EQ(m["matches"][1]["offset_px"], -2);
  EXPECT_DOUBLE_EQ(m["matches"][1]["offset_subpx"].get<double>(), -1.75);
  EXPECT_DOUBLE_EQ(m["matches"][0]["rho"].get<double>(), 2011.0);
  EXPECT_DOUBLE_EQ(m["matches"][1]["score"].get<double>(), 0.55);
  EXPECT_DOUBLE_EQ(m["matches"][1]["theta_rad"].get<double>(), -0.083);
  // One array per candidate, d = -half first: candidate 1's curve is the second half of the flat values.
  EXPECT_EQ(m["curves"]["half"], 2);
  EXPECT_EQ(m["curves"]["candidates"], 2);
  EXPECT_EQ(m["curves"]["values"], json({{1.0, 2.0, 3.0, 4.0, 5.0}, {10.0, 20.0, 30.0, 40.0, 50.0}}));
  EXPECT_EQ(m["correction"]["applied"], true);
  EXPECT_EQ(m["correction"]["turning"], true);
  EXPECT_EQ(m["correction"]["best_node"], 22);
  EXPECT_DOUBLE_EQ(m["correction"]["drho"].get<double>(), -0.1);
  EXPECT_DOUBLE_EQ(m["correction"]["rotation_rad"].get<double>(), -1.1e-7);
  EXPECT_EQ(m["weights"], json({212.0, 0.0}));
  EXPECT_DOUBLE_EQ(j["event_rate_hz"].get<double>(), 2.1e6);
  EXPECT_DOUBLE_EQ(j["match_latency_p99_us"].get<double>(), 690.0);
  EXPECT_DOUBLE_EQ(j["realtime_factor"].get<double>(), 0.98);
  ASSERT_EQ(j["queues"].size(), 2u);
  EXPECT_EQ(j["queues"][0]["policy"], "newest-wins");
  EXPECT_EQ(j["queues"][0]["dropped"], 38100);
  EXPECT_EQ(j["queues"][1]["capacity"], 64);
  EXPECT_EQ(j["camera"], "sim: ok");
  EXPECT_EQ(j["base"], "sim: link ok");
  EXPECT_EQ(j["teleop_active"], true);
  EXPECT_EQ(j["frame"], json({{"width", 320}, {"height", 180}}));
  EXPECT_EQ(j["frame_us"], 36'231'000);
  EXPECT_EQ(j["map"], "smoke");
  EXPECT_EQ(j["run"], "runs/smoke-3");
  EXPECT_EQ(j["log"][0]["message"], "resume refused: not allowed while repeating");
  EXPECT_EQ(j["log"][0]["t_us"], 1'200'000);
}

TEST(StatusJson, CurvesThatDoNotCoverTheWindowAreEmpty) {
  app::RuntimeSnapshot s = full_snapshot();
  s.match->curves = CorrelationCurves{};  // the window moved on before the match was applied
  const json j = json::parse(status_json(s));
  EXPECT_EQ(j["match"]["curves"]["candidates"], 0);
  EXPECT_TRUE(j["match"]["curves"]["values"].empty());
  EXPECT_EQ(j["match"]["nodes"].size(), 2u);
  // Fewer values than candidates x length: no curve is read past the end.
  s.match->curves.half = 2;
  s.match->curves.candidates = 3;
  s.match->curves.values.assign(10, 1.0F);
  EXPECT_TRUE(json::parse(status_json(s))["match"]["curves"]["values"].empty());
}

TEST(StatusJson, NonFiniteNumbersAreNullAndBadUtf8IsReplaced) {
  app::RuntimeSnapshot s;
  s.realtime_factor = std::numeric_limits<double>::quiet_NaN();
  s.event_rate_hz = std::numeric_limits<double>::infinity();
  s.reason = std::string("bad \xff\xfe byte");
  const std::string text = status_json(s);
  const json j = json::parse(text);  // valid JSON whatever the strings hold
  EXPECT_TRUE(j["realtime_factor"].is_null());
  EXPECT_TRUE(j["event_rate_hz"].is_null());
  EXPECT_EQ(j["reason"], "bad \xEF\xBF\xBD\xEF\xBF\xBD byte");
}

TEST(StatusJsonCache, SerialisesEachSnapshotOnce) {
  StatusJsonCache cache;
  auto a = std::make_shared<const app::RuntimeSnapshot>(full_snapshot());
  const auto first = cache.json_for(a);
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(*first, status_json(*a));
  EXPECT_EQ(cache.json_for(a).get(), first.get()) << "the same snapshot was serialised again";
  app::RuntimeSnapshot next = full_snapshot();
  next.seq = 1813;
  auto b = std::make_shared<const app::RuntimeSnapshot>(next);
  const auto second = cache.json_for(b);
  EXPECT_NE(second.get(), first.get());
  EXPECT_EQ(json::parse(*second)["seq"], 1813);
  EXPECT_EQ(json::parse(*first)["seq"], 1812) << "a string handed out changed";
}

TEST(StatusJsonCache, ConcurrentReadersShareOneString) {
  StatusJsonCache cache;
  auto a = std::make_shared<const app::RuntimeSnapshot>(full_snapshot());
  std::vector<std::shared_ptr<const std::string>> keep(8);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < keep.size(); ++i)
    threads.emplace_back([&, i] { keep[i] = cache.json_for(a); });
  for (auto& t : threads) t.join();
  for (std::size_t i = 1; i < keep.size(); ++i) EXPECT_EQ(keep[i].get(), keep[0].get()) << "reader " << i << " got its own serialisation";
}

}  // namespace
}  // namespace evtr::web
