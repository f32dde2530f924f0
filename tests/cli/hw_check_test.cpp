// `evtr hw check` as an operator runs it: on this machine (no OpenEB, usually no CAN) every absent
// device gets its line, and with --fake the simulated firmware answers as a Scout would.
#include <gtest/gtest.h>

#include "run_cli.hpp"

namespace evtr::test {
namespace {

TEST(HwCheck, SaysWhatIsAbsentAndExitsThree) {
  const auto r = run_cli("hw check --listen-s 0.2");
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;  // no camera can be opened in this build
  EXPECT_NE(r.out.find("camera: built without OpenEB (see docs/hardware.md)"), std::string::npos) << r.out;
  // Either no CAN interface at all, or a line for each, named by the interface.
  const auto second = r.out.find('\n') + 1;
  const std::string line = r.out.substr(second, r.out.find('\n', second) - second);
  EXPECT_TRUE(line.rfind("CAN: no CAN interfaces on this machine", 0) == 0 ||
              (line.find(": ") != std::string::npos && line.rfind("camera", 0) != 0))
      << r.out;
}

TEST(HwCheck, TheSimulatedFirmwareAnswersAsAScoutWould) {
  const auto r = run_cli("hw check --fake --listen-s 0.5");
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;  // still no camera
  EXPECT_NE(r.out.find("Scout Mini, protocol V2, firmware 'evtr simulated Scout Mini, protocol V2 (scout-fake)', battery 26.6 V (85%), "
                       "mode standby, normal, errors none"),
            std::string::npos)
      << r.out;
  const auto bad = run_cli("hw check --listen-s 100");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--listen-s"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace evtr::test
