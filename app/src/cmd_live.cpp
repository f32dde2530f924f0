// evtr repeat: the live runtime headless (docs/runtime.md). The source and base come from the
// device grammar; today the simulator in real time (`--source sim:WORLD`, `--base sim`).
#include <atomic>
#include <csignal>
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "commands.hpp"
#include "progress.hpp"
#include "sim_common.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/app/run_plots.hpp"

namespace evtr::cli {

namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_interrupted{false};

extern "C" void on_sigint(int) { g_interrupted.store(true); }

struct LiveRepeatCli {
  std::string map, source, base, method = "event", out;
  std::uint64_t seed = 2;
  double speed = 0.0;
  double max_seconds = 0.0;
  double off_route_m = app::SimRepeatOptions{}.off_route_m;
  long long laps = 1;
  bool no_global = false;
  bool no_plots = false;
  bool force = false;
};

// `--source sim:WORLD[:ROUTE]`: the world must be the map's (it was taught there).
Result<void> check_devices(const LiveRepeatCli& o, const app::SimMap& map) {
  if (o.source.rfind("sim:", 0) != 0) {
    if (o.source.rfind("file:", 0) == 0 || o.source.rfind("evk4", 0) == 0)
      return fail(ErrorCode::unsupported, fmt::format("--source {}: not available yet; the live runtime runs on the simulator "
                                                      "(sim:WORLD) for now (docs/runtime.md)", o.source));
    return fail(ErrorCode::invalid_argument, fmt::format("--source {}: expected sim:WORLD[:ROUTE]", o.source));
  }
  const std::string spec = o.source.substr(4);
  const auto colon = spec.find(':');
  const std::string world = spec.substr(0, colon), route = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (world != map.world.name)
    return fail(ErrorCode::invalid_argument, fmt::format("--source {}: the map {} was taught in world '{}'", o.source, o.map, map.world.name));
  if (!route.empty() && route != map.route)
    return fail(ErrorCode::invalid_argument, fmt::format("--source {}: the map {} was taught on route '{}'", o.source, o.map, map.route));
  if (!o.base.empty() && o.base != "sim")
    return fail(ErrorCode::invalid_argument, fmt::format("--base {}: with --source sim: the base is the simulator's (sim)", o.base));
  return {};
}

int run_live_repeat(const LiveRepeatCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto method = app::parse_method(o.method);
  if (!method) return report(method.error());
  app::LiveRepeatOptions opt;
  opt.run.method = *method;
  opt.run.seed = o.seed;
  opt.run.speed_mps = o.speed;
  opt.run.max_duration_s = o.max_seconds;
  opt.run.global_localisation = !o.no_global;
  opt.run.off_route_m = o.off_route_m;
  if (o.laps < 1 || o.laps > 1'000'000) return report({ErrorCode::invalid_argument, fmt::format("--laps {}: must be 1 to 1000000", o.laps)});
  opt.run.laps = static_cast<std::uint32_t>(o.laps);
  opt.interrupt = &g_interrupted;
  if (auto ok = app::check(opt); !ok) return report(ok.error());
  auto map = app::load_sim_map(o.map);
  if (!map) return report(map.error());
  if (auto ok = check_devices(o, *map); !ok) return report(ok.error());
  if (auto ok = app::check_repeat_options(opt.run, *map); !ok) return report(ok.error());
  std::error_code ec;
  if (fs::exists(o.out, ec) && !fs::is_empty(o.out, ec) && !o.force)
    return report({ErrorCode::invalid_argument, o.out + ": run directory exists and is not empty (use --force to replace it)"});
  if (o.force && fs::exists(o.out, ec)) {
    fs::remove_all(o.out, ec);
    if (ec) return report({ErrorCode::io, o.out + ": cannot remove: " + ec.message()});
  }
  app::SteadyClock clock;
  auto live = app::LiveRepeat::make(*map, *config, opt, o.out, clock);
  if (!live) return report(live.error());
  std::signal(SIGINT, on_sigint);
  Progress progress(fmt::format("repeat {} {} (real time)", map->world.name, o.method), 1000);
  auto run = (*live)->run([&](double f) { progress.update(static_cast<std::uint64_t>(f * 1000.0)); });
  progress.done();
  std::signal(SIGINT, SIG_DFL);
  if (!run) return report(run.error());
  if (!o.no_plots)
    if (auto ok = app::write_run_plots(*run, o.out); !ok) return report(ok.error());
  const RunSummary& s = run->evaluation.summary;
  fmt::print("{}: {} on {} at {:.2f} m/s, live: {} ({}); {:.0f}% of {:.1f} m; XTE mean {:.1f} cm, std {:.1f}, max {:.1f}; "
             "{} corrections ({:.0f} Hz); match latency p50 {:.0f} us, p99 {:.0f} us; {} frames, {} skipped; {:.1f} s "
             "simulated in {:.1f} s\n",
             o.out, run->method, run->world, run->speed_mps, s.success ? "success" : "FAILED", run->detail,
             100.0 * s.length_fraction, run->laps * run->evaluation.teach_length_m, 100.0 * s.xte_mean_m, 100.0 * s.xte_std_m,
             100.0 * s.xte_max_m, s.corrections, s.correction_rate_hz, s.match_latency_us_p50, s.match_latency_us_p99,
             run->frames, run->skipped_frames, run->duration_s, run->wall_s);
  return s.success ? 0 : 3;
}

}  // namespace

void register_live(CLI::App& app, Registry& registry) {
  auto o = std::make_shared<LiveRepeatCli>();
  auto* cmd = app.add_subcommand("repeat", "Repeat a map with the live runtime (threads, real time), headless: result.json, CSVs, plots");
  cmd->add_option("--map", o->map, "Map directory (from `evtr sim teach`)")->required();
  cmd->add_option("--source", o->source, "Camera: sim:WORLD[:ROUTE] (the simulator in real time)")->required();
  cmd->add_option("--base", o->base, "Robot base: sim (the default with --source sim:)");
  cmd->add_option("--method", o->method, "event, event-time or odom")->capture_default_str();
  cmd->add_option("--out", o->out, "Run directory to create")->required();
  cmd->add_option("--seed", o->seed, "Simulator seed (other odometry errors than the teach's)")->capture_default_str();
  cmd->add_option("--speed", o->speed, "Repeat speed, m/s (default: the teach's)")->check(CLI::Range(0.05, 2.5));
  cmd->add_option("--off-route-m", o->off_route_m, "Fail (off_route) this far from the taught path, metres (0: never)")
      ->capture_default_str();
  cmd->add_option("--laps", o->laps, "Times round a route that closes on itself (docs/repeat.md)")
      ->capture_default_str();
  cmd->add_flag("--no-global", o->no_global, "Start at node 0 without global localisation");
  cmd->add_option("--max-seconds", o->max_seconds, "Time budget in seconds (0: automatic)")->capture_default_str();
  cmd->add_flag("--no-plots", o->no_plots, "Do not draw the plots");
  cmd->add_flag("--force", o->force, "Replace an existing run directory");
  cmd->footer("Exit codes: 0 success, 3 the repeat ran but failed (or was aborted with Ctrl-C), 1 error. docs/runtime.md");
  cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_live_repeat(*o, registry.global); }; });
}

}  // namespace evtr::cli
