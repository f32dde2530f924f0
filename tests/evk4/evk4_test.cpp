// The EVK4's pure parts: its settings against the IMX636's ranges, Metavision .bias files, the
// settings saved with a map and compared, camera time onto the host clock with a skewed camera,
// and LiveCamera over a fake device: events in host time, drops counted, an unplugged camera
// looked for again every second. The OpenEB adapter itself needs OpenEB and a camera.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include "evtr/hw/evk4/camera.hpp"
#include "evtr/hw/evk4/settings.hpp"
#include "evtr/hw/evk4/time_sync.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace evtr;
using namespace evtr::evk4;

TEST(Evk4Settings, DefaultsAreThePapersBiasesAndPass) {
  const CameraSettings s;
  EXPECT_EQ(s.biases, (Biases{40, 40, -35, 0, 0}));
  EXPECT_TRUE(check(s).has_value());
  EXPECT_TRUE(warnings(s.biases).empty());
  EXPECT_FALSE(s.roi());
}

TEST(Evk4Settings, OutOfRangeValuesNameTheKeyAndTheRange) {
  CameraSettings s;
  s.biases.fo = 300;
  ASSERT_FALSE(check(s).has_value());
  EXPECT_EQ(check(s).error().message, "camera.bias_fo: 300 is outside the IMX636's -150..200");
  s = {};
  s.biases.hpf = -1;
  EXPECT_NE(check(s).error().message.find("camera.bias_hpf: -1"), std::string::npos);
  s = {};
  s.roi_width = 100;  // height 0
  EXPECT_NE(check(s).error().message.find("both 0"), std::string::npos);
  s.roi_height = 100;
  s.roi_x = 1200;
  EXPECT_NE(check(s).error().message.find("does not fit the 1280x720 sensor"), std::string::npos);
  s = {};
  s.erc_mev_s = -1;
  EXPECT_NE(check(s).error().message.find("camera.erc_mev_s"), std::string::npos);
  // Allowed but not recommended: passes, with a warning.
  s = {};
  s.biases.diff_off = -100;
  EXPECT_TRUE(check(s).has_value());
  ASSERT_EQ(warnings(s.biases).size(), 1u);
  EXPECT_NE(warnings(s.biases)[0].find("bias_diff_off -100"), std::string::npos);
}

TEST(Evk4Settings, ABiasFileReplacesTheBiasesItNames) {
  test::TempDir dir;
  const fs::path file = dir.path() / "night.bias";
  std::ofstream(file) << "% camera integrator Prophesee\n% evk4\n60     % bias_diff_on\n0x14 % bias_hpf\n\n";
  auto b = read_bias_file(file);
  ASSERT_TRUE(b.has_value()) << b.error().message;
  EXPECT_EQ(*b, (Biases{60, 40, -35, 20, 0}));
  CameraSettings s;
  s.bias_file = file.string();
  EXPECT_EQ(effective_biases(s).value(), *b);
}

TEST(Evk4Settings, ABadBiasFileNamesTheLine) {
  test::TempDir dir;
  const auto error_of = [&](const std::string& name, const std::string& text) {
    const fs::path file = dir.path() / name;
    std::ofstream(file) << text;
    auto b = read_bias_file(file);
    return b ? std::string("no error") : b.error().message;
  };
  EXPECT_NE(error_of("a.bias", "40 % bias_diff_on\nforty % bias_fo\n").find("a.bias:2: 'forty' is not a number"), std::string::npos);
  EXPECT_NE(error_of("b.bias", "40 % bias_colour\n").find("b.bias:1: 'bias_colour' is not one of"), std::string::npos);
  EXPECT_NE(error_of("c.bias", "299 % bias_diff\n").find("evtr does not change it"), std::string::npos);
  EXPECT_NE(error_of("d.bias", "400 % bias_fo\n").find("d.bias:1: bias_fo 400 is outside the IMX636's -150..200"), std::string::npos);
  EXPECT_NE(error_of("e.bias", "40 bias_fo\n").find("is not 'VALUE % bias_name'"), std::string::npos);
  EXPECT_NE(error_of("f.txt", "40 % bias_fo\n").find("ends in .bias"), std::string::npos);
  EXPECT_NE(read_bias_file(dir.path() / "none.bias").error().message.find("cannot open"), std::string::npos);
}

TEST(Evk4Settings, TheMapsSettingsAndTodaysDifferByName) {
  CameraSettings s;
  const auto map = describe(s.biases, s, "00050423", "4.2");
  EXPECT_EQ(map.at("bias_fo"), "-35");
  EXPECT_EQ(map.at("roi"), "off");
  EXPECT_EQ(map.at("erc_mev_s"), "off");
  EXPECT_TRUE(differences(map, map).empty());
  CameraSettings t = s;
  t.biases.fo = -20;
  t.roi_width = 640, t.roi_height = 360, t.roi_x = 320, t.roi_y = 180;
  const auto now = describe(t.biases, t, "00050423", "4.2");
  const auto d = differences(map, now);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0], "bias_fo: -35 in the map, -20 now");
  EXPECT_EQ(d[1], "roi: off in the map, 640x360+320+180 now");
  EXPECT_EQ(differences({}, {{"serial", "1"}}), std::vector<std::string>{"serial: not in the map, 1 now"});
}

