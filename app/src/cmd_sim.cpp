// evtr sim render / sim record, and evtr bench sim: the simulator's command-line tools.
//   sim render: a grayscale view of a world from a pose, plus the event frame (N events) that a
//               small motion from there produces, to look at a world quickly.
//   sim record: drives a route with the scripted operator and writes a dataset.
//   bench sim:  simulated seconds per wall-clock second with events, framing and gray frames on.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include "commands.hpp"
#include "progress.hpp"
#include "sim_common.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/frames/png.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/hw/sim/image_io.hpp"
#include "evtr/hw/sim/operator.hpp"
#include "evtr/hw/sim/recorder.hpp"
#include "evtr/hw/sim/simulator.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::cli {

namespace fs = std::filesystem;

// The shipped worlds: $EVTR_WORLDS if set; else assets/worlds beside the working directory; else
// where `cmake --install` put them relative to the installed executable; else assets/worlds in a
// directory above the executable (build trees live inside the source tree).
Result<fs::path> worlds_dir() {
  std::error_code ec;
  if (const char* env = std::getenv("EVTR_WORLDS"); env != nullptr && *env != '\0') {
    if (fs::is_directory(env, ec)) return fs::path(env);
    return fail(ErrorCode::not_found, fmt::format("EVTR_WORLDS={}: not a directory of world files", env));
  }
  if (fs::is_directory("assets/worlds", ec)) return fs::path("assets/worlds");
  std::string looked = "assets/worlds in the working directory";
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && !exe.empty()) {
    const fs::path installed = (exe.parent_path() / EVTR_INSTALLED_WORLDS).lexically_normal();
    if (fs::is_directory(installed, ec)) return installed;
    for (fs::path p = exe.parent_path(); !p.empty() && p != p.root_path(); p = p.parent_path())
      if (fs::is_directory(p / "assets" / "worlds", ec)) return p / "assets" / "worlds";
    looked += fmt::format(" and above {}, and for {}", exe.parent_path().string(), installed.string());
  }
  return fail(ErrorCode::not_found,
              "no shipped worlds: looked for " + looked + "; set EVTR_WORLDS to the directory of the world files");
}

// A world argument is a path, or the name of a shipped world ("smoke", "indoor-1").
Result<sim::World> load_named_world(const std::string& arg) {
  std::error_code ec;
  if (fs::exists(arg, ec)) return sim::load_world(arg);
  auto dir = worlds_dir();
  if (!dir) return fail(ErrorCode::not_found, arg + ": no such world file, and " + dir.error().message);
  const fs::path shipped = *dir / (arg + ".yaml");
  if (fs::exists(shipped, ec)) return sim::load_world(shipped);
  return fail(ErrorCode::not_found, arg + ": no such world file, and no shipped world of that name in " + dir->string());
}

constexpr double kDegToRad = std::numbers::pi / 180.0;

Result<Pose2> parse_pose(const std::string& s) {
  double v[3] = {0, 0, 0};
  std::size_t at = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t comma = s.find(',', at);
    const std::string part = s.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    char* end = nullptr;
    v[i] = std::strtod(part.c_str(), &end);
    if (part.empty() || end == nullptr || *end != '\0' || !std::isfinite(v[i]) || (i < 2 && comma == std::string::npos))
      return fail(ErrorCode::invalid_argument, "--pose: expected X,Y,YAW_DEG (metres, degrees), got '" + s + "'");
    at = comma + 1;
    if (i == 2 && comma != std::string::npos) return fail(ErrorCode::invalid_argument, "--pose: expected three numbers X,Y,YAW_DEG, got '" + s + "'");
  }
  return Pose2{v[0], v[1], wrap_angle(v[2] * kDegToRad)};
}

Result<void> start_flags(const std::string& prior, long long start_node, app::SimRepeatOptions& run) {
  if (auto ok = parse_start_prior(prior, run.prior, run.prior_node); !ok)
    return fail(ErrorCode::invalid_argument, "--start-prior: " + ok.error().message);
  if (start_node >= 0) run.start_node = static_cast<std::size_t>(start_node);
  return {};
}

void add_start_flags(CLI::App& cmd, std::string& prior, long long& start_node) {
  cmd.add_option("--start-prior", prior,
                 "Where the robot is believed to be: at-start (within localise.start_radius_m of the route's start), "
                 "near:NODE, or anywhere (docs/repeat.md, Starting)")
      ->capture_default_str();
  cmd.add_option("--start-node", start_node,
                 "Start at this node without localising (the operator's localise_at; a refusal names the best nodes)")
      ->check(CLI::NonNegativeNumber);
}

