// evtr map build / info / validate, run as a user runs them, on a small recording made here.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "evtr/events/file_writer.hpp"
#include "evtr/map/map_store.hpp"
#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

constexpr int kEvents = 300'000;
constexpr TimeUs kEventPeriodUs = 10;  // 100 kev/s: 3 s of recording

// The route: 2 s straight at 1 m/s along x, then 1 s turning on the spot at 1 rad/s.
Pose2 route_pose(double t_s) {
  if (t_s <= 2.0) return {t_s, 0.0, 0.0};
  return {2.0, 0.0, t_s - 2.0};
}

// A 256x144 recording of random events, one every 10 us, and the simulator's odometry.csv.
void make_dataset(const fs::path& dir, bool sim_columns = true) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> x(0, 255), y(0, 143), p(0, 1);
  std::vector<Event> events(kEvents);
  for (int i = 0; i < kEvents; ++i)
    events[static_cast<std::size_t>(i)] = {i * kEventPeriodUs, static_cast<std::uint16_t>(x(rng)),
                                            static_cast<std::uint16_t>(y(rng)), static_cast<std::uint8_t>(p(rng))};
  auto w = create_event_writer(dir / "teach.raw", Encoding::evt3, {256, 144});
  ASSERT_TRUE(w) << w.error().message;
  ASSERT_TRUE((*w)->write(events));
  ASSERT_TRUE((*w)->close());
  std::ofstream odom(dir / "odometry.csv");
  odom << (sim_columns ? "t_us,x_m,y_m,yaw_rad,v_mps,w_radps\n" : "yaw_rad,t_us,x_m,y_m\n");
  for (TimeUs t = 0; t <= 3'000'000; t += 20'000) {
    const Pose2 pose = route_pose(to_seconds(t));
    if (sim_columns)
      odom << fmt::format("{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", t, pose.x_m, pose.y_m, pose.yaw_rad, 1.0, 0.0);
    else
      odom << fmt::format("{:.6f},{},{:.6f},{:.6f}\n", pose.yaw_rad, t, pose.x_m, pose.y_m);
  }
}

std::string build_args(const TempDir& d, const std::string& out, const std::string& extra = "") {
  return "map build --events " + q(d / "teach.raw") + " --odom " + q(d / "odometry.csv") + " --out " + q(d / out) +
         " --n-events 2000 --stride 200 " + extra;
}

TEST(MapCli, BuildInfoValidate) {
  TempDir d;
  make_dataset(d.path());
  auto r = run_cli(build_args(d, "map"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Frames every 2 ms from t = 20 ms: nodes at x = 0.02 + 0.2 k up to 1.82 m (10), then one
  // 0.18 m further at 15 deg of the turn (normal: more than half a step) and two turning nodes
  // at 30 and 45 deg (the turn ends at 57 deg).
  EXPECT_NE(r.out.find("13 nodes (2 turning)"), std::string::npos) << r.out;

  r = run_cli("map info --json " + q(d / "map"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["nodes"], 13);
  EXPECT_EQ(j["turning_nodes"], 2);
  EXPECT_EQ(j["complete"], true);
  EXPECT_NEAR(j["length_m"].get<double>(), 1.98, 0.01);
  EXPECT_EQ(j["sensor"]["width"], 256);
  EXPECT_EQ(j["frame"]["width"], 64);
  EXPECT_EQ(j["frame"]["height"], 36);
  EXPECT_EQ(j["n_events"], 2000);
  EXPECT_EQ(j["stride_events"], 200);
  EXPECT_EQ(j["window"], "count");
  EXPECT_DOUBLE_EQ(j["delta_d_m"].get<double>(), 0.2);
  EXPECT_EQ(j["files"]["teach_events"], (d / "teach.raw").string());
  EXPECT_TRUE(fs::exists(d / "map/config.yaml"));

  r = run_cli("map info " + q(d / "map"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("13 (2 turning)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("complete"), std::string::npos) << r.out;

  r = run_cli("map validate " + q(d / "map"));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("13 nodes, 0 errors, 0 warnings"), std::string::npos) << r.out;

  auto m = load_map(d / "map");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->nodes[10].kind, NodeKind::normal);
  EXPECT_NEAR(m->nodes[10].T_odom_base.yaw_rad, 15.0 * std::numbers::pi / 180.0, 0.01);
  EXPECT_EQ(m->nodes[11].kind, NodeKind::turning);
}

TEST(MapCli, BuildOptionsForceCopyAndHeaderOrder) {
  TempDir d;
  make_dataset(d.path(), false);  // only the four columns, in another order
  ASSERT_EQ(run_cli(build_args(d, "map")).exit_code, 0);
  auto r = run_cli(build_args(d, "map"));
  EXPECT_NE(r.exit_code, 0);  // exists
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  // Delta_d 0.5 m and Delta_alpha 90 deg: x = 0.02, 0.52, 1.02, 1.52, and nothing in the turn.
  r = run_cli(build_args(d, "map", "--force --copy-inputs --delta-d 0.5 --delta-alpha-deg 90"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("4 nodes (0 turning)"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(d / "map/teach.raw"));
  EXPECT_TRUE(fs::exists(d / "map/odometry.csv"));
  const json j = json::parse(run_cli("map info --json " + q(d / "map")).out);
  EXPECT_EQ(j["files"]["teach_events"], "teach.raw");
  EXPECT_DOUBLE_EQ(j["delta_alpha_deg"].get<double>(), 90.0);

  std::ofstream(d / "bad.csv") << "t,x,y\n0,0,0\n";
  r = run_cli("map build --events " + q(d / "teach.raw") + " --odom " + q(d / "bad.csv") + " --out " + q(d / "m2"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("bad.csv:1:"), std::string::npos) << r.err;
}

TEST(MapCli, ValidateReportsFileAndLineAndFails) {
  TempDir d;
  make_dataset(d.path());
  ASSERT_EQ(run_cli(build_args(d, "map")).exit_code, 0);
  // A broken line 4 and a missing frame.
  std::string csv = slurp(d / "map/nodes.csv");
  std::size_t pos = 0;
  for (int i = 0; i < 3; ++i) pos = csv.find('\n', pos) + 1;
  csv.insert(pos, "garbage\n");
  std::ofstream(d / "map/nodes.csv", std::ios::trunc) << csv;
  fs::remove(d / "map/frames/000005.png");
  auto r = run_cli("map validate " + q(d / "map"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find((d / "map/nodes.csv").string() + ":4: error:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find((d / "map/frames/000005.png").string() + ": error: missing frame"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("evtr: error:"), std::string::npos) << r.err;
  r = run_cli("map validate --json " + q(d / "map"));
  EXPECT_EQ(r.exit_code, 1);
  const json j = json::parse(r.out);
  EXPECT_GE(j["errors"].get<int>(), 2);
  EXPECT_EQ(j["issues"][0]["line"], 4);

  r = run_cli("map info " + q(d / "nowhere"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("no such map directory"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace evtr::test
