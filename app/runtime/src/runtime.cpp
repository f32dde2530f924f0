// The long-lived runtime (runtime.hpp, docs/runtime.md "The long-lived runtime"). One thread: idle,
// it publishes a snapshot at idle_rate_hz and waits for a start; a start makes the run (a LiveTeach
// or a LiveRepeat) and runs it on this thread, its snapshots republished with the runtime's own
// sequence numbers; when the run ends, the runtime is idle again with the outcome as its reason
// (an e-stop or a fault stays latched until reset).
#include "evtr/app/runtime.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <variant>

#include <malloc.h>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "evtr/common/log.hpp"

namespace evtr::app {

namespace {

namespace fs = std::filesystem;

constexpr std::size_t kLogLines = 32;

// The state a run starts in: what a command posted while it is being made is checked against.
MissionState first_state(const RuntimeCommand& start) {
  return std::holds_alternative<TeachStartCommand>(start) ? MissionState::teaching : MissionState::localising;
}

// The first free <runs>/<map>-<n>.
fs::path next_run_dir(const fs::path& runs, const std::string& map) {
  std::error_code ec;
  for (int n = 1;; ++n) {
    fs::path p = runs / fmt::format("{}-{}", map, n);
    if (!fs::exists(p, ec)) return p;
  }
}

}  // namespace

Result<void> check(const RuntimeOptions& o) {
  if (!(o.idle_rate_hz >= 1.0 && o.idle_rate_hz <= 1000.0)) return fail(ErrorCode::invalid_argument, "idle_rate_hz: must be 1..1000 Hz");
  if (o.maps.empty()) return fail(ErrorCode::invalid_argument, "--maps: empty");
  if (o.runs.empty()) return fail(ErrorCode::invalid_argument, "--runs: empty");
  if (o.control.silence_us <= 0) return fail(ErrorCode::invalid_argument, "control silence: must be positive");
  if (o.devices.kind == DeviceSpec::Kind::sim && !o.world)
    return fail(ErrorCode::invalid_argument, "--source sim:" + o.devices.world + ": the runtime needs the world loaded");
  return check(o.repeat);
}

struct Runtime::Impl {
  Impl(const Config& c, RuntimeOptions o, const Clock& k) : options(std::move(o)), clock(k), control(k, options.control), config(c) {}

  RuntimeOptions options;
  const Clock& clock;
  ControlArbiter control;  // thread-safe itself

  mutable std::mutex mutex;  // everything below
  std::condition_variable wake;
  Config config;
  std::optional<RuntimeCommand> start;  // a start waiting for the thread
  std::optional<RuntimeCommand> after;  // a start sent while the last run was ending (its snapshot already idle)
  bool starting = false;                // a start is waiting or its run is being made
  std::vector<RuntimeCommand> forward;  // commands posted while the run is being made
  LiveTeach* teach = nullptr;           // the run (owned by the thread, valid while set)
  LiveRepeat* repeat = nullptr;
  MissionState idle_state = MissionState::idle;  // between runs: idle, finished, estop or fault
  std::string idle_reason = "ready";
  std::string map, run;                 // the map of the run (or the last), the run directory of the repeat
  std::shared_ptr<const RuntimeSnapshot> last;  // the last run's last snapshot (where the robot ended)
  std::deque<LogLine> log;              // the runtime's own warnings (a refused start, a failed run)
  std::uint64_t seq = 0;
  bool stopping = false;

  std::atomic<bool> interrupt{false};   // ends the run: a teach like teach_stop, a repeat aborted
  SnapshotBoard board;
  std::thread thread;

  void note(const std::string& level, const std::string& message) {  // under mutex
    log.push_back({clock.now_us(), level, message});
    while (log.size() > kLogLines) log.pop_front();
    if (level == "error") logger("runtime")->error("{}", message);
    else logger("runtime")->warn("{}", message);
  }
  bool paced_file() const { return options.devices.kind == DeviceSpec::Kind::file && options.realtime; }  // the simulator always is
  bool running() const { return teach != nullptr || repeat != nullptr || starting; }  // under mutex

