// What a run records while it goes: RunRecorder streams trajectory.csv and corrections.csv into
// the run directory and evaluates sample by sample, as the whole run would.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "evtr/app/run_recorder.hpp"
#include "evtr/metrics/summary.hpp"
#include "temp_dir.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<TrackSample> teach_line() {
  std::vector<TrackSample> t;
  for (int i = 0; i <= 500; ++i) t.push_back({i * 20'000, 0.01 * i, 0.0});
  return t;
}

TEST(RunRecorder, StreamsTheRowsAndEvaluatesThemAsTheWholeRunWould) {
  test::TempDir dir;
  const auto teach = teach_line();
  auto made = RunRecorder::make(dir / "run", teach);
  ASSERT_TRUE(made) << made.error().message;
  RunRecorder& rec = *made;
  EXPECT_TRUE(fs::exists(dir / "run" / "trajectory.csv.partial"));
  EXPECT_TRUE(fs::exists(dir / "run" / "corrections.csv.partial"));
  std::vector<TrackSample> repeat;
  for (int i = 0; i < 6000; ++i) {  // more rows than the plot series keeps
    TrajectoryRow row;
    row.t_us = i * 1'000;
    row.truth = {0.001 * i, 0.02 * std::sin(0.01 * i), 0.1};
    row.odom = {0.001 * i + 1e-4, 0.0, 0.2};
    row.goal = i / 100;
    row.nearest = i / 10;
    row.v_mps = 0.5;
    rec.trajectory(row);
    repeat.push_back({row.t_us, row.truth.x_m, row.truth.y_m});
  }
  CorrectionRow c{1'000, 1'300, 300.0, 4, {}, {{3, -1.5, 0.25, 120.0}, {4, 2.0, 0.5, 240.5}}};
  c.correction.applied = true;
  c.correction.u = 0.5;
  c.correction.best_node = 4;
  c.correction.best_score = 0.5;
  c.correction.dtheta_rad = 0.01;
  rec.correction(c);
  for (int i = 0; i < 3; ++i) rec.latency(10.0 * (i + 1));
  CandidateMatch a, b;
  a.score = 0.2, a.rho = 50.0, b.score = 0.6, b.rho = 40.0;
  const std::vector<CandidateMatch> ms{a, b};
  rec.best(ms);
  rec.best({});
  SimRepeatResult res;
  ASSERT_TRUE(rec.finish({.reached_end = true}, 1, res));

  EXPECT_FALSE(fs::exists(dir / "run" / "trajectory.csv.partial"));
  const std::string traj = slurp(dir / "run" / "trajectory.csv");
  EXPECT_EQ(traj.substr(0, traj.find('\n') + 1),
            "t_us,odom_x_m,odom_y_m,odom_yaw_rad,gt_x_m,gt_y_m,gt_yaw_rad,goal,goal_x_m,goal_y_m,goal_yaw_rad,nearest_node,"
            "v_cmd_mps,w_cmd_radps\n");
  EXPECT_NE(traj.find("\n1000,0.00110,0.00000,0.20000,0.00100,0.00020,0.10000,0,0.00000,0.00000,0.00000,0,0.5000,0.0000\n"),
            std::string::npos);
  EXPECT_EQ(std::count(traj.begin(), traj.end(), '\n'), 6001);
  EXPECT_EQ(slurp(dir / "run" / "corrections.csv"),
            "frame_t_us,t_us,latency_us,goal,applied,u,best_node,best_score,dtheta_rad,drho,rotation_rad,shift_m,candidates\n"
            "1000,1300,300.0,4,1,0.5000,4,0.5000,0.01000,0.0000,0.000000,0.000000,3:-1.5:0.2500:120;4:2:0.5000:240.5\n");

  // The evaluation and the statistics, as if every value had been kept.
  std::vector<double> lat{10.0, 20.0, 30.0};
  auto whole = evaluate_run({teach, repeat, {.reached_end = true}, 1, lat});
  ASSERT_TRUE(whole);
  EXPECT_EQ(res.evaluation.summary.xte_mean_m, whole->summary.xte_mean_m);
  EXPECT_EQ(res.evaluation.summary.xte_std_m, whole->summary.xte_std_m);
  EXPECT_EQ(res.evaluation.summary.xte_max_m, whole->summary.xte_max_m);
  EXPECT_EQ(res.evaluation.progress_m, whole->progress_m);
  EXPECT_EQ(res.evaluation.summary.match_latency_us_p50, 20.0);
  EXPECT_EQ(res.evaluation.summary.match_latency_us_p99, 30.0);
  EXPECT_EQ(res.best_rho_p50, 40.0);   // the best candidate is the highest score's, not the highest rho's
  EXPECT_EQ(res.best_score_p50, 0.6);
  // Bounded series for the plots, ending at the last row.
  EXPECT_LE(res.trajectory_series.size(), 4097u);
  EXPECT_GE(res.trajectory_series.size(), 2048u);
  EXPECT_EQ(res.trajectory_series.back().t_us, 5'999'000);
  EXPECT_LE(res.evaluation.samples.size(), 4097u);
  ASSERT_EQ(res.correction_series.size(), 1u);
  EXPECT_TRUE(res.correction_series[0].candidates.empty());
  EXPECT_EQ(res.correction_series[0].correction.dtheta_rad, 0.01);
}

TEST(RunRecorder, ErrorsNameTheDirectoryAndTheSample) {
  test::TempDir dir;
  std::ofstream(dir / "file") << "x";
  auto bad = RunRecorder::make(dir / "file" / "run", teach_line());
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("cannot create directory"), std::string::npos) << bad.error().message;
  EXPECT_FALSE(RunRecorder::make({}, teach_line()));
  auto rec = RunRecorder::make(dir / "run", teach_line());
  ASSERT_TRUE(rec);
  TrajectoryRow row;
  row.truth.x_m = std::nan("");
  rec->trajectory(row);
  SimRepeatResult res;
  auto done = rec->finish({}, 0, res);
  ASSERT_FALSE(done);
  EXPECT_EQ(done.error().message, "repeat sample 0 has a non-finite position");
}

}  // namespace
}  // namespace evtr::app
