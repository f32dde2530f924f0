#pragma once
/// The live runtime's devices (docs/runtime.md, "Devices"): a camera, a robot base and, in the
/// simulator, ground truth, behind the one interface the live drivers use. `--source` names the
/// camera and `--base` the base:
///   --source sim:WORLD[:ROUTE]  the simulator in real time; --base sim (its default) is the same
///                               simulated robot, with ground truth
///   --base scout-fake           with sim: the Scout driver over a fake CAN link to a simulated
///                               firmware that drives the simulated robot
///   --source evk4[:SERIAL]      the EVK4 through OpenEB (the first camera, or by serial), with
///   --base scout:IFACE          the Scout Mini on a SocketCAN interface: the robot
///   --source file:DIR           a recording (events.raw, odometry.csv, groundtruth.csv when
///                               present: what `evtr sim record` writes), paced by the clock
///                               (--realtime) or as fast as it goes; --base file (its default)
///                               is the recording's odometry, and commands are recorded, not driven

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>

#include "evtr/app/framing.hpp"
#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/events/event.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/hw/clock.hpp"
#include "evtr/hw/evk4/camera.hpp"
#include "evtr/hw/scout/driver.hpp"
#include "evtr/hw/sim/live_sim.hpp"
#include "evtr/hw/sim/simulator.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::app {

/// Ground truth of the robot (the simulator's, or a recording's groundtruth.csv).
struct GroundTruth {
  Pose2 T_world_base;       ///< base pose in the world
  bool collided = false;    ///< it has hit something (simulator only)
  TimeUs collision_us = 0;  ///< when
};

/// A camera and a base. Thread contract: step_to() is called by one thread (the driver's source
/// thread, which owns the camera side); every other member may be called from any thread: the
/// base's command() and stop() from the control thread, its odometry() from any.
class Devices {
 public:
  /// Called by step_to() with events in time order and the odometry around them.
  using EventSink = std::function<void(std::span<const Event>, const OdometrySpan& odometry)>;

  virtual ~Devices() = default;

  /// Moves the devices' time to t_us, handing the camera's events up to then to `sink`. An error
  /// (a corrupt recording) ends the run; at the end of a recording it returns without moving.
  virtual Result<void> step_to(TimeUs t_us, const EventSink& sink) = 0;
  /// The devices' time now.
  virtual TimeUs now_us() const noexcept = 0;
  /// True once no more data will come (the end of a recording); never for the simulator.
  virtual bool ended() const noexcept = 0;
  /// True when the devices' time follows the clock (the simulator, --realtime); false when a
  /// recording goes as fast as it can be read.
  virtual bool paced() const noexcept = 0;
  /// True when the commands move the robot (the simulator, a real base); false for a recording.
  virtual bool driven() const noexcept = 0;
  /// The base.
  virtual RobotBase& base() noexcept = 0;
  /// Ground truth now, when the devices have it.
  virtual std::optional<GroundTruth> truth() const = 0;
  /// The camera's sensor geometry.
  virtual Geometry sensor() const noexcept = 0;
  /// One line each on the camera and the base, for the snapshot ("sim: ok", "file: 12.0 of 24.8 s").
  virtual std::string camera_status() const = 0;
  virtual std::string base_status() const = 0;
  /// The camera's settings in force (biases, ROI, ERC, serial), saved with a map and compared at
  /// a repeat; empty for cameras without settings (the simulator's, a recording's).
  virtual std::map<std::string, std::string> camera_settings() const { return {}; }
};

/// A parsed `--source` / `--base` pair.
struct DeviceSpec {
  enum class Kind { sim, file, evk4 };
  /// The base: the source's own (sim, file), the Scout driver over a fake CAN link to the
  /// simulated firmware, which drives the simulator's robot (`--base scout-fake`), or the Scout
  /// on a CAN interface (`--base scout:IFACE`, with the EVK4).
  enum class Base { own, scout_fake, scout };
  Kind kind = Kind::sim;
  std::string world;            ///< sim: the world's name
  std::string route;            ///< sim: the route (empty: the map's)
  std::filesystem::path dir;    ///< file: the recording
  std::string serial;           ///< evk4: the camera's serial (empty: the first found)
  Base base = Base::own;        ///< the base
  std::string can_interface;    ///< scout: the SocketCAN interface ("can0")
  evk4::CameraSettings camera;  ///< evk4: biases, ROI, ERC (the config's camera section)
  scout::ScoutOptions scout;    ///< a Scout base's driver options (the config's scout_options())
  std::filesystem::path can_log;  ///< a Scout base logs its CAN traffic here, candump -l (empty: nowhere)
};

