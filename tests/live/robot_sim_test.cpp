// The robot's devices (RobotDevices: an EVK4 through LiveCamera and the Scout driver) on the
// simulator, for what this machine lacks: the simulator's event camera stands in for the EVK4
// (its events stamped by a camera clock 150 ppm fast with an origin of its own, delivered from a
// thread of the rig's as OpenEB's callback would be) and its robot for the Scout Mini (the
// simulated firmware over the fake CAN link). A map with no world and no ground truth, as one
// taught on the robot is, repeated the way the robot repeats it: judged by its mission, with the
// XTE measured here from the simulator's truth, which the runtime never sees.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>

#include "clock_stepper.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/hw/evk4/camera.hpp"
#include "evtr/hw/scout/fake_can.hpp"
#include "evtr/hw/scout/fake_robot.hpp"
#include "evtr/hw/sim/live_sim.hpp"
#include "evtr/metrics/run_evaluator.hpp"
#include "smoke_map.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace evtr::app {
namespace {

constexpr double kCameraPpm = 150.0;
constexpr TimeUs kCameraOrigin = 7'000'000;  // the camera's clock read 7 s when the simulator started

// The simulator as the robot: one thread steps it 5 ms at a time up to the pace clock (the
// test's ClockStepper moves it a control period per tick), exchanging the firmware's frames
// before each step and handing the camera's events to the camera device after it. The runtime,
// the driver and the camera run on the simulator's time (sim_clock()), which moves only once the
// simulator has produced it.
class SimRobotRig {
 public:
  SimRobotRig(sim::LiveSim& live, ManualClock& pace) : live_(live), pace_(pace), clock_(live) {
    auto pair = scout::make_fake_can_pair();
    EXPECT_TRUE(pair.has_value());
    host_ = std::move(pair->host);
    robot_ = std::make_unique<scout::FakeScoutRobot>(std::move(pair->robot), live_.base());
    EXPECT_TRUE(robot_->step(0).has_value());  // its frames are on the bus before the driver opens
  }
  ~SimRobotRig() { stop(); }

  const Clock& sim_clock() const noexcept { return clock_; }
  std::unique_ptr<scout::CanTransport> take_host_link() { return std::move(host_); }

  // The EVK4 stand-in: start() registers its callback with the rig.
  evk4::CameraOpener opener() {
    return [this](const std::string&, const evk4::CameraSettings&, const evk4::Biases&) -> Result<std::unique_ptr<evk4::CameraDevice>> {
      return std::unique_ptr<evk4::CameraDevice>(new Camera(*this));
    };
  }

  // Starts stepping; `driver` is the Scout driver reading the firmware's frames (the rig lets it
  // read each step's before time moves on, as ScoutFakeDevices does).
  void start(const scout::ScoutBase& driver) {
    thread_ = std::jthread([this, &driver](std::stop_token st) {
      while (!st.stop_requested()) {
        pace_.wait_until(live_.now_us() + 1, stop_flag_);
        if (stop_flag_.load()) return;
        const TimeUs target = pace_.now_us();
        while (live_.now_us() < target && !stop_flag_.load()) {
          const TimeUs now = live_.now_us();
          if (!robot_->step(now)) return;
          const std::uint64_t want = robot_->sent();
          const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
          while (driver.handled() < want && driver.link_ok() && std::chrono::steady_clock::now() < until)
            std::this_thread::sleep_for(std::chrono::microseconds(20));
          live_.step_to(std::min(target, now + 5'000), [&](std::span<const Event> ev, const OdometrySample&, const OdometrySample&) {
            std::lock_guard lock(mutex_);
            if (!on_events_ || ev.empty()) return;
            batch_.assign(ev.begin(), ev.end());
            for (Event& e : batch_)
              e.t_us = static_cast<TimeUs>(static_cast<double>(e.t_us + kCameraOrigin) * (1.0 + kCameraPpm * 1e-6));
            on_events_(batch_);
          });
        }
      }
    });
  }
  void stop() {
    stop_flag_.store(true);
    if (thread_.joinable()) thread_.join();
  }

 private:
  class Camera final : public evk4::CameraDevice {
   public:
    explicit Camera(SimRobotRig& rig) : rig_(rig) {}
    ~Camera() override { stop(); }
    const evk4::CameraInfo& info() const noexcept override { return info_; }
    Result<void> start(OnEvents on_events, OnError) override {
      std::lock_guard lock(rig_.mutex_);
      rig_.on_events_ = std::move(on_events);
      return {};
    }
    void stop() noexcept override {
      std::lock_guard lock(rig_.mutex_);
      rig_.on_events_ = nullptr;
    }

   private:
    SimRobotRig& rig_;
    evk4::CameraInfo info_{"SIM0001", "sim", "evtr", "the simulator's camera", kImx636Geometry};
  };

  sim::LiveSim& live_;
  ManualClock& pace_;
  SimClock clock_;
  std::unique_ptr<scout::CanTransport> host_;
  std::unique_ptr<scout::FakeScoutRobot> robot_;
  std::mutex mutex_;  // guards on_events_ and batch_
  evk4::CameraDevice::OnEvents on_events_;
  std::vector<Event> batch_;
  std::atomic<bool> stop_flag_{false};
  std::jthread thread_;
};

// The smoke map as the robot would have it: nodes and frames, no world, no ground truth.
fs::path robot_copy(const SimMap& map, const fs::path& dir) {
  fs::create_directories(dir);
  for (const auto& entry : fs::directory_iterator(map.dir)) {
    const std::string name = entry.path().filename().string();
    if (name == "sim.yaml" || name == "world.yaml" || name == "groundtruth.csv" || name == "odometry.csv") continue;
    fs::copy(entry.path(), dir / name, fs::copy_options::recursive);
  }
  return dir;
}

}  // namespace

