// evtr sim teach / sim repeat: teach a route in the simulator and repeat it with one method.
// (The suite, `sim table` and `sim ablation`, is in cmd_suite.cpp.)
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "commands.hpp"
#include "progress.hpp"
#include "sim_common.hpp"
#include "evtr/app/run_plots.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/app/variants.hpp"

namespace evtr::cli {

namespace {

namespace fs = std::filesystem;

// An output directory that must not hold anything unless --force.
Result<void> check_out_dir(const std::string& dir, bool force, const char* what) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec) && !force)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: {} exists and is not empty (use --force to replace it)", dir, what));
  if (force && fs::exists(dir, ec)) {
    fs::remove_all(dir, ec);
    if (ec) return fail(ErrorCode::io, dir + ": cannot remove: " + ec.message());
  }
  return {};
}

struct TeachCli {
  std::string world, route, out;
  std::uint64_t seed = 1;
  double speed = 0.0;
  bool force = false;
};

int run_teach(const TeachCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto world = load_named_world(o.world);
  if (!world) return report(world.error());
  if (auto ok = check_out_dir(o.out, o.force, "map directory"); !ok) return report(ok.error());
  app::SimTeachOptions opt;
  opt.route = o.route;
  opt.seed = o.seed;
  opt.speed_mps = o.speed;
  opt.teach = config->teach_config();
  opt.overwrite = o.force;
  Progress progress("sim teach " + world->name, 1000);
  auto done = app::sim_teach(*world, *config, opt, o.out,
                             [&](double f) { progress.update(static_cast<std::uint64_t>(f * 1000.0)); });
  progress.done();
  if (!done) return report(done.error());
  fmt::print("{}: {} nodes ({} turning) over {:.1f} m of {} in {:.1f} s simulated ({:.1f} s wall, {:.1f} M events)\n", o.out,
             done->nodes, done->turning_nodes, done->length_m, world->name, done->duration_s, done->wall_s,
             static_cast<double>(done->events) / 1e6);
  return 0;
}

struct RepeatCli {
  std::string map, method = "event", variant, out, start;
  std::uint64_t seed = 2;
  double speed = 0.0;
  double fixed_latency_us = 0.0;
  double max_seconds = 0.0;
  double odom_scale = 0.0;
  double gray_rate_hz = app::SimRepeatOptions{}.gray_rate_hz;
  double off_route_m = app::SimRepeatOptions{}.off_route_m;
  long long laps = 1;
  bool no_global = false;
  std::string start_prior = "at-start";
  long long start_node = -1;
  bool no_plots = false;
  bool force = false;
};

int run_repeat(const RepeatCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto method = app::parse_method(o.method);
  if (!method) return report(method.error());
  if (o.fixed_latency_us < 0) return report({ErrorCode::invalid_argument, "--fixed-latency-us: must be >= 0"});
  app::SimRepeatOptions opt;
  opt.method = *method;
  opt.variant = o.variant;
  if (auto ok = app::variant_config(*config, opt.method, opt.variant); !ok) return report({ErrorCode::invalid_argument, "--variant: " + ok.error().message});
  opt.seed = o.seed;
  opt.speed_mps = o.speed;
  opt.max_duration_s = o.max_seconds;
  opt.global_localisation = !o.no_global;
  if (auto ok = start_flags(o.start_prior, o.start_node, opt); !ok) return report(ok.error());
  if (o.fixed_latency_us > 0) opt.latency = {false, o.fixed_latency_us};
  if (o.odom_scale > 0) opt.odom_scale = o.odom_scale;
  opt.off_route_m = o.off_route_m;
  opt.gray_rate_hz = o.gray_rate_hz;
  if (o.laps < 1 || o.laps > 1'000'000) return report({ErrorCode::invalid_argument, fmt::format("--laps {}: must be 1 to 1000000", o.laps)});
  opt.laps = static_cast<std::uint32_t>(o.laps);
  if (!o.start.empty()) {
    auto p = parse_pose(o.start);
    if (!p) return report({ErrorCode::invalid_argument, "--start" + p.error().message.substr(6)});
    opt.start = *p;
  }
  if (auto ok = app::check_repeat_options(opt); !ok) return report(ok.error());
  auto map = app::load_sim_map(o.map);
  if (!map) return report(map.error());
  if (auto ok = app::check_repeat_options(opt, *map); !ok) return report(ok.error());
  if (auto ok = check_out_dir(o.out, o.force, "run directory"); !ok) return report(ok.error());
  Progress progress(fmt::format("sim repeat {} {}", map->world.name, o.method), 1000);
  auto run = app::sim_repeat(*map, *config, opt, o.out, [&](double f) { progress.update(static_cast<std::uint64_t>(f * 1000.0)); });
  progress.done();
  if (!run) return report(run.error());
  if (!o.no_plots)
    if (auto ok = app::write_run_plots(*run, o.out); !ok) return report(ok.error());
  const RunSummary& s = run->evaluation.summary;
  fmt::print("{}: {} on {} at {:.2f} m/s: {} ({}); {:.0f}% of {:.1f} m; XTE mean {:.1f} cm, std {:.1f}, max {:.1f}; "
             "{} corrections ({:.0f} Hz); match latency p50 {:.0f} us, p99 {:.0f} us; {:.1f} s simulated in {:.1f} s\n",
             o.out, run->method, run->world, run->speed_mps, s.success ? "success" : "FAILED",
             run->detail, 100.0 * s.length_fraction, run->laps * run->evaluation.teach_length_m, 100.0 * s.xte_mean_m,
             100.0 * s.xte_std_m, 100.0 * s.xte_max_m, s.corrections, s.correction_rate_hz, s.match_latency_us_p50,
             s.match_latency_us_p99, run->duration_s, run->wall_s);
  return s.success ? 0 : 3;
}

}  // namespace

