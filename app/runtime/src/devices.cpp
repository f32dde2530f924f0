// The live runtime's devices: the simulator (LiveSim's two halves) and a recording (docs/runtime.md).
#include "evtr/app/devices.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "evtr/app/logs.hpp"
#include "evtr/hw/scout/fake_can.hpp"
#include "evtr/hw/scout/fake_robot.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// The grammar

Result<DeviceSpec> parse_devices(const std::string& source, const std::string& base) {
  DeviceSpec d;
  const bool scout = base.rfind("scout:", 0) == 0;
  if (source == "evk4" || source.rfind("evk4:", 0) == 0) {
    d.kind = DeviceSpec::Kind::evk4;
    d.serial = source.size() > 5 ? source.substr(5) : "";
    if (!scout)
      return fail(ErrorCode::invalid_argument,
                  fmt::format("--source {}: the camera goes with the robot's base: --base scout:IFACE (e.g. scout:can0){}", source,
                              base.empty() ? "" : ", not " + base));
    d.base = DeviceSpec::Base::scout;
    d.can_interface = base.substr(6);
    if (d.can_interface.empty()) return fail(ErrorCode::invalid_argument, "--base " + base + ": expected scout:IFACE (e.g. scout:can0)");
    if (!evk4::built_with_openeb()) return fail(ErrorCode::unsupported, "built without OpenEB (see docs/hardware.md)");
    return d;
  }
  if (scout)
    return fail(ErrorCode::invalid_argument, fmt::format("--base {}: the Scout goes with the robot's camera (--source evk4[:SERIAL]); "
                                                         "--base scout-fake drives the simulator's robot through the same driver "
                                                         "(docs/hardware.md)",
                                                         base));
  if (source.rfind("sim:", 0) == 0) {
    const std::string spec = source.substr(4);
    const auto colon = spec.find(':');
    d.kind = DeviceSpec::Kind::sim;
    d.world = spec.substr(0, colon);
    d.route = colon == std::string::npos ? "" : spec.substr(colon + 1);
    if (d.world.empty()) return fail(ErrorCode::invalid_argument, "--source " + source + ": expected sim:WORLD[:ROUTE]");
    if (base == "scout-fake") d.base = DeviceSpec::Base::scout_fake;
    else if (!base.empty() && base != "sim")
      return fail(ErrorCode::invalid_argument,
                  fmt::format("--base {}: with --source sim: the base is the simulator's (sim) or the Scout driver on the "
                              "simulated firmware (scout-fake)",
                              base));
    return d;
  }
  if (source.rfind("file:", 0) == 0) {
    d.kind = DeviceSpec::Kind::file;
    d.dir = source.substr(5);
    if (d.dir.empty()) return fail(ErrorCode::invalid_argument, "--source " + source + ": expected file:DIR (a recording directory)");
    if (!base.empty() && base != "file")
      return fail(ErrorCode::invalid_argument,
                  fmt::format("--base {}: with --source file: the base is the recording's odometry (file)", base));
    return d;
  }
  return fail(ErrorCode::invalid_argument, fmt::format("--source {}: expected sim:WORLD[:ROUTE], file:DIR or evk4[:SERIAL]", source));
}

// ---------------------------------------------------------------------------------------------
// The simulator

Result<std::unique_ptr<SimDevices>> SimDevices::make(const sim::World& world, const sim::SimConfig& config, const Pose2& start) {
  auto sim = sim::Simulator::make(world, config, start);
  if (!sim) return std::unexpected(sim.error());
  return std::make_unique<SimDevices>(std::make_unique<sim::LiveSim>(std::move(*sim)), config.sensor);
}

Result<void> SimDevices::step_to(TimeUs t_us, const EventSink& sink) {
  live_->step_to(t_us, [&](std::span<const Event> ev, const OdometrySample& before, const OdometrySample& after) {
    if (sink) sink(ev, {before, after, true});
  });
  return {};
}

namespace {
// The simulator's half that SimDevices and ScoutFakeDevices share: its truth and its camera.
GroundTruth truth_of(const sim::LiveSim& live) {
  const sim::SimTruth t = live.truth();
  return GroundTruth{t.T_world_base, t.collided, t.collision_us};
}
std::string camera_of(const sim::LiveSim& live) { return live.camera_unplugged() ? "sim: unplugged" : "sim: ok"; }
}  // namespace

std::optional<GroundTruth> SimDevices::truth() const { return truth_of(*live_); }

std::string SimDevices::camera_status() const { return camera_of(*live_); }

