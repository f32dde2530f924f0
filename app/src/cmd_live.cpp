// evtr repeat: the live runtime headless (docs/runtime.md). The source and base come from the
// device grammar: the simulator in real time (`--source sim:WORLD`, `--base sim`) or a recording
// (`--source file:DIR`, `--base file`), paced (--realtime) or as fast as it goes.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <fmt/format.h>

#include "commands.hpp"
#include "progress.hpp"
#include "sim_common.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/app/live_teach.hpp"
#include "evtr/app/recording.hpp"
#include "evtr/app/run_plots.hpp"

namespace evtr::cli {

namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_interrupted{false};

extern "C" void on_sigint(int) { g_interrupted.store(true); }

struct LiveRepeatCli {
  std::string map, source, base, method = "event", out, can_log, record;
  std::uint64_t seed = 2;
  double speed = 0.0;
  double max_seconds = 0.0;
  double off_route_m = app::SimRepeatOptions{}.off_route_m;
  long long laps = 1;
  bool no_global = false;
  std::string start_prior = "at-start";
  long long start_node = -1;
  bool no_plots = false;
  bool force = false;
  bool realtime = false;
};

// A Scout base's driver options and the camera's settings from the config, and a Scout base's
// --can-log (refused for other bases).
Result<void> with_device_settings(app::DeviceSpec& spec, const app::Config& config, const std::string& can_log) {
  if (!can_log.empty() && spec.base != app::DeviceSpec::Base::scout_fake && spec.base != app::DeviceSpec::Base::scout)
    return fail(ErrorCode::invalid_argument, "--can-log " + can_log + ": only with a Scout base (--base scout:IFACE, scout-fake)");
  spec.scout = config.scout_options();
  spec.camera = config.camera;
  spec.can_log = can_log;
  return {};
}

// --record DIR: the devices, recording what they deliver into DIR (not the run's own directory).
Result<std::unique_ptr<app::RecordingDevices>> record_devices(std::unique_ptr<app::Devices> devices, const std::string& dir,
                                                              const std::string& out, bool force) {
  std::error_code ec;
  if (fs::weakly_canonical(dir, ec) == fs::weakly_canonical(out, ec))
    return fail(ErrorCode::invalid_argument, "--record " + dir + ": give a directory of its own, not --out's");
  return app::RecordingDevices::make(std::move(devices), dir, force);
}

// Closes a recording and says what it holds.
Result<void> finish_recording(app::RecordingDevices& recording) {
  auto s = recording.finish();
  if (!s) return std::unexpected(s.error());
  fmt::print("{}: recorded {:.1f} M events, {} odometry and {} ground-truth rows (none dropped; the source waited {:.3f} s "
             "for the writer); replay it with --source file:{}\n",
             recording.dir().string(), static_cast<double>(s->events) / 1e6, s->odometry, s->truth, s->source_blocked_s,
             recording.dir().string());
  return {};
}

}  // namespace

// The devices of `--source` and `--base` for a repeat of `map` (app::repeat_devices).
Result<std::unique_ptr<app::Devices>> repeat_devices(const std::string& source, const std::string& base, bool realtime,
                                                     const app::SimMap& map, const app::LiveRepeatOptions& opt,
                                                     const app::Config& config, const std::string& can_log, const Clock& clock) {
  auto spec = app::parse_devices(source, base);
  if (!spec) return std::unexpected(spec.error());
  if (auto ok = with_device_settings(*spec, config, can_log); !ok) return std::unexpected(ok.error());
  return app::repeat_devices(*spec, map, opt, realtime, config.open_options(), &clock);
}

