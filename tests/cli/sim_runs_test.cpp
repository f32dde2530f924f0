// evtr sim teach / sim repeat, run as a user runs them: one teach of the smoke world for the
// suite, odometry-only repeats of it (under a second each), their output files, and one-line
// errors with exit code 1 for bad arguments.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "built_once.hpp"
#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string first_line(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

std::size_t line_count(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

class SimRunsCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    // Taught once per build of evtr (each test runs in its own process under ctest).
    cache_ = test::built_once("sim-runs-smoke", EVTR_CLI, [](const fs::path& p) {
      const CliResult r = run_cli("sim teach --world smoke --out " + q(p / "map"));
      std::ofstream(p / "teach.out") << r.out;
      std::ofstream(p / "teach.err") << r.err;
      return r.exit_code == 0;
    });
    teach_ = std::make_unique<CliResult>();
    teach_->exit_code = cache_.empty() ? 1 : 0;
    if (!cache_.empty()) teach_->out = slurp(cache_ / "teach.out");
  }
  static void TearDownTestSuite() {
    teach_.reset();
    dir_.reset();
  }
  void SetUp() override { ASSERT_EQ(teach_->exit_code, 0) << teach_->out << teach_->err; }

  static fs::path d() { return dir_->path(); }
  static fs::path map() { return cache_ / "map"; }

  // The sim repeat command line of the smoke map with the odometry method into `out`.
  static std::string repeat_args(const fs::path& out, const std::string& more = "") {
    return "sim repeat --map " + q(map()) + " --method odom --out " + q(out) + (more.empty() ? "" : " " + more);
  }

  // Exit code 1 and exactly one "evtr: error: ..." line on stderr mentioning `what`.
  static void expect_error(const CliResult& r, const std::string& what) {
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_EQ(r.err.rfind("evtr: error: ", 0), 0u) << r.err;
    EXPECT_EQ(line_count(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << "expected '" << what << "' in: " << r.err;
  }

  static inline std::unique_ptr<TempDir> dir_;
  static inline std::unique_ptr<CliResult> teach_;
  static inline fs::path cache_;
};

TEST_F(SimRunsCli, TeachWritesAMapAndPrintsItsNodes) {
  EXPECT_NE(teach_->out.find(" nodes ("), std::string::npos) << teach_->out;
  EXPECT_NE(teach_->out.find("smoke"), std::string::npos) << teach_->out;
  for (const char* f : {"map.yaml", "nodes.csv", "groundtruth.csv", "odometry.csv", "world.yaml", "sim.yaml"})
    EXPECT_TRUE(fs::exists(map() / f)) << f;
  EXPECT_TRUE(fs::is_directory(map() / "frames"));
  // The smoke route is 17 m with Delta_d = 0.2 m: about 85 nodes, plus the turning nodes.
  std::istringstream in(teach_->out.substr(teach_->out.find(": ") + 2));
  int nodes = 0;
  in >> nodes;
  EXPECT_GT(nodes, 70) << teach_->out;
  EXPECT_LT(nodes, 130) << teach_->out;
}

TEST_F(SimRunsCli, TeachRefusesAnExistingMapWithoutForce) {
  const auto r = run_cli("sim teach --world smoke --out " + q(map()));
  expect_error(r, "--force");
}

TEST_F(SimRunsCli, OdometryRepeatWritesResultsCsvsAndPlots) {
  const fs::path out = d() / "run-odom";
  const auto r = run_cli(repeat_args(out, "--fixed-latency-us 100"));
  // 0 on success, 3 when the repeat ran but did not succeed (odometry alone may drift).
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 3) << r.exit_code << r.out << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_NE(r.out.find("odom on smoke"), std::string::npos) << r.out;

  std::ifstream in(out / "result.json");
  ASSERT_TRUE(in) << "no result.json";
  const json j = json::parse(in);
  for (const char* key : {"success", "failure_reason", "length_fraction", "xte_mean_m", "xte_std_m", "xte_max_m",
                          "corrections", "correction_rate_hz", "match_latency_us_p50", "match_latency_us_p99"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["success"].get<bool>(), r.exit_code == 0);
  EXPECT_EQ(j["failure_reason"].is_null(), r.exit_code == 0);
  EXPECT_EQ(j["corrections"].get<int>(), 0);  // odometry only
  EXPECT_EQ(j["method"], "odom");
  EXPECT_GT(j["length_fraction"].get<double>(), 0.3);
  EXPECT_LE(j["length_fraction"].get<double>(), 1.0);
  EXPECT_GE(j["xte_max_m"].get<double>(), j["xte_mean_m"].get<double>());

  EXPECT_EQ(first_line(out / "trajectory.csv"),
            "t_us,odom_x_m,odom_y_m,odom_yaw_rad,gt_x_m,gt_y_m,gt_yaw_rad,goal,goal_x_m,goal_y_m,goal_yaw_rad,nearest_node,"
            "v_cmd_mps,w_cmd_radps");
  EXPECT_EQ(first_line(out / "corrections.csv"),
            "frame_t_us,t_us,latency_us,goal,applied,u,best_node,best_score,dtheta_rad,drho,rotation_rad,shift_m,candidates");
  EXPECT_GT(line_count(slurp(out / "trajectory.csv")), 100u);
  for (const char* png : {"trajectory.png", "xte.png"}) {
    const std::string bytes = slurp(out / png);
    ASSERT_GT(bytes.size(), 8u) << png;
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << png;
  }

  // Deterministic: the same run again gives the same result.json except the wall-clock time.
  const fs::path again = d() / "run-odom-again";
  const auto r2 = run_cli(repeat_args(again, "--fixed-latency-us 100"));
  EXPECT_EQ(r2.exit_code, r.exit_code);
  std::ifstream in2(again / "result.json");
  json j2 = json::parse(in2);
  json j1 = j;
  j1.erase("wall_s");
  j2.erase("wall_s");
  EXPECT_EQ(j1, j2);
  EXPECT_EQ(slurp(out / "trajectory.csv"), slurp(again / "trajectory.csv"));
}

TEST_F(SimRunsCli, RepeatReplacesAnExistingRunWithForce) {
  const fs::path out = d() / "run-force";
  fs::create_directories(out);
  std::ofstream(out / "stale.txt") << "x";
  const auto r = run_cli(repeat_args(out, "--force --no-plots --fixed-latency-us 100"));
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 3) << r.out << r.err;
  EXPECT_FALSE(fs::exists(out / "stale.txt"));
  EXPECT_TRUE(fs::exists(out / "result.json"));
  EXPECT_FALSE(fs::exists(out / "trajectory.png"));
}