// What one repeat holds, destroyed in a safe order whichever way the test leaves: the run ends
// (the stepper joins it), then the rig stops stepping, then the rest goes.
struct RobotRun {
  test::TempDir dir;
  ManualClock pace;
  std::unique_ptr<sim::LiveSim> live;
  std::unique_ptr<SimRobotRig> rig;
  std::unique_ptr<LiveRepeat> repeat;
  std::unique_ptr<test::ClockStepper<SimRepeatResult>> stepper;
  ~RobotRun() {
    stepper.reset();
    if (rig) rig->stop();
  }
};

TEST(RobotSim, TheRobotRepeatsAMapWithoutGroundTruthThroughTheCameraAndTheDriver) {
  auto smoke = test::live_smoke_map();
  ASSERT_TRUE(smoke) << "could not teach the smoke world";
  RobotRun run;
  const fs::path map_dir = robot_copy(*smoke, run.dir / "map");
  // Taught, say, with another bias_fo: the repeat starts with a warning that names it.
  std::map<std::string, std::string> taught = evk4::describe(evk4::Biases{}, evk4::CameraSettings{}, "SIM0001", "sim");
  taught["bias_fo"] = "-20";
  ASSERT_TRUE(save_camera_settings(map_dir, taught).has_value());
  auto map = load_repeat_map(map_dir);
  ASSERT_TRUE(map.has_value()) << map.error().message;
  ASSERT_FALSE(map->simulated());
  ASSERT_TRUE(map->truth.empty());

  LiveRepeatOptions o;
  o.run.seed = 2;
  o.run.speed_mps = smoke->teach_speed_mps;
  o.run.global_localisation = false;
  run.stepper = std::make_unique<test::ClockStepper<SimRepeatResult>>(run.pace, o.control_rate_hz);
  test::ClockStepper<SimRepeatResult>& stepper = *run.stepper;
  o.on_snapshot = stepper.hook();
  o.interrupt = stepper.interrupt();

  const sim::Route* route = smoke->world.find_route(smoke->route);
  ASSERT_NE(route, nullptr);
  auto simulator = sim::Simulator::make(smoke->world, repeat_sim_config(o.run), route->start);
  ASSERT_TRUE(simulator.has_value()) << simulator.error().message;
  run.live = std::make_unique<sim::LiveSim>(std::move(*simulator));
  sim::LiveSim& live = *run.live;
  run.rig = std::make_unique<SimRobotRig>(live, run.pace);
  SimRobotRig& rig = *run.rig;
  auto base = scout::ScoutBase::open(rig.take_host_link(), rig.sim_clock(), scout::ScoutOptions{});
  ASSERT_TRUE(base.has_value()) << base.error().message;
  const scout::ScoutBase& driver = **base;
  auto camera = evk4::LiveCamera::open(rig.opener(), "", evk4::CameraSettings{}, rig.sim_clock());
  ASSERT_TRUE(camera.has_value()) << camera.error().message;
  const evk4::LiveCamera& cam = **camera;
  auto devices = std::make_unique<RobotDevices>(std::move(*camera), std::move(*base), rig.sim_clock(), "fake0");
  auto repeat = LiveRepeat::make(*map, Config{}, o, run.dir / "run", rig.sim_clock(), std::move(devices));
  ASSERT_TRUE(repeat.has_value()) << repeat.error().message;
  run.repeat = std::move(*repeat);
  rig.start(driver);

  // The XTE from the simulator's truth at every tick, against the teach's.
  auto evaluator = RunEvaluator::make(smoke->truth);
  ASSERT_TRUE(evaluator.has_value());
  ASSERT_TRUE(stepper.start([l = run.repeat.get()] { return l->run(); }));
  const auto& log = stepper.last().log;
  EXPECT_TRUE(std::any_of(log.begin(), log.end(), [](const LogLine& l) {
    return l.message == "the camera's settings differ from the map's (matching may suffer): bias_fo: -20 in the map, -35 now";
  })) << (log.empty() ? "no log" : log.back().message);
  int ticks = 0;
  while (stepper.step() != nullptr && ++ticks < 3000) {
    const sim::SimTruth t = live.truth();
    ASSERT_TRUE(evaluator->add({live.now_us(), t.T_world_base.x_m, t.T_world_base.y_m}).has_value());
    ASSERT_FALSE(t.collided);
  }
  auto result = stepper.finish(10);
  ASSERT_TRUE(result.has_value());
  ASSERT_TRUE(result->has_value()) << result->error().message;
  const SimRepeatResult& r = **result;
  EXPECT_FALSE(r.has_truth);
  EXPECT_TRUE(r.evaluation.summary.success) << r.detail;
  EXPECT_GT(r.evaluation.summary.corrections, 100);
  auto truth = evaluator->finish({.reached_end = true}, r.evaluation.summary.corrections, 0, 0,
                                 [](const std::function<void(double)>&) -> Result<void> { return {}; });
  ASSERT_TRUE(truth.has_value());
  std::printf("robot on the simulator: %s, XTE mean %.2f cm, max %.2f cm (the simulator's truth), %ld corrections; %s\n",
              r.detail.c_str(), 100.0 * truth->xte.mean_m, 100.0 * truth->xte.max_m, static_cast<long>(r.evaluation.summary.corrections),
              cam.status().c_str());
  EXPECT_LE(truth->xte.mean_m, 0.05);
  EXPECT_EQ(cam.dropped(), 0u);
  // result.json says there was no ground truth rather than a zero XTE.
  std::ifstream json(run.dir / "run" / "result.json");
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"xte_mean_m\": null"), std::string::npos) << text;
}

}  // namespace evtr::app
