#pragma once
/// The simulator: a world, a Scout Mini and its cameras on one virtual clock, stepped as fast as
/// the machine allows. Adapters expose it through core's interfaces (EventSource, GrayFrameSource,
/// RobotBase), exactly as files and real devices are exposed.

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/events/event_source.hpp"
#include "evtr/frames/gray_source.hpp"
#include "evtr/hw/sim/event_camera.hpp"
#include "evtr/hw/sim/parallel.hpp"
#include "evtr/hw/sim/renderer.hpp"
#include "evtr/hw/sim/robot.hpp"
#include "evtr/hw/sim/scene.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::sim {

/// Everything that parameterises a simulation run (saved with every dataset).
struct SimConfig {
  std::uint64_t seed = 1;                 ///< run seed: fixed pattern, noise, odometry errors
  Geometry sensor = kImx636Geometry;      ///< event sensor size (1280x720)
  PinholeConfig camera{};                 ///< render size, FOV, mounting
  bool events = true;                     ///< simulate the event camera
  std::optional<EventCameraConfig> event_camera;  ///< default: the world's day / night preset
  double max_flow_px = 1.0;               ///< adaptive step: image motion per render, render pixels (docs/worlds.md)
  TimeUs min_step_us = 100;               ///< shortest render step
  TimeUs max_step_us = 33'333;            ///< longest render step (at least 30 Hz, as ESIM)
  bool gray = true;                       ///< simulate the conventional camera
  double gray_rate_hz = 30.0;             ///< its frame rate
  double gray_noise_dn = 0.0;             ///< its read noise (DN); < 0 = automatic (2 day, 6 night)
  TimeUs physics_step_us = 5'000;         ///< step when no camera needs a render
  RobotConfig robot{};                    ///< the base
  int threads = 1;                        ///< 1 or 2 threads for rendering and events (same results; 2 pays only on an otherwise idle machine)

  /// The event camera parameters in force for a world.
  EventCameraConfig event_camera_for(const World& world) const noexcept;
};

/// Counters of a run.
struct SimStats {
  std::uint64_t steps = 0;       ///< clock steps
  std::uint64_t renders = 0;     ///< renders (event and / or gray camera)
  std::uint64_t events = 0;      ///< events produced
  std::uint64_t gray_frames = 0; ///< conventional frames produced
};

/// The simulation. The stepping thread owns it and everything it returns; inside a step, one
/// helper thread (ForkJoin2) renders and detects events for the right half of the columns.
class Simulator {
 public:
  /// Builds the scene and cameras and puts the robot at `start` at time 0.
  static Result<std::unique_ptr<Simulator>> make(const World& world, const SimConfig& config, const Pose2& start);

  /// Sets the velocity command (clamped to the robot's limits) from now on.
  void command(const VelocityCommand& cmd) noexcept;
  /// Sets the robot's velocity at once (no acceleration ramp), e.g. to start a tool moving.
  void set_velocity(const VelocityCommand& vel) noexcept {
    if (!collided_) robot_.set_velocity(vel);
  }
  /// Steps the clock up to t_us (no-op when t_us is not in the future).
  void advance_to(TimeUs t_us);
  /// Steps one adaptive step (at most max_step_us).
  void step();

  /// Virtual time now.
  TimeUs now_us() const noexcept { return now_us_; }
  /// Ground-truth base pose.
  const Pose2& truth() const noexcept { return robot_.truth(); }
  /// Newest odometry reading.
  const OdometrySample& odometry() const noexcept { return robot_.odometry(); }
  /// The robot model.
  const SimRobot& robot() const noexcept { return robot_; }
  /// True once the footprint has touched a wall or prop; the robot then stays stopped.
  bool collided() const noexcept { return collided_; }
  /// When the collision happened.
  TimeUs collision_us() const noexcept { return collision_us_; }

  /// Events produced and not yet taken, in time order; the caller clears what it consumed.
  std::vector<Event>& pending_events() noexcept { return events_; }
  /// Conventional frames produced and not yet taken.
  std::deque<GrayFrame>& pending_gray() noexcept { return gray_; }
  /// The last rendered linear image (render size).
  std::span<const float> image() const noexcept { return image_; }
  /// Renders the view from an arbitrary camera pose into `out` (does not touch the clock).
  void render_at(const Pose2& T_world_camera, std::span<float> out) noexcept { renderer_.render(T_world_camera, out); }