std::string SimDevices::base_status() const {
  if (live_->base_link_cut()) return "sim: link cut";
  return live_->truth().collided ? "sim: collided" : "sim: ok";
}

// ---------------------------------------------------------------------------------------------
// The simulator with a Scout base

void SimClock::wait_until(TimeUs t_us, const std::atomic<bool>& cancel) const {
  while (live_.now_us() < t_us && !cancel.load(std::memory_order_relaxed)) std::this_thread::sleep_for(std::chrono::microseconds(500));
}

struct ScoutFakeDevices::Parts {
  std::unique_ptr<sim::LiveSim> live;
  std::unique_ptr<SimClock> clock;
  std::unique_ptr<scout::FakeScoutRobot> robot;
  std::unique_ptr<scout::ScoutBase> driver;  // last: destroyed first (its threads use the clock and the link)
};

ScoutFakeDevices::ScoutFakeDevices(std::unique_ptr<Parts> parts)
    : parts_(std::move(parts)), live_(parts_->live.get()), driver_(parts_->driver.get()) {}

ScoutFakeDevices::~ScoutFakeDevices() {
  if (parts_) parts_->driver.reset();  // sends zero while the robot's end is still there
}

Result<std::unique_ptr<ScoutFakeDevices>> ScoutFakeDevices::make(const sim::World& world, const sim::SimConfig& config, const Pose2& start,
                                                                 const scout::ScoutOptions& options, const fs::path& can_log) {
  auto sim = sim::Simulator::make(world, config, start);
  if (!sim) return std::unexpected(sim.error());
  auto parts = std::make_unique<Parts>();
  parts->live = std::make_unique<sim::LiveSim>(std::move(*sim));
  parts->clock = std::make_unique<SimClock>(*parts->live);
  auto pair = scout::make_fake_can_pair();
  if (!pair) return std::unexpected(pair.error());
  parts->robot = std::make_unique<scout::FakeScoutRobot>(std::move(pair->robot), parts->live->base());
  // The firmware has been talking since it was powered on: its frames are on the bus.
  if (auto sent = parts->robot->step(parts->live->now_us()); !sent) return std::unexpected(sent.error());
  std::unique_ptr<scout::CanLog> log;
  if (!can_log.empty()) {
    auto opened = scout::CanLog::open(can_log, "fake0");
    if (!opened) return std::unexpected(opened.error());
    log = std::move(*opened);
  }
  auto driver = scout::ScoutBase::open(std::move(pair->host), *parts->clock, options, std::move(log));
  if (!driver) return std::unexpected(driver.error());
  parts->driver = std::move(*driver);
  std::unique_ptr<ScoutFakeDevices> d(new ScoutFakeDevices(std::move(parts)));
  d->sensor_ = config.sensor;
  return d;
}

Result<void> ScoutFakeDevices::step_robot(TimeUs t_us) {
  scout::FakeScoutRobot& robot = *parts_->robot;
  if (const int v = rc_.exchange(-1); v >= 0) robot.firmware().set_rc_authority(v == 1);
  if (const int v = estop_.exchange(-1); v >= 0) robot.firmware().set_estop(v == 1);
  if (const int v = cable_.exchange(-1); v >= 0) robot.mute(v == 1);
  auto sent = robot.step(t_us);
  if (!sent) return fail(ErrorCode::io, "scout-fake: the simulated firmware lost its link: " + sent.error().message);
  {
    std::lock_guard lock(heard_mutex_);
    heard_ = robot.firmware().last_command();
    heard_mode_ = robot.firmware().mode();
  }
  // The driver stamps what it reads with the simulator's time: let it read before time moves on.
  const std::uint64_t want = robot.sent();
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (driver_->handled() < want && driver_->link_ok() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::microseconds(20));
  return {};
}

Result<void> ScoutFakeDevices::step_to(TimeUs t_us, const EventSink& sink) {
  constexpr TimeUs kStepUs = 5'000;
  while (live_->now_us() < t_us) {
    const TimeUs now = live_->now_us(), next = std::min(t_us, now + kStepUs);
    if (auto ok = step_robot(now); !ok) return ok;  // the commands sent since, in force for this step
    live_->step_to(next, [&](std::span<const Event> ev, const OdometrySample&, const OdometrySample&) {
      if (!sink) return;
      const TimeUs a = ev.empty() ? now : ev.front().t_us, b = ev.empty() ? next : ev.back().t_us;
      sink(ev, {driver_->odometry_at(a), driver_->odometry_at(b), true});  // the driver's odometry, not the simulator's
    });
  }
  return step_robot(live_->now_us());  // the feedback up to now, read before the control loop ticks
}

