// The robot's devices (RobotDevices: the EVK4's LiveCamera and the Scout driver on one clock)
// under a live teach, with fakes for what this machine lacks: a camera that streams on its own
// thread with a clock 100 ppm fast and its own origin, and the simulated Scout firmware over the
// fake CAN link driving a plant. Driven by teleop in real time, as an operator would.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "evtr/app/devices.hpp"
#include "evtr/app/live_teach.hpp"
#include "evtr/hw/evk4/camera.hpp"
#include "evtr/hw/scout/fake_can.hpp"
#include "evtr/hw/scout/fake_robot.hpp"
#include "evtr/map/map_store.hpp"
#include "temp_dir.hpp"
#include "test_plant.hpp"

namespace fs = std::filesystem;
using namespace evtr;
using namespace evtr::app;

namespace {

// Streams 1000 random events every millisecond, stamped with its own skewed clock.
class StreamingCamera final : public evk4::CameraDevice {
 public:
  ~StreamingCamera() override { stop(); }
  const evk4::CameraInfo& info() const noexcept override { return info_; }
  Result<void> start(OnEvents on_events, OnError) override {
    thread_ = std::jthread([this, on_events](std::stop_token stop) {
      const auto t0 = std::chrono::steady_clock::now();
      std::mt19937 rng(3);
      std::vector<Event> batch(1000);
      for (auto next = t0; !stop.stop_requested(); next += std::chrono::milliseconds(1)) {
        std::this_thread::sleep_until(next);
        const double host_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
        const auto camera_us = static_cast<TimeUs>(host_us * (1.0 + 100e-6));
        for (std::size_t i = 0; i < batch.size(); ++i)
          batch[i] = Event{camera_us - static_cast<TimeUs>(batch.size() - 1 - i) / 2, static_cast<std::uint16_t>(rng() % 1280),
                           static_cast<std::uint16_t>(rng() % 720), static_cast<std::uint8_t>(rng() & 1)};
        on_events(batch);
      }
    });
    return {};
  }
  void stop() noexcept override {
    thread_.request_stop();
    if (thread_.joinable()) thread_.join();
  }

 private:
  evk4::CameraInfo info_{"FAKE4", "1.0", "test", "streaming", kImx636Geometry};
  std::jthread thread_;
};

}  // namespace

TEST(RobotDevices, ATeleopTeachOnTheRobotStoresNodesAtTheDriversOdometryAndTheCameraSettings) {
  test::TempDir dir;
  SteadyClock clock;
  // The Scout: the firmware and its plant on their own 5 ms loop.
  auto pair = scout::make_fake_can_pair();
  ASSERT_TRUE(pair.has_value());
  test::TestPlant plant;
  scout::FakeScoutRobot robot(std::move(pair->robot), plant);
  std::atomic<bool> stop_firmware{false};
  std::jthread firmware([&] {
    for (TimeUs t = clock.now_us(); !stop_firmware.load(); t += 5'000) {
      clock.wait_until(t, stop_firmware);
      plant.advance_to(clock.now_us());
      if (!robot.step(clock.now_us())) return;
    }
  });
  auto base = scout::ScoutBase::open(std::move(pair->host), clock, scout::ScoutOptions{});
  ASSERT_TRUE(base.has_value()) << base.error().message;
  evk4::CameraSettings settings;
  settings.biases.diff_on = 55;
  auto camera = evk4::LiveCamera::open(
      [](const std::string&, const evk4::CameraSettings&, const evk4::Biases&) -> Result<std::unique_ptr<evk4::CameraDevice>> {
        return std::unique_ptr<evk4::CameraDevice>(new StreamingCamera());
      },
      "", settings, clock);
  ASSERT_TRUE(camera.has_value()) << camera.error().message;
  auto devices = std::make_unique<RobotDevices>(std::move(*camera), std::move(*base), clock, "fake0");
  RobotDevices& robot_devices = *devices;
  EXPECT_FALSE(robot_devices.truth().has_value());

  LiveTeachOptions o;
  o.teleop = true;
  o.max_duration_s = 3.0;
  o.sync = false;
  auto teach = LiveTeach::make(std::move(devices), std::nullopt, Config{}, o, clock, dir / "map");
  ASSERT_TRUE(teach.has_value()) << teach.error().message;
  std::atomic<bool> done{false};
  std::jthread operator_thread([&] {  // the operator holds the stick forward, resending as teleop needs
    while (!done.load()) {
      (*teach)->post(TeleopCommand{0.5, 0.0});
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  auto run = (*teach)->run();
  done.store(true);
  operator_thread.join();
  ASSERT_TRUE(run.has_value()) << run.error().message;
  EXPECT_FALSE(run->fault) << run->ended_by;
  EXPECT_GE(run->nodes, 4u) << run->ended_by;  // about 1.2 m at 0.5 m/s after the ramp, a node every 0.2 m
  // The camera delivers about 1 Mev/s for 3 s and the runtime keeps up. Under a sanitizer it does
  // not (TSan: 24 M of the camera's events shed over a 37 s run; 1.27 M taken in another), which is
  // the ring's rule: refused and counted, in bounded memory. Either way nothing is lost uncounted.
#if !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
  EXPECT_GT(run->events, 2'000'000u);
  EXPECT_EQ(robot_devices.camera().dropped(), 0u);
#else
  EXPECT_GT(run->events, 0u);
  EXPECT_GT(run->events + robot_devices.camera().dropped(), 2'000'000u);
#endif
  EXPECT_NE(robot_devices.camera_status().find("evk4 FAKE4: "), std::string::npos) << robot_devices.camera_status();
  stop_firmware.store(true);
  firmware.join();

  auto map = load_map(dir / "map");
  ASSERT_TRUE(map.has_value()) << map.error().message;
  ASSERT_GE(map->nodes.size(), 4u);
  // The nodes stand where the driver's odometry (0x221 integrated) put them: on the plant's path.
  const double last_x = map->nodes.back().T_odom_base.x_m;
  EXPECT_GT(last_x, 0.6);
  EXPECT_LE(last_x, plant.truth().T_odom_base.x_m + 0.05);
  for (const MapNode& n : map->nodes) EXPECT_NEAR(n.T_odom_base.y_m, 0.0, 1e-3);
  // The camera's settings are saved with the map.
  auto saved = load_camera_settings(dir / "map");
  ASSERT_TRUE(saved.has_value()) << saved.error().message;
  EXPECT_EQ(saved->at("serial"), "FAKE4");
  EXPECT_EQ(saved->at("bias_diff_on"), "55");
  EXPECT_EQ(saved->at("bias_fo"), "-35");
  auto same = camera_settings_warning(*saved, *saved);
  EXPECT_FALSE(same.has_value());
  auto now = *saved;
  now["bias_diff_on"] = "40";
  EXPECT_EQ(camera_settings_warning(*saved, now).value_or(""),
            "the camera's settings differ from the map's (matching may suffer): bias_diff_on: 55 in the map, 40 now");
}
