// The live runtime headless, as an operator runs it: `evtr teach` then `evtr repeat` on the
// simulator in real time (the acceptance of docs/runtime.md), `evtr teach` from a recording
// against `evtr map build` of the same files, and the device grammar's errors.

#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;

// Every file of two directories byte-identical, the same names.
void expect_same_tree(const fs::path& a, const fs::path& b) {
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    ASSERT_TRUE(fs::exists(b / rel)) << rel;
    EXPECT_EQ(slurp(e.path()), slurp(b / rel)) << rel;
    ++files;
  }
  std::size_t other = 0;
  for (const auto& e : fs::recursive_directory_iterator(b)) other += e.is_regular_file() ? 1u : 0u;
  EXPECT_EQ(files, other);
  EXPECT_GT(files, 10u);
}

TEST(LiveCli, TeachThenRepeatInRealTime) {
  TempDir dir;
  const auto teach = run_cli("teach --source sim:smoke --out '" + (dir / "map").string() + "'");
  ASSERT_EQ(teach.exit_code, 0) << teach.err;
  EXPECT_NE(teach.out.find("the route is driven"), std::string::npos) << teach.out;
  EXPECT_NE(teach.out.find("none dropped (must-keep)"), std::string::npos) << teach.out;

  const auto repeat = run_cli("repeat --map '" + (dir / "map").string() + "' --source sim:smoke --seed 2 --no-plots --out '" +
                              (dir / "run").string() + "'");
  ASSERT_EQ(repeat.exit_code, 0) << repeat.out << repeat.err;
  const auto r = nlohmann::json::parse(slurp(dir / "run" / "result.json"));
  EXPECT_TRUE(r["success"].get<bool>());
  EXPECT_LE(r["xte_mean_m"].get<double>(), 0.05);
  // The rate is the machine's: under a sanitizer (5-15x slower) it is not checked.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  EXPECT_GT(r["correction_rate_hz"].get<double>(), 300.0);
#endif
  std::printf("live teach + repeat: XTE mean %.2f cm, %.0f corrections/s\n", 100.0 * r["xte_mean_m"].get<double>(),
              r["correction_rate_hz"].get<double>());

  const auto odom = run_cli("repeat --map '" + (dir / "map").string() + "' --source sim:smoke --seed 2 --method odom --no-plots --out '" +
                            (dir / "odom").string() + "'");
  EXPECT_EQ(odom.exit_code, 3) << odom.out << odom.err;
  const auto o = nlohmann::json::parse(slurp(dir / "odom" / "result.json"));
  EXPECT_FALSE(o["success"].get<bool>());
}

// The Scout base on the simulated firmware (docs/hardware.md): every motion command and all the
// odometry pass as CAN frames, and the CAN log is what `evtr can decode` reads.
TEST(LiveCli, TeachThenRepeatThroughTheScoutDriverAndTheSimulatedFirmware) {
  TempDir dir;
  const auto teach = run_cli("teach --source sim:smoke --base scout-fake --out '" + (dir / "map").string() + "' --can-log '" +
                             (dir / "teach.log").string() + "'");
  ASSERT_EQ(teach.exit_code, 0) << teach.err;
  EXPECT_NE(teach.out.find("the route is driven"), std::string::npos) << teach.out;
  const auto repeat = run_cli("repeat --map '" + (dir / "map").string() + "' --source sim:smoke --base scout-fake --seed 2 --no-plots "
                              "--can-log '" + (dir / "repeat.log").string() + "' --out '" + (dir / "run").string() + "'");
  ASSERT_EQ(repeat.exit_code, 0) << repeat.out << repeat.err;
  const auto r = nlohmann::json::parse(slurp(dir / "run" / "result.json"));
  EXPECT_TRUE(r["success"].get<bool>());
  EXPECT_LE(r["xte_mean_m"].get<double>(), 0.05);
  std::printf("scout-fake teach + repeat: XTE mean %.2f cm\n", 100.0 * r["xte_mean_m"].get<double>());

  const auto decoded = run_cli("can decode --json '" + (dir / "repeat.log").string() + "'");
  ASSERT_EQ(decoded.exit_code, 0) << decoded.err;
  std::size_t motion = 0, commands = 0, moving = 0, system = 0, wheels = 0;
  std::size_t at = 0;
  for (std::size_t end; (end = decoded.out.find('\n', at)) != std::string::npos; at = end + 1) {
    const auto j = nlohmann::json::parse(decoded.out.substr(at, end - at));
    const std::string type = j["type"];
    if (type == "motion_state") {
      ++motion;
      EXPECT_TRUE(j["fields"].contains("angular_radps"));
      if (j["fields"]["linear_mps"].get<double>() > 0.5) ++moving;
    } else if (type == "motion_command") {
      ++commands;
    } else if (type == "system_state") {
      ++system;
      EXPECT_TRUE(j["fields"].contains("battery_v") && j["fields"].contains("control_mode"));
    } else if (type == "odometry") {
      ++wheels;
      EXPECT_TRUE(j["fields"].contains("left_mm") && j["fields"].contains("right_mm"));
    }
  }
  const double seconds = r["duration_s"].get<double>();
  EXPECT_GT(static_cast<double>(motion), 45.0 * seconds);  // 50 Hz feedback for the whole run
  EXPECT_GT(static_cast<double>(commands), 45.0 * seconds);
  EXPECT_GT(moving, motion / 2);
  EXPECT_GT(static_cast<double>(system), 9.0 * seconds);
  EXPECT_EQ(wheels, motion);
}