/// Parses `--source` and `--base` (empty: the source's own base). Errors name the flag: an
/// unknown scheme, a base that cannot go with the source (scout:IFACE goes with evk4 and evk4
/// with it), and evk4 in a build without OpenEB ("built without OpenEB (see docs/hardware.md)").
Result<DeviceSpec> parse_devices(const std::string& source, const std::string& base);

/// The simulator as devices: one simulated robot, its camera half stepped by the source thread
/// and its base half driven by the control thread (sim::LiveSim), with ground truth.
class SimDevices final : public Devices {
 public:
  /// The world with `config`, the robot starting at `start`.
  static Result<std::unique_ptr<SimDevices>> make(const sim::World& world, const sim::SimConfig& config, const Pose2& start);
  explicit SimDevices(std::unique_ptr<sim::LiveSim> live, Geometry sensor) : live_(std::move(live)), sensor_(sensor) {}

  Result<void> step_to(TimeUs t_us, const EventSink& sink) override;
  TimeUs now_us() const noexcept override { return live_->now_us(); }
  bool ended() const noexcept override { return false; }
  bool paced() const noexcept override { return true; }
  bool driven() const noexcept override { return true; }
  RobotBase& base() noexcept override { return live_->base(); }
  std::optional<GroundTruth> truth() const override;
  Geometry sensor() const noexcept override { return sensor_; }
  std::string camera_status() const override;
  std::string base_status() const override;
  /// The simulator behind: to unplug the camera or cut the base link (tests, demonstrations).
  sim::LiveSim& live_sim() noexcept { return *live_; }

 private:
  std::unique_ptr<sim::LiveSim> live_;
  Geometry sensor_;
};

/// The simulator's time as a clock, for drivers that run beside it (the Scout driver's TX loop
/// and link timeout follow the simulated robot, however fast the simulator runs).
class SimClock final : public Clock {
 public:
  explicit SimClock(const sim::LiveSim& live) : live_(live) {}
  TimeUs now_us() const noexcept override { return live_.now_us(); }
  /// Polls every 0.5 ms of real time.
  void wait_until(TimeUs t_us, const std::atomic<bool>& cancel) const override;

 private:
  const sim::LiveSim& live_;
};

/// The simulator's camera with a Scout base (`--base scout-fake`): the driver (ScoutBase) over a
/// fake CAN link to the simulated firmware (FakeScoutRobot), which drives the simulator's robot.
/// Every command and every odometry reading passes as CAN frames: the firmware reads the host's
/// frames and sends its feedback as the source thread steps the simulator, and camera frames get
/// the driver's odometry. Thread contract: as Devices; the firmware's buttons from any thread.
class ScoutFakeDevices final : public Devices {
 public:
  /// The world with `config`, the robot at `start`, the driver with `options`; `can_log`
  /// (empty: none) gets every frame both ways. Errors: the driver did not open.
  static Result<std::unique_ptr<ScoutFakeDevices>> make(const sim::World& world, const sim::SimConfig& config, const Pose2& start,
                                                        const scout::ScoutOptions& options, const std::filesystem::path& can_log);
  ~ScoutFakeDevices() override;

  Result<void> step_to(TimeUs t_us, const EventSink& sink) override;
  TimeUs now_us() const noexcept override { return live_->now_us(); }
  bool ended() const noexcept override { return false; }
  bool paced() const noexcept override { return true; }
  bool driven() const noexcept override { return true; }
  RobotBase& base() noexcept override { return *driver_; }
  std::optional<GroundTruth> truth() const override;
  Geometry sensor() const noexcept override { return sensor_; }
  std::string camera_status() const override;
  std::string base_status() const override;

  /// The simulated robot's RC transmitter takes (true) or gives back authority; applied at the
  /// next step. Any thread.
  void set_rc_authority(bool rc) noexcept { rc_.store(rc ? 1 : 0); }
  /// Its e-stop button pressed (true) or released. Any thread.
  void set_estop(bool pressed) noexcept { estop_.store(pressed ? 1 : 0); }
  /// Its CAN cable pulled (true: no feedback, commands unheard) or back. Any thread.
  void pull_cable(bool pulled) noexcept { cable_.store(pulled ? 1 : 0); }
  /// The driver (its status, odometry_at).
  const scout::ScoutBase& driver() const noexcept { return *driver_; }
  /// The newest 0x111 the firmware heard, and its control mode, as of the last step. Any thread.
  scout::MotionCommand firmware_command() const;
  scout::ControlMode firmware_mode() const;

 private:
  struct Parts;
  explicit ScoutFakeDevices(std::unique_ptr<Parts> parts);
  Result<void> step_robot(TimeUs t_us);