// A camera whose clock runs 200 ppm fast (or slow) against the host's, and batches that reach
// the host 0.3 to 4 ms after their newest event: mapped times stay within 1.5 ms of the host
// time each event happened at, for a minute, and never go backwards. A fixed offset from the
// first batch would be 12 ms off by the end.
TEST(Evk4TimeSync, FollowsASkewedCameraClockWithoutItsJitter) {
  for (const double ppm : {200.0, -200.0}) {
    CameraTimeSync sync;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> delay_us(300.0, 4000.0);
    const TimeUs camera_start_on_host = 5'000'000;  // the camera's 0 is the host's 5 s
    TimeUs last = 0;
    double worst = 0.0, fixed_worst = 0.0;
    TimeUs first_offset = 0;
    for (TimeUs host_event = camera_start_on_host + 1000; host_event < camera_start_on_host + 60'000'000; host_event += 1000) {
      const auto camera_t = static_cast<TimeUs>(std::llround(static_cast<double>(host_event - camera_start_on_host) * (1.0 + ppm * 1e-6)));
      const TimeUs arrival = host_event + static_cast<TimeUs>(delay_us(rng));
      sync.observe(camera_t, arrival);
      if (first_offset == 0) first_offset = sync.offset_us();
      const TimeUs mapped = sync.to_host(camera_t);
      ASSERT_GE(mapped, last);
      last = mapped;
      if (host_event > camera_start_on_host + 2'000'000) {  // after the first window
        worst = std::max(worst, std::abs(static_cast<double>(mapped - host_event)));
        fixed_worst = std::max(fixed_worst, std::abs(static_cast<double>(camera_t + first_offset - host_event)));
      }
    }
    EXPECT_LT(worst, 1500.0) << ppm << " ppm";
    EXPECT_GT(fixed_worst, 8000.0) << ppm << " ppm";
  }
}

