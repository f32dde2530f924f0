#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "evtr/app/suite.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) out.push_back(cur), cur.clear();
    else cur += c;
  }
  out.push_back(cur);
  return out;
}

SuiteRun make_run(const std::string& world, const std::string& method, std::uint64_t seed, bool success, double fraction,
                  double xte_cm, double std_cm, double speed = 0.5) {
  SuiteRun r;
  r.world = world;
  r.method = method;
  r.seed = seed;
  r.success = success;
  r.failure_reason = success ? "" : "lost";
  r.length_fraction = fraction;
  r.xte_mean_m = xte_cm / 100.0;
  r.xte_std_m = std_cm / 100.0;
  r.speed_mps = speed;
  r.dir = fs::path("runs") / world / (method + "-s" + std::to_string(seed));
  r.fields = {{"success", success ? "true" : "false"}, {"failure_reason", r.failure_reason}, {"method", method}, {"world", world},
              {"seed", std::to_string(seed)}};
  return r;
}

// The paper's suite in miniature: one indoor and one outdoor world, two repeats.
SuiteReport hand_made_table() {
  SuiteReport rep;
  rep.kind = SuiteKind::table;
  rep.name = "hand";
  rep.methods = {"event", "odom", "dallosto", "nourizadeh"};
  rep.seeds = 2;
  rep.worlds = {{"indoor-1", "", true, false, 65.0, 0.6}, {"outdoor-3", "", false, true, 381.0, 1.0}};
  rep.runs = {make_run("indoor-1", "event", 2, true, 1.0, 6.1, 2.0),     make_run("indoor-1", "event", 3, true, 1.0, 5.9, 1.8),
              make_run("outdoor-3", "event", 2, true, 1.0, 12.0, 4.0),   make_run("outdoor-3", "event", 3, false, 0.42, 30.0, 9.0),
              make_run("indoor-1", "odom", 2, false, 0.23, 80.0, 40.0),  make_run("indoor-1", "odom", 3, false, 0.31, 90.0, 40.0),
              make_run("outdoor-3", "odom", 2, false, 0.12, 99.0, 50.0), make_run("outdoor-3", "odom", 3, false, 0.18, 99.0, 50.0),
              make_run("indoor-1", "dallosto", 2, true, 1.0, 9.0, 3.0),  make_run("indoor-1", "nourizadeh", 2, true, 1.0, 8.0, 3.0)};
  rep.command_line = "evtr sim table --suite hand --out x";
  rep.wall_s = 75.0;
  return rep;
}

TEST(SuiteFormat, CellListsEveryRepeatThenTheSuccessCount) {
  const auto a = make_run("w", "event", 2, true, 1.0, 6.14, 2.04);
  const auto b = make_run("w", "event", 3, false, 0.42, 30.0, 9.0);
  EXPECT_EQ(table_cell({&a, &b}, false), "6.1 ± 2.0; ✗ 42% (1/2)");
  EXPECT_EQ(table_cell({&b}, true), "✗ 42% (0/1)");
  EXPECT_EQ(table_cell({}, false), "not run");
}

