// evtr sim table / sim ablation: the evaluation suites (docs/suite.md), run by app::run_suite.
#include <algorithm>
#include <cstdio>
#include <filesystem>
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

namespace fs = std::filesystem;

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
  bool ablation = false;
  int seeds = 0;
  std::uint64_t first_seed = 2;
  bool list_tasks = false;
  std::string task;
  std::vector<std::string> methods, worlds;
  std::vector<double> speeds;
  int jobs = 2;
  bool force = false;
  bool no_plots = false;
};

Result<std::vector<app::MethodSpec>> parse_methods(const std::vector<std::string>& names) {
  std::vector<app::MethodSpec> out;
  for (const auto& n : names) {
    auto m = app::parse_method_spec(n);
    if (!m) return fail(ErrorCode::invalid_argument, "--methods: " + m.error().message);
    out.push_back(*m);
  }
  return out;
}

// A word for the shell: bare when it is safe, else in single quotes.
std::string shell_word(const std::string& w) {
  if (!w.empty() && w.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./:=@+,") == std::string::npos)
    return w;
  std::string out = "'";
  for (char c : w) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The command line that runs one task of this suite into the same directory: the config the
// suite saved there, the same selection, one worker, and --task.
std::string task_command(const app::SuiteSpec& spec, const SuiteCli& o, const std::string& task) {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) exe = "evtr";
  const fs::path out = fs::absolute(spec.out, ec);
  std::vector<std::string> w{exe.string(), "--config", (out / "config.yaml").string(), "sim"};
  if (o.ablation) {
    w.insert(w.end(), {"ablation", "--kind", o.kind});
  } else {
    w.insert(w.end(), {"table", "--suite", o.suite});
  }
  w.insert(w.end(), {"--out", out.string()});
  if (!o.worlds.empty()) {
    w.emplace_back("--worlds");
    w.insert(w.end(), o.worlds.begin(), o.worlds.end());
  }
  w.emplace_back("--methods");
  for (const auto& m : spec.methods) w.push_back(m.label());
  if (!o.speeds.empty()) {
    w.emplace_back("--speeds");
    for (double v : o.speeds) w.push_back(fmt::format("{}", v));
  }
  w.insert(w.end(), {"--seeds", std::to_string(spec.seeds), "--first-seed", std::to_string(spec.first_seed), "--jobs", "1"});
  if (!spec.plots) w.emplace_back("--no-plots");
  w.insert(w.end(), {"--task", task});
  std::string line;
  for (const auto& x : w) line += (line.empty() ? "" : " ") + shell_word(x);
  return line;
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
  spec.first_seed = o.first_seed;
  spec.task = o.task;
  if (!o.methods.empty()) {
    auto m = parse_methods(o.methods);
    if (!m) return report(m.error());
    spec.methods = *m;
  }
  if (o.list_tasks) {
    if (!o.task.empty()) return report({ErrorCode::invalid_argument, "--list-tasks and --task: one or the other"});
    auto list = app::list_suite_tasks(spec);
    if (!list) return report(list.error());
    for (const auto& t : list->ready) fmt::print("{}\n", task_command(spec, o, t));
    std::fprintf(stderr, "%zu tasks ready, %zu repeats waiting for their teach (list again once the teaches are done), %zu done\n",
                 list->ready.size(), list->waiting, list->done);
    return 0;
  }
  std::FILE* err = stderr;
  auto result = app::run_suite(spec, [err](const app::SuiteTaskDone& d) {
    std::fprintf(err, "[%zu/%zu] %s%s\n", d.index, d.total, d.line.c_str(), eta_text(d.eta_s).c_str());
    std::fflush(err);
  });
  if (!result) return report(result.error());
  const app::SuiteReport& r = result->report;
  if (!o.task.empty()) {
    fmt::print("{}: {}\n", o.task, result->runs_reused + result->teaches_reused > 0 ? "already done" : "done");
    return 0;
  }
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
  cmd->add_option("--methods", o.methods, "Only these methods (event, event-time, odom, dallosto, nourizadeh), each with an optional named variant: event:paper, dallosto:published, nourizadeh:published");
  cmd->add_option("--jobs", o.jobs, "Worker threads (each task is single-threaded)")->capture_default_str()->check(CLI::Range(1, 64));
  cmd->add_flag("--force", o.force, "Redo everything (default: reuse finished maps and runs in --out)");
  cmd->add_flag("--no-plots", o.no_plots, "Do not draw the PNG plots");
  cmd->add_option("--first-seed", o.first_seed, "Seed of the first repeat (the others follow it); 5 for the held-out seeds")
      ->capture_default_str()
      ->check(CLI::Range(2, 1'000'000));
  cmd->add_flag("--list-tasks", o.list_tasks,
                "Print one command line per task that can run now (for GNU parallel or a job array; docs/suite.md) and exit");
  cmd->add_option("--task", o.task, "Run only this task of the suite (a name as --list-tasks gives) and write no report");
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
  ao->ablation = true;
  auto* ablation = sim.add_subcommand("ablation", "Fig. 4: repeat at other speeds than the teach's with count and with time windows");
  ablation->add_option("--kind", ao->kind, "Which ablation: velocity")->required();
  ablation->add_option("--seeds", ao->seeds, "Repeats per speed, seeds 2, 3, ... (default 1)")->check(CLI::Range(1, 100));
  ablation->add_option("--speeds", ao->speeds, "Repeat speeds in m/s for every world (default: the paper's)")
      ->check(CLI::Range(0.05, 2.5));
  add_common(ablation, *ao);
  ablation->callback([ao, &registry] { registry.action = [ao, &registry] { return run_ablation(*ao, registry.global); }; });
}

}  // namespace evtr::cli