scout::MotionCommand ScoutFakeDevices::firmware_command() const {
  std::lock_guard lock(heard_mutex_);
  return heard_;
}

scout::ControlMode ScoutFakeDevices::firmware_mode() const {
  std::lock_guard lock(heard_mutex_);
  return heard_mode_;
}

std::optional<GroundTruth> ScoutFakeDevices::truth() const { return truth_of(*live_); }

std::string ScoutFakeDevices::camera_status() const { return camera_of(*live_); }

std::string ScoutFakeDevices::base_status() const {
  std::string s = "scout-fake: " + driver_->status().line();
  if (live_->truth().collided) s += "; collided";
  return s;
}

Result<std::unique_ptr<Devices>> make_sim_devices(const DeviceSpec& spec, const sim::World& world, const sim::SimConfig& config,
                                                  const Pose2& start) {
  if (spec.base == DeviceSpec::Base::scout_fake) {
    auto d = ScoutFakeDevices::make(world, config, start, spec.scout, spec.can_log);
    if (!d) return std::unexpected(d.error());
    return std::unique_ptr<Devices>(std::move(*d));
  }
  auto d = SimDevices::make(world, config, start);
  if (!d) return std::unexpected(d.error());
  return std::unique_ptr<Devices>(std::move(*d));
}

// ---------------------------------------------------------------------------------------------
// The robot

RobotDevices::RobotDevices(std::unique_ptr<evk4::LiveCamera> camera, std::unique_ptr<scout::ScoutBase> base, const Clock& clock,
                           std::string name)
    : camera_(std::move(camera)), base_(std::move(base)), clock_(clock), name_(std::move(name)) {
  now_us_.store(clock_.now_us());
}

Result<void> RobotDevices::step_to(TimeUs t_us, const EventSink& sink) {
  events_.clear();
  camera_->take_until(t_us, events_);
  constexpr std::size_t kChunk = 1 << 14;  // the odometry around each chunk: a few ms at 20 Mev/s
  for (std::size_t i = 0; i < events_.size() && sink; i += kChunk) {
    const std::span<const Event> ev(events_.data() + i, std::min(kChunk, events_.size() - i));
    sink(ev, {base_->odometry_at(ev.front().t_us), base_->odometry_at(ev.back().t_us), true});
  }
  now_us_.store(std::max(now_us_.load(), t_us));
  return {};
}

std::string RobotDevices::base_status() const { return "scout " + name_ + ": " + base_->status().line(); }

Result<std::unique_ptr<Devices>> make_robot_devices(const DeviceSpec& spec, const Clock& clock) {
  if (spec.kind != DeviceSpec::Kind::evk4 || spec.base != DeviceSpec::Base::scout)
    return fail(ErrorCode::invalid_argument, "the robot's devices are --source evk4[:SERIAL] with --base scout:IFACE");
  // The base first: a robot that does not answer is found before the camera starts streaming.
  auto link = scout::open_socketcan({spec.can_interface, scout::scout_receive_filters()});
  if (!link) return fail(link.error().code, "--base scout:" + spec.can_interface + ": " + link.error().message);
  std::unique_ptr<scout::CanLog> log;
  if (!spec.can_log.empty()) {
    auto opened = scout::CanLog::open(spec.can_log, spec.can_interface);
    if (!opened) return std::unexpected(opened.error());
    log = std::move(*opened);
  }
  auto base = scout::ScoutBase::open(std::move(*link), clock, spec.scout, std::move(log));
  if (!base) return fail(base.error().code, "--base scout:" + spec.can_interface + ": " + base.error().message);
  auto camera = evk4::LiveCamera::open(evk4::open_openeb_camera, spec.serial, spec.camera, clock);
  if (!camera) return std::unexpected(camera.error());
  return std::unique_ptr<Devices>(new RobotDevices(std::move(*camera), std::move(*base), clock, spec.can_interface));
}

Result<void> save_camera_settings(const fs::path& map_dir, const std::map<std::string, std::string>& settings) {
  if (settings.empty()) return {};
  YAML::Emitter y;
  y << YAML::BeginMap;
  for (const auto& [key, value] : settings) y << YAML::Key << key << YAML::Value << value;
  y << YAML::EndMap;
  return detail::write_text_atomic(map_dir / "camera.yaml",
                                   "# The camera settings in force during the teach (a repeat warns when its own differ)\n" +
                                       std::string(y.c_str()) + "\n");
}