  /// The world, scene, configuration and counters.
  const World& world() const noexcept { return scene_->world(); }
  /// The scene.
  const Scene& scene() const noexcept { return *scene_; }
  /// The configuration.
  const SimConfig& config() const noexcept { return config_; }
  /// Event camera model (stats, geometry).
  const EventCamera* event_camera() const noexcept { return event_cam_ ? &*event_cam_ : nullptr; }
  /// Counters.
  const SimStats& stats() const noexcept { return stats_; }
  /// The conventional camera's exposure gain (linear intensity multiplier).
  float gray_gain() const noexcept { return gray_gain_; }
  /// The camera pose in the world now.
  Pose2 camera_pose() const noexcept { return robot_.truth() * config_.camera.T_base_camera(); }

 private:
  Simulator(std::unique_ptr<Scene> scene, Renderer renderer, const SimConfig& config, const Pose2& start);
  void step_until(TimeUs limit_us);
  void render_now();
  void render_and_detect();

  std::unique_ptr<Scene> scene_;
  Renderer renderer_;
  std::unique_ptr<ForkJoin2> fork_;
  SimConfig config_;
  SimRobot robot_;
  std::optional<EventCamera> event_cam_;
  std::vector<float> image_;
  std::vector<Event> events_;
  std::deque<GrayFrame> gray_;
  std::vector<GrayFrame> gray_pool_;
  Rng gray_rng_;
  float gray_gain_ = 1.0f;
  double gray_noise_ = 0.0;
  TimeUs now_us_ = 0;
  TimeUs next_odom_us_ = 0;
  std::uint64_t odom_ticks_ = 0;
  std::uint64_t gray_index_ = 0;
  TimeUs next_gray_us_ = 0;
  double flow_px_s_ = 0.0;
  bool collided_ = false;
  TimeUs collision_us_ = -1;
  SimStats stats_;
};

/// The simulated event camera as an EventSource: read() steps the simulator when it has no
/// events, so a consumer that only pulls events drives the clock.
class SimEventSource final : public EventSource {
 public:
  /// Reads from `sim` (not owned) until `end_us`.
  SimEventSource(Simulator& sim, TimeUs end_us);
  Geometry geometry() const noexcept override;                        ///< the sensor
  Encoding encoding() const noexcept override { return Encoding::evt3; }  ///< what recordings use
  Result<std::size_t> read(std::span<Event> out) override;            ///< steps as needed
  bool at_end() const noexcept override { return at_end_; }          ///< past end_us or collided
  SourceStats stats() const noexcept override { return stats_; }      ///< events delivered
  void take_triggers(std::vector<TriggerEvent>&) override {}          ///< none
  const std::string& name() const noexcept override { return name_; } ///< "simulator"

 private:
  Simulator& sim_;
  TimeUs end_us_;
  std::size_t head_ = 0;
  bool at_end_ = false;
  SourceStats stats_;
  std::string name_ = "simulator";
};

/// The simulated conventional camera as a GrayFrameSource.
class SimGraySource final : public GrayFrameSource {
 public:
  /// Reads from `sim` (not owned) until `end_us`.
  SimGraySource(Simulator& sim, TimeUs end_us);
  Result<bool> read(GrayFrame& out) override;                          ///< steps as needed
  double rate_hz() const noexcept override;                            ///< the configured rate
  const std::string& name() const noexcept override { return name_; } ///< "simulator"

 private:
  Simulator& sim_;
  TimeUs end_us_;
  std::string name_ = "simulator";
};

/// The simulated Scout Mini as a RobotBase.
class SimBase final : public RobotBase {
 public:
  /// Drives `sim` (not owned).
  explicit SimBase(Simulator& sim) : sim_(sim) {}
  Result<void> command(const VelocityCommand& cmd) override;        ///< errors after a collision
  Result<OdometrySample> odometry() override;                       ///< newest 50 Hz reading
  BaseLimits limits() const noexcept override;                      ///< the Scout Mini's
  bool link_ok() const noexcept override { return true; }           ///< in-process: always
  Result<void> stop() override { return command({}); }              ///< zero command
  const std::string& name() const noexcept override { return name_; }  ///< "simulator"

 private:
  Simulator& sim_;
  std::string name_ = "simulator";
};

}  // namespace evtr::sim
