// The live driver: three threads over one RepeatPipeline (docs/runtime.md).
//   source:  steps the devices (the simulator, a recording) to the clock, frames their events,
//            puts each frame in `frames_` (NewestSlot: the matcher only ever wants the newest).
//   matcher: takes the newest frame; localises with it or matches it against the window, then
//            applies the match at the odometry pose and time of its completion.
//   control: the caller's thread, at control_rate_hz: operator commands, the observer, the
//            pipeline's command, the safety rules, the base, the snapshot.
// pipe_mutex_ guards the pipeline, the observer, the result and the latest match; the matcher's
// compute runs outside it, so the control loop never waits for a match.
#include "evtr/app/live_repeat.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>

#include <fmt/format.h>

#include "evtr/app/framing.hpp"
#include "evtr/app/histogram.hpp"
#include "evtr/app/observer.hpp"
#include "evtr/app/repeat_pipeline.hpp"
#include "evtr/app/run_recorder.hpp"
#include "evtr/common/log.hpp"
#include "evtr/control/velocity_limits.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/metrics/summary.hpp"
#include "lockstep.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace {

// A frame on its way from the source thread to the matcher.
struct FramePacket {
  BinaryFrame frame;
  TimeUs t_us = 0;         // frame time (devices' time)
  Pose2 pose;              // odometry at that time
  TimeUs made_clock_us = 0;  // the clock when its last event was framed
};

// The most recent match latencies, for the snapshot's p50 / p99.
class LatencyWindow {
 public:
  void add(double us) {
    if (v_.size() == kSize) v_.pop_front();
    v_.push_back(us);
  }
  double percentile(double p) const {
    std::vector<double> c(v_.begin(), v_.end());
    return percentile_nearest_rank(c, p);
  }

 private:
  static constexpr std::size_t kSize = 512;
  std::deque<double> v_;
};

}  // namespace

Result<void> check(const LiveRepeatOptions& o) {
  if (auto ok = check_repeat_options(o.run); !ok) return ok;
  if (!(o.control_rate_hz >= 1.0 && o.control_rate_hz <= 1000.0))
    return fail(ErrorCode::invalid_argument, "--control-rate: must be 1..1000 Hz");
  if (!(o.teleop_timeout_s > 0.0)) return fail(ErrorCode::invalid_argument, "teleop_timeout_s: must be > 0");
  if (!(o.camera_stall_s > 0.0)) return fail(ErrorCode::invalid_argument, "camera_stall_s: must be > 0");
  if (!(o.match_slow_s > 0.0 && o.match_stop_s >= o.match_slow_s))
    return fail(ErrorCode::invalid_argument, "match_stop_s: must be >= match_slow_s > 0");
  return {};
}

struct LiveRepeat::Impl {
  Impl(const SimMap& m, const Config& c, const LiveRepeatOptions& o, const Clock& k, RepeatPipeline p, RepeatObserver obs,
       RunRecorder r, std::unique_ptr<Devices> d, std::optional<MapFramer> f)
      : map(m), config(c), options(o), clock(k), pipe(std::move(p)), observer(std::move(obs)), recorder(std::move(r)), dev(std::move(d)),
        framer(std::move(f)),
        frames("frames", FramePacket{BinaryFrame{m.map.parameters.frame.width, m.map.parameters.frame.height,
                                                 std::vector<std::uint8_t>(static_cast<std::size_t>(m.map.parameters.frame.width) *
                                                                           static_cast<std::size_t>(m.map.parameters.frame.height))},
                                     0, {}}),
        commands("commands", 256) {}

  void source_loop();
  void matcher_loop();
  void handle(const RuntimeCommand& c, TimeUs t_us, const Pose2& pose);
  void warn(TimeUs t_us, std::string message);
  std::shared_ptr<const RuntimeSnapshot> make_snapshot(TimeUs t_us, const OdometrySample& o, const std::optional<GroundTruth>& truth);

  const SimMap& map;
  Config config;  // control loop: the settings in force (set_param changes them)
  const bool subpixel_offsets = config.match.subpixel;  // corrections.csv's offsets (fixed at start)
  LiveRepeatOptions options;
  const Clock& clock;