TEST(SuiteFormat, TableHasOneRowPerWorldAndOneColumnPerMethod) {
  const std::string md = table_markdown(hand_made_table());
  EXPECT_NE(md.find("| Trajectory | Event VT&R (count windows) | Odometry only | Dall'Osto et al. | Nourizadeh et al. |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| indoor-1 (65 m, day) | 6.1 ± 2.0; 5.9 ± 1.8 (2/2) | ✗ 23%; ✗ 31% (0/2) | 9.0 ± 3.0 (1/1) | 8.0 ± 3.0 (1/1) |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| outdoor-3 (381 m, night) | 12.0 ± 4.0; ✗ 42% (1/2) | ✗ 12%; ✗ 18% (0/2) | not run | not run |"),
            std::string::npos)
      << md;
  // Per-method summary: event 3/4, indoor mean (6.1 + 5.9) / 2, outdoor 12.0.
  EXPECT_NE(md.find("| Event VT&R (count windows) | 3/4 | 75% | 6.0 | 12.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("evtr sim table --suite hand --out x"), std::string::npos);
}

TEST(SuiteFormat, TargetsSayPassOrFail) {
  const std::string md = table_markdown(hand_made_table());
  EXPECT_NE(md.find("**FAIL** event VT&R completes every repeat: 3/4"), std::string::npos) << md;
  EXPECT_NE(md.find("**PASS** event mean XTE indoor <= 10 cm: 6.0 cm"), std::string::npos) << md;
  EXPECT_NE(md.find("**PASS** event mean XTE outdoor <= 15 cm: 12.0 cm"), std::string::npos) << md;
  EXPECT_NE(md.find("**PASS** odometry only fails every trajectory before 40%"), std::string::npos) << md;
  // The baselines ran on one of the two trajectories only.
  EXPECT_NE(md.find("**FAIL** Dall'Osto and Nourizadeh reported side by side: on 1/2 and 1/2"), std::string::npos) << md;

  SuiteReport rep = hand_made_table();
  rep.runs[4].length_fraction = 0.45;  // odom got past 40% once
  EXPECT_NE(table_markdown(rep).find("**FAIL** odometry only"), std::string::npos);
}

TEST(SuiteFormat, TargetsOfMethodsNotAskedForAreNotApplicable) {
  // `--methods event`: the odometry and baseline lines say N/A, not FAIL.
  SuiteReport rep = hand_made_table();
  rep.methods = {"event"};
  std::erase_if(rep.runs, [](const SuiteRun& r) { return r.method != "event"; });
  const std::string md = table_markdown(rep);
  EXPECT_NE(md.find("- N/A odometry only fails before 40%: method odom not run"), std::string::npos) << md;
  EXPECT_NE(md.find("- N/A Dall'Osto and Nourizadeh reported side by side: methods dallosto and nourizadeh not run"),
            std::string::npos)
      << md;
  EXPECT_EQ(md.find("**FAIL** Dall'Osto"), std::string::npos) << md;

  // Asked for but missing on some trajectory: still a FAIL.
  rep.methods = {"event", "dallosto"};
  EXPECT_NE(table_markdown(rep).find("**FAIL** Dall'Osto and Nourizadeh reported side by side: on 0/2 and 0/2"),
            std::string::npos);
}

TEST(SuiteFormat, AblationTableAndTargets) {
  SuiteReport rep;
  rep.kind = SuiteKind::velocity;
  rep.name = "velocity";
  rep.methods = {"event", "event-time"};
  rep.seeds = 1;
  rep.worlds = {{"indoor-1", "", true, false, 65.0, 0.33}};
  rep.speeds = {{"indoor-1", 0.33, {0.33, 0.66, 1.00}}};
  for (double v : {0.33, 0.66, 1.00}) rep.runs.push_back(make_run("indoor-1", "event", 2, true, 1.0, 5.0, 1.0, v));
  rep.runs.push_back(make_run("indoor-1", "event-time", 2, true, 1.0, 6.0, 1.0, 0.33));
  rep.runs.push_back(make_run("indoor-1", "event-time", 2, true, 1.0, 7.0, 1.0, 0.66));
  rep.runs.push_back(make_run("indoor-1", "event-time", 2, false, 0.3, 40.0, 9.0, 1.00));
  const std::string md = ablation_markdown(rep);
  EXPECT_NE(md.find("| Method | 0.33 m/s (teach) | 0.66 m/s | 1.00 m/s |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Event VT&R (time windows) | 6.0 ± 1.0 (1/1) | 7.0 ± 1.0 (1/1) | ✗ 30% (0/1) |"), std::string::npos) << md;
  EXPECT_NE(md.find("**PASS** count windows succeed at every speed: 3/3"), std::string::npos) << md;
  EXPECT_NE(md.find("**PASS** time windows fail at least one speed other than the teach speed: failed indoor-1 at 1.00 m/s"),
            std::string::npos)
      << md;
  // No frame statistics (runs of an older result.json): no section.
  EXPECT_EQ(md.find("## Frame statistics"), std::string::npos) << md;
  rep.runs[5].success = true;
  EXPECT_NE(ablation_markdown(rep).find("**FAIL** time windows"), std::string::npos);

  // Frame statistics against the teach speed: count windows steady, time windows growing.
  const double rho[] = {1000.0, 1010.0, 990.0, 500.0, 750.0, 1000.0};
  for (std::size_t i = 0; i < 6; ++i) {
    rep.runs[i].best_rho_p50 = rho[i];
    rep.runs[i].best_score_p50 = 0.5;
  }
  rep.runs[0].best_rho_p50 = 0.0;  // the teach-speed count run has none: the first speed that has is the reference
  const std::string stats = ablation_markdown(rep);
  EXPECT_NE(stats.find("## Frame statistics"), std::string::npos) << stats;
  EXPECT_NE(stats.find("| indoor-1 | Event VT&R (count windows) | — | 0.66 m/s: 1010 (1.00x) / 0.500 | 1.00 m/s: 990 (0.98x) / 0.500 |"),
            std::string::npos)
      << stats;
  EXPECT_NE(stats.find("| indoor-1 | Event VT&R (time windows) | 0.33 m/s: 500 (1.00x) / 0.500 | 0.66 m/s: 750 (1.50x) / 0.500 | "
                       "1.00 m/s: 1000 (2.00x) / 0.500 |"),
            std::string::npos)
      << stats;
}

TEST(SuiteFormat, CsvHasTheUnionOfKeysAndQuotes) {
  auto a = make_run("w", "event", 2, true, 1.0, 6.0, 2.0);
  auto b = make_run("w", "odom", 2, false, 0.2, 60.0, 20.0);
  b.fields.emplace_back("detail", "lost at 3.1 m, score 0.02");
  const auto rows = lines(results_csv({a, b}));
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], "success,failure_reason,method,world,seed,detail,run_dir");
  EXPECT_EQ(split(rows[1]).size(), 7u);
  EXPECT_EQ(split(rows[2])[5], "lost at 3.1 m, score 0.02");
}

