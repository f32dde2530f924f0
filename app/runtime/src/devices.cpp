// The live runtime's devices: the simulator (LiveSim's two halves) and a recording (docs/runtime.md).
#include "evtr/app/devices.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <vector>

#include <fmt/format.h>

#include "evtr/app/logs.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// The grammar

Result<DeviceSpec> parse_devices(const std::string& source, const std::string& base) {
  DeviceSpec d;
  if (source.rfind("sim:", 0) == 0) {
    const std::string spec = source.substr(4);
    const auto colon = spec.find(':');
    d.kind = DeviceSpec::Kind::sim;
    d.world = spec.substr(0, colon);
    d.route = colon == std::string::npos ? "" : spec.substr(colon + 1);
    if (d.world.empty()) return fail(ErrorCode::invalid_argument, "--source " + source + ": expected sim:WORLD[:ROUTE]");
    if (!base.empty() && base != "sim")
      return fail(ErrorCode::invalid_argument, fmt::format("--base {}: with --source sim: the base is the simulator's (sim)", base));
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
  if (source.rfind("evk4", 0) == 0)
    return fail(ErrorCode::unsupported, fmt::format("--source {}: not available yet; the live runtime runs on the simulator "
                                                    "(sim:WORLD) and on recordings (file:DIR) for now (docs/runtime.md)",
                                                    source));
  return fail(ErrorCode::invalid_argument, fmt::format("--source {}: expected sim:WORLD[:ROUTE] or file:DIR", source));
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

std::optional<GroundTruth> SimDevices::truth() const {
  const sim::SimTruth t = live_->truth();
  return GroundTruth{t.T_world_base, t.collided, t.collision_us};
}

std::string SimDevices::camera_status() const { return live_->camera_unplugged() ? "sim: unplugged" : "sim: ok"; }

std::string SimDevices::base_status() const {
  if (live_->base_link_cut()) return "sim: link cut";
  return live_->truth().collided ? "sim: collided" : "sim: ok";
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