  std::mutex pipe_mutex;  // guards pipe, observer, recorder, res, latest, latencies, correction_row, log, failure
  RepeatPipeline pipe;
  RepeatObserver observer;
  RunRecorder recorder;  // the run's rows and statistics, streamed into the run directory
  SimRepeatResult res;
  std::optional<MatchSnapshot> latest;
  std::shared_ptr<const BinaryFrame> latest_frame;  // the frame of `latest`
  LatencyWindow latencies;
  CorrectionRow correction_row;  // reused: its candidates keep their capacity
  std::int64_t corrections = 0;
  std::deque<LogLine> log;
  std::optional<Error> failure;

  std::unique_ptr<Devices> dev;        // stepped by the source thread only
  std::optional<MapFramer> framer;     // source thread only (none for odometry only)
  NewestSlot<FramePacket> frames;
  DropRing<RuntimeCommand> commands;
  std::atomic<bool> cancel{false};
  std::atomic<std::uint64_t> events{0}, frames_made{0};
  std::atomic<TimeUs> last_match_us{0};
  std::atomic<TimeUs> last_camera_us{0};  // devices' time of the camera's last delivery
  LatencyHistogram frame_to_correction;   // clock: a frame's last event -> its correction applied (under pipe_mutex)
  LatencyHistogram correction_to_command; // devices' time: a correction -> the control tick that used it (control loop)
  std::atomic<TimeUs> last_correction_us{-1};
  detail::Lockstep lockstep{*dev, clock};  // the devices' time between the source and the control loop

  // Control loop only.
  VelocityCommand sent{};
  TimeUs teleop_at_us = -1;
  VelocityCommand teleop{};
  double match_age_s = 0.0;   // what the match rule saw this tick
  std::string safety;         // what the safety rules did to this tick's command
  bool match_stopped = false; // the match rule holds the robot (warned once per stop)
  std::string fault;          // the latched fault's reason (a reset out of it ends the run as a fault)
  std::string held;           // why the base said it does not follow commands (empty: it does)
  detail::Rate event_rate, frame_rate, correction_rate;
  std::uint64_t seq = 0;
  TimeUs sim0_us = 0;  // the devices' time at the start
  double wall_s = 0.0;  // of run(), once it returned
};