Result<std::map<std::string, std::string>> load_camera_settings(const fs::path& map_dir) {
  const fs::path file = map_dir / "camera.yaml";
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::map<std::string, std::string>{};
  try {
    const YAML::Node y = YAML::LoadFile(file.string());
    if (!y.IsMap()) return fail(ErrorCode::format, file.string() + ": expected `key: value` lines");
    std::map<std::string, std::string> out;
    for (const auto& kv : y) out[kv.first.as<std::string>()] = kv.second.IsNull() ? "" : kv.second.as<std::string>();
    return out;
  } catch (const YAML::Exception& e) {
    return fail(ErrorCode::format, file.string() + ": " + e.what());
  }
}

std::optional<std::string> camera_settings_warning(const std::map<std::string, std::string>& map,
                                                   const std::map<std::string, std::string>& now) {
  if (map.empty() || now.empty()) return std::nullopt;
  const auto d = evk4::differences(map, now);
  if (d.empty()) return std::nullopt;
  std::string s = "the camera's settings differ from the map's (matching may suffer): ";
  for (std::size_t i = 0; i < d.size(); ++i) s += (i ? "; " : "") + d[i];
  return s;
}

// ---------------------------------------------------------------------------------------------
// A recording

Result<RecordingFiles> find_recording(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return fail(ErrorCode::not_found, dir.string() + ": no such recording directory");
  RecordingFiles f;
  for (const char* name : {"events.raw", "events.dat", "events.csv"})
    if (fs::is_regular_file(dir / name, ec)) {
      f.events = dir / name;
      break;
    }
  if (f.events.empty()) return fail(ErrorCode::not_found, dir.string() + ": no events.raw (nor events.dat, events.csv) in the recording");
  if (!fs::is_regular_file(dir / "odometry.csv", ec))
    return fail(ErrorCode::not_found, dir.string() + ": no odometry.csv beside the events");
  f.odometry = dir / "odometry.csv";
  if (fs::is_regular_file(dir / "groundtruth.csv", ec)) f.groundtruth = dir / "groundtruth.csv";
  return f;
}

namespace {

// The recording's odometry as the base reports it: the pose interpolated at t, the velocity of
// the log's segment around t.
OdometrySample odometry_at(const std::vector<OdomSample>& log, TimeUs t_us) {
  const TimeUs t = std::clamp(t_us, log.front().t_us, log.back().t_us);
  OdometrySample o;
  o.t_us = t;
  o.T_odom_base = pose_at(log, t).value_or(log.back().pose);
  auto it = std::lower_bound(log.begin(), log.end(), t, [](const OdomSample& s, TimeUs x) { return s.t_us < x; });
  if (it == log.begin()) ++it;
  if (it != log.end()) {
    const OdomSample& a = *(it - 1);
    const OdomSample& b = *it;
    const double dt = to_seconds(b.t_us - a.t_us);
    if (dt > 0.0) {
      const double dx = b.pose.x_m - a.pose.x_m, dy = b.pose.y_m - a.pose.y_m;
      o.v_mps = (dx * std::cos(a.pose.yaw_rad) + dy * std::sin(a.pose.yaw_rad)) / dt;
      o.w_radps = wrap_angle(b.pose.yaw_rad - a.pose.yaw_rad) / dt;
    }
  }
  return o;
}

OdometrySample sample(const OdomSample& s) {
  OdometrySample o;
  o.t_us = s.t_us;
  o.T_odom_base = s.pose;
  return o;
}

class FileDevices final : public Devices {
 public:
  FileDevices(RecordingFiles files, std::unique_ptr<EventSource> events, std::vector<OdomSample> odom,
              std::vector<OdomSample> truth, bool realtime)
      : files_(std::move(files)), events_(std::move(events)), odom_(std::move(odom)), truth_(std::move(truth)),
        realtime_(realtime), base_(*this), buffer_(1 << 16) {
    now_us_.store(odom_.front().t_us);
  }