namespace {

struct CameraOptions {
  int width = 320;
  double hfov_deg = 70.0;
  double height_m = 0.45;
  double max_flow_px = sim::SimConfig{}.max_flow_px;
  void add(CLI::App* cmd, bool flow_option = true) {
    cmd->add_option("--render-width", width, "Render columns (1280 / k; rows follow at 16:9)")->capture_default_str();
    cmd->add_option("--hfov", hfov_deg, "Horizontal field of view, degrees")->capture_default_str();
    cmd->add_option("--camera-height", height_m, "Camera height above the floor, metres")->capture_default_str();
    if (flow_option)
      cmd->add_option("--max-flow-px", max_flow_px, "Adaptive render step: image motion per render, render pixels (ESIM's lambda)")
          ->capture_default_str()
          ->check(CLI::Range(0.05, 8.0));
  }
  void apply(sim::SimConfig& c) const {
    c.camera.width = width;
    c.camera.height = width * 9 / 16;
    c.camera.hfov_deg = hfov_deg;
    c.camera.height_m = height_m;
    c.max_flow_px = max_flow_px;
  }
};

// ---------------------------------------------------------------------------------------------
// sim render

struct RenderOptions {
  std::string world, pose, out;
  double v_mps = 0.5, w_radps = 0.3;
  std::uint64_t seed = 1;
  std::size_t n_events = 100'000;
  CameraOptions camera;
};

int run_render(const RenderOptions& o) {
  auto world = load_named_world(o.world);
  if (!world) return report(world.error());
  auto pose = parse_pose(o.pose);
  if (!pose) return report(pose.error());
  sim::SimConfig cfg;
  cfg.seed = o.seed;
  cfg.gray = false;
  o.camera.apply(cfg);
  // The pose is the camera's, so the view is exactly what was asked for.
  const Pose2 T_world_base = *pose * cfg.camera.T_base_camera().inverse();
  auto made = sim::Simulator::make(*world, cfg, T_world_base);
  if (!made) return report(made.error());
  sim::Simulator& s = **made;
  const fs::path out(o.out);
  std::vector<std::uint8_t> gray(s.image().size());
  sim::linear_to_gray8(s.image(), s.gray_gain(), gray);
  if (auto ok = sim::write_gray_png(out, cfg.camera.width, cfg.camera.height, gray); !ok) return report(ok.error());

  auto binning = Binning::make(cfg.sensor, cfg.sensor.width / 320);
  if (!binning) return report(binning.error());
  auto framer = CountWindowFramer::make(*binning, o.n_events, std::min<std::size_t>(1000, o.n_events));
  if (!framer) return report(framer.error());
  s.set_velocity({o.v_mps, o.w_radps});
  TimeUs first_t = -1;
  while (!framer->frame_ready() && s.now_us() < 5'000'000 && !s.collided()) {
    s.advance_to(s.now_us() + 5'000);
    auto& ev = s.pending_events();
    if (!ev.empty() && first_t < 0) first_t = ev.front().t_us;
    std::size_t used = 0;
    while (used < ev.size() && !framer->frame_ready())
      used += framer->push(std::span<const Event>(ev).subspan(used));
    ev.clear();
  }
  if (!framer->frame_ready())
    return report(Error{ErrorCode::state, "the motion produced fewer than " + std::to_string(o.n_events) + " events in 5 s (a blank view?)"});
  fs::path ev_path = out;
  ev_path.replace_filename(out.stem().string() + "_events" + out.extension().string());
  if (auto ok = write_frame_png(framer->frame(), ev_path); !ok) return report(ok.error());
  const double window_ms = 1e-3 * static_cast<double>(framer->frame_time_us() - first_t);
  std::printf("%s: view %dx%d; %s: %zu events from v = %.2f m/s, w = %.2f rad/s in %.1f ms (%.1f Mev/s)\n",
              out.string().c_str(), cfg.camera.width, cfg.camera.height, ev_path.string().c_str(), o.n_events, o.v_mps,
              o.w_radps, window_ms, static_cast<double>(o.n_events) / std::max(1e-3, window_ms) * 1e-3);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// sim record

struct RecordCliOptions {
  std::string world, route, out;
  std::uint64_t seed = 1;
  bool no_frames = false, no_events = false;
  double max_seconds = 0.0;
  double speed = 0.0;
  double error_scale = 1.0;
  CameraOptions camera;
};

int run_record(const RecordCliOptions& o) {
  auto world = load_named_world(o.world);
  if (!world) return report(world.error());
  const sim::Route* route = o.route.empty() ? (world->routes.empty() ? nullptr : &world->routes.front()) : world->find_route(o.route);
  if (!route) {
    std::string names;
    for (const auto& r : world->routes) names += (names.empty() ? "" : ", ") + r.name;
    return report(Error{ErrorCode::invalid_argument, world->name + ": no route '" + o.route + "' (routes: " + names + ")"});
  }
  sim::Route r = *route;
  if (o.speed > 0) r.speed_mps = o.speed;
  sim::SimConfig cfg;
  cfg.seed = o.seed;
  cfg.events = !o.no_events;
  cfg.robot.error_scale = o.error_scale;
  o.camera.apply(cfg);
  sim::RecordOptions ro;
  ro.frames = !o.no_frames;
  ro.max_duration_s = o.max_seconds;
  Progress progress("recording " + world->name + "/" + r.name, 1000);
  auto sum = sim::record_route(*world, r, cfg, ro, o.out, [&](double f) { progress.update(static_cast<std::uint64_t>(f * 1000)); });
  progress.done();
  if (!sum) return report(sum.error());
  std::printf("%s: %s/%s, %.1f m in %.1f s simulated (%.1fx real time), %.2f M events (%.2f Mev/s), %llu frames%s\n",
              o.out.c_str(), world->name.c_str(), r.name.c_str(), sum->distance_m, sum->duration_s,
              sum->duration_s / std::max(1e-9, sum->wall_s), 1e-6 * static_cast<double>(sum->events),
              1e-6 * static_cast<double>(sum->events) / std::max(1e-9, sum->duration_s),
              static_cast<unsigned long long>(sum->frames), sum->completed ? "" : " (route not finished)");
  if (sum->collided) return report(Error{ErrorCode::state, "the robot collided; the dataset up to the collision is in " + o.out});
  if (!sum->completed) return report(Error{ErrorCode::state, "the route was not finished within the time limit"});
  return 0;
}

// ---------------------------------------------------------------------------------------------
// bench sim

// CPU time of the process (all threads): on a shared machine it says what the wall clock would
// say on an idle one, for one thread.
double cpu_seconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct BenchSimOptions {
  std::vector<std::string> worlds{"smoke", "indoor-1"};
  std::vector<int> threads{1, 2};
  std::vector<double> flows{sim::SimConfig{}.max_flow_px};
  double seconds = 60.0;
  std::uint64_t seed = 1;
  CameraOptions camera;
};

int run_bench_sim(const BenchSimOptions& o) {
  std::printf("%-10s %7s %7s %7s %7s %8s %8s %7s %9s %9s %8s %7s %9s\n", "world", "threads", "flow px", "sim s", "wall s",
              "speed", "cpu s", "sim/cpu", "Mev/s", "render Hz", "frames/s", "gray/s", "window ms");
  for (const auto& name : o.worlds)
  for (const double flow : o.flows)
  for (const int threads : o.threads) {
    auto world = load_named_world(name);
    if (!world) return report(world.error());
    if (world->routes.empty()) return report(Error{ErrorCode::invalid_argument, name + ": no routes"});
    const sim::Route& route = world->routes.front();
    sim::SimConfig cfg;
    cfg.seed = o.seed;
    cfg.threads = threads;
    o.camera.apply(cfg);
    cfg.max_flow_px = flow;
    const auto wall0 = std::chrono::steady_clock::now();
    const double cpu0 = cpu_seconds();
    auto made = sim::Simulator::make(*world, cfg, route.start);
    if (!made) return report(made.error());
    sim::Simulator& s = **made;
    auto binning = Binning::make(cfg.sensor, 4);
    auto framer = CountWindowFramer::make(*binning, 100'000, 1'000);
    if (!binning || !framer) return report(Error{ErrorCode::invalid_argument, "framer set-up failed"});
    sim::ScriptedOperator op(route);
    const TimeUs end_us = from_seconds(o.seconds);
    std::uint64_t frames = 0, gray = 0, events = 0;
    while (s.now_us() < end_us && !op.done() && !s.collided()) {
      s.command(op.update(s.truth()));
      s.advance_to(s.now_us() + 20'000);
      auto& ev = s.pending_events();
      std::span<const Event> rest(ev);
      while (!rest.empty()) {
        const std::size_t used = framer->push(rest);
        rest = rest.subspan(used);
        if (framer->frame_ready()) ++frames;
      }
      events += ev.size();
      ev.clear();
      gray += s.pending_gray().size();
      s.pending_gray().clear();
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    const double cpu = cpu_seconds() - cpu0;
    const double sim_s = to_seconds(s.now_us());
    const double mevs = 1e-6 * static_cast<double>(events) / sim_s;
    std::printf("%-10s %7d %7.2f %7.1f %7.2f %7.2fx %8.2f %6.2fx %9.2f %9.0f %8.0f %7.1f %9.1f\n", world->name.c_str(), threads,
                flow, sim_s, wall, sim_s / wall, cpu, sim_s / cpu, mevs, static_cast<double>(s.stats().renders) / sim_s,
                static_cast<double>(frames) / sim_s, static_cast<double>(gray) / sim_s,
                mevs > 0 ? 100'000.0 / (mevs * 1e6) * 1e3 : 0.0);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

void register_sim(CLI::App& app, Registry& registry) {
  auto* sim = app.add_subcommand("sim", "Simulator: look at worlds, record datasets, teach and repeat, run the evaluation suite");
  sim->require_subcommand(1);

  auto ro = std::make_shared<RenderOptions>();
  auto* render = sim->add_subcommand("render", "Render a world from a pose (grayscale view, plus the event frame of a small motion)");
  render->add_option("--world", ro->world, "World file or shipped world name (smoke, indoor-1, ...)")->required();
  render->add_option("--pose", ro->pose, "Camera pose X,Y,YAW_DEG in the world (metres, degrees)")->required();
  render->add_option("--out", ro->out, "Output PNG; the event frame goes beside it as <name>_events.png")->required();
  render->add_option("--v", ro->v_mps, "Forward speed of the small motion, m/s")->capture_default_str();
  render->add_option("--w", ro->w_radps, "Turn rate of the small motion, rad/s")->capture_default_str();
  render->add_option("--events", ro->n_events, "Events in the event frame (the paper's N)")->capture_default_str();
  render->add_option("--seed", ro->seed, "Seed")->capture_default_str();
  ro->camera.add(render);
  render->callback([ro, &registry] { registry.action = [ro] { return run_render(*ro); }; });

  auto rc = std::make_shared<RecordCliOptions>();
  auto* record = sim->add_subcommand("record", "Drive a route with the scripted operator and write a dataset");
  record->add_option("--world", rc->world, "World file or shipped world name")->required();
  record->add_option("--route", rc->route, "Route name (default: the world's first route)");
  record->add_option("--out", rc->out, "Output directory")->required();
  record->add_option("--seed", rc->seed, "Seed (same seed, same bytes)")->capture_default_str();
  record->add_option("--speed", rc->speed, "Override the route's speed, m/s");
  record->add_option("--max-seconds", rc->max_seconds, "Stop after this much simulated time (0: automatic)")->capture_default_str();
  record->add_option("--error-scale", rc->error_scale, "Scale of the run-to-run odometry errors (0: repeatable)")->capture_default_str();
  record->add_flag("--no-frames", rc->no_frames, "Do not write the conventional camera's frames");
  record->add_flag("--no-events", rc->no_events, "Do not simulate the event camera");
  rc->camera.add(record);
  record->callback([rc, &registry] { registry.action = [rc] { return run_record(*rc); }; });

  register_sim_runs(*sim, registry);
}

void register_bench_sim(CLI::App& bench, Registry& registry) {
  auto bo = std::make_shared<BenchSimOptions>();
  auto* cmd = bench.add_subcommand("sim", "Simulator speed: simulated seconds per wall second (events, framing, gray frames on)");
  cmd->add_option("--world", bo->worlds, "Worlds to run (default: smoke indoor-1)");
  cmd->add_option("--seconds", bo->seconds, "Simulated seconds per world at most")->capture_default_str();
  cmd->add_option("--threads", bo->threads, "Thread counts to compare (1 and/or 2; default: 1 2)");
  cmd->add_option("--seed", bo->seed, "Seed")->capture_default_str();
  cmd->add_option("--max-flow-px", bo->flows, "Adaptive-step bounds to compare, render pixels per render (default: the simulator's)")
      ->check(CLI::Range(0.05, 8.0));
  bo->camera.add(cmd, false);
  cmd->callback([bo, &registry] { registry.action = [bo] { return run_bench_sim(*bo); }; });
}

}  // namespace evtr::cli