LiveRepeat::LiveRepeat(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

LiveRepeat::~LiveRepeat() = default;

Devices& LiveRepeat::devices() noexcept { return *impl_->dev; }

Result<std::unique_ptr<Devices>> repeat_devices(const DeviceSpec& spec, const SimMap& map, const LiveRepeatOptions& options,
                                                bool realtime, const OpenOptions& open, const Clock* clock) {
  if (spec.kind == DeviceSpec::Kind::evk4) {
    if (realtime) return fail(ErrorCode::invalid_argument, "--realtime: only for --source file: (the robot runs in real time)");
    if (clock == nullptr) return fail(ErrorCode::invalid_argument, "--source evk4: the robot's devices need the runtime's clock");
    return make_robot_devices(spec, *clock);
  }
  if (spec.kind == DeviceSpec::Kind::file) {
    auto dev = make_file_devices(spec.dir, {realtime, open});
    if (!dev) return std::unexpected(dev.error());
    return std::move(*dev);
  }
  if (realtime) return fail(ErrorCode::invalid_argument, "--realtime: only for --source file: (the simulator always runs in real time)");
  if (!map.simulated())
    return fail(ErrorCode::invalid_argument, fmt::format("--source sim:{}: the map {} was not taught in the simulator (it has no "
                                                         "world.yaml): repeat it on the devices it was taught with",
                                                         spec.world, map.dir.string()));
  if (spec.world != map.world.name)
    return fail(ErrorCode::invalid_argument, fmt::format("--source sim:{}: the map {} was taught in world '{}'", spec.world,
                                                         map.dir.string(), map.world.name));
  if (!spec.route.empty() && spec.route != map.route)
    return fail(ErrorCode::invalid_argument, fmt::format("--source sim:{}:{}: the map {} was taught on route '{}'", spec.world,
                                                         spec.route, map.dir.string(), map.route));
  const sim::Route* route = map.world.find_route(map.route);
  if (route == nullptr) return fail(ErrorCode::format, "map: no route '" + map.route + "' in its world");
  return make_sim_devices(spec, map.world, repeat_sim_config(options.run), options.run.start.value_or(route->start));
}

Result<std::unique_ptr<SimDevices>> repeat_sim_devices(const SimMap& m, const LiveRepeatOptions& o) {
  const sim::Route* route = m.world.find_route(m.route);
  if (route == nullptr) return fail(ErrorCode::format, "map: no route '" + m.route + "' in its world");
  return SimDevices::make(m.world, repeat_sim_config(o.run), o.run.start.value_or(route->start));
}

Result<std::unique_ptr<LiveRepeat>> LiveRepeat::make(const SimMap& m, const Config& config, const LiveRepeatOptions& o,
                                                     const std::filesystem::path& out, const Clock& clock) {
  auto dev = repeat_sim_devices(m, o);
  if (!dev) return std::unexpected(dev.error());
  return make(m, config, o, out, clock, std::move(*dev));
}

Result<std::unique_ptr<LiveRepeat>> LiveRepeat::make(const SimMap& m, const Config& config, const LiveRepeatOptions& o,
                                                     const std::filesystem::path& out, const Clock& clock,
                                                     std::unique_ptr<Devices> dev) {
  if (auto ok = check(o); !ok) return std::unexpected(ok.error());
  if (uses_gray(o.run.method))
    return fail(ErrorCode::unsupported, fmt::format("--method {}: the live driver frames events only (the NCC baselines run in `evtr sim repeat`)",
                                                    method_name(o.run.method)));
  // A map taught on the robot or from a recording has no world and no route: only the devices.
  const sim::Route* route = m.simulated() ? m.world.find_route(m.route) : nullptr;
  if (m.simulated() && route == nullptr) return fail(ErrorCode::format, "map: no route '" + m.route + "' in its world");
  const double speed =
      o.run.speed_mps > 0.0 ? o.run.speed_mps : m.teach_speed_mps > 0.0 ? m.teach_speed_mps : config.control.speed_mps;
  const sim::SimConfig sc = repeat_sim_config(o.run);  // odometry only: no camera
  if (auto ok = check_repeat_options(o.run, m); !ok) return std::unexpected(ok.error());
  RepeatPipelineOptions po = pipeline_options(m, o.run, speed, sc);
  po.wait_on_refusal = !o.end_on_refusal;
  auto frames = load_method_frames(m.map, m.dir, o.run.method);
  if (!frames) return std::unexpected(frames.error());
  auto pipe = RepeatPipeline::make(m.map, *frames, config, po);
  if (!pipe) return std::unexpected(pipe.error());
  const double route_m = std::max(0.2, m.map.length_m());
  auto observer = RepeatObserver::make(m, o.run.off_route_m,
                                       route ? repeat_budget_s(o.run.max_duration_s, *route, route_m, speed, o.run.laps,
                                                               localise_budget_s(config.localise))
                                             : repeat_budget_s(o.run.max_duration_s, m.map, speed, o.run.laps,
                                                               localise_budget_s(config.localise)),
                                       o.run.laps);
  if (!observer) return std::unexpected(observer.error());
  if (dev == nullptr) return fail(ErrorCode::invalid_argument, "live repeat: no devices");
  // Without ground truth (the robot, a recording without groundtruth.csv) the run is judged by its
  // mission alone: no XTE, no collision or off-route checks (docs/runtime.md, "Ground truth").
  auto binning = Binning::make(dev->sensor(), m.map.parameters.binning);
  if (!binning) return std::unexpected(binning.error());
  if (binning->frame() != m.map.parameters.frame)
    return fail(ErrorCode::format, fmt::format("map: its {}x{} frames do not match the camera's {}x{} sensor at binning {}",
                                               m.map.parameters.frame.width, m.map.parameters.frame.height, dev->sensor().width,
                                               dev->sensor().height, m.map.parameters.binning));
  std::optional<MapFramer> framer;
  if (uses_events(o.run.method)) {
    auto made = MapFramer::make(m.map.parameters, *binning,
                                o.run.method == RepeatMethod::event_time ? FrameWindow::time : FrameWindow::count);
    if (!made) return std::unexpected(made.error());
    framer.emplace(std::move(*made));
  }
  // XTE needs both the teach's ground truth and the devices'.
  const bool with_truth = dev->truth().has_value() && !m.truth.empty();
  auto recorder = RunRecorder::make(out, with_truth ? std::span<const TrackSample>(m.truth) : std::span<const TrackSample>(), o.run.laps,
                                    m.map.length_m());
  if (!recorder) return std::unexpected(recorder.error());
  auto impl = std::make_unique<Impl>(m, config, o, clock, std::move(*pipe), std::move(*observer), std::move(*recorder),
                                     std::move(dev), std::move(framer));
  impl->res.method = method_name(o.run.method);
  impl->res.world = m.world.name;
  impl->res.route = m.route;
  impl->res.speed_mps = speed;
  impl->res.teach_speed_mps = m.teach_speed_mps;
  impl->res.seed = o.run.seed;
  impl->res.teach_truth = m.truth;
  auto taught_with = load_camera_settings(m.dir);
  if (!taught_with) return std::unexpected(taught_with.error());
  if (auto w = camera_settings_warning(*taught_with, impl->dev->camera_settings())) impl->warn(impl->dev->now_us(), *w);
  return std::unique_ptr<LiveRepeat>(new LiveRepeat(std::move(impl)));
}

LiveRunStats LiveRepeat::stats() const {
  Impl& m = *impl_;
  std::lock_guard lock(m.pipe_mutex);
  LiveRunStats s;
  s.events = m.events.load();
  s.frames = m.frames_made.load();
  s.frame_slot = m.frames.stats();
  s.command_ring = m.commands.stats();
  s.corrections = static_cast<std::uint64_t>(m.corrections);
  s.frame_to_correction_p50_us = m.frame_to_correction.percentile(50.0);
  s.frame_to_correction_p99_us = m.frame_to_correction.percentile(99.0);
  s.frame_to_correction_max_us = m.frame_to_correction.max();
  s.correction_to_command_p50_us = m.correction_to_command.percentile(50.0);
  s.correction_to_command_p99_us = m.correction_to_command.percentile(99.0);
  s.wall_s = m.wall_s;
  s.devices_s = to_seconds(m.dev->now_us() - m.sim0_us);
  return s;
}

void LiveRepeat::post(RuntimeCommand command) {
  if (!impl_->commands.push(std::move(command)))
    logger("runtime")->warn("command queue full: {} dropped", command_name(command));
}

void LiveRepeat::Impl::warn(TimeUs t_us, std::string message) {
  logger("runtime")->warn("{}", message);
  if (log.size() >= 64) log.pop_front();
  log.push_back({t_us, "warn", std::move(message)});
}

// Simulated time follows the clock. When the simulator cannot keep up, its time (the time every
// other part of the runtime uses) falls behind the clock: physics is never skipped, and the
// snapshot shows the real-time factor.
void LiveRepeat::Impl::source_loop() {
  FramePacket pkt = {BinaryFrame{map.map.parameters.frame.width, map.map.parameters.frame.height,
                                 std::vector<std::uint8_t>(static_cast<std::size_t>(map.map.parameters.frame.width) *
                                                           static_cast<std::size_t>(map.map.parameters.frame.height))},
                     0, {}};
  const auto sink = [&](std::span<const Event> ev, const OdometrySpan& odometry) {
    events.fetch_add(ev.size(), std::memory_order_relaxed);
    last_camera_us.store(odometry.after.t_us, std::memory_order_relaxed);
    while (framer && !ev.empty()) {
      ev = ev.subspan(framer->push(ev));
      if (!framer->frame_ready()) continue;
      pkt.t_us = framer->frame_time_us();
      if (!odometry.known) continue;  // no odometry for it (before a recording's log)
      const FrameView f = framer->frame();
      std::copy_n(f.data, pkt.frame.data.size(), pkt.frame.data.begin());
      pkt.pose = detail::interpolate(odometry.before, odometry.after, pkt.t_us);
      pkt.made_clock_us = clock.now_us();
      frames.put_swap(pkt);
      frames_made.fetch_add(1, std::memory_order_relaxed);
    }
  };
  lockstep.source_loop(sink, cancel, [&](Error e) {
    std::lock_guard lock(pipe_mutex);
    failure = std::move(e);
  });
}

void LiveRepeat::Impl::matcher_loop() {
  FramePacket pkt = {BinaryFrame{map.map.parameters.frame.width, map.map.parameters.frame.height,
                                 std::vector<std::uint8_t>(static_cast<std::size_t>(map.map.parameters.frame.width) *
                                                           static_cast<std::size_t>(map.map.parameters.frame.height))},
                     0, {}};
  std::vector<std::uint32_t> window;
  std::vector<CandidateMatch> matches;
  CorrelationCurves curves;
  while (!cancel.load(std::memory_order_relaxed)) {
    if (!frames.take_swap(pkt, std::chrono::milliseconds(20))) continue;
    const RepeatFrame frame{pkt.frame.view(), nullptr, pkt.t_us};
    {
      std::lock_guard lock(pipe_mutex);
      if (pipe.localising()) {
        const int scored = pipe.global_fix().frames;
        if (auto ok = pipe.localise(frame, pkt.pose); !ok) failure = ok.error();
        // The frame the operator compares with the hypotheses' stored frames.
        if (pipe.global_fix().frames != scored || pipe.repeating()) latest_frame = std::make_shared<const BinaryFrame>(pkt.frame);
        if (pipe.repeating()) {
          observer.on_localised();
          last_match_us.store(pkt.t_us);
        }
        continue;
      }
      if (!pipe.repeating()) continue;
      const auto w = pipe.window();
      window.assign(w.begin(), w.end());
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto ok = pipe.matcher().match(frame, window, matches, &curves);
    const double took_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    auto odom = dev->base().odometry();  // the odometry at completion
    const TimeUs t_c = dev->now_us();
    std::lock_guard lock(pipe_mutex);
    if (!ok) {
      failure = ok.error();
      continue;
    }
    ++res.matches;
    recorder.best(matches);  // the frame statistics of result.json
    latencies.add(took_us);
    recorder.latency(took_us);
    last_match_us.store(t_c);
    const AppliedMatch a = pipe.apply(window, matches, odom ? odom->T_odom_base : pkt.pose, t_c);
    if (!a.used) continue;
    // The curves belong to the nodes matched; a window that moved on meanwhile has none.
    const bool same_window = a.window == window;
    latest = MatchSnapshot{pkt.t_us, t_c, took_us, a.window, {a.matches.begin(), a.matches.end()},
                           same_window ? curves : CorrelationCurves{}, a.correction, pipe.localiser().along_path_weights()};
    latest_frame = std::make_shared<const BinaryFrame>(pkt.frame);
    if (!a.correction.applied) continue;
    ++corrections;
    frame_to_correction.add(static_cast<double>(clock.now_us() - pkt.made_clock_us));
    last_correction_us.store(t_c);
    CorrectionRow& row = correction_row;
    row.frame_us = pkt.t_us;
    row.t_us = t_c;
    row.latency_us = took_us;
    row.goal = a.goal;
    row.correction = a.correction;
    row.candidates.clear();
    for (std::size_t i = 0; i < a.window.size(); ++i)
      row.candidates.push_back({a.window[i], subpixel_offsets ? a.matches[i].offset_subpx : a.matches[i].offset_px * 1.0,
                                a.matches[i].score, a.matches[i].rho});
    recorder.correction(row);
  }
}

void LiveRepeat::Impl::handle(const RuntimeCommand& c, TimeUs t_us, const Pose2& pose) {
  const MissionState s = pipe.state();
  if (!command_allowed(c, s)) {
    warn(t_us, fmt::format("{} refused: not allowed while {}", command_name(c), to_string(s)));
    return;
  }
  if (const auto* p = std::get_if<SetParamCommand>(&c)) {
    if (!live_setting(p->key)) {
      warn(t_us, fmt::format("set_param {} refused: only repeat.* and control.* settings can change while running", p->key));
      return;
    }
    auto next = with_setting(config, p->key, p->value);
    if (next) {
      auto ok = pipe.set_config(*next);
      if (ok) config = std::move(*next);
      else next = std::unexpected(ok.error());
    }
    if (!next) warn(t_us, fmt::format("set_param {} refused: {}", p->key, next.error().message));
    return;
  }
  if (const auto* l = std::get_if<LocaliseAtCommand>(&c)) {
    if (auto ok = pipe.localise_at(l->node, pose, t_us); !ok) warn(t_us, ok.error().message);
    else observer.on_localised(), last_match_us.store(t_us);
    return;
  }
  if (const auto* t = std::get_if<TeleopCommand>(&c)) {
    teleop = {t->v_mps, t->w_radps};
    teleop_at_us = t_us;
    return;
  }
  const MissionEvent e = std::holds_alternative<PauseCommand>(c)    ? MissionEvent::pause
                         : std::holds_alternative<ResumeCommand>(c) ? MissionEvent::resume
                         : std::holds_alternative<AbortCommand>(c)  ? MissionEvent::abort
                         : std::holds_alternative<EStopCommand>(c)  ? MissionEvent::estop
                                                                    : MissionEvent::reset;
  if (e == MissionEvent::resume) {
    if (const std::string why = dev->base().hold(); !why.empty()) {
      warn(t_us, fmt::format("resume refused: {} (the robot does not take commands)", why));
      return;
    }
  }
  if (e == MissionEvent::reset)  // the base's latched errors too (the Scout's after its e-stop)
    if (auto ok = dev->base().reset(); !ok) warn(t_us, "reset: " + ok.error().message);
  if (auto ok = pipe.operate(e, pose, t_us); !ok) warn(t_us, ok.error().message);
  if (e == MissionEvent::estop || e == MissionEvent::abort) teleop_at_us = -1;
}

std::shared_ptr<const RuntimeSnapshot> LiveRepeat::Impl::make_snapshot(TimeUs t_us, const OdometrySample& o,
                                                                       const std::optional<GroundTruth>& truth) {
  auto s = std::make_shared<RuntimeSnapshot>();
  s->seq = ++seq;
  s->t_us = t_us;
  s->state = pipe.state();
  s->reason = pipe.reason();
  s->allowed = allowed_commands(s->state);
  s->odometry = o;
  if (truth) s->truth = truth->T_world_base;
  s->xte_m = observer.xte_m();
  s->goal = pipe.start_node() ? static_cast<std::int64_t>(pipe.localiser().goal().index) : -1;
  s->nodes = map.map.nodes.size();
  s->laps = options.run.laps;
  s->laps_completed = pipe.laps_completed();
  s->command = sent;
  s->match = latest;
  if (pipe.localising()) {
    const GlobalFix& f = pipe.global_fix();
    LocalisationSnapshot l;
    l.prior = pipe.relocalising() ? "relocalise" : std::string(to_string(options.run.prior));
    l.hypotheses = f.hypotheses;
    l.frames = f.frames;
    l.crept_m = pipe.crept_m(o.T_odom_base);
    l.max_creep_m = pipe.max_creep_m();
    l.status = to_string(f.status);
    l.refused = pipe.refused();
    l.margin = f.margin;
    l.margin_needed = f.margin_needed;
    l.min_score = f.min_score;
    l.best.assign(f.top.begin(), f.top.begin() + static_cast<std::ptrdiff_t>(f.top_count));
    s->localisation = std::move(l);
  }
  s->frame = latest_frame;
  s->frame_us = latest ? latest->frame_us : 0;
  s->event_rate_hz = event_rate.update(events.load(), t_us);
  s->frame_rate_hz = frame_rate.update(frames_made.load(), t_us);
  s->correction_rate_hz = correction_rate.update(static_cast<std::uint64_t>(corrections), t_us);
  s->match_latency_p50_us = latencies.percentile(50.0);
  s->match_latency_p99_us = latencies.percentile(99.0);
  s->realtime_factor = lockstep.realtime_factor(t_us);
  s->queues = {frames.stats(), commands.stats()};
  s->camera = framer ? dev->camera_status() : "none (odometry only)";
  s->base = dev->base_status();
  s->teleop_active = teleop_at_us >= 0;
  s->match_age_s = match_age_s;
  s->safety = safety;
  s->log.assign(log.begin(), log.end());
  return s;
}

Result<SimRepeatResult> LiveRepeat::run(const RunProgress& progress) {
  Impl& m = *impl_;
  const auto wall0 = std::chrono::steady_clock::now();
  const TimeUs period_us = std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(1e6 / m.options.control_rate_hz)));
  m.lockstep.start();
  m.sim0_us = m.lockstep.dev0_us();
  {
    auto o = m.dev->base().odometry();
    if (!o) return std::unexpected(o.error());
    std::lock_guard lock(m.pipe_mutex);
    if (auto ok = m.pipe.start(o->T_odom_base, m.sim0_us); !ok) return std::unexpected(ok.error());
  }
  std::jthread source([&] { m.source_loop(); });
  std::jthread matcher([&] { m.matcher_loop(); });
  struct Stop {  // the threads end whichever way the loop is left
    Impl& m;
    ~Stop() {
      m.cancel.store(true);
      m.frames.close();
    }
  } stop{m};

  const VelocityLimits& limits = m.config.control.limits;
  const bool matches = m.options.run.method != RepeatMethod::odom;
  double next_report = 0.0;
  const double dt_s = to_seconds(period_us);
  m.last_camera_us.store(m.sim0_us);
  m.last_match_us.store(m.sim0_us);  // a repeat that starts at node 0 counts its match age from here
  OdometrySample last_odom{};
  if (auto o = m.dev->base().odometry()) last_odom = *o;
  for (TimeUs t = m.sim0_us;; t += period_us) {
    // The control loop runs on the devices' clock: it ticks when they have reached t.
    const bool out_of_data = !m.lockstep.wait_for_tick(t);  // a recording ended before this tick
    auto read = m.dev->base().odometry();
    if (read) last_odom = *read;
    const OdometrySample* odom = &last_odom;
    const std::optional<GroundTruth> truth = m.dev->truth();  // none on the robot
    if (const TimeUs tc = m.last_correction_us.exchange(-1); tc >= 0) m.correction_to_command.add(static_cast<double>(t - tc));
    VelocityCommand cmd{};
    bool ended = false, halt = false;
    {
      std::lock_guard lock(m.pipe_mutex);
      if (m.failure) return std::unexpected(*m.failure);
      // Device faults stop the robot and latch until reset (here: the run ends, nobody resets).
      std::string fault;
      if (!m.dev->base().link_ok() || !read) fault = "base: link lost (" + (read ? std::string("no feedback") : read.error().message) + ")";
      else if (m.framer && to_seconds(t - m.last_camera_us.load()) > m.options.camera_stall_s)
        fault = fmt::format("camera: no data for {:.1f} s", to_seconds(t - m.last_camera_us.load()));
      if (!fault.empty() && m.pipe.state() != MissionState::fault && m.pipe.state() != MissionState::estop) {
        (void)m.pipe.operate(MissionEvent::fault, odom->T_odom_base, t, fault);
        m.warn(t, "fault: " + fault);
        m.fault = m.pipe.reason();
      }
      // The base does not follow commands (the RC transmitter took over, its own e-stop): the
      // repeat pauses, saying why, and resumes only on the operator's word.
      if (std::string held = m.dev->base().hold(); held != m.held) {
        if (!held.empty() && command_allowed(PauseCommand{}, m.pipe.state())) {
          (void)m.pipe.operate(MissionEvent::pause, odom->T_odom_base, t, held);
          m.warn(t, "paused: " + held);
        }
        m.held = std::move(held);
      }
      while (auto c = m.commands.pop(std::chrono::microseconds(0))) m.handle(*c, t, odom->T_odom_base);
      ended = m.observer.step({t, *odom, truth ? std::optional<Pose2>(truth->T_world_base) : std::nullopt, truth && truth->collided,
                               truth ? truth->collision_us : 0, m.sent},
                              m.pipe, m.recorder, m.res);
      if (!ended && out_of_data) {  // the recording is over before the route: "incomplete"
        m.observer.end({});
        m.res.detail = fmt::format("the recording ended at t = {:.1f} s", to_seconds(m.dev->now_us()));
        ended = true;
      }
      if (!ended && m.options.interrupt != nullptr && m.options.interrupt->load()) {  // Ctrl-C: outputs complete, "aborted"
        if (command_allowed(AbortCommand{}, m.pipe.state())) (void)m.pipe.operate(MissionEvent::abort, odom->T_odom_base, t);
        m.observer.end({.aborted = true});
        m.res.detail = fmt::format("aborted (interrupted) at t = {:.1f} s", to_seconds(t));
        ended = true;
      }
      if (!ended && m.pipe.state() == MissionState::fault && m.options.end_on_fault) {
        m.observer.end({.fault = true});
        m.res.detail = m.pipe.reason();
        ended = true;
      }
      if (!ended && m.pipe.state() == MissionState::idle && !m.fault.empty()) {  // reset out of a latched fault
        m.observer.end({.fault = true});
        m.res.detail = m.fault + "; reset by the operator";
        ended = true;
      }
      if (!ended && m.pipe.state() == MissionState::idle) {  // aborted, or the start refused
        m.observer.end(m.pipe.refused() ? RunOutcome{.not_localised = true} : RunOutcome{.aborted = true});
        m.res.detail = m.pipe.reason();
        m.res.localisation_failed = m.pipe.refused();
        ended = true;
      }
      if (!ended) {
        const bool was_repeating = m.pipe.repeating();
        cmd = m.pipe.command(*odom, t, dt_s);
        if (!was_repeating && m.pipe.repeating()) {  // a turn test started the repeat, not a frame
          m.observer.on_localised();
          m.last_match_us.store(t);
        }
        if (m.pipe.refused() && m.pipe.state() == MissionState::idle) {
          m.observer.end({.not_localised = true});
          m.res.detail = m.pipe.reason();
          m.res.localisation_failed = true;
          ended = true;
        }
        // Devices that do not follow the commands (a recording) take the open-loop rule.
        if (m.dev->driven()) m.pipe.advance(odom->T_odom_base);
        else m.pipe.advance_passed(odom->T_odom_base);
      }
      // Safety. Teleop drives only when the pipeline does not, and only while it is fresh.
      if (m.teleop_at_us >= 0 && t - m.teleop_at_us > from_seconds(m.options.teleop_timeout_s))
        m.teleop_at_us = -1;
      if (m.teleop_at_us >= 0 && command_allowed(TeleopCommand{}, m.pipe.state())) cmd = m.teleop;
      // No fresh match while repeating: half speed after match_slow_s, stopped after match_stop_s.
      m.safety.clear();
      m.match_age_s = m.pipe.repeating() && matches ? to_seconds(t - m.last_match_us.load()) : 0.0;
      const bool stop_for_match = m.match_age_s > m.options.match_stop_s;
      if (stop_for_match) {
        if (!m.match_stopped) m.warn(t, fmt::format("no fresh match for {:.1f} s: stopped", m.match_age_s));
        m.safety = fmt::format("stopped: no fresh match for {:.2f} s", m.match_age_s);
        cmd = {};
      } else if (m.match_age_s > m.options.match_slow_s) {
        m.safety = fmt::format("slowed: no fresh match for {:.2f} s", m.match_age_s);
        cmd.v_mps *= 0.5;
        cmd.w_radps *= 0.5;
      }
      m.match_stopped = stop_for_match;
      cmd = clamp_command(cmd, m.sent, dt_s, limits);
      // An e-stop and a fault stop at once: no deceleration ramp (the base brakes as it can).
      halt = m.pipe.state() == MissionState::estop || m.pipe.state() == MissionState::fault || ended;
      if (halt) cmd = {};
    }
    // A refused command (link down, or after a collision) is what the fault and the observer
    // above report; the base's own watchdog stops the robot then.
    (void)(halt ? m.dev->base().stop() : m.dev->base().command(cmd));
    m.sent = cmd;
    m.lockstep.release(t + period_us);
    {
      std::lock_guard lock(m.pipe_mutex);
      auto snap = m.make_snapshot(t, *odom, truth);
      board_.publish(snap);
      if (m.options.on_snapshot) m.options.on_snapshot(*snap);
      if (progress && m.pipe.start_node()) {
        const double frac = m.pipe.run_fraction();
        if (frac >= next_report) {
          progress(frac);
          next_report = frac + 0.01;
        }
      }
    }
    if (ended) break;
  }
  m.cancel.store(true);
  m.frames.close();
  source.join();
  matcher.join();

  std::lock_guard lock(m.pipe_mutex);
  m.res.start_node = m.pipe.start_node() ? static_cast<std::int64_t>(*m.pipe.start_node()) : -1;
  m.res.localisation = m.pipe.localisation();
  set_start_fields(m.pipe, m.res);
  m.res.frames = m.frames_made.load();
  m.res.skipped_frames = m.frames.stats().dropped;
  if (auto ok = m.recorder.finish(m.observer.outcome(), m.corrections, m.res); !ok) return std::unexpected(ok.error());
  m.res.duration_s = to_seconds(m.dev->now_us() - m.sim0_us);
  m.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  m.observer.summarise(m.res);
  m.res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (auto ok = write_result_json(m.res, m.recorder.dir()); !ok) return std::unexpected(ok.error());
  if (progress) progress(1.0);
  return std::move(m.res);
}

}  // namespace evtr::app