  Result<void> step_to(TimeUs t_us, const EventSink& sink) override {
    const TimeUs target = std::min(t_us, odom_.back().t_us);
    while (!events_done_) {
      if (next_ == filled_) {
        auto n = events_->read(buffer_);
        if (!n) {
          events_done_ = true;
          ended_.store(true);
          return std::unexpected(n.error());
        }
        next_ = 0;
        filled_ = *n;
        if (filled_ == 0) {
          events_done_ = true;
          break;
        }
      }
      // Deliver up to the target, one odometry segment at a time: before and after are then the
      // log's own samples, so a frame's pose is the log's interpolation at its time, exactly.
      const Event* begin = buffer_.data() + next_;
      const Event* end = buffer_.data() + filled_;
      if (begin->t_us > target) break;
      while (seg_ < odom_.size() && odom_[seg_].t_us < begin->t_us) ++seg_;
      // Events up to odom_[seg_].t (or to the target) go with the segment (seg_-1, seg_); events
      // before the log's first sample have no odometry (framed, but their frames get no pose).
      const bool known = begin->t_us >= odom_.front().t_us;
      const TimeUs upto = std::min(known ? odom_[seg_].t_us : odom_.front().t_us - 1, target);
      const Event* stop = std::upper_bound(begin, end, upto, [](TimeUs t, const Event& e) { return t < e.t_us; });
      const OdomSample& a = odom_[seg_ == 0 ? 0 : seg_ - 1];  // seg_ < size: begin <= target <= the log's end
      const OdomSample& b = odom_[seg_];
      if (sink && stop > begin) sink(std::span<const Event>(begin, stop), {sample(a), sample(b), known});
      delivered_.fetch_add(static_cast<std::uint64_t>(stop - begin), std::memory_order_relaxed);
      next_ += static_cast<std::size_t>(stop - begin);  // stop > begin: begin <= upto
    }
    now_us_.store(std::max(now_us_.load(), target), std::memory_order_release);
    if (events_done_ || target >= odom_.back().t_us) ended_.store(true);
    return {};
  }
  TimeUs now_us() const noexcept override { return now_us_.load(std::memory_order_acquire); }
  bool ended() const noexcept override { return ended_.load(); }
  bool paced() const noexcept override { return realtime_; }
  bool driven() const noexcept override { return false; }
  RobotBase& base() noexcept override { return base_; }
  std::optional<GroundTruth> truth() const override {
    if (truth_.empty()) return std::nullopt;
    const TimeUs t = std::clamp(now_us(), truth_.front().t_us, truth_.back().t_us);
    return GroundTruth{pose_at(truth_, t).value_or(truth_.back().pose), false, 0};
  }
  Geometry sensor() const noexcept override { return events_->geometry(); }
  std::string camera_status() const override {
    return fmt::format("file: {:.1f} of {:.1f} s, {} events{}", to_seconds(now_us() - odom_.front().t_us),
                       to_seconds(odom_.back().t_us - odom_.front().t_us), delivered_.load(), ended() ? " (ended)" : "");
  }
  std::string base_status() const override { return "file: odometry from the recording, commands recorded"; }

 private:
  class Base final : public RobotBase {
   public:
    explicit Base(FileDevices& owner) : owner_(owner) {}
    Result<void> command(const VelocityCommand& cmd) override {
      last_ = cmd;
      return {};
    }
    Result<OdometrySample> odometry() override { return odometry_at(owner_.odom_, owner_.now_us()); }
    BaseLimits limits() const noexcept override { return {}; }
    bool link_ok() const noexcept override { return true; }
    Result<void> stop() override { return command({}); }
    const std::string& name() const noexcept override { return name_; }

   private:
    FileDevices& owner_;
    VelocityCommand last_{};
    std::string name_ = "file";
  };

  RecordingFiles files_;
  std::unique_ptr<EventSource> events_;  // source thread
  std::vector<OdomSample> odom_, truth_;
  bool realtime_;
  Base base_;
  std::vector<Event> buffer_;            // source thread
  std::size_t next_ = 0, filled_ = 0, seg_ = 0;
  bool events_done_ = false;
  std::atomic<TimeUs> now_us_{0};
  std::atomic<bool> ended_{false};
  std::atomic<std::uint64_t> delivered_{0};
};

}  // namespace

Result<std::unique_ptr<Devices>> make_file_devices(const fs::path& dir, const FileDeviceOptions& options) {
  auto files = find_recording(dir);
  if (!files) return std::unexpected(files.error());
  return make_file_devices(*files, options);
}

Result<std::unique_ptr<Devices>> make_file_devices(const RecordingFiles& files, const FileDeviceOptions& options) {
  auto odom = read_odometry(files.odometry);
  if (!odom) return std::unexpected(odom.error());
  if (odom->size() < 2) return fail(ErrorCode::format, files.odometry.string() + ": fewer than two samples");
  std::vector<OdomSample> truth;
  if (!files.groundtruth.empty()) {
    auto gt = read_odometry(files.groundtruth);
    if (!gt) return std::unexpected(gt.error());
    truth = std::move(*gt);
  }
  auto events = open_event_file(files.events, options.open);
  if (!events) return std::unexpected(events.error());
  return std::make_unique<FileDevices>(files, std::move(*events), std::move(*odom), std::move(truth), options.realtime);
}

}  // namespace evtr::app
