#include "evtr/app/suite.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "evtr/app/logs.hpp"
#include "evtr/app/plots.hpp"
#include "evtr/app/run_plots.hpp"
#include "evtr/metrics/summary.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

bool same_speed(double a, double b) { return std::abs(a - b) < 1e-6; }

std::string speed_text(double v) { return fmt::format("{:.2f}", v); }

// Wall seconds per metre of route, measured on the smoke world: only the ratios matter (they
// order the tasks and weight the ETA).
double cost_per_m(RepeatMethod m) {
  switch (m) {
    case RepeatMethod::event:
    case RepeatMethod::event_time: return 2.0;
    case RepeatMethod::odom: return 0.1;
    case RepeatMethod::dallosto:
    case RepeatMethod::nourizadeh: return 0.2;
  }
  return 1.0;
}
constexpr double kTeachCostPerM = 1.4;

std::string display_name(const std::string& method) {
  if (const auto colon = method.find(':'); colon != std::string::npos) {
    const std::string variant = method.substr(colon + 1);
    return fmt::format("{} ({})", display_name(method.substr(0, colon)),
                       variant == "paper" ? "as in the paper" : variant == "published" ? "as published" : variant);
  }
  if (method == "event") return "Event VT&R (count windows)";
  if (method == "event-time") return "Event VT&R (time windows)";
  if (method == "odom") return "Odometry only";
  if (method == "dallosto") return "Dall'Osto et al.";
  if (method == "nourizadeh") return "Nourizadeh et al.";
  return method;
}

std::string duration_text(double s) {
  if (s < 60.0) return fmt::format("{:.0f} s", s);
  const auto total = static_cast<long long>(std::llround(s));
  if (total < 3600) return fmt::format("{} min {} s", total / 60, total % 60);
  return fmt::format("{} h {} min", total / 3600, (total % 3600) / 60);
}