namespace {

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
  if (auto ok = start_flags(o.start_prior, o.start_node, opt.run); !ok) return report(ok.error());
  opt.run.off_route_m = o.off_route_m;
  if (o.laps < 1 || o.laps > 1'000'000) return report({ErrorCode::invalid_argument, fmt::format("--laps {}: must be 1 to 1000000", o.laps)});
  opt.run.laps = static_cast<std::uint32_t>(o.laps);
  opt.interrupt = &g_interrupted;
  if (auto ok = app::check(opt); !ok) return report(ok.error());
  auto map = app::load_repeat_map(o.map);
  if (!map) return report(map.error());
  if (auto ok = app::check_repeat_options(opt.run, *map); !ok) return report(ok.error());
  SteadyClock clock;  // before the devices: the robot's run on it
  auto devices = repeat_devices(o.source, o.base, o.realtime, *map, opt, *config, o.can_log, clock);
  if (!devices) return report(devices.error());
  const bool paced = (*devices)->paced();
  std::error_code ec;
  if (fs::exists(o.out, ec) && !fs::is_empty(o.out, ec) && !o.force)
    return report({ErrorCode::invalid_argument, o.out + ": run directory exists and is not empty (use --force to replace it)"});
  if (o.force && fs::exists(o.out, ec)) {
    fs::remove_all(o.out, ec);
    if (ec) return report({ErrorCode::io, o.out + ": cannot remove: " + ec.message()});
  }
  app::RecordingDevices* recording = nullptr;
  if (!o.record.empty()) {
    auto rec = record_devices(std::move(*devices), o.record, o.out, o.force);
    if (!rec) return report(rec.error());
    recording = rec->get();
    *devices = std::move(*rec);
  }
  auto live = app::LiveRepeat::make(*map, *config, opt, o.out, clock, std::move(*devices));
  if (!live) return report(live.error());
  std::signal(SIGINT, on_sigint);
  Progress progress(fmt::format("repeat {} {} ({})", map->world.name, o.method, paced ? "real time" : "as fast as it goes"), 1000);
  auto run = (*live)->run([&](double f) { progress.update(static_cast<std::uint64_t>(f * 1000.0)); });
  progress.done();
  std::signal(SIGINT, SIG_DFL);
  if (recording != nullptr)
    if (auto ok = finish_recording(*recording); !ok) return report(ok.error());
  if (!run) return report(run.error());
  if (!o.no_plots)
    if (auto ok = app::write_run_plots(*run, o.out); !ok) return report(ok.error());
  const RunSummary& s = run->evaluation.summary;
  const std::string xte = run->has_truth ? fmt::format("XTE mean {:.1f} cm, std {:.1f}, max {:.1f}", 100.0 * s.xte_mean_m,
                                                       100.0 * s.xte_std_m, 100.0 * s.xte_max_m)
                                         : std::string("no ground truth, so no XTE");
  fmt::print("{}: {} on {} at {:.2f} m/s, live: {} ({}); {:.0f}% of {:.1f} m; {}; "
             "{} corrections ({:.0f} Hz); match latency p50 {:.0f} us, p99 {:.0f} us; {} frames, {} skipped; {:.1f} s "
             "{} in {:.1f} s\n",
             o.out, run->method, run->world.empty() ? o.map : run->world, run->speed_mps, s.success ? "success" : "FAILED", run->detail,
             100.0 * s.length_fraction, run->laps * run->evaluation.teach_length_m, xte, s.corrections, s.correction_rate_hz,
             s.match_latency_us_p50, s.match_latency_us_p99, run->frames, run->skipped_frames, run->duration_s,
             map->simulated() ? "simulated" : "on the devices", run->wall_s);
  return s.success ? 0 : 3;
}

struct LiveTeachCli {
  std::string source, base, out, drive = "script", can_log, record;
  std::uint64_t seed = 1;
  double speed = 0.0;
  double max_seconds = 0.0;
  bool force = false;
  bool realtime = false;
};

int run_live_teach(const LiveTeachCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto spec = app::parse_devices(o.source, o.base);
  if (!spec) return report(spec.error());
  if (auto ok = with_device_settings(*spec, *config, o.can_log); !ok) return report(ok.error());
  if (o.drive != "script" && o.drive != "teleop")
    return report({ErrorCode::invalid_argument, "--drive " + o.drive + ": expected script or teleop"});
  app::LiveTeachOptions opt;
  opt.teleop = o.drive == "teleop";
  opt.max_duration_s = o.max_seconds;
  opt.overwrite = o.force;
  opt.interrupt = &g_interrupted;
  std::optional<sim::World> world;
  if (spec->kind == app::DeviceSpec::Kind::sim) {
    auto loaded = load_named_world(spec->world);
    if (!loaded) return report(loaded.error());
    world = std::move(*loaded);
  }
  SteadyClock clock;  // before the devices: the robot's run on it
  auto setup = app::teach_devices(*spec, world ? &*world : nullptr,
                                  {opt.teleop, o.seed, o.speed, o.realtime, config->open_options(), &clock});
  if (!setup) return report(setup.error());
  opt.files = setup->files;
  app::RecordingDevices* recording = nullptr;
  if (!o.record.empty()) {
    auto rec = record_devices(std::move(setup->devices), o.record, o.out, o.force);
    if (!rec) return report(rec.error());
    recording = rec->get();
    setup->devices = std::move(*rec);
  }
  auto teach = app::LiveTeach::make(std::move(setup->devices), std::move(setup->sim), *config, opt, clock, o.out);
  if (!teach) return report(teach.error());
  std::signal(SIGINT, on_sigint);
  Progress progress(fmt::format("teach {}", o.source), 1000);
  auto run = (*teach)->run([&](double f) { progress.update(static_cast<std::uint64_t>(f * 1000.0)); });
  progress.done();
  std::signal(SIGINT, SIG_DFL);
  if (recording != nullptr)
    if (auto ok = finish_recording(*recording); !ok) return report(ok.error());
  if (!run) return report(run.error());
  fmt::print("{}: {} nodes ({} turning) over {:.1f} m, {}; {:.1f} s in {:.1f} s wall, {:.1f} M events, {} frames; node queue: "
             "{} pushed, none dropped (must-keep), the source waited {:.3f} s for the writer\n",
             o.out, run->nodes, run->turning_nodes, run->length_m, run->ended_by, run->duration_s, run->wall_s,
             static_cast<double>(run->events) / 1e6, run->frames, run->node_queue.pushed, run->source_blocked_s);
  return run->fault ? 3 : 0;
}

}  // namespace

