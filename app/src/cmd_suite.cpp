// evtr sim table / sim ablation: the evaluation suites (docs/suite.md), run by app::run_suite.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "sim_common.hpp"
#include "evtr/app/suite.hpp"

namespace evtr::cli {

namespace {

// The command line as typed (for results.md), from /proc; empty when unavailable.
std::string command_line() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string out;
  std::size_t at = 0;
  bool first = true;
  while (at < raw.size()) {
    std::size_t end = raw.find('\0', at);
    if (end == std::string::npos) end = raw.size();
    std::string arg = raw.substr(at, end - at);
    if (first) arg = "evtr", first = false;
    if (!out.empty()) out += ' ';
    out += arg.find_first_of(" \t'\"") == std::string::npos ? arg : "'" + arg + "'";
    at = end + 1;
  }
  return out;
}

std::string eta_text(double s) {
  if (s < 0) return "";
  if (s < 90) return fmt::format(", ETA {:.0f} s", s);
  return fmt::format(", ETA {:.0f} min", s / 60.0);
}

struct SuiteCli {
  std::string suite = "paper", kind, out;
  int seeds = 0;
  std::vector<std::string> methods, worlds;
  std::vector<double> speeds;
  int jobs = 2;
  bool force = false;
  bool no_plots = false;
};

Result<std::vector<app::RepeatMethod>> parse_methods(const std::vector<std::string>& names) {
  std::vector<app::RepeatMethod> out;
  for (const auto& n : names) {
    auto m = app::parse_method(n);
    if (!m) return fail(ErrorCode::invalid_argument, "--methods: " + m.error().message);
    out.push_back(*m);
  }
  return out;
}

int run(app::SuiteSpec spec, const SuiteCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  spec.config = *config;
  spec.out = o.out;
  auto worlds = worlds_dir();
  if (!worlds) return report(worlds.error());
  spec.worlds_dir = *worlds;
  spec.jobs = o.jobs;
  spec.force = o.force;
  spec.plots = !o.no_plots;
  spec.command_line = command_line();
  if (o.seeds > 0) spec.seeds = o.seeds;
  if (!o.methods.empty()) {
    auto m = parse_methods(o.methods);
    if (!m) return report(m.error());
    spec.methods = *m;
  }
  std::FILE* err = stderr;
  auto result = app::run_suite(spec, [err](const app::SuiteTaskDone& d) {
    std::fprintf(err, "[%zu/%zu] %s%s\n", d.index, d.total, d.line.c_str(), eta_text(d.eta_s).c_str());
    std::fflush(err);
  });
  if (!result) return report(result.error());
  const app::SuiteReport& r = result->report;
  fmt::print("{}: {} maps taught ({} reused), {} repeats run ({} reused), {} errors; {:.0f} s wall\n", result->results_md.string(),
             result->teaches_run, result->teaches_reused, result->runs_computed, result->runs_reused, r.errors.size(), r.wall_s);
  if (!r.errors.empty()) {
    for (const auto& e : r.errors) std::fprintf(stderr, "evtr: error: %s: %s\n", e.task.c_str(), e.message.c_str());
    return report({ErrorCode::state, fmt::format("{} tasks errored (listed in {})", r.errors.size(), result->results_md.string())});
  }
  return 0;
}

int run_table(const SuiteCli& o, const GlobalOptions& global) {
  auto spec = app::table_suite(o.suite);
  if (!spec) return report(spec.error());
  if (!o.worlds.empty()) spec->worlds = o.worlds;
  return run(std::move(*spec), o, global);
}

int run_ablation(const SuiteCli& o, const GlobalOptions& global) {
  if (o.kind != "velocity") return report({ErrorCode::invalid_argument, "--kind: expected velocity, got '" + o.kind + "'"});
  app::SuiteSpec spec = app::velocity_ablation();
  if (!o.worlds.empty()) {
    // A shipped ablation world keeps its speeds; any other world gets indoor-1's, or outdoor-1's
    // when its name starts with "outdoor".
    std::vector<app::SpeedCase> cases;
    for (const auto& w : o.worlds) {
      auto it = std::find_if(spec.speeds.begin(), spec.speeds.end(), [&](const app::SpeedCase& c) { return c.world == w; });
      app::SpeedCase c = it != spec.speeds.end() ? *it : spec.speeds[w.rfind("outdoor", 0) == 0 ? 1 : 0];
      c.world = w;
      cases.push_back(c);
    }
    spec.speeds = cases;
  }
  if (!o.speeds.empty())
    for (auto& c : spec.speeds) c.repeat_speeds_mps = o.speeds;
  return run(std::move(spec), o, global);
}

void add_common(CLI::App* cmd, SuiteCli& o) {
  cmd->add_option("--out", o.out, "Output directory (results.md, results.csv, maps/, runs/, plots/)")->required();
  cmd->add_option("--worlds", o.worlds, "Only these worlds (shipped names or names of files in assets/worlds)");
  cmd->add_option("--methods", o.methods, "Only these methods (event, event-time, odom, dallosto, nourizadeh)");
  cmd->add_option("--jobs", o.jobs, "Worker threads (each task is single-threaded)")->capture_default_str()->check(CLI::Range(1, 64));
  cmd->add_flag("--force", o.force, "Redo everything (default: reuse finished maps and runs in --out)");
  cmd->add_flag("--no-plots", o.no_plots, "Do not draw the PNG plots");
}

}  // namespace

void register_suite(CLI::App& sim, Registry& registry) {
  auto to = std::make_shared<SuiteCli>();
  auto* table = sim.add_subcommand("table", "Table I: every method on every world, several repeats (results.md, results.csv, plots)");
  table->add_option("--suite", to->suite, "paper (six worlds, three repeats) or smoke (world smoke, one repeat: for CI)")
      ->capture_default_str();
  table->add_option("--seeds", to->seeds, "Repeats per world, seeds 2, 3, ... (default: 3 for paper, 1 for smoke)")
      ->check(CLI::Range(1, 100));
  add_common(table, *to);
  table->callback([to, &registry] { registry.action = [to, &registry] { return run_table(*to, registry.global); }; });

  auto ao = std::make_shared<SuiteCli>();
  auto* ablation = sim.add_subcommand("ablation", "Fig. 4: repeat at other speeds than the teach's with count and with time windows");
  ablation->add_option("--kind", ao->kind, "Which ablation: velocity")->required();
  ablation->add_option("--seeds", ao->seeds, "Repeats per speed, seeds 2, 3, ... (default 1)")->check(CLI::Range(1, 100));
  ablation->add_option("--speeds", ao->speeds, "Repeat speeds in m/s for every world (default: the paper's)")
      ->check(CLI::Range(0.05, 2.5));
  add_common(ablation, *ao);
  ablation->callback([ao, &registry] { registry.action = [ao, &registry] { return run_ablation(*ao, registry.global); }; });
}

}  // namespace evtr::cli
