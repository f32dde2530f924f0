#include "evtr/web/status_json.hpp"

#include <nlohmann/json.hpp>

namespace evtr::web {
namespace {

using Json = nlohmann::ordered_json;

// One line per field: adding a snapshot field is one line here and one row in docs/http-api.md.
Json pose_json(const Pose2& p) { return {{"x_m", p.x_m}, {"y_m", p.y_m}, {"yaw_rad", p.yaw_rad}}; }

Json match_json(const app::MatchSnapshot& m) {
  Json matches = Json::array();
  for (const CandidateMatch& c : m.matches)
    matches.push_back({{"offset_px", c.offset_px},
                       {"offset_subpx", c.offset_subpx},
                       {"rho", c.rho},
                       {"score", c.score},
                       {"theta_rad", c.theta_rad}});
  Json values = Json::array();
  if (m.curves.length() > 0 && m.curves.values.size() >= static_cast<std::size_t>(m.curves.candidates) *
                                                             static_cast<std::size_t>(m.curves.length()))
    for (int j = 0; j < m.curves.candidates; ++j) {
      const auto curve = m.curves.curve(j);
      values.push_back(Json(std::vector<float>(curve.begin(), curve.end())));
    }
  const Correction& c = m.correction;
  return {{"frame_us", m.frame_us},
          {"t_us", m.t_us},
          {"latency_us", m.latency_us},
          {"nodes", m.nodes},
          {"matches", std::move(matches)},
          {"curves", {{"half", m.curves.half}, {"candidates", values.size()}, {"values", std::move(values)}}},
          {"correction",
           {{"applied", c.applied},
            {"u", c.u},
            {"best_score", c.best_score},
            {"best_node", c.best_node},
            {"dtheta_rad", c.dtheta_rad},
            {"drho", c.drho},
            {"dt_s", c.dt_s},
            {"rotation_rad", c.rotation_rad},
            {"shift_m", c.shift_m},
            {"turning", c.turning}}},
          {"weights", m.weights}};
}

Json log_json(const std::vector<app::LogLine>& lines) {
  Json log = Json::array();
  for (const app::LogLine& l : lines) log.push_back({{"t_us", l.t_us}, {"level", l.level}, {"message", l.message}});
  return log;
}

// Strings come from files and devices too: replace invalid UTF-8 rather than throw.
std::string text(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

}  // namespace

std::string match_status_json(const app::RuntimeSnapshot& s) { return text(s.match ? match_json(*s.match) : Json(nullptr)); }

std::string log_status_json(const app::RuntimeSnapshot& s) { return text(Json{{"log", log_json(s.log)}}); }

std::string status_json(const app::RuntimeSnapshot& s) {
  Json queues = Json::array();
  for (const app::QueueStats& q : s.queues)
    queues.push_back({{"name", q.name},
                      {"policy", q.policy},
                      {"depth", q.depth},
                      {"capacity", q.capacity},
                      {"pushed", q.pushed},
                      {"dropped", q.dropped}});
  Json j;
  j["seq"] = s.seq;
  j["t_us"] = s.t_us;
  j["state"] = std::string(to_string(s.state));
  j["reason"] = s.reason;
  j["allowed"] = s.allowed;
  j["odometry"] = {{"t_us", s.odometry.t_us},
                   {"T_odom_base", pose_json(s.odometry.T_odom_base)},
                   {"v_mps", s.odometry.v_mps},
                   {"w_radps", s.odometry.w_radps}};
  j["truth"] = s.truth ? pose_json(*s.truth) : Json(nullptr);
  j["xte_m"] = s.xte_m ? Json(*s.xte_m) : Json(nullptr);
  j["goal"] = s.goal;
  j["nodes"] = s.nodes;
  j["laps"] = s.laps;
  j["laps_completed"] = s.laps_completed;
  j["command"] = {{"v_mps", s.command.v_mps}, {"w_radps", s.command.w_radps}};
  j["match"] = s.match ? match_json(*s.match) : Json(nullptr);
  if (s.localisation) {
    const app::LocalisationSnapshot& l = *s.localisation;
    Json best = Json::array();
    for (const Hypothesis& h : l.best) best.push_back({{"node", h.node}, {"score", h.score}});
    j["localisation"] = {{"prior", l.prior},         {"hypotheses", l.hypotheses}, {"frames", l.frames},
                         {"crept_m", l.crept_m},     {"max_creep_m", l.max_creep_m}, {"status", l.status},
                         {"refused", l.refused},     {"margin", l.margin},         {"margin_needed", l.margin_needed},
                         {"min_score", l.min_score}, {"best", std::move(best)}};
  } else {
    j["localisation"] = nullptr;
  }
  j["event_rate_hz"] = s.event_rate_hz;
  j["frame_rate_hz"] = s.frame_rate_hz;
  j["correction_rate_hz"] = s.correction_rate_hz;
  j["match_latency_p50_us"] = s.match_latency_p50_us;
  j["match_latency_p99_us"] = s.match_latency_p99_us;
  j["realtime_factor"] = s.realtime_factor;
  j["queues"] = std::move(queues);
  j["camera"] = s.camera;
  j["base"] = s.base;
  j["teleop_active"] = s.teleop_active;
  j["match_age_s"] = s.match_age_s;
  j["safety"] = s.safety;
  j["frame"] = s.frame ? Json{{"width", s.frame->width}, {"height", s.frame->height}} : Json(nullptr);
  j["frame_us"] = s.frame_us;
  j["map"] = s.map;
  j["run"] = s.run;
  j["log"] = log_json(s.log);
  return text(j);
}

std::shared_ptr<const std::string> StatusJsonCache::json_for(const std::shared_ptr<const app::RuntimeSnapshot>& snapshot) {
  // Serialised under the mutex, so exactly once per snapshot: a request that comes while it is
  // being serialised (tens of microseconds) waits for that string rather than making its own.
  std::lock_guard lock(mutex_);
  if (snapshot != snapshot_) {
    json_ = std::make_shared<const std::string>(status_json(*snapshot));
    snapshot_ = snapshot;
  }
  return json_;
}

}  // namespace evtr::web
