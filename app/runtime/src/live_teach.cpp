// The live teach driver: three threads around one TeachPipeline (docs/runtime.md).
//   source:  steps the devices (lockstep with the control loop), runs the teach pipeline; each
//            node goes into `nodes` (MustKeepQueue: when the writer falls behind, the source
//            waits, and the devices' clock with it; a node is never dropped).
//   writer:  stores the nodes (MapWriter, and the time-window frame for the baselines).
//   control: the caller's thread, at control_rate_hz of the devices' time: operator commands, the
//            drive (the scripted operator, teleop, or nothing for a recording), the safety rules,
//            the base, the odometry log, the snapshot.
#include "evtr/app/live_teach.hpp"

#include <chrono>
#include <cmath>
#include <deque>
#include <iterator>
#include <mutex>
#include <numbers>
#include <thread>

#include <fmt/format.h>

#include "evtr/app/teach_pipeline.hpp"
#include "evtr/common/log.hpp"
#include "evtr/control/velocity_limits.hpp"
#include "evtr/frames/png.hpp"
#include "evtr/hw/sim/operator.hpp"
#include "lockstep.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

struct LiveTeach::Impl {
  Impl(std::unique_ptr<Devices> d, std::optional<SimTeachContext> s, const Config& c, const LiveTeachOptions& o, const Clock& k,
       fs::path out, MapWriter w, TeachPipeline p, std::shared_ptr<MustKeepQueue<TaughtNode>> q,
       std::shared_ptr<std::atomic<std::int64_t>> b)
      : dev(std::move(d)), sim(std::move(s)), config(c), options(o), clock(k), dir(std::move(out)), writer(std::move(w)),
        pipeline(std::move(p)), nodes(std::move(q)), blocked_us(std::move(b)), commands("commands", 256), lockstep(*dev, clock) {}

  void source_loop();
  void writer_loop();
  void warn(TimeUs t_us, std::string message);
  void handle(const RuntimeCommand& c, TimeUs t_us);

  std::unique_ptr<Devices> dev;
  std::optional<SimTeachContext> sim;
  Config config;
  LiveTeachOptions options;
  const Clock& clock;
  fs::path dir;
  MapWriter writer;          // writer thread (and the control loop after it joined)
  TeachPipeline pipeline;    // source thread
  std::shared_ptr<MustKeepQueue<TaughtNode>> nodes;  // the pipeline's sink pushes, the writer pops
  std::shared_ptr<std::atomic<std::int64_t>> blocked_us;  // the source's waits on a full `nodes`
  DropRing<RuntimeCommand> commands;
  detail::Lockstep lockstep;

  std::mutex mutex;  // guards failure, log, mission
  std::optional<Error> failure;
  std::deque<LogLine> log;
  Mission mission;
  std::string ended_by;

  std::atomic<bool> cancel{false};
  std::atomic<std::uint64_t> events{0}, frames{0}, stored{0};
  std::shared_ptr<const BinaryFrame> newest_frame;  // the newest stored node's (under mutex)
  TimeUs newest_frame_us = 0;
  std::atomic<TimeUs> last_camera_us{0};

  // Control loop only.
  VelocityCommand sent{};
  TimeUs teleop_at_us = -1;
  VelocityCommand teleop{};
  bool stop_requested = false;
  detail::Rate event_rate, frame_rate;
  std::uint64_t seq = 0;
};