// The CI suite end to end: world smoke, one repeat, every method; then again, reusing it all.
TEST(Suite, SmokeRunsEveryMethodAndResumes) {
  const fs::path out = fs::temp_directory_path() / ("evtr_suite_test_" + std::to_string(::getpid()));
  fs::remove_all(out);
  auto spec = table_suite("smoke");
  ASSERT_TRUE(spec) << spec.error().message;
  spec->worlds_dir = fs::path(EVTR_SOURCE_DIR) / "assets" / "worlds";
  spec->out = out;
  spec->jobs = 2;
  std::size_t lines_seen = 0;
  auto first = run_suite(*spec, [&](const SuiteTaskDone& d) {
    ++lines_seen;
    EXPECT_LE(d.index, d.total);
  });
  ASSERT_TRUE(first) << first.error().message;
  const std::size_t methods = all_methods().size();
  EXPECT_TRUE(first->report.errors.empty()) << first->report.errors.front().task << ": " << first->report.errors.front().message;
  EXPECT_EQ(first->teaches_run, 1u);
  EXPECT_EQ(first->runs_computed, methods);
  EXPECT_EQ(lines_seen, 1 + methods);

  for (const char* f : {"results.md", "results.csv", "config.yaml", "maps/smoke/map.yaml", "runs/smoke/event-s2/result.json",
                        "runs/smoke/event-s2/trajectory.png", "plots/smoke-s2-trajectory.png", "plots/smoke-s2-xte.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;

  const auto rows = lines(read(out / "results.csv"));
  ASSERT_EQ(rows.size(), 1 + methods);
  const auto header = split(rows[0]);
  for (const char* key : {"success", "failure_reason", "length_fraction", "xte_mean_m", "xte_std_m", "method", "world", "seed",
                          "wall_s", "run_dir"})
    EXPECT_NE(std::find(header.begin(), header.end(), key), header.end()) << key;
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(split(rows[i]).size(), header.size()) << rows[i];

  const std::string md = read(out / "results.md");
  EXPECT_NE(md.find("| smoke ("), std::string::npos) << md;
  for (const char* name : {"Event VT&R (count windows)", "Event VT&R (time windows)", "Odometry only", "Dall'Osto et al.",
                           "Nourizadeh et al."})
    EXPECT_NE(md.find(name), std::string::npos) << name;
  EXPECT_NE(md.find("## Targets"), std::string::npos);
  EXPECT_NE(md.find("plots/smoke-s2-xte.png"), std::string::npos);

  auto second = run_suite(*spec);
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_EQ(second->teaches_run, 0u);
  EXPECT_EQ(second->teaches_reused, 1u);
  EXPECT_EQ(second->runs_computed, 0u);
  EXPECT_EQ(second->runs_reused, methods);
  EXPECT_EQ(second->report.runs.size(), methods);
  EXPECT_LT(second->report.wall_s, 0.5 * first->report.wall_s);

  // Another config cannot silently reuse runs made with this one.
  spec->config.repeat.min_score = 0.2;
  auto third = run_suite(*spec);
  ASSERT_FALSE(third);
  EXPECT_NE(third.error().message.find("config"), std::string::npos);

  if (const char* keep = std::getenv("EVTR_KEEP_SUITE"); keep == nullptr || *keep == '\0') fs::remove_all(out);
}

}  // namespace
}  // namespace evtr::app