TEST_F(SimRunsCli, RepeatFailsOffRouteWhenTheRobotLeavesThePath) {
  // Odometry alone drifts off the taught path: with a 5 cm bound the run stops as off_route long
  // before it would hit a wall, and says how far off it was.
  const fs::path out = d() / "run-off-route";
  const auto r = run_cli(repeat_args(out, "--no-plots --fixed-latency-us 100 --off-route-m 0.05"));
  ASSERT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_NE(r.out.find("left the taught path"), std::string::npos) << r.out;
  const json j = json::parse(slurp(out / "result.json"));
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_EQ(j["failure_reason"], "off_route");
  EXPECT_GT(j["xte_max_m"].get<double>(), 0.05);
  EXPECT_LT(j["xte_max_m"].get<double>(), 0.10);  // stopped as soon as it crossed the bound
}

TEST_F(SimRunsCli, RepeatErrors) {
  {
    SCOPED_TRACE("unknown method");
    expect_error(run_cli("sim repeat --map " + q(map()) + " --method teleport --out " + q(d() / "e1")), "teleport");
  }
  {
    SCOPED_TRACE("missing map");
    expect_error(run_cli("sim repeat --map " + q(d() / "no-such-map") + " --method odom --out " + q(d() / "e2")), "no-such-map");
  }
  {
    SCOPED_TRACE("not a sim map");
    const fs::path bogus = d() / "not-a-map";
    fs::create_directories(bogus);
    std::ofstream(bogus / "notes.txt") << "hello\n";
    expect_error(run_cli("sim repeat --map " + q(bogus) + " --method odom --out " + q(d() / "e3")), "not-a-map");
  }
  {
    SCOPED_TRACE("existing non-empty --out");
    const fs::path full = d() / "full";
    fs::create_directories(full);
    std::ofstream(full / "keep.txt") << "mine\n";
    expect_error(run_cli(repeat_args(full)), "--force");
    EXPECT_EQ(slurp(full / "keep.txt"), "mine\n");
  }
  for (const char* bad : {"1,2", "a,b,c", "1,2,3,4", "1,2,nan"}) {
    SCOPED_TRACE(std::string("bad --start '") + bad + "'");
    expect_error(run_cli(repeat_args(d() / "e5", std::string("--start '") + bad + "'")), "--start");
  }
  {
    SCOPED_TRACE("negative --off-route-m");
    expect_error(run_cli(repeat_args(d() / "e6", "--off-route-m -1")), "--off-route-m");
  }
  {
    SCOPED_TRACE("--laps on a route that does not close");
    const fs::path keep = d() / "laps-keep";
    fs::create_directories(keep);
    std::ofstream(keep / "keep.txt") << "mine\n";
    const auto r = run_cli(repeat_args(keep, "--laps 2 --force"));
    expect_error(r, "--laps 2: the route of ");
    EXPECT_NE(r.err.find("does not close on itself: its last node is "), std::string::npos) << r.err;
    EXPECT_EQ(slurp(keep / "keep.txt"), "mine\n");  // refused before --force replaced anything
  }
  {
    SCOPED_TRACE("--laps 0");
    expect_error(run_cli(repeat_args(d() / "e7", "--laps 0")), "--laps");
  }
  {
    SCOPED_TRACE("live --laps on a route that does not close");
    expect_error(run_cli("repeat --map " + q(map()) + " --source sim:smoke --laps 3 --out " + q(d() / "e8")),
                 "--laps 3: the route of ");
  }
  for (const char* never : {"e1", "e2", "e3", "e5", "e6", "e7", "e8"}) EXPECT_FALSE(fs::exists(d() / never)) << never;
}

}  // namespace
}  // namespace evtr::test
