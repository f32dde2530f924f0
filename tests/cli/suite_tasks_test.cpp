// A suite split into tasks and run as the docs say (docs/suite.md, "Across machines"): `sim table
// --list-tasks` piped into GNU parallel, listed again once the teach is done, then one `sim table`
// that collects the finished runs into results.md without rerunning them. World smoke with the
// fast methods (odometry, Dall'Osto as published) on the held-out seeds' numbering.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::size_t lines_in(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

std::string suite_args(const fs::path& out) {
  return "sim table --suite smoke --methods odom dallosto:published --seeds 2 --first-seed 5 --no-plots --out " + q(out);
}

TEST(SuiteTasks, ListedTasksRunUnderGnuParallelAndTheTableCollectsThem) {
  ASSERT_EQ(run_command("command -v parallel").exit_code, 0) << "GNU parallel is missing: run scripts/setup";
  TempDir dir;
  const fs::path out = dir / "suite";

  // Only the teach can run: the four repeats wait for its map.
  CliResult first = run_cli(suite_args(out) + " --list-tasks");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_EQ(lines_in(first.out), 1u) << first.out;
  EXPECT_NE(first.out.find("--task 'teach smoke'"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("--config " + (out / "config.yaml").string()), std::string::npos) << first.out;
  EXPECT_NE(first.err.find("1 tasks ready, 4 repeats waiting"), std::string::npos) << first.err;
  EXPECT_TRUE(fs::exists(out / "config.yaml"));

  const fs::path list = dir / "tasks";
  std::ofstream(list) << first.out;
  CliResult ran = run_command("parallel --halt now,fail=1 -j 2 -a " + q(list));
  ASSERT_EQ(ran.exit_code, 0) << ran.out << ran.err;
  EXPECT_TRUE(fs::exists(out / "maps/smoke/map.yaml"));
  EXPECT_FALSE(fs::exists(out / "results.md"));  // a task writes no report

  // Now the repeats, two at a time.
  CliResult second = run_cli(suite_args(out) + " --list-tasks");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(lines_in(second.out), 4u) << second.out;
  for (const char* task : {"'smoke odom s5'", "'smoke odom s6'", "'smoke dallosto:published s5'", "'smoke dallosto:published s6'"})
    EXPECT_NE(second.out.find(std::string("--task ") + task), std::string::npos) << task << " in " << second.out;
  std::ofstream(list) << second.out;
  ran = run_command("parallel --halt now,fail=1 -j 2 -a " + q(list));
  ASSERT_EQ(ran.exit_code, 0) << ran.out << ran.err;
  for (const char* run : {"odom-s5", "odom-s6", "dallosto-published-s5", "dallosto-published-s6"})
    EXPECT_TRUE(fs::exists(out / "runs/smoke" / run / "result.json")) << run;
  const auto published = nlohmann::json::parse(slurp(out / "runs/smoke/dallosto-published-s6/result.json"));
  EXPECT_EQ(published["method"], "dallosto");
  EXPECT_EQ(published["variant"], "published");
  EXPECT_EQ(published["seed"], 6);

  CliResult third = run_cli(suite_args(out) + " --list-tasks");
  ASSERT_EQ(third.exit_code, 0) << third.err;
  EXPECT_EQ(third.out, "");
  EXPECT_NE(third.err.find("0 tasks ready, 0 repeats waiting"), std::string::npos) << third.err;
  EXPECT_NE(third.err.find("5 done"), std::string::npos) << third.err;

  // Running a finished task again does nothing.
  CliResult again = run_cli(suite_args(out) + " --task 'smoke odom s5'");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("already done"), std::string::npos) << again.out;
  CliResult reteach = run_cli(suite_args(out) + " --task 'teach smoke'");
  ASSERT_EQ(reteach.exit_code, 0) << reteach.err;
  EXPECT_NE(reteach.out.find("already done"), std::string::npos) << reteach.out;

  // The collecting run reuses everything and writes the report.
  CliResult table = run_cli(suite_args(out));
  ASSERT_EQ(table.exit_code, 0) << table.out << table.err;
  EXPECT_NE(table.out.find("0 maps taught (1 reused), 0 repeats run (4 reused)"), std::string::npos) << table.out;
  const std::string md = slurp(out / "results.md");
  EXPECT_NE(md.find("Dall'Osto et al. (as published)"), std::string::npos) << md;
  EXPECT_NE(md.find("seeds 5 to 6"), std::string::npos) << md;
}

TEST(SuiteTasks, TaskErrorsNameTheProblem) {
  TempDir dir;
  const fs::path out = dir / "suite";
  CliResult unknown = run_cli(suite_args(out) + " --task 'smoke odom s9'");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.err.find("no such task"), std::string::npos) << unknown.err;
  CliResult early = run_cli(suite_args(out) + " --task 'smoke odom s5'");
  EXPECT_EQ(early.exit_code, 1);
  EXPECT_NE(early.err.find("not taught yet"), std::string::npos) << early.err;
  EXPECT_NE(early.err.find("'teach smoke'"), std::string::npos) << early.err;
  CliResult variant = run_cli(suite_args(out).replace(suite_args(out).find("dallosto:published"), 18, "dallosto:paper"));
  EXPECT_EQ(variant.exit_code, 1);
  EXPECT_NE(variant.err.find("published"), std::string::npos) << variant.err;
  CliResult seed = run_cli("sim table --suite smoke --first-seed 1 --out " + q(out));
  EXPECT_NE(seed.exit_code, 0);
  EXPECT_NE(seed.err.find("--first-seed"), std::string::npos) << seed.err;
}

}  // namespace
}  // namespace evtr::test
