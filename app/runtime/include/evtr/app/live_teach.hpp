#pragma once
/// The threaded live driver of a teach (DESIGN.md section 4, docs/runtime.md): a source thread
/// steps the devices and runs the teach pipeline; each node goes through a must-keep queue to a
/// writer thread that stores it (the map is never missing a node: a full queue holds the source
/// back); the control loop (the caller's thread) drives the robot at a fixed rate of the devices'
/// time: the world's scripted operator, or teleop commands from a front-end (`--drive teleop`),
/// or nothing for a recording (its robot was driven when it was recorded).

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "evtr/hw/clock.hpp"
#include "evtr/app/config.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/queues.hpp"
#include "evtr/app/runtime_commands.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/app/snapshot.hpp"

namespace evtr::app {

/// What `evtr teach` does.
struct LiveTeachOptions {
  bool teleop = false;              ///< --drive teleop: teleop commands drive (else the scripted operator; a recording drives itself)
  double control_rate_hz = 50.0;    ///< control loop and odometry log rate
  double teleop_timeout_s = 0.25;   ///< a teleop command stops the robot this long after it was sent
  double camera_stall_s = 0.5;      ///< no data from the camera for this long: fault
  double max_duration_s = 0.0;      ///< end the teach after this much of the devices' time (0: the scripted drive's budget, else none)
  std::size_t node_queue = 64;      ///< nodes the writer may fall behind by before the source waits
  bool overwrite = false;           ///< replace an existing map directory
  bool sync = true;                 ///< fsync the map as it is written
  MapFiles files;                   ///< the inputs map.yaml references (a recording's events and logs)
  const std::atomic<bool>* interrupt = nullptr;  ///< when set (Ctrl-C), the teach ends like teach_stop
  std::function<void(const RuntimeSnapshot&)> on_snapshot;  ///< every snapshot, on the control loop (must not block)
};

/// The simulator's part of a teach: the world and route (for the scripted operator, and written
/// with the map so that it repeats in the simulator), and the simulator's configuration.
struct SimTeachContext {
  sim::World world;       ///< the world
  sim::Route route;       ///< the route driven
  sim::SimConfig config;  ///< seed, cameras
};

/// What teach_devices() needs beyond the device grammar.
struct TeachDeviceOptions {
  bool teleop = false;      ///< the teach is driven by teleop (refused for a recording: it is not driven)
  std::uint64_t seed = 1;   ///< simulator seed
  double speed_mps = 0.0;   ///< simulator: drive speed (0: the route's)
  bool realtime = false;    ///< recording: paced by the clock (refused for the simulator: it always is)
  OpenOptions open;         ///< recording: how events.raw is opened
  const Clock* clock = nullptr;  ///< the robot (evk4 with scout:IFACE): its devices run on this clock, which outlives them
};

/// The devices of a teach and what goes with them.
struct TeachDevices {
  std::unique_ptr<Devices> devices;    ///< camera and base
  std::optional<SimTeachContext> sim;  ///< the simulator's world and route (none for a recording)
  MapFiles files;                      ///< a recording's files, absolute (map.yaml references them)
};

/// The devices of `spec` for a teach: the simulator of `world` (its route, or its first), put at
/// the route's start, or a recording. Errors name the flag (`--realtime`, `--drive`, `--source`).
Result<TeachDevices> teach_devices(const DeviceSpec& spec, const sim::World* world, const TeachDeviceOptions& options);

/// How a live teach ended.
struct LiveTeachSummary {
  std::uint32_t nodes = 0;          ///< map nodes stored
  std::uint32_t turning_nodes = 0;  ///< of which turning
  double length_m = 0.0;            ///< the map's length (odometry)
  double duration_s = 0.0;          ///< devices' time
  double wall_s = 0.0;              ///< wall-clock time
  std::uint64_t events = 0;         ///< events framed
  std::uint64_t frames = 0;         ///< frames made
  std::string ended_by;             ///< "the route is driven", "teach_stop", "interrupted", "the recording ended", or the fault
  bool fault = false;               ///< a device failed (the map is complete up to then)
  QueueStats node_queue;            ///< the must-keep queue to the writer
  double source_blocked_s = 0.0;    ///< time the source waited for the writer (a full node queue)
};

/// One live teach into `dir`. Thread contract: run() on one thread (the control loop; it owns the
/// source and writer threads and joins them before returning); post() and snapshot() from any.
class LiveTeach {
 public:
  /// A teach on `devices`; `sim` for the simulator (the scripted operator and the map's world),
  /// none for a recording. Errors for options it cannot run with and a map directory it may not use.
  static Result<std::unique_ptr<LiveTeach>> make(std::unique_ptr<Devices> devices, std::optional<SimTeachContext> sim,
                                                 const Config& config, const LiveTeachOptions& options, const Clock& clock,
                                                 const std::filesystem::path& dir);
  ~LiveTeach();
  LiveTeach(const LiveTeach&) = delete;
  LiveTeach& operator=(const LiveTeach&) = delete;

  /// Sends an operator command (teach_stop, teleop, estop, reset); carried out at the next tick.
  void post(RuntimeCommand command);
  /// The newest snapshot.
  std::shared_ptr<const RuntimeSnapshot> snapshot() const { return board_.get(); }
  /// Teaches until the route is driven, teach_stop, Ctrl-C, the recording's end or a fault, then
  /// finishes the map (complete, every node stored) and returns how it went.
  Result<LiveTeachSummary> run(const RunProgress& progress = {});
  /// The devices.
  Devices& devices() noexcept;

 private:
  struct Impl;
  explicit LiveTeach(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  SnapshotBoard board_;
};

}  // namespace evtr::app