TEST(LiveCli, TeachFromARecordingIsMapBuild) {
  TempDir dir;
  const fs::path rec = dir / "rec";
  const auto recorded = run_cli("sim record --world smoke --seed 2 --max-seconds 3 --no-frames --out '" + rec.string() + "'");
  // Three seconds of the route: sim record keeps the dataset and says the route was not finished.
  ASSERT_TRUE(fs::exists(rec / "events.raw") && fs::exists(rec / "odometry.csv")) << recorded.err;
  const auto teach = run_cli("teach --source file:'" + rec.string() + "' --out '" + (dir / "taught").string() + "'");
  ASSERT_EQ(teach.exit_code, 0) << teach.err;
  EXPECT_NE(teach.out.find("the recording ended"), std::string::npos) << teach.out;
  const auto built = run_cli("map build --events '" + (rec / "events.raw").string() + "' --odom '" + (rec / "odometry.csv").string() +
                             "' --groundtruth '" + (rec / "groundtruth.csv").string() + "' --out '" + (dir / "built").string() + "'");
  ASSERT_EQ(built.exit_code, 0) << built.err;
  expect_same_tree(dir / "taught", dir / "built");
}

TEST(LiveCli, DeviceErrorsNameTheProblem) {
  TempDir dir;
  const auto evk4 = run_cli("teach --source evk4 --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(evk4.exit_code, 1);
  EXPECT_NE(evk4.err.find("--base scout:IFACE"), std::string::npos) << evk4.err;
  // CI builds without OpenEB: choosing the camera is that one line.
  const auto robot = run_cli("teach --source evk4 --base scout:can0 --out '" + (dir / "m").string() + "'");
  EXPECT_NE(robot.exit_code, 0);
  EXPECT_TRUE(robot.err.find("built without OpenEB (see docs/hardware.md)") != std::string::npos ||
              robot.err.find("can0") != std::string::npos)
      << robot.err;
  const auto missing = run_cli("teach --source file:'" + (dir / "none").string() + "' --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("no such recording directory"), std::string::npos) << missing.err;
  const auto drive = run_cli("teach --source sim:smoke --drive fly --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(drive.exit_code, 1);
  EXPECT_NE(drive.err.find("--drive fly"), std::string::npos) << drive.err;
  const auto base = run_cli("teach --source sim:smoke --base file --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(base.exit_code, 1);
  EXPECT_NE(base.err.find("--base file"), std::string::npos) << base.err;
  const auto scout = run_cli("teach --source sim:smoke --base scout:can0 --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(scout.exit_code, 1);
  EXPECT_NE(scout.err.find("--base scout:can0: the Scout goes with the robot's camera"), std::string::npos) << scout.err;
  const auto log = run_cli("teach --source sim:smoke --can-log x.log --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(log.exit_code, 1);
  EXPECT_NE(log.err.find("--can-log x.log: only with a Scout base"), std::string::npos) << log.err;
  const auto realtime = run_cli("teach --source sim:smoke --realtime --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(realtime.exit_code, 1);
  EXPECT_NE(realtime.err.find("--realtime"), std::string::npos) << realtime.err;
  EXPECT_FALSE(fs::exists(dir / "m" / "map.yaml"));
}

}  // namespace
}  // namespace evtr::test