TEST(Evk4TimeSync, ARestartedCameraClockKeepsHostTimesMonotonic) {
  CameraTimeSync sync;
  sync.observe(10'000'000, 10'001'000);
  EXPECT_EQ(sync.to_host(10'000'000), 10'001'000);
  sync.reset();  // replugged: the camera counts from 0 again
  sync.observe(1'000, 12'002'000);
  EXPECT_EQ(sync.offset_us(), 12'001'000);
  EXPECT_EQ(sync.to_host(1'000), 12'002'000);
}

namespace {

// A camera that sends what the test gives it, on the test's thread (standing for the SDK's).
struct FakeCamera final : CameraDevice {
  CameraInfo info_{"FAKE01", "9.9", "test", "fake", {64, 48}};
  OnEvents on_events;
  OnError on_error;
  bool started = false;
  const CameraInfo& info() const noexcept override { return info_; }
  Result<void> start(OnEvents e, OnError err) override {
    on_events = std::move(e);
    on_error = std::move(err);
    started = true;
    return {};
  }
  void stop() noexcept override { started = false; }
};

struct Opener {
  int opened = 0, refuse = 0;  // refuse: the next opens that fail (unplugged)
  FakeCamera* last = nullptr;
  CameraSettings settings_seen;
  Biases biases_seen;
  CameraOpener fn() {
    return [this](const std::string&, const CameraSettings& s, const Biases& b) -> Result<std::unique_ptr<CameraDevice>> {
      if (refuse > 0) {
        --refuse;
        return fail(ErrorCode::not_found, "evk4: no camera");
      }
      ++opened;
      settings_seen = s;
      biases_seen = b;
      auto cam = std::make_unique<FakeCamera>();
      last = cam.get();
      return std::unique_ptr<CameraDevice>(std::move(cam));
    };
  }
};

LiveCameraOptions small() {
  LiveCameraOptions o;
  o.capacity_events = 4096;
  return o;
}

std::vector<Event> batch(TimeUs t0, int n) {
  std::vector<Event> ev;
  for (int i = 0; i < n; ++i) ev.push_back(Event{t0 + i, static_cast<std::uint16_t>(i % 64), 3, 1});
  return ev;
}

}  // namespace

TEST(Evk4LiveCamera, EventsComeInHostTimeUpToTheTimeAsked) {
  ManualClock clock;
  clock.set(1'000'000);
  Opener opener;
  auto cam = LiveCamera::open(opener.fn(), "", CameraSettings{}, clock, small());
  ASSERT_TRUE(cam.has_value()) << cam.error().message;
  ASSERT_TRUE(opener.last->started);
  EXPECT_EQ(opener.biases_seen, Biases{});
  // The camera's t = 100 arrives at host 1.000100 s: the offset is 1 s.
  clock.set(1'000'100);
  opener.last->on_events(batch(0, 101));
  std::vector<Event> out;
  (*cam)->take_until(1'000'050, out);
  ASSERT_EQ(out.size(), 51u);
  EXPECT_EQ(out.front().t_us, 1'000'000);
  EXPECT_EQ(out.back().t_us, 1'000'050);
  out.clear();
  (*cam)->take_until(1'000'100, out);
  EXPECT_EQ(out.size(), 50u);  // the rest, kept until asked for
  EXPECT_TRUE((*cam)->connected());
  EXPECT_NE((*cam)->status().find("evk4 FAKE01: "), std::string::npos) << (*cam)->status();
  EXPECT_EQ((*cam)->settings_in_force().at("serial"), "FAKE01");
  EXPECT_EQ((*cam)->settings_in_force().at("firmware"), "9.9");
}

TEST(Evk4LiveCamera, AFullRingRefusesBatchesAndCountsThem) {
  ManualClock clock;
  Opener opener;
  LiveCameraOptions o;
  o.capacity_events = 100;
  auto cam = LiveCamera::open(opener.fn(), "", CameraSettings{}, clock, o);
  ASSERT_TRUE(cam.has_value());
  opener.last->on_events(batch(0, 80));
  opener.last->on_events(batch(80, 80));  // does not fit: refused whole
  EXPECT_EQ((*cam)->dropped(), 80u);
  EXPECT_NE((*cam)->status().find("80 dropped"), std::string::npos) << (*cam)->status();
}

// A runtime that falls behind (it asks for an early time while the camera streams on) holds at
// most the ring's capacity: the ring fills and refuses the camera's batches, counted.
TEST(Evk4LiveCamera, ARuntimeThatFallsBehindHoldsBoundedMemoryAndCountsTheDrops) {
  ManualClock clock;
  Opener opener;
  auto cam = LiveCamera::open(opener.fn(), "", CameraSettings{}, clock, small());
  ASSERT_TRUE(cam.has_value());
  std::vector<Event> out;
  for (int i = 0; i < 100; ++i) {
    clock.set(1'000 * (i + 1));
    opener.last->on_events(batch(1'000 * i, 1'000));
    (*cam)->take_until(0, out);  // the runtime is stuck at t = 0
  }
  EXPECT_TRUE(out.empty());
  // At most 4096 wait on this side and 4096 in the ring; every other event was refused and counted.
  for (int i = 0; i < 3; ++i) (*cam)->take_until(1'000'000, out);  // the runtime catches up
  EXPECT_LE(out.size(), 2 * 4096u);
  EXPECT_GT(out.size(), 4096u);
  EXPECT_EQ((*cam)->dropped() + out.size(), 100'000u);
}

TEST(Evk4LiveCamera, AnUnpluggedCameraIsLookedForEverySecond) {
  ManualClock clock;
  clock.set(1'000'000);
  Opener opener;
  auto cam = LiveCamera::open(opener.fn(), "FAKE01", CameraSettings{}, clock, small());
  ASSERT_TRUE(cam.has_value());
  opener.last->on_events(batch(0, 10));
  opener.last->on_error("USB device disconnected");
  std::vector<Event> out;
  (*cam)->take_until(2'000'000, out);
  EXPECT_EQ(out.size(), 10u);  // what came before it went is not lost
  EXPECT_FALSE((*cam)->connected());
  EXPECT_NE((*cam)->status().find("unplugged (USB device disconnected); looking for it every 1 s"), std::string::npos) << (*cam)->status();
  opener.refuse = 1;  // still unplugged at the first retry
  clock.set(1'500'000);
  (*cam)->take_until(2'000'000, out);
  EXPECT_EQ(opener.opened, 1);  // not yet: a second has not passed
  clock.set(2'000'000);
  (*cam)->take_until(2'000'000, out);
  EXPECT_FALSE((*cam)->connected());
  EXPECT_NE((*cam)->status().find("evk4: no camera"), std::string::npos) << (*cam)->status();
  clock.set(3'000'000);
  (*cam)->take_until(3'000'000, out);
  EXPECT_TRUE((*cam)->connected());
  EXPECT_EQ(opener.opened, 2);
  EXPECT_EQ((*cam)->reopened(), 1u);
  // Its clock started again from 0: the events map onto the host's time after the old ones.
  out.clear();
  opener.last->on_events(batch(0, 5));
  (*cam)->take_until(3'000'000, out);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_GE(out.front().t_us, 2'999'990);
}

TEST(Evk4LiveCamera, BadSettingsNeverReachTheDevice) {
  ManualClock clock;
  Opener opener;
  CameraSettings s;
  s.biases.refr = 999;
  auto cam = LiveCamera::open(opener.fn(), "", s, clock);
  ASSERT_FALSE(cam.has_value());
  EXPECT_NE(cam.error().message.find("camera.bias_refr: 999"), std::string::npos);
  EXPECT_EQ(opener.opened, 0);
}

TEST(Evk4OpenEb, WithoutOpenEbTheCameraSaysSoInOneLine) {
  if (built_with_openeb()) GTEST_SKIP() << "this build has OpenEB " << openeb_version();
  auto cam = open_openeb_camera("", CameraSettings{}, Biases{});
  ASSERT_FALSE(cam.has_value());
  EXPECT_EQ(cam.error().message, "built without OpenEB (see docs/hardware.md)");
  EXPECT_EQ(list_cameras().error().message, "built without OpenEB (see docs/hardware.md)");
}
