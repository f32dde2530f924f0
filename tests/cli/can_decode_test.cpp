// evtr can decode: a candump log written here (frames from the Scout reference's golden examples)
// decoded as JSON and text; a malformed line is named, the rest still decodes, the exit code is 1.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "run_cli.hpp"

namespace evtr::test {
namespace {

using nlohmann::json;

constexpr const char* kLog =
    "(1700000000.123456) can0 221#01F4FF3800000000\n"
    "(1700000000.133456) can0 211#0001010A0005002A\n"
    "(1700000000.143456) can0 311#00003039FFFFFF9C\n"
    "(1700000000.153456) can0 111#FED4FE0C00000000 T\n"
    "(1700000000.163456) can0 123#DEADBEEF\n";

std::filesystem::path write_log(const TempDir& dir, const std::string& text) {
  const auto log = dir / "bus.log";
  std::ofstream(log) << text;
  return log;
}

std::vector<json> json_lines(const std::string& out) {
  std::vector<json> objects;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) objects.push_back(json::parse(line));
  return objects;
}

TEST(CliCan, DecodeJsonFields) {
  TempDir dir;
  auto r = run_cli("can decode --json '" + write_log(dir, kLog).string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const auto frames = json_lines(r.out);
  ASSERT_EQ(frames.size(), 5u) << r.out;

  EXPECT_NEAR(frames[0]["t"].get<double>(), 1700000000.123456, 1e-6);
  EXPECT_EQ(frames[0]["id"], "0x221");
  EXPECT_EQ(frames[0]["type"], "motion_state");
  EXPECT_EQ(frames[0]["fields"]["linear_mps"].get<double>(), 0.5);
  EXPECT_EQ(frames[0]["fields"]["angular_radps"].get<double>(), -0.2);

  EXPECT_EQ(frames[1]["type"], "system_state");
  EXPECT_EQ(frames[1]["fields"]["vehicle_state"], "normal");
  EXPECT_EQ(frames[1]["fields"]["control_mode"], "can");
  EXPECT_EQ(frames[1]["fields"]["battery_v"].get<double>(), 26.6);
  EXPECT_EQ(frames[1]["fields"]["error_code"], 5);
  EXPECT_EQ(frames[1]["fields"]["error_flags"], json::array({"battery_fault", "rc_signal_lost"}));

  EXPECT_EQ(frames[2]["type"], "odometry");
  EXPECT_EQ(frames[2]["fields"]["left_mm"], 12345);
  EXPECT_EQ(frames[2]["fields"]["right_mm"], -100);

  EXPECT_EQ(frames[3]["id"], "0x111");
  EXPECT_EQ(frames[3]["type"], "motion_command");
  EXPECT_EQ(frames[3]["fields"]["linear_mps"].get<double>(), -0.3);
  EXPECT_EQ(frames[3]["fields"]["angular_radps"].get<double>(), -0.5);

  EXPECT_EQ(frames[4]["id"], "0x123");
  EXPECT_EQ(frames[4]["type"], "unknown");
  EXPECT_EQ(frames[4]["fields"]["data"], "DEADBEEF");
}

TEST(CliCan, DecodeTextHasUnits) {
  TempDir dir;
  auto r = run_cli("can decode '" + write_log(dir, kLog).string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("1700000000.123456 can0 0x221 motion_state: linear 0.5 m/s, angular -0.2 rad/s\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("battery 26.6 V"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("left 12345 mm, right -100 mm"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0x123 unknown: data DEADBEEF"), std::string::npos) << r.out;
}

TEST(CliCan, MalformedLinesAreNamedAndTheRestDecodes) {
  TempDir dir;
  const auto log = write_log(dir, std::string(kLog) +
                                      "not a candump line\n"
                                      "(1700000000.173456) can0 221#01F4\n"
                                      "(1700000000.183456) can0 311#0000000100000002\n");
  auto r = run_cli("can decode --json '" + log.string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("evtr: error: " + log.string() + ":6: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("evtr: error: " + log.string() + ":7: 0x221 motion_state: DLC 2"), std::string::npos) << r.err;
  const auto frames = json_lines(r.out);
  ASSERT_EQ(frames.size(), 6u) << r.out;
  EXPECT_EQ(frames.back()["fields"]["left_mm"], 1);
  EXPECT_EQ(frames.back()["fields"]["right_mm"], 2);
}

TEST(CliCan, MissingLogIsOneLineError) {
  auto r = run_cli("can decode /nonexistent/bus.log");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("evtr: error: /nonexistent/bus.log: cannot open"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST(CliCan, HelpListsDecode) {
  auto r = run_cli("can --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("decode"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace evtr::test