void register_live(CLI::App& app, Registry& registry) {
  {
    auto o = std::make_shared<LiveTeachCli>();
    auto* cmd = app.add_subcommand("teach", "Teach a map with the live runtime (threads, real time), headless");
    cmd->add_option("--source", o->source,
                    "Camera: sim:WORLD[:ROUTE] (the simulator in real time), file:DIR (a recording) or evk4[:SERIAL] (the EVK4, "
                    "with --base scout:IFACE; drive it with the RC transmitter or --drive teleop)")
        ->required();
    cmd->add_option("--base", o->base, "Robot base: sim (the default with --source sim:), scout-fake (the Scout driver over CAN to a simulated "
                   "firmware driving the simulator's robot), file (with --source file:) or scout:IFACE (the Scout Mini on "
                   "SocketCAN, with --source evk4)");
    cmd->add_option("--can-log", o->can_log, "With a Scout base: write its CAN traffic here (candump -l, `evtr can decode`)");
    cmd->add_option("--record", o->record, "Record the devices' events, odometry and ground truth into this directory (a "
                                           "dataset for --source file:DIR, evtr eval and map build)");
    cmd->add_option("--out", o->out, "Map directory to create")->required();
    cmd->add_option("--drive", o->drive, "script (the world's scripted operator) or teleop (teleop commands from a front-end)")
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "Simulator seed")->capture_default_str();
    cmd->add_option("--speed", o->speed, "Drive speed, m/s (default: the route's)")->check(CLI::Range(0.05, 2.5));
    cmd->add_option("--max-seconds", o->max_seconds, "End the teach after this long (0: the scripted drive's budget, else none)")
        ->capture_default_str();
    cmd->add_flag("--realtime", o->realtime, "With --source file: replay at the recording's pace (default: as fast as it goes)");
    cmd->add_flag("--force", o->force, "Replace an existing map directory");
    cmd->footer("Ctrl-C ends the teach like teach_stop: the map is kept, complete. Exit codes: 0 taught, 3 a device fault "
                "ended it (the map is kept up to then), 1 error. docs/runtime.md");
    cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_live_teach(*o, registry.global); }; });
  }
  auto o = std::make_shared<LiveRepeatCli>();
  auto* cmd = app.add_subcommand("repeat", "Repeat a map with the live runtime (threads, real time), headless: result.json, CSVs, plots");
  cmd->add_option("--map", o->map, "Map directory (from `evtr sim teach`)")->required();
  cmd->add_option("--source", o->source, "Camera: sim:WORLD[:ROUTE] (the simulator in real time) or file:DIR (a recording)")
      ->required();
  cmd->add_option("--base", o->base, "Robot base: sim (the default with --source sim:), scout-fake (the Scout driver over CAN to a simulated "
                   "firmware driving the simulator's robot) or file (with --source file:)");
  cmd->add_option("--can-log", o->can_log, "With a Scout base: write its CAN traffic here (candump -l, `evtr can decode`)");
  cmd->add_option("--record", o->record, "Record the devices' events, odometry and ground truth into this directory (a "
                                         "dataset for --source file:DIR, evtr eval and map build)");
  cmd->add_flag("--realtime", o->realtime, "With --source file: replay at the recording's pace (default: as fast as it goes)");
  cmd->add_option("--method", o->method, "event, event-time or odom")->capture_default_str();
  cmd->add_option("--out", o->out, "Run directory to create")->required();
  cmd->add_option("--seed", o->seed, "Simulator seed (other odometry errors than the teach's)")->capture_default_str();
  cmd->add_option("--speed", o->speed, "Repeat speed, m/s (default: the teach's)")->check(CLI::Range(0.05, 2.5));
  cmd->add_option("--off-route-m", o->off_route_m, "Fail (off_route) this far from the taught path, metres (0: never)")
      ->capture_default_str();
  cmd->add_option("--laps", o->laps, "Times round a route that closes on itself (docs/repeat.md)")
      ->capture_default_str();
  cmd->add_flag("--no-global", o->no_global, "Start at node 0 without global localisation");
  add_start_flags(*cmd, o->start_prior, o->start_node);
  cmd->add_option("--max-seconds", o->max_seconds, "Time budget in seconds (0: automatic)")->capture_default_str();
  cmd->add_flag("--no-plots", o->no_plots, "Do not draw the plots");
  cmd->add_flag("--force", o->force, "Replace an existing run directory");
  cmd->footer("Exit codes: 0 success, 3 the repeat ran but failed (or was aborted with Ctrl-C), 1 error. docs/runtime.md");
  cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_live_repeat(*o, registry.global); }; });
}

}  // namespace evtr::cli
