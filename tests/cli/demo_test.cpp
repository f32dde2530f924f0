// `evtr demo`, README's first command, as a user runs it: it serves the page (URL and token
// first), teaches the smoke world, repeats it with event VT&R in real time, and ends with a
// summary line; exit 0 on success. Where Xvfb is installed the demo runs on its display, and the
// desktop GUI shows the run in a window meanwhile (when this evtr is built with the GUI).

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <string>

#include <cstdlib>

#include "run_cli.hpp"
#include "temp_dir.hpp"
#include "xvfb.hpp"

namespace {

namespace fs = std::filesystem;

TEST(DemoCli, TeachesRepeatsAndSumsUp) {
  evtr::test::TempDir dir;
  evtr::test::Xvfb x;  // the display the window opens on, when Xvfb is there
  if (x.display().empty()) ::unsetenv("DISPLAY");
  else ::setenv("DISPLAY", x.display().c_str(), 1);
  ::unsetenv("WAYLAND_DISPLAY");
  const auto r = evtr::test::run_cli("demo --port 0 --out '" + (dir / "demo").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
#ifdef EVTR_TEST_GUI
  if (!x.display().empty()) {
    EXPECT_NE(r.out.find("  desktop GUI: a window on " + x.display()), std::string::npos) << r.out;
    std::smatch frames;
    ASSERT_TRUE(std::regex_search(r.out, frames, std::regex("desktop GUI: closed after ([0-9]+) frames"))) << r.out;
    EXPECT_GT(std::stoi(frames[1]), 50) << "the window showed the teach and the repeat";
  }
#endif
  if (x.display().empty()) {
    EXPECT_NE(r.out.find("no desktop window: no display (DISPLAY is not set)"), std::string::npos) << r.out;
  }
  // The URL and the token come first.
  EXPECT_TRUE(std::regex_search(r.out, std::regex("^evtr serve: http://127\\.0\\.0\\.1:[0-9]+/ token [0-9a-f]{32}\n"))) << r.out;
  EXPECT_NE(r.out.find("taught smoke: "), std::string::npos) << r.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex("demo: success .* mean cross-track error ([0-9.]+) cm .* ([0-9]+) corrections/s, match latency p50 ([0-9]+) us")))
      << r.out;
  EXPECT_LE(std::stod(m[1]), 5.0);
  // The rate is the machine's: under a sanitizer (5-15x slower) it is not checked.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  EXPECT_GT(std::stod(m[2]), 300.0);
#endif
  EXPECT_TRUE(fs::exists(dir / "demo" / "maps" / "smoke" / "map.yaml"));
  EXPECT_TRUE(fs::exists(dir / "demo" / "runs" / "smoke-1" / "result.json"));
  EXPECT_TRUE(fs::exists(dir / "demo" / "runs" / "smoke-1" / "trajectory.png"));
}

}  // namespace