  Result<void> accept(RuntimeCommand c);  // under mutex
  void publish_idle();                    // under mutex
  void republish(const RuntimeSnapshot& s);
  void loop();
  void run_teach(const TeachStartCommand& c);
  void run_repeat(const RepeatStartCommand& c);
  void made(LiveTeach* t, LiveRepeat* r);           // the run exists: forward what waited
  void ended(MissionState state, std::string reason, const std::string& level);
};

Result<void> Runtime::Impl::accept(RuntimeCommand c) {
  const std::string name(command_name(c));
  // The state the command is checked against: the run's (or the one it starts in), or the runtime's between runs.
  const bool in_run = running();
  const MissionState state = teach != nullptr || repeat != nullptr ? board.get()->state
                             : starting                            ? first_state(*start)
                                                                   : idle_state;
  if (!command_allowed(c, state))
    return fail(ErrorCode::state, fmt::format("{}: not allowed while {}", name, to_string(state)));
  if (const auto* p = std::get_if<SetParamCommand>(&c)) {
    if (!live_setting(p->key))
      return fail(ErrorCode::invalid_argument, fmt::format("set_param {}: only repeat.* and control.* settings can change at run time", p->key));
    auto next = with_setting(config, p->key, p->value);
    if (!next) return fail(ErrorCode::invalid_argument, fmt::format("set_param {}: {}", p->key, next.error().message));
    config = std::move(*next);  // for the next runs; the run now takes it by its own rules
  }
  if (in_run && (std::holds_alternative<TeachStartCommand>(c) || std::holds_alternative<RepeatStartCommand>(c))) {
    // The run has ended (its last snapshot says idle) but is still writing its outputs: the start
    // waits for it, and is checked then (a refusal goes to the log).
    if (after) return fail(ErrorCode::state, fmt::format("{}: another start is already waiting for the last run to end", name));
    after = std::move(c);
    return {};
  }
  if (in_run) {
    if (teach != nullptr) teach->post(std::move(c));
    else if (repeat != nullptr) repeat->post(std::move(c));
    else forward.push_back(std::move(c));
    return {};
  }
  // Between runs.
  if (const auto* t = std::get_if<TeachStartCommand>(&c)) {
    if (auto ok = check_map_name(t->map); !ok) return ok;
    std::error_code ec;
    if (fs::exists(options.maps / t->map, ec))
      return fail(ErrorCode::invalid_argument, fmt::format("teach_start: the map '{}' exists in {} (choose another name)", t->map,
                                                           options.maps.string()));
    if (t->teleop && options.devices.kind == DeviceSpec::Kind::file)
      return fail(ErrorCode::invalid_argument, "teach_start teleop: a recording is not driven");
  } else if (const auto* r = std::get_if<RepeatStartCommand>(&c)) {
    if (auto ok = check_map_name(r->map); !ok) return ok;
    std::error_code ec;
    if (!fs::exists(options.maps / r->map / "map.yaml", ec))
      return fail(ErrorCode::not_found, fmt::format("repeat_start: no map '{}' in {}", r->map, options.maps.string()));
    auto method = parse_method(r->method);
    if (!method) return std::unexpected(method.error());
    if (*method != RepeatMethod::event && *method != RepeatMethod::event_time && *method != RepeatMethod::odom)
      return fail(ErrorCode::unsupported, fmt::format("repeat_start {}: the live runtime runs event, event-time and odom", r->method));
    LiveRepeatOptions o = options.repeat;
    o.run.method = *method;
    o.run.laps = r->laps;
    o.run.speed_mps = r->speed_mps;
    if (auto ok = check(o); !ok) return ok;
  } else if (std::holds_alternative<EStopCommand>(c)) {
    idle_state = MissionState::estop;
    idle_reason = "e-stop by the operator (latched until reset)";
    return {};
  } else if (std::holds_alternative<ResetCommand>(c) || std::holds_alternative<AbortCommand>(c)) {
    idle_state = MissionState::idle;
    idle_reason = "ready";
    return {};
  } else if (std::holds_alternative<TeleopCommand>(c)) {
    return fail(ErrorCode::state, "teleop: nothing runs to drive (teach_start with teleop drives by hand)");
  } else {
    return {};  // set_param, done above
  }
  // A start: the thread makes the run.
  start = std::move(c);
  starting = true;
  wake.notify_all();
  return {};
}

void Runtime::Impl::publish_idle() {
  auto s = std::make_shared<RuntimeSnapshot>();
  if (last) *s = *last;  // where the last run left the robot, its map and figures
  s->seq = ++seq;
  s->t_us = clock.now_us();
  s->state = idle_state;
  s->reason = starting ? "starting" : idle_reason;
  s->allowed = allowed_commands(idle_state);
  std::erase(s->allowed, "teleop");  // nothing is driven between runs
  s->command = {};
  s->teleop_active = false;
  s->event_rate_hz = s->frame_rate_hz = s->correction_rate_hz = 0.0;
  s->map = map;
  s->run = run;
  s->log.assign(log.begin(), log.end());
  board.publish(std::move(s));
}

void Runtime::Impl::republish(const RuntimeSnapshot& r) {
  auto s = std::make_shared<RuntimeSnapshot>(r);
  std::lock_guard lock(mutex);
  s->seq = ++seq;
  s->map = map;
  s->run = run;
  if (!log.empty()) s->log.insert(s->log.begin(), log.begin(), log.end());  // the runtime's own, then the run's
  board.publish(std::move(s));
}

void Runtime::Impl::made(LiveTeach* t, LiveRepeat* r) {
  std::lock_guard lock(mutex);
  teach = t;
  repeat = r;
  starting = false;
  start.reset();
  for (auto& c : forward) {
    if (t != nullptr) t->post(std::move(c));
    else r->post(std::move(c));
  }
  forward.clear();
}

void Runtime::Impl::ended(MissionState state, std::string reason, const std::string& level) {
  std::lock_guard lock(mutex);
  teach = nullptr;
  repeat = nullptr;
  starting = false;
  start.reset();
  // Commands for a run that never started are dropped, but not an e-stop: it latches here.
  const bool estop_waiting = std::any_of(forward.begin(), forward.end(), [](const RuntimeCommand& f) { return std::holds_alternative<EStopCommand>(f); });
  forward.clear();
  last = board.get();
  idle_state = state;
  idle_reason = std::move(reason);
  if (!level.empty()) note(level, idle_reason);
  if (estop_waiting && idle_state != MissionState::fault) {
    idle_state = MissionState::estop;
    idle_reason = "e-stop by the operator (latched until reset)";
  }
  publish_idle();
}

void Runtime::Impl::run_teach(const TeachStartCommand& c) {
  Config cfg;
  {
    std::lock_guard lock(mutex);
    cfg = config;
    map = c.map;
    run.clear();
  }
  DeviceSpec spec = options.devices;
  spec.scout = cfg.scout_options();  // a Scout base's driver and the camera take the settings in force
  spec.camera = cfg.camera;
  auto dev = teach_devices(spec, options.world ? &*options.world : nullptr,
                           {c.teleop, 1, 0.0, paced_file(), cfg.open_options(), &clock});
  if (!dev) return ended(MissionState::idle, fmt::format("teach of {} did not start: {}", c.map, dev.error().message), "error");
  LiveTeachOptions o = options.teach;
  o.teleop = c.teleop;
  o.overwrite = false;
  o.files = dev->files;
  o.interrupt = &interrupt;
  auto user = o.on_snapshot;
  o.on_snapshot = [this, user](const RuntimeSnapshot& s) {
    republish(s);
    if (user) user(s);
  };
  auto made_teach = LiveTeach::make(std::move(dev->devices), std::move(dev->sim), cfg, o, clock, options.maps / c.map);
  if (!made_teach) return ended(MissionState::idle, fmt::format("teach of {} did not start: {}", c.map, made_teach.error().message), "error");
  made(made_teach->get(), nullptr);
  auto r = (*made_teach)->run();
  if (!r) return ended(MissionState::idle, fmt::format("teach of {} failed: {}", c.map, r.error().message), "error");
  const std::string what = fmt::format("taught {}: {} nodes ({} turning) over {:.1f} m, ended by {}", c.map, r->nodes,
                                       r->turning_nodes, r->length_m, r->ended_by);
  if (r->fault) return ended(MissionState::fault, what, "error");
  ended(board.get()->state == MissionState::estop ? MissionState::estop : MissionState::idle, what, "");
}

void Runtime::Impl::run_repeat(const RepeatStartCommand& c) {
  Config cfg;
  fs::path dir;
  {
    std::lock_guard lock(mutex);
    cfg = config;
    map = c.map;
    dir = next_run_dir(options.runs, c.map);
    run = dir.string();
  }
  const auto refuse = [&](const Error& e) {
    ended(MissionState::idle, fmt::format("repeat of {} did not start: {}", c.map, e.message), "error");
  };
  auto sim_map = load_repeat_map(options.maps / c.map);
  if (!sim_map) return refuse(sim_map.error());
  LiveRepeatOptions o = options.repeat;
  auto method = parse_method(c.method);
  if (!method) return refuse(method.error());
  o.run.method = *method;
  o.run.seed = c.seed;
  o.run.laps = c.laps;
  o.run.speed_mps = c.speed_mps;
  o.run.global_localisation = c.global_localisation;
  if (auto ok = parse_start_prior(c.start, o.run.prior, o.run.prior_node); !ok) return refuse(ok.error());
  o.end_on_refusal = false;  // a front-end's operator can say where the robot is (localise_at)
  o.interrupt = &interrupt;
  auto user = o.on_snapshot;
  o.on_snapshot = [this, user](const RuntimeSnapshot& s) {
    republish(s);
    if (user) user(s);
  };
  if (auto ok = check_repeat_options(o.run, *sim_map); !ok) return refuse(ok.error());
  DeviceSpec spec = options.devices;
  spec.scout = cfg.scout_options();
  spec.camera = cfg.camera;
  auto dev = repeat_devices(spec, *sim_map, o, paced_file(), cfg.open_options(), &clock);
  if (!dev) return refuse(dev.error());
  auto live = LiveRepeat::make(*sim_map, cfg, o, dir, clock, std::move(*dev));
  if (!live) return refuse(live.error());
  made(nullptr, live->get());
  auto r = (*live)->run();
  if (!r) return ended(MissionState::idle, fmt::format("repeat of {} failed: {}", c.map, r.error().message), "error");
  if (options.on_repeat_done) options.on_repeat_done(*r, dir);
  const RunSummary& s = r->evaluation.summary;
  const std::string what =
      fmt::format("repeat of {} ({}): {}, {:.0f}% of the route, {}, {:.0f} corrections/s ({}); {}", c.map, r->method,
                  s.success ? "success" : "FAILED (" + s.failure_reason.value_or("?") + ")", 100.0 * s.length_fraction,
                  r->has_truth ? fmt::format("mean XTE {:.1f} cm", 100.0 * s.xte_mean_m) : std::string("no ground truth"),
                  s.correction_rate_hz, r->detail, dir.string());
  const MissionState at_end = board.get()->state;
  if (s.failure_reason == "fault") return ended(MissionState::fault, what, "error");
  if (at_end == MissionState::estop) return ended(MissionState::estop, what, "warn");
  ended(s.success ? MissionState::finished : MissionState::idle, what, s.success ? "" : "warn");
}

void Runtime::Impl::loop() {
  const auto period = std::chrono::microseconds(std::max<long long>(1, std::llround(1e6 / options.idle_rate_hz)));
  std::unique_lock lock(mutex);
  while (!stopping) {
    publish_idle();
    wake.wait_for(lock, period, [&] { return stopping || start.has_value(); });
    if (stopping) break;
    if (!start) continue;
    const RuntimeCommand c = *start;
    publish_idle();  // "starting"
    interrupt.store(false);
    lock.unlock();
    if (const auto* t = std::get_if<TeachStartCommand>(&c)) run_teach(*t);
    else run_repeat(std::get<RepeatStartCommand>(c));
    // A run's threads leave their freed memory in glibc's per-thread arenas; without this a
    // long-lived runtime grew by 5-10 MiB a repeat (docs/performance.md, "Memory between runs").
    ::malloc_trim(0);
    lock.lock();
    if (after) {
      RuntimeCommand next = std::move(*after);
      after.reset();
      if (auto ok = accept(std::move(next)); !ok) note("warn", ok.error().message);
    }
  }
}

Runtime::Runtime(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Runtime::~Runtime() { shutdown(); }

Result<std::unique_ptr<Runtime>> Runtime::make(const Config& config, RuntimeOptions options, const Clock& clock) {
  if (auto ok = check(options); !ok) return std::unexpected(ok.error());
  for (const fs::path& d : {options.maps, options.runs}) {
    std::error_code ec;
    fs::create_directories(d, ec);
    if (ec || !fs::is_directory(d, ec)) return fail(ErrorCode::io, d.string() + ": cannot create the folder: " + ec.message());
  }
  auto impl = std::make_unique<Impl>(config, std::move(options), clock);
  std::unique_ptr<Runtime> rt(new Runtime(std::move(impl)));
  {
    std::lock_guard lock(rt->impl_->mutex);
    rt->impl_->publish_idle();
  }
  rt->impl_->thread = std::thread([r = rt->impl_.get()] { r->loop(); });
  return rt;
}

Result<void> Runtime::post(RuntimeCommand command) {
  std::lock_guard lock(impl_->mutex);
  if (impl_->stopping) return fail(ErrorCode::state, std::string(command_name(command)) + ": the runtime is shutting down");
  return impl_->accept(std::move(command));
}

Result<void> Runtime::post_as(std::string_view client, RuntimeCommand command) {
  if (auto ok = impl_->control.authorise(client, command); !ok) return ok;
  return post(std::move(command));
}

ControlArbiter& Runtime::control() noexcept { return impl_->control; }

std::shared_ptr<const RuntimeSnapshot> Runtime::snapshot() const { return impl_->board.get(); }

Config Runtime::config() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->config;
}

const std::filesystem::path& Runtime::maps_dir() const noexcept { return impl_->options.maps; }

std::vector<MapSummary> Runtime::maps() const {
  std::vector<MapSummary> out;
  std::error_code ec;
  for (fs::directory_iterator it(impl_->options.maps, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_directory(ec) || !check_map_name(it->path().filename().string())) continue;
    MapSummary m;
    m.name = it->path().filename().string();
    if (auto nodes = read_map_nodes(it->path()); nodes) {
      m.nodes = nodes->nodes.size();
      m.length_m = nodes->length_m();
    } else {
      m.error = nodes.error().message;
    }
    if (fs::exists(it->path() / "sim.yaml", ec)) {
      try {
        const YAML::Node y = YAML::LoadFile((it->path() / "sim.yaml").string());
        if (y["world"]) m.world = y["world"].as<std::string>();
        if (y["route"]) m.route = y["route"].as<std::string>();
      } catch (const YAML::Exception& e) {
        if (m.error.empty()) m.error = (it->path() / "sim.yaml").string() + ": " + e.what();
      }
    }
    out.push_back(std::move(m));
  }
  std::sort(out.begin(), out.end(), [](const MapSummary& a, const MapSummary& b) { return a.name < b.name; });
  return out;
}

void Runtime::shutdown() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
    impl_->interrupt.store(true);
    impl_->wake.notify_all();
  }
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace evtr::app