LiveTeach::LiveTeach(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Result<TeachDevices> teach_devices(const DeviceSpec& spec, const sim::World* world, const TeachDeviceOptions& o) {
  TeachDevices out;
  if (spec.kind == DeviceSpec::Kind::sim) {
    if (o.realtime) return fail(ErrorCode::invalid_argument, "--realtime: only for --source file: (the simulator always runs in real time)");
    if (world == nullptr) return fail(ErrorCode::invalid_argument, "--source sim:" + spec.world + ": no world loaded for it");
    const sim::Route* route = spec.route.empty() ? (world->routes.empty() ? nullptr : &world->routes.front()) : world->find_route(spec.route);
    if (route == nullptr)
      return fail(ErrorCode::not_found, spec.route.empty() ? world->name + ": the world has no routes"
                                                           : world->name + ": no route named '" + spec.route + "'");
    sim::SimConfig sc;
    sc.seed = o.seed;
    sc.events = true;
    sc.gray = false;  // the live teach stores event frames (and time/); `evtr sim teach` also stores the conventional camera's
    out.sim = SimTeachContext{*world, with_speed(*route, o.speed_mps), sc};
    auto dev = make_sim_devices(spec, out.sim->world, sc, out.sim->route.start);
    if (!dev) return std::unexpected(dev.error());
    out.devices = std::move(*dev);
    return out;
  }
  if (spec.kind == DeviceSpec::Kind::evk4) {  // the robot: driven by teleop or by its RC transmitter
    if (o.realtime) return fail(ErrorCode::invalid_argument, "--realtime: only for --source file: (the robot runs in real time)");
    if (o.clock == nullptr) return fail(ErrorCode::invalid_argument, "--source evk4: the robot's devices need the runtime's clock");
    auto dev = make_robot_devices(spec, *o.clock);
    if (!dev) return std::unexpected(dev.error());
    out.devices = std::move(*dev);
    return out;
  }
  if (o.teleop) return fail(ErrorCode::invalid_argument, "--drive teleop: a recording is not driven");
  auto files = find_recording(spec.dir);
  if (!files) return std::unexpected(files.error());
  const auto abs = [](const fs::path& p) { return p.empty() ? std::string() : fs::absolute(p).lexically_normal().string(); };
  out.files = {abs(files->events), abs(files->odometry), abs(files->groundtruth)};
  auto dev = make_file_devices(*files, {o.realtime, o.open});
  if (!dev) return std::unexpected(dev.error());
  out.devices = std::move(*dev);
  return out;
}

LiveTeach::~LiveTeach() = default;
Devices& LiveTeach::devices() noexcept { return *impl_->dev; }

Result<std::unique_ptr<LiveTeach>> LiveTeach::make(std::unique_ptr<Devices> dev, std::optional<SimTeachContext> sim,
                                                   const Config& config, const LiveTeachOptions& o, const Clock& clock,
                                                   const fs::path& dir) {
  if (dev == nullptr) return fail(ErrorCode::invalid_argument, "live teach: no devices");
  if (!(o.control_rate_hz >= 1.0 && o.control_rate_hz <= 1000.0))
    return fail(ErrorCode::invalid_argument, "--control-rate: must be 1..1000 Hz");
  if (!(o.teleop_timeout_s > 0.0)) return fail(ErrorCode::invalid_argument, "teleop_timeout_s: must be > 0");
  if (!(o.camera_stall_s > 0.0)) return fail(ErrorCode::invalid_argument, "camera_stall_s: must be > 0");
  if (!(o.max_duration_s >= 0.0)) return fail(ErrorCode::invalid_argument, "--max-seconds: must be >= 0");
  if (o.node_queue < 1) return fail(ErrorCode::invalid_argument, "node_queue: must be >= 1");
  if (o.teleop && !dev->driven())
    return fail(ErrorCode::invalid_argument, "--drive teleop: a recording is not driven (its robot was driven when it was recorded)");
  if (auto ok = validate(config, "config"); !ok) return std::unexpected(ok.error());
  auto binning = Binning::make(dev->sensor(), config.frames.binning);
  if (!binning) return std::unexpected(binning.error());
  Config teach_config = config;
  if (sim) teach_config.frames.window = WindowKind::count;  // a simulated map serves every method: count frames, time/ beside
  MapParameters p = teach_config.map_parameters(dev->sensor(), binning->frame());
  if (sim) p.fov_rad = sim->config.camera.hfov_deg * std::numbers::pi / 180.0;  // the simulated lens

  MapWriterOptions wo;
  wo.overwrite = o.overwrite;
  wo.sync = o.sync;
  wo.config_yaml = dump_config(config);
  auto writer = MapWriter::create(dir, p, wo);
  if (!writer) return std::unexpected(writer.error());
  if (auto ok = save_camera_settings(dir, dev->camera_settings()); !ok) return std::unexpected(ok.error());
  if (sim) {
    std::error_code ec;
    fs::create_directories(dir / "time", ec);
    if (ec) return fail(ErrorCode::io, (dir / "time").string() + ": cannot create directory: " + ec.message());
    if (auto ok = detail::write_text_atomic(dir / "world.yaml", sim->world.source); !ok) return std::unexpected(ok.error());
    if (auto ok = detail::write_text_atomic(dir / "sim.yaml", teach_sim_yaml(sim->world, sim->route, sim->config, false,
                                                                            o.control_rate_hz));
        !ok)
      return std::unexpected(ok.error());
  }
  auto nodes = std::make_shared<MustKeepQueue<TaughtNode>>("nodes", o.node_queue);
  auto blocked = std::make_shared<std::atomic<std::int64_t>>(0);
  auto pipeline = TeachPipeline::make(p, *binning, {.time_frames = sim.has_value()}, [nodes, blocked](TaughtNode&& n) -> Result<void> {
    const std::uint32_t id = n.node.id;
    const auto t0 = std::chrono::steady_clock::now();
    if (!nodes->push(std::move(n)))
      return fail(ErrorCode::state, "teach: the map writer stopped; node " + std::to_string(id) + " could not be stored");
    blocked->fetch_add(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count());
    return {};
  });
  if (!pipeline) return std::unexpected(pipeline.error());
  auto impl = std::make_unique<Impl>(std::move(dev), std::move(sim), config, o, clock, dir, std::move(*writer), std::move(*pipeline),
                                     std::move(nodes), std::move(blocked));
  return std::unique_ptr<LiveTeach>(new LiveTeach(std::move(impl)));
}

void LiveTeach::post(RuntimeCommand command) {
  if (!impl_->commands.push(std::move(command))) logger("runtime")->warn("command queue full: {} dropped", command_name(command));
}

void LiveTeach::Impl::warn(TimeUs t_us, std::string message) {
  logger("runtime")->warn("{}", message);
  std::lock_guard lock(mutex);
  if (log.size() >= 64) log.pop_front();
  log.push_back({t_us, "warn", std::move(message)});
}

void LiveTeach::Impl::source_loop() {
  const auto sink = [&](std::span<const Event> ev, const OdometrySpan& odometry) {
    events.fetch_add(ev.size(), std::memory_order_relaxed);
    last_camera_us.store(odometry.after.t_us, std::memory_order_relaxed);
    {
      std::lock_guard lock(mutex);
      if (failure) return;
    }
    auto ok = pipeline.push(ev, odometry);
    frames.store(pipeline.frames(), std::memory_order_relaxed);
    if (!ok) {
      std::lock_guard lock(mutex);
      failure = ok.error();
    }
  };
  lockstep.source_loop(sink, cancel, [&](Error e) {
    std::lock_guard lock(mutex);
    failure = std::move(e);
  });
}

void LiveTeach::Impl::writer_loop() {
  // Until the queue is closed and drained: every node the pipeline made is stored.
  while (true) {
    auto n = nodes->pop(std::chrono::milliseconds(50));
    if (!n) {
      if (nodes->drained()) break;
      continue;
    }
    Result<void> ok = writer.append(n->node, n->frame.view());
    if (ok && n->time_frame) ok = write_frame_png(n->time_frame->view(), dir / "time" / fmt::format("{:06d}.png", n->node.id));
    if (!ok) {
      std::lock_guard lock(mutex);
      failure = ok.error();
      nodes->close();  // the source's next push fails loudly
      break;
    }
    {
      std::lock_guard lock(mutex);
      newest_frame = std::make_shared<const BinaryFrame>(std::move(n->frame));
      newest_frame_us = n->node.t_us;
    }
    stored.fetch_add(1);
  }
}

void LiveTeach::Impl::handle(const RuntimeCommand& c, TimeUs t_us) {
  const MissionState s = mission.state();
  if (!command_allowed(c, s)) {
    warn(t_us, fmt::format("{} refused: not allowed while {}", command_name(c), to_string(s)));
    return;
  }
  if (const auto* t = std::get_if<TeleopCommand>(&c)) {
    if (!options.teleop) {
      warn(t_us, dev->driven() ? "teleop refused: the scripted operator drives this teach (use --drive teleop)"
                               : "teleop refused: a recording is not driven");
      return;
    }
    teleop = {t->v_mps, t->w_radps};
    teleop_at_us = t_us;
    return;
  }
  if (std::holds_alternative<SetParamCommand>(c)) {
    warn(t_us, "set_param refused: a teach has no live settings");
    return;
  }
  if (std::holds_alternative<TeachStopCommand>(c) || std::holds_alternative<AbortCommand>(c)) {
    stop_requested = true;  // an aborted teach keeps its map as far as it got: nothing is lost
    ended_by = command_name(c);
    return;
  }
  const MissionEvent e = std::holds_alternative<EStopCommand>(c) ? MissionEvent::estop : MissionEvent::reset;
  std::lock_guard lock(mutex);
  (void)mission.handle(e);
  if (e == MissionEvent::estop) teleop_at_us = -1;
  if (e == MissionEvent::reset) {  // out of the e-stop: the teach ended there
    stop_requested = true;
    ended_by = "reset after an e-stop";
  }
}

Result<LiveTeachSummary> LiveTeach::run(const RunProgress& progress) {
  Impl& m = *impl_;
  const auto wall0 = std::chrono::steady_clock::now();
  const TimeUs period_us = std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(1e6 / m.options.control_rate_hz)));
  const double dt_s = to_seconds(period_us);
  std::optional<detail::CsvStream> odom_log, truth_log;  // the simulator's maps get their pose logs
  const bool simulated = m.sim.has_value();
  if (simulated) {
    auto o = detail::CsvStream::open(m.dir / "odometry.csv", "t_us,x_m,y_m,yaw_rad,v_mps,w_radps\n");
    if (!o) return std::unexpected(o.error());
    auto g = detail::CsvStream::open(m.dir / "groundtruth.csv", "t_us,x_m,y_m,yaw_rad\n");
    if (!g) return std::unexpected(g.error());
    odom_log.emplace(std::move(*o));
    truth_log.emplace(std::move(*g));
  }
  std::optional<sim::ScriptedOperator> op;
  double budget_s = m.options.max_duration_s;
  if (simulated && !m.options.teleop) {
    op.emplace(m.sim->route);
    const sim::Route& route = m.sim->route;
    double turns = 0.0;
    for (const auto& st : route.steps) turns += st.is_turn ? std::fabs(st.turn_rad) : std::numbers::pi / 2;
    if (budget_s == 0.0) budget_s = 3.0 * (route.length_m() / std::max(0.05, route.speed_mps) + turns / route.turn_radps) + 60.0;
  }
  (void)m.mission.handle(MissionEvent::start_teach);
  m.lockstep.start();
  const TimeUs t0 = m.lockstep.dev0_us();
  m.last_camera_us.store(t0);
  std::jthread source([&] { m.source_loop(); });
  std::jthread writer([&] { m.writer_loop(); });
  struct Stop {  // the threads end whichever way the loop is left
    Impl& m;
    ~Stop() {
      m.cancel.store(true);
      m.nodes->close();
    }
  } stop{m};

  const VelocityLimits& limits = m.config.control.limits;
  double next_report = 0.0;
  bool fault = false, timed_out = false;
  OdometrySample last{};
  for (TimeUs t = t0;; t += period_us) {
    const bool out_of_data = !m.lockstep.wait_for_tick(t);
    auto read = m.dev->base().odometry();
    if (read) last = *read;
    const std::optional<GroundTruth> truth = m.dev->truth();
    {
      std::lock_guard lock(m.mutex);
      if (m.failure) return std::unexpected(*m.failure);
    }
    std::string problem;
    if (!m.dev->base().link_ok() || !read) problem = "base: link lost";
    else if (to_seconds(t - m.last_camera_us.load()) > m.options.camera_stall_s)
      problem = fmt::format("camera: no data for {:.1f} s", to_seconds(t - m.last_camera_us.load()));
    else if (truth && truth->collided) problem = fmt::format("the robot hit something at t = {:.2f} s", to_seconds(truth->collision_us));
    if (!problem.empty() && m.mission.state() != MissionState::fault) {
      std::lock_guard lock(m.mutex);
      (void)m.mission.handle(MissionEvent::fault);
      m.ended_by = "fault: " + problem;
      fault = true;
    }
    while (auto c = m.commands.pop(std::chrono::microseconds(0))) m.handle(*c, t);
    if (m.options.interrupt != nullptr && m.options.interrupt->load() && m.ended_by.empty()) {
      m.stop_requested = true;
      m.ended_by = "interrupted";
    }
    if (out_of_data && m.ended_by.empty()) m.ended_by = "the recording ended";
    if (op && op->done() && m.ended_by.empty()) m.ended_by = "the route is driven";
    if (budget_s > 0.0 && to_seconds(t - t0) > budget_s && m.ended_by.empty()) {
      m.ended_by = fmt::format("the time budget of {:.0f} s ran out", budget_s);
      timed_out = op.has_value();
    }
    const bool ended = !m.ended_by.empty();
    if (simulated && truth) {
      fmt::format_to(std::back_inserter(odom_log->buffer()), "{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", last.t_us,
                     last.T_odom_base.x_m, last.T_odom_base.y_m, last.T_odom_base.yaw_rad, last.v_mps, last.w_radps);
      fmt::format_to(std::back_inserter(truth_log->buffer()), "{},{:.6f},{:.6f},{:.6f}\n", t, truth->T_world_base.x_m,
                     truth->T_world_base.y_m, truth->T_world_base.yaw_rad);
      odom_log->row_done();
      truth_log->row_done();
    }
    VelocityCommand cmd{};
    if (op) cmd = op->update(truth ? truth->T_world_base : last.T_odom_base);
    if (m.teleop_at_us >= 0 && t - m.teleop_at_us > from_seconds(m.options.teleop_timeout_s)) m.teleop_at_us = -1;
    if (m.options.teleop && m.teleop_at_us >= 0) cmd = m.teleop;
    cmd = clamp_command(cmd, m.sent, dt_s, limits);
    const bool halt = m.mission.state() != MissionState::teaching || ended;
    if (halt) cmd = {};  // e-stop and fault: at once, no ramp (the base brakes as it can)
    if (m.dev->driven()) (void)(halt ? m.dev->base().stop() : m.dev->base().command(cmd));
    m.sent = cmd;
    m.lockstep.release(t + period_us);

    auto snap = std::make_shared<RuntimeSnapshot>();
    snap->seq = ++m.seq;
    snap->t_us = t;
    {
      std::lock_guard lock(m.mutex);
      snap->state = m.mission.state();
      snap->log.assign(m.log.begin(), m.log.end());
      snap->frame = m.newest_frame;
      snap->frame_us = m.newest_frame_us;
    }
    snap->reason = m.ended_by;
    snap->allowed = allowed_commands(snap->state);
    snap->odometry = last;
    if (truth) snap->truth = truth->T_world_base;
    snap->nodes = m.stored.load();
    snap->command = m.sent;
    snap->event_rate_hz = m.event_rate.update(m.events.load(), t);
    snap->frame_rate_hz = m.frame_rate.update(m.frames.load(), t);
    snap->realtime_factor = m.lockstep.realtime_factor(t);
    snap->queues = {m.nodes->stats(), m.commands.stats()};
    snap->camera = m.dev->camera_status();
    snap->base = m.dev->base_status();
    snap->teleop_active = m.teleop_at_us >= 0;
    board_.publish(snap);
    if (m.options.on_snapshot) m.options.on_snapshot(*snap);
    if (progress && op) {
      const double frac = static_cast<double>(op->steps_done()) / static_cast<double>(std::max<std::size_t>(1, m.sim->route.steps.size()));
      if (frac >= next_report) {
        progress(frac);
        next_report = frac + 0.01;
      }
    }
    if (ended) break;
  }
  // The source stops; every node it made is still stored (the queue is drained, then closed).
  m.cancel.store(true);
  source.join();
  m.nodes->close();
  writer.join();
  {
    std::lock_guard lock(m.mutex);
    if (m.failure) return std::unexpected(*m.failure);
  }
  if (timed_out)
    return fail(ErrorCode::state, fmt::format("teach: the route was not finished within {:.0f} s", budget_s));
  if (m.writer.nodes() < 2)
    return fail(ErrorCode::state, fmt::format("teach: fewer than two map nodes were stored ({}; {})", m.writer.nodes(), m.ended_by));
  MapFiles files = m.options.files;
  if (simulated) {
    if (auto ok = odom_log->close(); !ok) return std::unexpected(ok.error());
    if (auto ok = truth_log->close(); !ok) return std::unexpected(ok.error());
    files = {"", "odometry.csv", "groundtruth.csv"};
  }
  m.writer.set_files(files);
  if (auto ok = m.writer.finish(); !ok) return std::unexpected(ok.error());
  auto built = read_map_nodes(m.dir);
  if (!built) return std::unexpected(built.error());
  LiveTeachSummary sum;
  sum.nodes = static_cast<std::uint32_t>(built->nodes.size());
  sum.turning_nodes = static_cast<std::uint32_t>(built->turning_nodes());
  sum.length_m = built->length_m();
  sum.duration_s = to_seconds(m.dev->now_us() - t0);
  sum.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  sum.events = m.events.load();
  sum.frames = m.frames.load();
  sum.ended_by = m.ended_by;
  sum.fault = fault;
  sum.node_queue = m.nodes->stats();
  sum.source_blocked_s = static_cast<double>(m.blocked_us->load()) * 1e-6;
  if (progress) progress(1.0);
  return sum;
}

}  // namespace evtr::app
