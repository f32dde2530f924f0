// Recording a run (RecordingDevices, docs/runtime.md "Recording"): what the devices deliver is
// written in the layout `--source file:DIR` reads, nothing dropped, and a failed write ends the
// run with its error.

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include "evtr/app/devices.hpp"
#include "evtr/app/logs.hpp"
#include "evtr/app/recording.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/hw/sim/world.hpp"
#include "temp_dir.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

std::unique_ptr<Devices> smoke_devices() {
  auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
  EXPECT_TRUE(world) << world.error().message;
  sim::SimConfig sc;
  sc.seed = 2;
  sc.gray = false;
  auto dev = SimDevices::make(*world, sc, world->routes.front().start);
  EXPECT_TRUE(dev) << dev.error().message;
  (*dev)->base().command({0.6, 0.2}).value();
  return std::move(*dev);
}

TEST(Recording, WritesWhatTheDevicesDeliverAsARecordingThatReplays) {
  test::TempDir dir;
  auto rec = RecordingDevices::make(smoke_devices(), dir.path() / "rec");
  ASSERT_TRUE(rec) << rec.error().message;
  std::uint64_t seen = 0;
  for (TimeUs t = 20'000; t <= 2'000'000; t += 20'000)
    ASSERT_TRUE((*rec)->step_to(t, [&](std::span<const Event> ev, const OdometrySpan&) { seen += ev.size(); }));
  EXPECT_NE((*rec)->camera_status().find("recording"), std::string::npos);
  auto stats = (*rec)->finish();
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_GT(seen, 100'000u);
  EXPECT_EQ(stats->events, seen);  // every event the pipeline saw is in the file
  EXPECT_NEAR(static_cast<double>(stats->odometry), 100.0, 2.0);  // the base's 50 Hz readings for 2 s
  EXPECT_GT(stats->truth, 100u);

  // The layout --source file:DIR reads, and the same events back.
  auto files = find_recording(dir.path() / "rec");
  ASSERT_TRUE(files) << files.error().message;
  EXPECT_FALSE(files->groundtruth.empty());
  auto reader = open_event_file(files->events);
  ASSERT_TRUE(reader) << reader.error().message;
  std::vector<Event> buf(1 << 16);
  std::uint64_t back = 0;
  for (;;) {
    auto n = (*reader)->read(buf);
    ASSERT_TRUE(n) << n.error().message;
    if (*n == 0) break;
    back += *n;
  }
  EXPECT_EQ(back, seen);
  auto odom = read_odometry(files->odometry);
  ASSERT_TRUE(odom) << odom.error().message;
  EXPECT_GT(odom->back().pose.x_m, 0.5);  // it drove
  auto replay = make_file_devices(dir.path() / "rec", {});
  EXPECT_TRUE(replay) << replay.error().message;
}

TEST(Recording, RefusesToOverwriteARecording) {
  test::TempDir dir;
  {
    auto rec = RecordingDevices::make(smoke_devices(), dir.path());
    ASSERT_TRUE(rec);
  }
  auto again = RecordingDevices::make(smoke_devices(), dir.path());
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("already holds a recording"), std::string::npos) << again.error().message;
}

// A disk that is full (/dev/full): the run ends with the error naming the recording, not with
// events quietly lost.
TEST(Recording, AFailedWriteEndsTheRunWithItsError) {
  test::TempDir dir;
  fs::create_symlink("/dev/full", dir.path() / "events.raw");
  auto rec = RecordingDevices::make(smoke_devices(), dir.path(), true);
  ASSERT_TRUE(rec) << rec.error().message;
  Result<void> step;
  for (TimeUs t = 20'000; t <= 5'000'000 && step; t += 20'000) step = (*rec)->step_to(t, {});
  ASSERT_FALSE(step);
  EXPECT_NE(step.error().message.find("recording " + dir.path().string()), std::string::npos) << step.error().message;
  auto done = (*rec)->finish();
  EXPECT_FALSE(done);
}

}  // namespace
}  // namespace evtr::app
