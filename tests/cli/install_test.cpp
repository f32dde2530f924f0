// Where evtr finds the shipped worlds when it is not run from the source tree: installed with
// `cmake --install`, pointed elsewhere with EVTR_WORLDS, or copied somewhere with neither.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// `evtr ARGS` run from a working directory outside the source tree, with ENV ("NAME=value " or "").
CliResult run_in(const fs::path& cwd, const fs::path& evtr, const std::string& args, const std::string& env = "") {
  return run_command("cd " + q(cwd) + " && " + env + q(evtr) + " " + args);
}

// `sim render` of a shipped world into PNG.
std::string render(const std::string& world, const fs::path& png) { return "sim render --world " + world + " --pose 1,0,0 --out " + q(png); }

TEST(Install, TheInstalledBinaryFindsTheShippedWorldsFromAnyDirectory) {
  TempDir prefix, cwd;
  const CliResult inst = run_command(q(EVTR_CMAKE) + " --install " + q(EVTR_BINARY_DIR) + " --prefix " + q(prefix.path()));
  ASSERT_EQ(inst.exit_code, 0) << inst.out << inst.err;
  const fs::path evtr = prefix / "bin/evtr";
  ASSERT_TRUE(fs::exists(evtr));
  EXPECT_TRUE(fs::exists(prefix / "share/evtr/worlds/smoke.yaml"));
  EXPECT_TRUE(fs::exists(prefix / "share/evtr/worlds/outdoor-3.yaml"));
  EXPECT_TRUE(fs::exists(prefix / "share/evtr/config/default.yaml"));

  const CliResult r = run_in(cwd.path(), evtr, render("smoke", cwd / "view.png"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(cwd / "view.png"));
  EXPECT_TRUE(fs::exists(cwd / "view_events.png"));
}

TEST(Install, EvtrWorldsPointsAtAnotherDirectoryOfWorlds) {
  TempDir worlds, cwd;
  fs::copy_file(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml", worlds / "smoke.yaml");
  const std::string env = "EVTR_WORLDS=" + q(worlds.path()) + " ";
  const CliResult ok = run_in(cwd.path(), EVTR_CLI, render("smoke", cwd / "a.png"), env);
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_TRUE(fs::exists(cwd / "a.png"));

  // A name the directory does not hold is refused with the directory named.
  const CliResult missing = run_in(cwd.path(), EVTR_CLI, render("indoor-1", cwd / "b.png"), env);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("indoor-1: no such world file, and no shipped world of that name in " + worlds.path().string()),
            std::string::npos)
      << missing.err;

  // EVTR_WORLDS that is not a directory is an error that names it, not a silent fallback.
  const CliResult bad = run_in(cwd.path(), EVTR_CLI, render("smoke", cwd / "c.png"), "EVTR_WORLDS=/no/such/dir ");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("EVTR_WORLDS=/no/such/dir: not a directory of world files"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(cwd / "c.png"));
}

TEST(Install, ACopiedBinarySaysWhereItLookedAndHowToPointIt) {
  TempDir bin, cwd;
  fs::copy_file(EVTR_CLI, bin / "evtr");
  fs::permissions(bin / "evtr", fs::perms::owner_exec, fs::perm_options::add);
  const CliResult r = run_in(cwd.path(), bin / "evtr", render("smoke", cwd / "view.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("smoke: no such world file, and no shipped worlds"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(bin.path().string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("set EVTR_WORLDS"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;

  // The suite says the same before it teaches anything.
  const CliResult suite = run_in(cwd.path(), bin / "evtr", "sim table --suite smoke --out " + q(cwd / "suite"));
  EXPECT_EQ(suite.exit_code, 1);
  EXPECT_NE(suite.err.find("no shipped worlds"), std::string::npos) << suite.err;
  EXPECT_FALSE(fs::exists(cwd / "suite"));
}

}  // namespace
}  // namespace evtr::test