  std::unique_ptr<Parts> parts_;  // the simulator, its clock and the firmware: destroyed after the driver
  sim::LiveSim* live_ = nullptr;
  Geometry sensor_;
  scout::ScoutBase* driver_ = nullptr;
  std::atomic<int> rc_{-1}, estop_{-1}, cable_{-1};  // presses not applied yet (-1: none)
  mutable std::mutex heard_mutex_;  // guards the two below, written by step_robot()
  scout::MotionCommand heard_{};
  scout::ControlMode heard_mode_ = scout::ControlMode::standby;
};

/// The simulator's devices for `spec` (its base: the simulator's own, or scout-fake).
Result<std::unique_ptr<Devices>> make_sim_devices(const DeviceSpec& spec, const sim::World& world, const sim::SimConfig& config,
                                                  const Pose2& start);

/// The robot (`--source evk4[:SERIAL] --base scout:IFACE`): the EVK4 (evk4::LiveCamera, its
/// events on the host's clock) and the Scout driver (scout::ScoutBase), on one clock. step_to()
/// hands on the camera's events up to t with the driver's odometry around them; the lockstep
/// keeps t behind the clock, so the camera's events for it have arrived. No ground truth.
/// Thread contract: as Devices.
class RobotDevices final : public Devices {
 public:
  /// Over an open camera and base that both run on `clock`, which must outlive them; `name` is
  /// the base's interface for messages ("can0").
  RobotDevices(std::unique_ptr<evk4::LiveCamera> camera, std::unique_ptr<scout::ScoutBase> base, const Clock& clock, std::string name);

  Result<void> step_to(TimeUs t_us, const EventSink& sink) override;
  TimeUs now_us() const noexcept override { return now_us_.load(); }
  bool ended() const noexcept override { return false; }
  bool paced() const noexcept override { return true; }
  bool driven() const noexcept override { return true; }
  RobotBase& base() noexcept override { return *base_; }
  std::optional<GroundTruth> truth() const override { return std::nullopt; }
  Geometry sensor() const noexcept override { return camera_->info().geometry; }
  std::string camera_status() const override { return camera_->status(); }
  std::string base_status() const override;
  std::map<std::string, std::string> camera_settings() const override { return camera_->settings_in_force(); }
  /// The camera and the driver (their counters, the driver's status).
  const evk4::LiveCamera& camera() const noexcept { return *camera_; }
  const scout::ScoutBase& driver() const noexcept { return *base_; }

 private:
  std::unique_ptr<evk4::LiveCamera> camera_;
  std::unique_ptr<scout::ScoutBase> base_;  // after the camera: destroyed first, sending zero
  const Clock& clock_;
  std::string name_;
  std::atomic<TimeUs> now_us_{0};
  std::vector<Event> events_;  // the source thread's
};

/// The robot's devices for `spec` (evk4 with scout:IFACE) on `clock` (which must outlive them):
/// OpenEB's camera with spec.camera, the Scout driver with spec.scout over SocketCAN. Errors: the
/// camera or the CAN interface could not be opened, or the robot did not answer (each named).
Result<std::unique_ptr<Devices>> make_robot_devices(const DeviceSpec& spec, const Clock& clock);

/// camera.yaml beside a map (docs/map-format.md): the camera settings in force during the teach
/// (Devices::camera_settings()), one `key: value` line each. Written atomically; nothing for
/// an empty `settings`.
Result<void> save_camera_settings(const std::filesystem::path& map_dir, const std::map<std::string, std::string>& settings);
/// Reads a map's camera.yaml; empty when the map has none (taught in the simulator or from a
/// recording). Errors name the file.
Result<std::map<std::string, std::string>> load_camera_settings(const std::filesystem::path& map_dir);
/// The warning a repeat starts with when its camera's settings differ from the map's (naming
/// each), or nothing when they agree or either side has none.
std::optional<std::string> camera_settings_warning(const std::map<std::string, std::string>& map,
                                                   const std::map<std::string, std::string>& now);

/// What a recording is replayed with.
struct FileDeviceOptions {
  bool realtime = false;    ///< paced by the clock (otherwise as fast as it goes)
  OpenOptions open;         ///< how events.raw is opened
};

/// The files of a recording directory (events.raw, odometry.csv, groundtruth.csv when present).
struct RecordingFiles {
  std::filesystem::path events, odometry, groundtruth;  ///< groundtruth empty when absent
};

/// Finds a recording's files in `dir` (errors name what is missing).
Result<RecordingFiles> find_recording(const std::filesystem::path& dir);

/// A recording as devices: the files find_recording() finds in `dir`, or the files given.
Result<std::unique_ptr<Devices>> make_file_devices(const std::filesystem::path& dir, const FileDeviceOptions& options);
Result<std::unique_ptr<Devices>> make_file_devices(const RecordingFiles& files, const FileDeviceOptions& options);

}  // namespace evtr::app