void register_sim_runs(CLI::App& sim, Registry& registry) {
  auto to = std::make_shared<TeachCli>();
  auto* teach = sim.add_subcommand("teach", "Teach a route in the simulator: drive it with the scripted operator and write a map");
  teach->add_option("--world", to->world, "World file or shipped world name (smoke, indoor-1, ...)")->required();
  teach->add_option("--route", to->route, "Route name (default: the world's first route)");
  teach->add_option("--out", to->out, "Map directory to create")->required();
  teach->add_option("--seed", to->seed, "Simulator seed of the teach")->capture_default_str();
  teach->add_option("--speed", to->speed, "Drive speed, m/s (default: the route's)")->check(CLI::Range(0.05, 2.5));
  teach->add_flag("--force", to->force, "Replace an existing map directory");
  teach->callback([to, &registry] { registry.action = [to, &registry] { return run_teach(*to, registry.global); }; });

  auto ro = std::make_shared<RepeatCli>();
  auto* repeat = sim.add_subcommand("repeat", "Repeat a simulated teach with one method and evaluate it (result.json, CSVs, plots)");
  repeat->add_option("--map", ro->map, "Map directory from `evtr sim teach`")->required();
  repeat->add_option("--method", ro->method, "event, event-time, odom, dallosto or nourizadeh")->capture_default_str();
  repeat->add_option("--variant", ro->variant, "A named variant of the method: paper (event, event-time), published (dallosto, nourizadeh); docs/results.md");
  repeat->add_option("--out", ro->out, "Run directory to create")->required();
  repeat->add_option("--seed", ro->seed, "Simulator seed of the repeat (other odometry errors than the teach's)")->capture_default_str();
  repeat->add_option("--speed", ro->speed, "Repeat speed, m/s (default: the teach's)")->check(CLI::Range(0.05, 2.5));
  repeat->add_option("--fixed-latency-us", ro->fixed_latency_us,
                     "Every match takes this long in virtual time (default: as long as it took to compute)");
  repeat->add_option("--start", ro->start, "Start pose X,Y,YAW_DEG in the world (default: the taught start)");
  repeat->add_option("--odom-scale", ro->odom_scale, "Odometry scale error of the repeat's base (1.1: reports 10 % too far)")
      ->check(CLI::Range(0.5, 2.0));
  repeat->add_option("--off-route-m", ro->off_route_m,
                     "Fail (off_route) once the robot is this far from the taught path, metres (0: never)")
      ->capture_default_str();
  repeat->add_option("--laps", ro->laps, "Times round a route that closes on itself (docs/repeat.md)")
      ->capture_default_str();
  repeat->add_option("--gray-rate-hz", ro->gray_rate_hz,
                     "Frame rate of the simulated conventional camera (NCC baselines; their gains are per image)")
      ->capture_default_str();
  repeat->add_flag("--no-global", ro->no_global, "Start at node 0 without global localisation");
  add_start_flags(*repeat, ro->start_prior, ro->start_node);
  repeat->add_option("--max-seconds", ro->max_seconds, "Time budget in simulated seconds (0: automatic)")->capture_default_str();
  repeat->add_flag("--no-plots", ro->no_plots, "Do not draw the plots");
  repeat->add_flag("--force", ro->force, "Replace an existing run directory");
  repeat->callback([ro, &registry] { registry.action = [ro, &registry] { return run_repeat(*ro, registry.global); }; });

  register_suite(sim, registry);
}

}  // namespace evtr::cli