std::string csv_quote(const std::string& v) {
  if (v.find_first_of(",\"\n") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

// A JSON scalar as CSV text: strings bare, null empty.
std::string json_text(const nlohmann::ordered_json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// The SuiteRun of a result.json text; errors when it does not parse or lacks the table's keys.
Result<SuiteRun> parse_result(const std::string& text, const std::string& name) {
  SuiteRun r;
  try {
    const auto j = nlohmann::ordered_json::parse(text);
    if (!j.is_object() || !j.contains("success") || !j.contains("method") || !j.contains("world"))
      return fail(ErrorCode::format, name + ": not a run's result.json");
    for (const auto& [k, v] : j.items()) r.fields.emplace_back(k, json_text(v));
    r.world = j.at("world").get<std::string>();
    r.method = j.at("method").get<std::string>();
    if (j.contains("variant") && j["variant"].is_string() && !j["variant"].get<std::string>().empty())
      r.method += ":" + j["variant"].get<std::string>();
    r.seed = j.value("seed", std::uint64_t{0});
    r.speed_mps = j.value("speed_mps", 0.0);
    r.teach_speed_mps = j.value("teach_speed_mps", 0.0);
    r.success = j.at("success").get<bool>();
    if (j.contains("failure_reason") && j["failure_reason"].is_string()) r.failure_reason = j["failure_reason"].get<std::string>();
    r.length_fraction = j.value("length_fraction", 0.0);
    r.xte_mean_m = j.value("xte_mean_m", 0.0);
    r.xte_std_m = j.value("xte_std_m", 0.0);
    r.wall_s = j.value("wall_s", 0.0);
    r.best_rho_p50 = j.value("best_rho_p50", 0.0);
    r.best_score_p50 = j.value("best_score_p50", 0.0);
    r.detail = j.value("detail", std::string());
  } catch (const std::exception& e) {
    return fail(ErrorCode::format, name + ": " + e.what());
  }
  return r;
}

Result<std::string> read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::not_found, path.string() + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// What the plots need of a run, small enough to keep for every run of the suite.
std::shared_ptr<SimRepeatResult> slim_copy(const SimRepeatResult& r) {
  auto s = std::make_shared<SimRepeatResult>();
  s->evaluation.summary = r.evaluation.summary;
  s->evaluation.by_distance = r.evaluation.by_distance;
  s->method = r.method;
  s->world = r.world;
  s->seed = r.seed;
  s->speed_mps = r.speed_mps;
  const std::size_t n = r.trajectory_series.size();
  const std::size_t step = std::max<std::size_t>(1, n / 4000);
  for (std::size_t i = 0; i < n; i += step) s->trajectory_series.push_back(r.trajectory_series[i]);
  if (n > 0 && (n - 1) % step != 0) s->trajectory_series.push_back(r.trajectory_series.back());
  return s;
}

// The plot data of a run written earlier: its trajectory.csv against the teach's ground truth.
std::shared_ptr<SimRepeatResult> slim_from_disk(const fs::path& dir, const SuiteRun& run, const std::vector<TrackSample>& teach) {
  auto track = read_track(dir / "trajectory.csv", trajectory_truth_columns());
  if (!track || track->empty() || teach.size() < 2) return nullptr;
  SimRepeatResult r;
  r.method = run.method;
  r.world = run.world;
  r.seed = run.seed;
  r.speed_mps = run.speed_mps;
  r.evaluation.summary.success = run.success;
  r.evaluation.summary.xte_mean_m = run.xte_mean_m;
  r.evaluation.summary.xte_std_m = run.xte_std_m;
  r.evaluation.summary.length_fraction = run.length_fraction;
  RunRecord rec;
  rec.teach = teach;
  rec.repeat = *track;
  if (auto ev = evaluate_run(rec); ev) r.evaluation.by_distance = std::move(ev->by_distance);
  for (const auto& s : *track) {
    TrajectoryRow row;
    row.t_us = s.t_us;
    row.truth = Pose2{s.x_m, s.y_m, 0.0};
    r.trajectory_series.push_back(row);
  }
  return slim_copy(r);
}

// ---- the tasks -------------------------------------------------------------------------------

struct MapTask {
  std::string world;
  double teach_speed_mps = 0.0;  // 0: the route's
  std::string key;               // maps/<key>, runs/<key>/
  sim::World w;
  bool loaded = false;           // the world file loaded
  bool reused = false;
  bool failed = false;
  double length_m = 0.0;
  double weight = 0.0;
  std::vector<TrackSample> truth;
  std::vector<std::size_t> repeats;
};

struct RepeatTask {
  std::size_t map = 0;
  MethodSpec spec;                      // the column: method and variant
  RepeatMethod method = RepeatMethod::event;
  std::uint64_t seed = 2;
  double speed_mps = 0.0;  // 0: the teach's
  fs::path rel_dir;
  std::string name;        // "indoor-2 event s3"
  double weight = 0.0;
  std::optional<SuiteRun> run;
  std::shared_ptr<SimRepeatResult> plot;
};

std::string repeat_name(const SuiteSpec& spec, const std::string& world, const MethodSpec& m, double speed, std::uint64_t seed) {
  if (spec.kind == SuiteKind::velocity) return fmt::format("{} {} {} m/s s{}", world, m.label(), speed_text(speed), seed);
  return fmt::format("{} {} s{}", world, m.label(), seed);
}

// The run directory's leaf for a method: its label with '-' for ':' ("dallosto-published").
std::string dir_label(const MethodSpec& m) {
  std::string s = m.label();
  std::replace(s.begin(), s.end(), ':', '-');
  return s;
}

std::string run_line(const SuiteRun& r, const std::string& name) {
  if (r.success)
    return fmt::format("{}: success, XTE {:.1f} cm, {:.0f} s wall", name, 100.0 * r.xte_mean_m, r.wall_s);
  return fmt::format("{}: FAILED ({}) at {:.0f}%, XTE {:.1f} cm, {:.0f} s wall", name,
                     r.failure_reason.empty() ? r.detail : r.failure_reason, 100.0 * r.length_fraction, 100.0 * r.xte_mean_m,
                     r.wall_s);
}

// Shared state of the worker threads; everything in it is guarded by `mutex`.
struct Scheduler {
  std::mutex mutex;
  std::condition_variable wake;
  std::vector<std::size_t> ready_maps;
  std::vector<std::size_t> ready_runs;
  std::size_t unfinished = 0;  // tasks not finished (ready, running or waiting for their teach)
  std::size_t finished = 0;
  std::size_t total = 0;
  double total_weight = 0.0;
  double done_weight = 0.0;
  Clock::time_point t0 = Clock::now();
};

}  // namespace

// ---- specs -----------------------------------------------------------------------------------

Result<SuiteSpec> table_suite(const std::string& name) {
  SuiteSpec s;
  s.kind = SuiteKind::table;
  s.name = name;
  for (RepeatMethod m : all_methods()) s.methods.push_back({m, ""});
  if (name == "paper") {
    s.worlds = {"indoor-1", "indoor-2", "indoor-3", "outdoor-1", "outdoor-2", "outdoor-3"};
    s.seeds = 3;
  } else if (name == "smoke") {
    s.worlds = {"smoke"};
    s.seeds = 1;
  } else {
    return fail(ErrorCode::invalid_argument, "--suite: expected paper or smoke, got '" + name + "'");
  }
  return s;
}

SuiteSpec velocity_ablation() {
  SuiteSpec s;
  s.kind = SuiteKind::velocity;
  s.name = "velocity";
  s.methods = {{RepeatMethod::event, ""}, {RepeatMethod::event_time, ""}};
  s.seeds = 1;
  s.speeds = {{"indoor-1", 0.33, {0.33, 0.66, 1.00}}, {"outdoor-1", 1.37, {1.00, 1.50, 1.68}}};
  return s;
}

// ---- reports ---------------------------------------------------------------------------------

std::string results_csv(const std::vector<SuiteRun>& runs) {
  std::vector<std::string> keys;
  std::set<std::string> seen;
  for (const auto& r : runs)
    for (const auto& [k, v] : r.fields)
      if (seen.insert(k).second) keys.push_back(k);
  std::string out;
  for (const auto& k : keys) out += csv_quote(k) + ",";
  out += "run_dir\n";
  for (const auto& r : runs) {
    for (const auto& k : keys) {
      auto it = std::find_if(r.fields.begin(), r.fields.end(), [&](const auto& f) { return f.first == k; });
      out += (it == r.fields.end() ? std::string() : csv_quote(it->second)) + ",";
    }
    out += csv_quote(r.dir.generic_string()) + "\n";
  }
  return out;
}

std::string table_cell(const std::vector<const SuiteRun*>& runs, bool fractions_only) {
  if (runs.empty()) return "not run";
  std::string out;
  int ok = 0;
  for (const SuiteRun* r : runs) {
    if (!out.empty()) out += "; ";
    if (r->success) ++ok;
    if (fractions_only) out += fmt::format("{}{:.0f}%", r->success ? "" : "✗ ", 100.0 * r->length_fraction);
    else if (r->success) out += fmt::format("{:.1f} ± {:.1f}", 100.0 * r->xte_mean_m, 100.0 * r->xte_std_m);
    else out += fmt::format("✗ {:.0f}%", 100.0 * r->length_fraction);
  }
  return out + fmt::format(" ({}/{})", ok, runs.size());
}

namespace {

std::vector<const SuiteRun*> select(const SuiteReport& rep, const std::string& world, const std::string& method,
                                    std::optional<double> speed = std::nullopt) {
  std::vector<const SuiteRun*> out;
  for (const auto& r : rep.runs)
    if (r.world == world && r.method == method && (!speed || same_speed(r.speed_mps, *speed))) out.push_back(&r);
  std::sort(out.begin(), out.end(), [](const SuiteRun* a, const SuiteRun* b) { return a->seed < b->seed; });
  return out;
}

// Whether the suite was asked to run method m (its target lines say N/A when not).
bool asked_for(const SuiteReport& rep, const std::string& m) { return std::ranges::find(rep.methods, m) != rep.methods.end(); }

const SuiteWorld* find_world(const SuiteReport& rep, const std::string& name) {
  for (const auto& w : rep.worlds)
    if (w.name == name) return &w;
  return nullptr;
}

std::string verdict(bool pass) { return pass ? "**PASS**" : "**FAIL**"; }

void append_tail(std::string& md, const SuiteReport& rep) {
  if (!rep.errors.empty()) {
    md += "\n## Errors\n\nThese tasks could not run (errors, not failed repeats):\n\n";
    for (const auto& e : rep.errors) md += fmt::format("- {}: {}\n", e.task, e.message);
  }
  if (!rep.plots.empty()) {
    md += "\n## Plots\n\n";
    for (std::size_t i = 0; i < rep.plots.size(); ++i) {
      const fs::path p(rep.plots[i]);
      md += fmt::format("- [{}]({})\n", p.stem().string(), p.generic_string());
    }
  }
  md += "\n## Provenance\n\n";
  md += fmt::format("- command: `{}`\n", rep.command_line.empty() ? "(library call)" : rep.command_line);
  md += fmt::format("- wall time: {}\n", duration_text(rep.wall_s));
  md += "- config: config.yaml; every run: runs/<trajectory>/<method>-.../result.json (all of them in results.csv)\n";
}

}  // namespace

std::string table_markdown(const SuiteReport& rep) {
  std::string md = fmt::format("# Suite \"{}\": repeat accuracy and success (Table I)\n\n", rep.name);
  md += fmt::format("Each cell lists the cross-track error (XTE) mean ± std in cm of every repeat "
                    "({}), then the success count. ✗ marks a failed repeat with the "
                    "fraction of the route it completed. Odometry only shows the fraction completed of every repeat.\n\n",
                    rep.seeds == 1 ? fmt::format("one per trajectory, seed {}", rep.first_seed)
                                   : fmt::format("{} per trajectory, seeds {} to {}", rep.seeds, rep.first_seed,
                                                 rep.first_seed + static_cast<std::uint64_t>(rep.seeds) - 1));
  md += "| Trajectory |";
  for (const auto& m : rep.methods) md += " " + display_name(m) + " |";
  md += "\n|---|";
  for (std::size_t i = 0; i < rep.methods.size(); ++i) md += "---|";
  md += "\n";
  for (const auto& w : rep.worlds) {
    md += fmt::format("| {} ({:.0f} m, {}) |", w.name, w.length_m, w.night ? "night" : "day");
    for (const auto& m : rep.methods) md += " " + table_cell(select(rep, w.name, m), m == "odom") + " |";
    md += "\n";
  }

  md += "\n## Per method\n\nMean XTE over the successful repeats (mean of the per-repeat means).\n\n";
  md += "| Method | Success | Rate | Mean XTE indoor [cm] | Mean XTE outdoor [cm] |\n|---|---|---|---|---|\n";
  struct Stats {
    int runs = 0, ok = 0, indoor_n = 0, outdoor_n = 0;
    double indoor = 0.0, outdoor = 0.0, max_fraction = 0.0;
  };
  std::map<std::string, Stats> stats;
  for (const auto& m : rep.methods) {
    Stats s;
    for (const auto& w : rep.worlds)
      for (const SuiteRun* r : select(rep, w.name, m)) {
        ++s.runs;
        s.max_fraction = std::max(s.max_fraction, r->length_fraction);
        if (!r->success) continue;
        ++s.ok;
        if (w.indoor) s.indoor += r->xte_mean_m, ++s.indoor_n;
        else s.outdoor += r->xte_mean_m, ++s.outdoor_n;
      }
    auto mean_text = [](double sum, int n) { return n > 0 ? fmt::format("{:.1f}", 100.0 * sum / n) : std::string("–"); };
    md += fmt::format("| {} | {}/{} | {} | {} | {} |\n", display_name(m), s.ok, s.runs,
                      s.runs > 0 ? fmt::format("{:.0f}%", 100.0 * s.ok / s.runs) : std::string("–"), mean_text(s.indoor, s.indoor_n),
                      mean_text(s.outdoor, s.outdoor_n));
    stats[m] = s;
  }

  md += "\n## Targets (the paper's claims)\n\n";
  const int expected = static_cast<int>(rep.worlds.size()) * rep.seeds;
  if (auto it = stats.find("event"); it != stats.end()) {
    const Stats& s = it->second;
    md += fmt::format("- {} event VT&R completes every repeat: {}/{} (the paper: 18/18)\n", verdict(s.ok == expected && expected > 0),
                      s.ok, expected);
    auto xte_target = [&](const char* where, double sum, int n, double limit_cm) {
      if (n == 0) {
        md += fmt::format("- N/A event mean XTE {} <= {:.0f} cm: no successful {} repeat in this suite\n", where, limit_cm, where);
        return;
      }
      const double cm = 100.0 * sum / n;
      md += fmt::format("- {} event mean XTE {} <= {:.0f} cm: {:.1f} cm over {} successful repeat{}\n", verdict(cm <= limit_cm), where, limit_cm,
                        cm, n, n == 1 ? "" : "s");
    };
    xte_target("indoor", s.indoor, s.indoor_n, 10.0);
    xte_target("outdoor", s.outdoor, s.outdoor_n, 15.0);
  } else {
    md += "- N/A event VT&R targets: method event not run\n";
  }
  if (auto it = stats.find("odom"); it != stats.end() && it->second.runs > 0) {
    const Stats& s = it->second;
    const bool pass = s.ok == 0 && s.max_fraction < 0.4;
    md += fmt::format("- {} odometry only fails every trajectory before 40% of its length: {} of {} repeats failed, "
                      "the furthest reached {:.0f}%\n",
                      verdict(pass), s.runs - s.ok, s.runs, 100.0 * s.max_fraction);
  } else {
    md += "- N/A odometry only fails before 40%: method odom not run\n";
  }
  if (!asked_for(rep, "dallosto") && !asked_for(rep, "nourizadeh")) {
    md += "- N/A Dall'Osto and Nourizadeh reported side by side: methods dallosto and nourizadeh not run\n";
  } else {
    auto covered = [&](const std::string& m) {
      int n = 0;
      for (const auto& w : rep.worlds) n += select(rep, w.name, m).empty() ? 0 : 1;
      return n;
    };
    const int d = covered("dallosto"), n = covered("nourizadeh"), worlds = static_cast<int>(rep.worlds.size());
    const auto sd = stats.count("dallosto") ? stats["dallosto"] : Stats{};
    const auto sn = stats.count("nourizadeh") ? stats["nourizadeh"] : Stats{};
    md += fmt::format("- {} Dall'Osto and Nourizadeh reported side by side: on {}/{} and {}/{} trajectories, "
                      "success {}/{} and {}/{}\n",
                      verdict(d == worlds && n == worlds && worlds > 0), d, worlds, n, worlds, sd.ok, sd.runs, sn.ok, sn.runs);
  }
  append_tail(md, rep);
  return md;
}

// The paper's premise, measured: per world, method and speed, the median over every match of the
// best candidate's raw rho and normalised score (first seed), and rho relative to the teach speed's.
std::string frame_statistics_markdown(const SuiteReport& rep) {
  std::string md =
      "\n## Frame statistics\n\n"
      "Median over every match of the best candidate's raw correlation peak rho (paper Eq. 4) and its normalised "
      "score, at each repeat speed; in brackets rho against rho at the teach speed (or at the first speed when "
      "the teach speed was not repeated). A window whose frames do not change with speed keeps rho at 1.00x.\n\n"
      "| World | Method |";
  std::size_t columns = 0;
  for (const auto& sc : rep.speeds) columns = std::max(columns, sc.repeat_speeds_mps.size());
  for (std::size_t i = 0; i < columns; ++i) md += fmt::format(" speed {}: rho / score |", i + 1);
  md += "\n|---|---|";
  for (std::size_t i = 0; i < columns; ++i) md += "---|";
  md += "\n";
  bool any = false;
  for (const auto& sc : rep.speeds) {
    for (const auto& m : rep.methods) {
      std::vector<const SuiteRun*> first;
      for (double v : sc.repeat_speeds_mps) {
        const auto runs = select(rep, sc.world, m, v);
        first.push_back(runs.empty() || runs.front()->best_rho_p50 <= 0.0 ? nullptr : runs.front());
      }
      // The reference: the run at the teach speed, else the first speed that ran.
      const SuiteRun* ref = nullptr;
      for (std::size_t i = 0; i < first.size(); ++i) {
        if (first[i] == nullptr) continue;
        if (ref == nullptr) ref = first[i];
        if (same_speed(sc.repeat_speeds_mps[i], sc.teach_speed_mps)) {
          ref = first[i];
          break;
        }
      }
      if (ref == nullptr) continue;
      any = true;
      md += fmt::format("| {} | {} |", sc.world, display_name(m));
      for (std::size_t i = 0; i < columns; ++i) {
        const SuiteRun* r = i < first.size() ? first[i] : nullptr;
        if (r == nullptr) md += " — |";
        else
          md += fmt::format(" {} m/s: {:.0f} ({:.2f}x) / {:.3f} |", speed_text(r->speed_mps), r->best_rho_p50,
                            r->best_rho_p50 / ref->best_rho_p50, r->best_score_p50);
      }
      md += "\n";
    }
  }
  return any ? md : std::string();
}

std::string ablation_markdown(const SuiteReport& rep) {
  std::string md = fmt::format("# Suite \"{}\": repeat speed against teach speed (Fig. 4)\n\n", rep.name);
  md += fmt::format("Each map is taught once and repeated at several speeds, with count windows (event) and with fixed-time "
                    "windows (event-time). Each cell: XTE mean ± std in cm of every repeat ({} per speed), ✗ and the "
                    "fraction completed for a failed one, then the success count.\n",
                    rep.seeds == 1 ? std::string("one") : std::to_string(rep.seeds));
  int count_ok = 0, count_runs = 0;
  std::vector<std::string> time_fails;
  for (const auto& sc : rep.speeds) {
    const SuiteWorld* w = find_world(rep, sc.world);
    md += fmt::format("\n## {} ({}, {:.0f} m, taught at {} m/s)\n\n", sc.world, w && !w->indoor ? "outdoor" : "indoor",
                      w ? w->length_m : 0.0, speed_text(sc.teach_speed_mps));
    md += "| Method |";
    for (double v : sc.repeat_speeds_mps) md += fmt::format(" {} m/s{} |", speed_text(v), same_speed(v, sc.teach_speed_mps) ? " (teach)" : "");
    md += "\n|---|";
    for (std::size_t i = 0; i < sc.repeat_speeds_mps.size(); ++i) md += "---|";
    md += "\n";
    for (const auto& m : rep.methods) {
      md += "| " + display_name(m) + " |";
      for (double v : sc.repeat_speeds_mps) {
        const auto runs = select(rep, sc.world, m, v);
        md += " " + table_cell(runs, false) + " |";
        for (const SuiteRun* r : runs) {
          if (m == "event") count_runs += 1, count_ok += r->success ? 1 : 0;
          if (m == "event-time" && !r->success && !same_speed(v, sc.teach_speed_mps))
            time_fails.push_back(fmt::format("{} at {} m/s", sc.world, speed_text(v)));
        }
      }
      md += "\n";
    }
  }
  time_fails.erase(std::unique(time_fails.begin(), time_fails.end()), time_fails.end());
  md += frame_statistics_markdown(rep);
  md += "\n## Targets (the paper's claims)\n\n";
  if (asked_for(rep, "event"))
    md += fmt::format("- {} count windows succeed at every speed: {}/{} repeats\n", verdict(count_runs > 0 && count_ok == count_runs),
                      count_ok, count_runs);
  else
    md += "- N/A count windows succeed at every speed: method event not run\n";
  if (asked_for(rep, "event-time"))
    md += fmt::format("- {} time windows fail at least one speed other than the teach speed: {}\n", verdict(!time_fails.empty()),
                      time_fails.empty() ? std::string("no such failure") : "failed " + fmt::format("{}", fmt::join(time_fails, ", ")));
  else
    md += "- N/A time windows fail at another speed: method event-time not run\n";
  append_tail(md, rep);
  return md;
}

// ---- running ---------------------------------------------------------------------------------

namespace {

// One repeat in a suite plot: legend text and a fixed look, so that a method (or a speed) has the
// same colour in every plot of the suite.
struct PlotLine {
  std::string label;
  const SimRepeatResult* run = nullptr;
  PlotStyle style;
};

// Teach ground truth (black) and every repeat's ground truth, metres on both axes.
Result<void> trajectory_plot(const fs::path& png, const std::string& title, const std::vector<TrackSample>& teach,
                             const std::vector<PlotLine>& lines) {
  LinePlot p;
  p.title = title;
  p.x_label = "x [m]";
  p.y_label = "y [m]";
  p.equal_aspect = true;
  Series t{"teach (ground truth)", {}, {}, {}};
  t.style.colour = Rgb{0, 0, 0};
  t.style.dash = Dash::solid;
  t.style.line_width_px = 4.0;
  for (const auto& s : teach) t.x.push_back(s.x_m), t.y.push_back(s.y_m);
  p.series.push_back(std::move(t));
  for (const auto& l : lines) {
    Series s{l.label, {}, {}, l.style};
    for (const auto& row : l.run->trajectory_series) s.x.push_back(row.truth.x_m), s.y.push_back(row.truth.y_m);
    p.series.push_back(std::move(s));
  }
  if (!teach.empty()) {
    p.markers.push_back({"start", teach.front().x_m, teach.front().y_m});
    p.markers.push_back({"end", teach.back().x_m, teach.back().y_m});
  }
  return write_line_plot(png, p);
}

// XTE (cm) against distance travelled. A run that drifts far (odometry only) would flatten the
// others, so the y range stops at 1.5 times the largest error of the successful runs when some
// run goes beyond 2.5 times that; the title says so.
Result<void> xte_plot(const fs::path& png, std::string title, const std::vector<PlotLine>& lines) {
  LinePlot p;
  p.x_label = "distance travelled [m]";
  p.y_label = "cross-track error [cm]";
  p.height_px = 750;
  p.y_min = 0.0;
  double ok_max = 0.0, all_max = 0.0;
  for (const auto& l : lines) {
    Series s{l.label, {}, {}, l.style};
    for (const auto& b : l.run->evaluation.by_distance) {
      s.x.push_back(0.5 * (b.from_m + b.to_m));
      s.y.push_back(b.count > 0 ? 100.0 * b.mean_m : std::numeric_limits<double>::quiet_NaN());
      if (b.count == 0) continue;
      all_max = std::max(all_max, 100.0 * b.mean_m);
      if (l.run->evaluation.summary.success) ok_max = std::max(ok_max, 100.0 * b.mean_m);
    }
    p.series.push_back(std::move(s));
  }
  if (ok_max > 0.0 && all_max > 2.5 * ok_max) {
    p.y_max = 1.5 * ok_max;
    title += fmt::format(" (clipped at {:.0f} cm; largest {:.0f} cm)", *p.y_max, all_max);
  }
  p.title = std::move(title);
  return write_line_plot(png, p);
}

std::string short_label(const SimRepeatResult& r, const std::string& name) {
  const auto& s = r.evaluation.summary;
  if (s.success) return fmt::format("{}: {:.1f} cm", name, 100.0 * s.xte_mean_m);
  return fmt::format("{}: failed at {:.0f}%", name, 100.0 * s.length_fraction);
}

// The plots of the whole suite into out/plots/; returns their paths relative to out.
std::vector<std::string> write_suite_plots(const SuiteSpec& spec, const std::vector<MapTask>& maps, const std::vector<RepeatTask>& runs,
                                           std::vector<SuiteError>& errors) {
  std::vector<std::string> written;
  const fs::path dir = spec.out / "plots";
  std::error_code ec;
  fs::create_directories(dir, ec);
  auto draw = [&](const std::string& file, auto&& fn) {
    if (auto ok = fn(dir / file); !ok) errors.push_back({"plot " + file, ok.error().message});
    else written.push_back("plots/" + file);
  };
  // A method keeps its colour across plots (the palette after black, which is the teach's).
  // A named variant has its method's colour, dotted.
  auto method_style = [](const MethodSpec& ms) {
    const RepeatMethod m = ms.method;
    PlotStyle st;
    const auto all = all_methods();
    const auto at = static_cast<std::size_t>(std::find(all.begin(), all.end(), m) - all.begin());
    st.colour = palette_colour(at + 1);
    st.dash = !ms.variant.empty() ? Dash::dotted : m == RepeatMethod::event ? Dash::solid : m == RepeatMethod::event_time ? Dash::dash_dot
              : m == RepeatMethod::odom ? Dash::dotted : Dash::dashed;
    return st;
  };

  if (spec.kind == SuiteKind::table) {
    for (std::size_t mi = 0; mi < maps.size(); ++mi) {
      const MapTask& m = maps[mi];
      if (m.truth.empty()) continue;
      for (int k = 0; k < spec.seeds; ++k) {
        const std::uint64_t seed = spec.first_seed + static_cast<std::uint64_t>(k);
        std::vector<PlotLine> lr;
        for (std::size_t ri : m.repeats)
          if (runs[ri].seed == seed && runs[ri].plot)
            lr.push_back({short_label(*runs[ri].plot, runs[ri].spec.label()), runs[ri].plot.get(), method_style(runs[ri].spec)});
        if (lr.empty()) continue;
        const std::string stem = fmt::format("{}-s{}", m.world, seed);
        draw(stem + "-trajectory.png", [&](const fs::path& p) {
          return trajectory_plot(p, fmt::format("{} ({:.0f} m), repeat seed {}: ground truth of every method", m.world, m.length_m, seed),
                                 m.truth, lr);
        });
        draw(stem + "-xte.png", [&](const fs::path& p) {
          return xte_plot(p, fmt::format("{}, repeat seed {}: cross-track error along the route", m.world, seed), lr);
        });
      }
    }
    return written;
  }

  // Velocity: success per world and speed, one bar per window kind; then per world every speed.
  BarPlot bars;
  bars.title = "velocity ablation: repeats that reached the end";
  bars.x_label = "world and repeat speed in m/s (in-1: indoor-1, out-1: outdoor-1; teach speed marked *)";
  bars.y_label = "success [%]";
  bars.y_max = 100.0;
  bars.value_suffix = "%";
  for (const MethodSpec& ms : spec.methods)
    bars.series.push_back({!ms.variant.empty() ? ms.label()
                           : ms.method == RepeatMethod::event ? "count windows (event)"
                           : ms.method == RepeatMethod::event_time ? "time windows (event-time)"
                                                                   : std::string(method_name(ms.method)),
                           {}, std::nullopt});
  for (std::size_t mi = 0; mi < maps.size(); ++mi) {
    const SpeedCase* sc = nullptr;
    for (const auto& c : spec.speeds)
      if (c.world == maps[mi].world && same_speed(c.teach_speed_mps, maps[mi].teach_speed_mps)) sc = &c;
    if (sc == nullptr) continue;
    for (double v : sc->repeat_speeds_mps) {
      // Short labels (they must fit under a pair of bars): "in-1 0.66", "out-1 1.50*".
      std::string world = maps[mi].world;
      if (world.rfind("indoor-", 0) == 0) world = "in-" + world.substr(7);
      if (world.rfind("outdoor-", 0) == 0) world = "out-" + world.substr(8);
      bars.groups.push_back(fmt::format("{} {}{}", world, speed_text(v), same_speed(v, sc->teach_speed_mps) ? "*" : ""));
      for (std::size_t si = 0; si < spec.methods.size(); ++si) {
        int n = 0, ok = 0;
        for (std::size_t ri : maps[mi].repeats)
          if (runs[ri].spec == spec.methods[si] && same_speed(runs[ri].speed_mps, v) && runs[ri].run)
            ++n, ok += runs[ri].run->success ? 1 : 0;
        bars.series[si].values.push_back(n > 0 ? 100.0 * ok / n : std::numeric_limits<double>::quiet_NaN());
      }
    }
  }
  if (!bars.groups.empty()) draw("ablation-success.png", [&](const fs::path& p) { return write_bar_plot(p, bars); });
  for (const MapTask& m : maps) {
    if (m.truth.empty()) continue;
    std::vector<PlotLine> lr;
    // Colour by repeat speed, solid for count and dashed for time windows.
    std::vector<double> speeds;
    for (std::size_t ri : m.repeats)
      if (std::none_of(speeds.begin(), speeds.end(), [&](double v) { return same_speed(v, runs[ri].plot ? runs[ri].plot->speed_mps : -1.0); }) &&
          runs[ri].plot)
        speeds.push_back(runs[ri].plot->speed_mps);
    for (std::size_t ri : m.repeats) {
      if (runs[ri].seed != spec.first_seed || !runs[ri].plot) continue;
      const auto at = static_cast<std::size_t>(
          std::find_if(speeds.begin(), speeds.end(), [&](double v) { return same_speed(v, runs[ri].plot->speed_mps); }) - speeds.begin());
      PlotStyle st;
      st.colour = palette_colour(at + 1);
      st.dash = runs[ri].method == RepeatMethod::event ? Dash::solid : Dash::dashed;
      const std::string name = fmt::format("{} {} m/s", runs[ri].method == RepeatMethod::event ? "count" : runs[ri].method == RepeatMethod::event_time ? "time" : method_name(runs[ri].method),
                                           speed_text(runs[ri].plot->speed_mps));
      lr.push_back({short_label(*runs[ri].plot, name), runs[ri].plot.get(), st});
    }
    if (lr.empty()) continue;
    draw(m.key + "-trajectory.png", [&](const fs::path& p) {
      return trajectory_plot(p, fmt::format("{} taught at {} m/s, repeat seed {}: every repeat speed", m.world, speed_text(m.teach_speed_mps), spec.first_seed),
                             m.truth, lr);
    });
    draw(m.key + "-xte.png", [&](const fs::path& p) {
      return xte_plot(p, fmt::format("{} taught at {} m/s: cross-track error along the route", m.world, speed_text(m.teach_speed_mps)), lr);
    });
  }
  return written;
}

}  // namespace

namespace {

// The output directory and its config.yaml: created, or checked against the effective config
// (reused runs must have run with it).
Result<void> prepare_out(const SuiteSpec& spec) {
  if (spec.jobs < 1) return fail(ErrorCode::invalid_argument, "--jobs: must be >= 1");
  if (spec.seeds < 1) return fail(ErrorCode::invalid_argument, "--seeds: must be >= 1");
  if (spec.first_seed < 2)
    return fail(ErrorCode::invalid_argument, "--first-seed: must be >= 2 (seed 1 teaches: its repeat would have the teach's odometry errors)");
  if (spec.methods.empty()) return fail(ErrorCode::invalid_argument, "--methods: no method");
  for (const MethodSpec& m : spec.methods)
    if (auto ok = variant_config(spec.config, m.method, m.variant); !ok) return fail(ErrorCode::invalid_argument, "--methods: " + ok.error().message);
  std::error_code ec;
  if (spec.force)
    for (const char* sub : {"maps", "runs", "plots", "results.md", "results.csv", "config.yaml"}) {
      fs::remove_all(spec.out / sub, ec);
      if (ec) return fail(ErrorCode::io, (spec.out / sub).string() + ": cannot remove: " + ec.message());
    }
  fs::create_directories(spec.out, ec);
  if (ec) return fail(ErrorCode::io, spec.out.string() + ": cannot create directory: " + ec.message());
  const std::string config_text = dump_config(spec.config);
  if (fs::exists(spec.out / "config.yaml", ec)) {
    auto old = read_text(spec.out / "config.yaml");
    if (!old) return std::unexpected(old.error());
    if (*old != config_text)
      return fail(ErrorCode::state, (spec.out / "config.yaml").string() +
                                        ": the earlier runs used another config; use the same --config, or --force to redo everything");
    return {};
  }
  return detail::write_text_atomic(spec.out / "config.yaml", config_text);
}

// The suite's tasks: one map per world (and teach speed), its repeats by method, speed and seed.
// Worlds that do not load are marked failed, with their error in rep.errors.
void plan_suite(const SuiteSpec& spec, SuiteReport& rep, std::vector<MapTask>& maps, std::vector<RepeatTask>& runs) {
  rep.kind = spec.kind;
  rep.name = spec.name;
  rep.seeds = spec.seeds;
  rep.first_seed = spec.first_seed;
  rep.speeds = spec.speeds;
  rep.command_line = spec.command_line;
  for (const MethodSpec& m : spec.methods) rep.methods.push_back(m.label());
  struct Case {
    std::string world;
    double teach_speed;
    std::vector<double> speeds;
  };
  std::vector<Case> cases;
  if (spec.kind == SuiteKind::table)
    for (const auto& w : spec.worlds) cases.push_back({w, 0.0, {0.0}});
  else
    for (const auto& sc : spec.speeds) cases.push_back({sc.world, sc.teach_speed_mps, sc.repeat_speeds_mps});
  for (const auto& c : cases) {
    MapTask m;
    m.world = c.world;
    m.teach_speed_mps = c.teach_speed;
    m.key = spec.kind == SuiteKind::table ? c.world : fmt::format("{}-v{}", c.world, speed_text(c.teach_speed));
    auto world = sim::load_world(spec.worlds_dir / (c.world + ".yaml"));
    SuiteWorld sw;
    sw.name = c.world;
    sw.teach_speed_mps = c.teach_speed;
    if (world) {
      m.w = std::move(*world);
      m.loaded = true;
      sw.description = m.w.description;
      sw.indoor = m.w.ceiling_m > 0.0;
      sw.night = m.w.lighting.night;
      if (!m.w.routes.empty()) sw.length_m = m.w.routes.front().length_m();
      m.length_m = sw.length_m;
    } else {
      m.failed = true;
      rep.errors.push_back({"teach " + m.key, world.error().message});
    }
    if (find_world(rep, c.world) == nullptr) rep.worlds.push_back(sw);
    const std::size_t mi = maps.size();
    for (const MethodSpec& method : spec.methods)
      for (double v : c.speeds)
        for (int k = 0; k < spec.seeds; ++k) {
          RepeatTask t;
          t.map = mi;
          t.spec = method;
          t.method = method.method;
          t.seed = spec.first_seed + static_cast<std::uint64_t>(k);
          t.speed_mps = v;
          const std::string leaf = spec.kind == SuiteKind::table ? fmt::format("{}-s{}", dir_label(method), t.seed)
                                                                 : fmt::format("{}-v{}-s{}", dir_label(method), speed_text(v), t.seed);
          t.rel_dir = fs::path("runs") / m.key / leaf;
          t.name = repeat_name(spec, c.world, method, v, t.seed);
          t.weight = m.length_m * cost_per_m(method.method);
          m.repeats.push_back(runs.size());
          runs.push_back(std::move(t));
        }
    m.weight = m.length_m * kTeachCostPerM;
    maps.push_back(std::move(m));
  }
}

// The first world that did not load, as the error of a suite that needs it.
Error world_error(const SuiteReport& rep) {
  return {ErrorCode::invalid_argument, rep.errors.front().task + ": " + rep.errors.front().message};
}

// The finished run of a task, when its result.json is there and parses.
std::optional<SuiteRun> finished_run(const SuiteSpec& spec, const RepeatTask& t) {
  auto text = read_text(spec.out / t.rel_dir / "result.json");
  if (!text) return std::nullopt;
  auto r = parse_result(*text, (t.rel_dir / "result.json").string());
  if (!r) return std::nullopt;
  r->dir = t.rel_dir;
  r->method = t.spec.label();  // the column it was run for (older runs have no variant key)
  r->reused = true;
  return std::move(*r);
}

// Resume: maps that load and runs whose result.json parses are reused. Counts what it reused in
// `outcome`; returns the tasks finished.
std::size_t resume_suite(const SuiteSpec& spec, std::vector<MapTask>& maps, std::vector<RepeatTask>& runs, SuiteOutcome& outcome) {
  std::size_t finished = 0;
  std::error_code ec;
  for (MapTask& m : maps) {
    if (m.failed) continue;
    const fs::path dir = spec.out / "maps" / m.key;
    bool all_reused = true;
    for (std::size_t ri : m.repeats) {
      RepeatTask& t = runs[ri];
      t.run = finished_run(spec, t);
      if (!t.run) {
        all_reused = false;
        continue;
      }
      ++outcome.runs_reused;
      ++finished;
    }
    // A map whose runs are all reused is only read for its ground truth.
    if (all_reused && fs::exists(dir / "map.yaml", ec)) {
      if (auto truth = read_track(dir / "groundtruth.csv"); truth && truth->size() >= 2) {
        m.truth = std::move(*truth);
        m.reused = true;
      }
    } else if (fs::exists(dir, ec)) {
      if (auto loaded = load_sim_map(dir); loaded) {
        m.truth = std::move(loaded->truth);
        m.reused = true;
      }
    }
    if (m.reused) {
      ++outcome.teaches_reused;
      ++finished;
    }
  }
  return finished;
}

}  // namespace

Result<SuiteTaskList> list_suite_tasks(const SuiteSpec& spec) {
  if (auto ok = prepare_out(spec); !ok) return std::unexpected(ok.error());
  SuiteReport rep;
  std::vector<MapTask> maps;
  std::vector<RepeatTask> runs;
  plan_suite(spec, rep, maps, runs);
  if (!rep.errors.empty()) return std::unexpected(world_error(rep));
  SuiteOutcome outcome;
  SuiteTaskList list;
  list.done = resume_suite(spec, maps, runs, outcome);
  for (const MapTask& m : maps) {
    if (!m.reused) list.ready.push_back("teach " + m.key);
    for (std::size_t ri : m.repeats) {
      if (runs[ri].run) continue;
      if (m.reused) list.ready.push_back(runs[ri].name);
      else ++list.waiting;
    }
  }
  return list;
}

Result<SuiteOutcome> run_suite(const SuiteSpec& spec, const SuiteProgress& progress) {
  const auto t0 = Clock::now();
  if (!spec.task.empty() && spec.force) return fail(ErrorCode::invalid_argument, "--task with --force: one task does not redo the whole suite");
  if (auto ok = prepare_out(spec); !ok) return std::unexpected(ok.error());

  SuiteOutcome outcome;
  SuiteReport& rep = outcome.report;
  std::vector<MapTask> maps;
  std::vector<RepeatTask> runs;
  plan_suite(spec, rep, maps, runs);

  Scheduler sched;
  sched.total = maps.size() + runs.size();
  if (!spec.task.empty()) {
    // One task of many processes sharing the directory: only its own map is read, nothing else
    // is written (the report is the job of a last `sim table` without --task).
    const auto map_it = std::find_if(maps.begin(), maps.end(), [&](const MapTask& m) { return "teach " + m.key == spec.task; });
    const auto run_it = std::find_if(runs.begin(), runs.end(), [&](const RepeatTask& t) { return t.name == spec.task; });
    if (map_it == maps.end() && run_it == runs.end())
      return fail(ErrorCode::invalid_argument,
                  fmt::format("--task '{}': no such task in this suite (`--list-tasks` prints them; e.g. 'teach {}', '{}')", spec.task,
                              maps.empty() ? std::string("WORLD") : maps.front().key, runs.empty() ? std::string("WORLD METHOD s2") : runs.front().name));
    if (map_it != maps.end()) {
      if (map_it->failed) return std::unexpected(world_error(rep));
      if (load_sim_map(spec.out / "maps" / map_it->key)) {
        ++outcome.teaches_reused;
        return outcome;
      }
      sched.ready_maps.push_back(static_cast<std::size_t>(map_it - maps.begin()));
    } else {
      RepeatTask& t = *run_it;
      MapTask& m = maps[t.map];
      if (m.failed) return std::unexpected(world_error(rep));
      t.run = finished_run(spec, t);
      if (t.run) {
        ++outcome.runs_reused;
        return outcome;
      }
      if (!load_sim_map(spec.out / "maps" / m.key))
        return fail(ErrorCode::state, fmt::format("--task '{}': its map {} is not taught yet; run the task 'teach {}' first",
                                                  spec.task, (spec.out / "maps" / m.key).string(), m.key));
      m.reused = true;
      sched.ready_runs.push_back(static_cast<std::size_t>(run_it - runs.begin()));
    }
    sched.total = 1;
    sched.unfinished = 1;
    for (std::size_t mi : sched.ready_maps) sched.total_weight += maps[mi].weight;
    for (std::size_t ri : sched.ready_runs) sched.total_weight += runs[ri].weight;
  } else {
    sched.finished = resume_suite(spec, maps, runs, outcome);
    for (std::size_t mi = 0; mi < maps.size(); ++mi) {
      MapTask& m = maps[mi];
      if (m.failed) continue;
      if (m.reused) {
        for (std::size_t ri : m.repeats)
          if (!runs[ri].run) sched.ready_runs.push_back(ri);
      } else {
        sched.ready_maps.push_back(mi);
        sched.total_weight += m.weight;
      }
      for (std::size_t ri : m.repeats)
        if (!runs[ri].run) sched.total_weight += runs[ri].weight;
    }
    for (const auto& m : maps)
      if (m.failed) {
        sched.finished += 1 + m.repeats.size();
        for (std::size_t ri : m.repeats) rep.errors.push_back({runs[ri].name, "not run: its world did not load"});
      }
    sched.unfinished = sched.total - sched.finished;
  }

  // Workers: teaches first (they unlock repeats), then the heaviest repeat.
  const bool one_task = !spec.task.empty();
  std::vector<SuiteError> errors;  // guarded by sched.mutex
  auto report_done = [&](std::size_t count, double weight, const std::string& line, bool error) {
    // Called with sched.mutex held.
    sched.finished += count;
    sched.unfinished -= count;
    sched.done_weight += weight;
    SuiteTaskDone d;
    d.index = sched.finished;
    d.total = sched.total;
    d.line = line;
    d.error = error;
    if (sched.done_weight > 0.0 && sched.unfinished > 0)
      d.eta_s = seconds_since(sched.t0) * std::max(0.0, sched.total_weight - sched.done_weight) / sched.done_weight;
    else if (sched.unfinished == 0)
      d.eta_s = 0.0;
    if (progress) progress(d);
  };

  auto teach = [&](std::size_t mi) {
    MapTask& m = maps[mi];
    SimTeachOptions opt;
    opt.seed = spec.teach_seed;
    opt.speed_mps = m.teach_speed_mps;
    opt.teach = spec.config.teach_config();
    opt.overwrite = true;
    const fs::path dir = spec.out / "maps" / m.key;
    std::error_code e;
    fs::create_directories(dir.parent_path(), e);
    auto done = sim_teach(m.w, spec.config, opt, dir);
    std::vector<TrackSample> truth;
    std::optional<Error> error;
    if (!done) error = done.error();
    else if (auto loaded = load_sim_map(dir); !loaded) error = loaded.error();
    else truth = std::move(loaded->truth);
    std::lock_guard lock(sched.mutex);
    if (error && one_task) {
      errors.push_back({"teach " + m.key, error->message});
      report_done(1, m.weight, fmt::format("teach {}: ERROR: {}", m.key, error->message), true);
    } else if (error) {
      m.failed = true;
      errors.push_back({"teach " + m.key, error->message});
      for (std::size_t ri : m.repeats) {
        errors.push_back({runs[ri].name, "not run: its teach failed"});
        sched.done_weight += runs[ri].weight;
      }
      report_done(1 + m.repeats.size(), m.weight,
                  fmt::format("teach {}: ERROR: {} ({} repeats not run)", m.key, error->message, m.repeats.size()), true);
    } else {
      m.truth = std::move(truth);
      m.length_m = done->length_m;
      ++outcome.teaches_run;
      if (!one_task)
        for (std::size_t ri : m.repeats) sched.ready_runs.push_back(ri);
      report_done(1, m.weight,
                  fmt::format("teach {}: {} nodes over {:.1f} m, {:.0f} s wall", m.key, done->nodes, done->length_m, done->wall_s), false);
    }
    sched.wake.notify_all();
  };

  auto repeat = [&](std::size_t ri) {
    RepeatTask& t = runs[ri];
    const MapTask& m = maps[t.map];
    std::optional<Error> error;
    std::optional<SuiteRun> run;
    std::shared_ptr<SimRepeatResult> plot;
    const fs::path dir = spec.out / t.rel_dir;
    if (auto map = load_sim_map(spec.out / "maps" / m.key); !map) {
      error = map.error();
    } else {
      SimRepeatOptions opt;
      opt.method = t.method;
      opt.variant = t.spec.variant;
      opt.seed = t.seed;
      opt.speed_mps = t.speed_mps;
      // The paper's protocol: the robot is put down at the taught start, so the repeat starts at
      // node 0 (global localisation is tested on its own: tests/app/closed_loop_test.cpp).
      opt.global_localisation = false;
      auto result = sim_repeat(*map, spec.config, opt, dir);
      if (!result) error = result.error();
      else if (auto plotted = spec.plots ? write_run_plots(*result, dir) : Result<void>{}; !plotted) error = plotted.error();
      else if (auto parsed = parse_result(result_json(*result), (t.rel_dir / "result.json").string()); !parsed) error = parsed.error();
      else {
        run = std::move(*parsed);
        run->dir = t.rel_dir;
        run->method = t.spec.label();
        plot = slim_copy(*result);
      }
    }
    std::lock_guard lock(sched.mutex);
    if (error) {
      errors.push_back({t.name, error->message});
      report_done(1, t.weight, fmt::format("{}: ERROR: {}", t.name, error->message), true);
    } else {
      ++outcome.runs_computed;
      t.plot = std::move(plot);
      const std::string line = run_line(*run, t.name);
      t.run = std::move(run);
      report_done(1, t.weight, line, false);
    }
    sched.wake.notify_all();
  };

  auto worker = [&] {
    for (;;) {
      std::optional<std::size_t> map_task, run_task;
      {
        std::unique_lock lock(sched.mutex);
        sched.wake.wait(lock, [&] { return !sched.ready_maps.empty() || !sched.ready_runs.empty() || sched.unfinished == 0; });
        if (!sched.ready_maps.empty()) {
          auto it = std::max_element(sched.ready_maps.begin(), sched.ready_maps.end(),
                                     [&](std::size_t a, std::size_t b) { return maps[a].weight < maps[b].weight; });
          map_task = *it;
          sched.ready_maps.erase(it);
        } else if (!sched.ready_runs.empty()) {
          auto it = std::max_element(sched.ready_runs.begin(), sched.ready_runs.end(),
                                     [&](std::size_t a, std::size_t b) { return runs[a].weight < runs[b].weight; });
          run_task = *it;
          sched.ready_runs.erase(it);
        } else {
          return;
        }
      }
      if (map_task) teach(*map_task);
      else repeat(*run_task);
    }
  };
  if (sched.unfinished > 0) {
    std::vector<std::jthread> pool;
    for (int j = 0; j < spec.jobs; ++j) pool.emplace_back(worker);
  }
  rep.errors.insert(rep.errors.end(), errors.begin(), errors.end());
  if (one_task) {
    rep.wall_s = seconds_since(t0);
    if (!errors.empty()) return fail(ErrorCode::state, errors.front().task + ": " + errors.front().message);
    for (const auto& t : runs)
      if (t.run) rep.runs.push_back(*t.run);
    return outcome;
  }

  // Plot data of the reused runs, then the report in table order.
  for (auto& t : runs)
    if (t.run && t.run->reused && spec.plots) t.plot = slim_from_disk(spec.out / t.rel_dir, *t.run, maps[t.map].truth);
  for (auto& m : maps) {
    if (m.truth.empty()) continue;
    double len = 0.0;
    for (std::size_t i = 1; i < m.truth.size(); ++i)
      len += std::hypot(m.truth[i].x_m - m.truth[i - 1].x_m, m.truth[i].y_m - m.truth[i - 1].y_m);
    m.length_m = len;
    for (auto& w : rep.worlds)
      if (w.name == m.world) w.length_m = len;
  }
  for (const auto& t : runs)
    if (t.run) rep.runs.push_back(*t.run);
  if (spec.plots) rep.plots = write_suite_plots(spec, maps, runs, rep.errors);

  rep.wall_s = seconds_since(t0);
  outcome.results_md = spec.out / "results.md";
  if (auto ok = detail::write_text_atomic(spec.out / "results.csv", results_csv(rep.runs)); !ok) return std::unexpected(ok.error());
  const std::string md = spec.kind == SuiteKind::table ? table_markdown(rep) : ablation_markdown(rep);
  if (auto ok = detail::write_text_atomic(outcome.results_md, md); !ok) return std::unexpected(ok.error());
  return outcome;
}

}  // namespace evtr::app
