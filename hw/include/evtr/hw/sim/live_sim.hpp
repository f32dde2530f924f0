#pragma once
/// The simulator as live devices (docs/runtime.md): one simulated robot with two halves, the
/// camera (events, produced as the source thread steps the world) and the base (a RobotBase:
/// commands in, odometry out, from the control thread). A later base driver (CAN to a simulated
/// firmware) can replace the base half while the camera half stays.

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>

#include "evtr/control/robot_base.hpp"
#include "evtr/hw/sim/simulator.hpp"

namespace evtr::sim {

/// Ground truth of the simulated robot, for the runtime's observer.
struct SimTruth {
  TimeUs t_us = 0;           ///< simulated time
  Pose2 T_world_base;        ///< base pose in the world
  bool collided = false;     ///< it has hit something
  TimeUs collision_us = 0;   ///< when
};

/// The simulator behind the live runtime. Thread contract: step_to() is called by one thread
/// (the source thread, which owns the Simulator); base() and truth() may be called from any
/// thread (a mutex guards the command, the newest odometry and the ground truth).
class LiveSim {
 public:
  /// Called by step_to() for each step's events, with the odometry before and after the step.
  using EventSink = std::function<void(std::span<const Event>, const OdometrySample& before, const OdometrySample& after)>;

  /// Takes over a simulator; commands are applied every `step_us` of simulated time.
  LiveSim(std::unique_ptr<Simulator> sim, TimeUs step_us = 5'000);

  /// Steps the world to t_us (simulated time) with the base half's newest command, `step_us` at a
  /// time, handing each step's events to `sink`. Source thread only.
  void step_to(TimeUs t_us, const EventSink& sink);
  /// Simulated time now (any thread).
  TimeUs now_us() const noexcept { return now_us_.load(std::memory_order_acquire); }
  /// The base half (any thread).
  RobotBase& base() noexcept { return base_; }
  /// Ground truth now (any thread).
  SimTruth truth() const;
  /// The simulator (source thread only).
  Simulator& simulator() noexcept { return *sim_; }

  /// Unplugs (true) or plugs back (false) the simulated camera: while unplugged, step_to() moves
  /// the world but delivers no camera data. Any thread.
  void unplug_camera(bool unplugged) noexcept { camera_unplugged_.store(unplugged); }
  /// True while the camera is unplugged.
  bool camera_unplugged() const noexcept { return camera_unplugged_.load(); }
  /// Cuts (true) or restores (false) the simulated base link: while cut, commands and odometry
  /// fail, and the robot stops by its own watchdog 500 ms after the cut (as the Scout Mini's
  /// firmware does after its last command). Any thread.
  void cut_base_link(bool cut) noexcept { link_cut_.store(cut); }
  /// True while the base link is cut.
  bool base_link_cut() const noexcept { return link_cut_.load(); }

 private:
  class Base final : public RobotBase {
   public:
    explicit Base(LiveSim& owner) : owner_(owner) {}
    Result<void> command(const VelocityCommand& cmd) override;
    Result<OdometrySample> odometry() override;
    BaseLimits limits() const noexcept override;
    bool link_ok() const noexcept override { return !owner_.link_cut_.load(); }
    Result<void> stop() override { return command({}); }
    const std::string& name() const noexcept override { return name_; }

   private:
    LiveSim& owner_;
    std::string name_ = "sim";
  };

  std::unique_ptr<Simulator> sim_;
  TimeUs step_us_;
  Base base_;
  mutable std::mutex mutex_;  // guards command_, odometry_, truth_
  VelocityCommand command_{};
  OdometrySample odometry_;
  SimTruth truth_;
  BaseLimits limits_;
  std::atomic<TimeUs> now_us_{0};
  std::atomic<bool> camera_unplugged_{false}, link_cut_{false};
  TimeUs cut_since_us_ = -1;  // source thread: when step_to() first saw the link cut
};

}  // namespace evtr::sim
