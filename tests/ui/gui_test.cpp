// The GUI as people use it, on a virtual X display (Xvfb, Mesa's software OpenGL): `evtr gui
// --screenshot` renders the whole window; without a display it says so in one line; and input
// fed through ImGui's own state (io.MousePos, io.MouseDown, io.KeysDown) clicks "Start teach",
// holds W to drive by teleop, stops the teach, starts a repeat of the new map and presses E-STOP,
// while the runtime's snapshots show each step. Every panel must fit the 1280x800 window.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "run_cli.hpp"
#include "temp_dir.hpp"
#include "xvfb.hpp"
#include "evtr/app/config.hpp"
#include "evtr/app/runtime.hpp"
#include "evtr/hw/sim/world.hpp"
#include "evtr/ui/gui.hpp"

namespace evtr::ui {
namespace {

namespace fs = std::filesystem;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

TEST(Gui, ScreenshotIsTheWholeWindowAndNotBlank) {
  test::Xvfb x;
  if (x.display().empty()) GTEST_SKIP() << x.why();
  test::TempDir dir;
  const fs::path png = dir / "gui.png";
  const auto r = test::run_command("DISPLAY=" + x.display() + " " + q(EVTR_CLI) + " gui --sim smoke --maps " + q(dir / "maps") +
                                   " --runs " + q(dir / "runs") + " --screenshot " + q(png) + " --frames 12");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty()) << png;
  EXPECT_EQ(img.cols, 1280);
  EXPECT_EQ(img.rows, 800);
  cv::Scalar mean, sd;
  cv::meanStdDev(img, mean, sd);
  EXPECT_GT(sd[0] + sd[1] + sd[2], 15.0) << "a blank window";
  // The E-STOP button is there, red (BGR), in the top right corner.
  int red = 0;
  for (int y = 0; y < 58; ++y)
    for (int xx = 1280 - 240; xx < 1280; ++xx) {
      const auto& p = img.at<cv::Vec3b>(y, xx);
      if (p[2] > 150 && p[1] < 60 && p[0] < 60) ++red;
    }
  EXPECT_GT(red, 3000) << "no red E-STOP button in the header";
}

TEST(Gui, WithoutADisplayItSaysSoInOneLine) {
  test::TempDir dir;
  const auto r = test::run_command("env -u DISPLAY -u WAYLAND_DISPLAY " + q(EVTR_CLI) + " gui --sim smoke --maps " + q(dir / "maps") +
                                   " --runs " + q(dir / "runs") + " --screenshot " + q(dir / "x.png") + " --frames 2");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("no display"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.png"));
}

TEST(Gui, AScriptStepThatRunsOutFailsWithItsLine) {
  test::Xvfb x;
  if (x.display().empty()) GTEST_SKIP() << x.why();
  test::TempDir dir;
  {
    std::ofstream(dir / "steps.txt") << "# nothing starts a teach, so this wait runs out\nframes 2\nuntil state teaching 0.5\n";
  }
  const auto r = test::run_command("DISPLAY=" + x.display() + " " + q(EVTR_CLI) + " gui --sim smoke --maps " + q(dir / "maps") +
                                   " --runs " + q(dir / "runs") + " --script " + q(dir / "steps.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("steps.txt:3: until: timed out after 0.5 s (state idle"), std::string::npos) << r.err;
}

TEST(Gui, ScriptErrorsNameTheLine) {
  auto bad = parse_script("click Start teach\npress q\n", "s.txt");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("s.txt:2: unknown key 'q'"), std::string::npos) << bad.error().message;
  auto bad_state = parse_script("# comment\n\nuntil state flying 3\n", "s.txt");
  ASSERT_FALSE(bad_state);
  EXPECT_NE(bad_state.error().message.find("s.txt:3:"), std::string::npos);
  auto ok = parse_script("click E-STOP   # stop\nuntil nodes 5 20\nwait 0.5\nscreenshot a b.png\n", "s.txt");
  ASSERT_TRUE(ok) << ok.error().message;
  ASSERT_EQ(ok->size(), 4u);
  EXPECT_EQ((*ok)[0].arg, "E-STOP");
  EXPECT_EQ((*ok)[1].value, 5.0);
  EXPECT_EQ((*ok)[1].timeout_s, 20.0);
  EXPECT_EQ((*ok)[3].arg, "a b.png");
  auto refused = parse_script("until refused 30\n", "s.txt");
  ASSERT_TRUE(refused) << refused.error().message;
  EXPECT_EQ((*refused)[0].kind, ScriptStep::Kind::until_refused);
  EXPECT_EQ((*refused)[0].timeout_s, 30.0);
  auto bad_until = parse_script("until lunch\n", "s.txt");
  ASSERT_FALSE(bad_until);
  EXPECT_NE(bad_until.error().message.find("expected state, nodes, teleop or refused"), std::string::npos);
}

std::unique_ptr<app::Runtime> smoke_runtime(const test::TempDir& dir, const Clock& clock, const app::Config& config = {}) {
  auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
  EXPECT_TRUE(world) << (world ? "" : world.error().message);
  if (!world) return nullptr;
  app::RuntimeOptions ro;
  ro.devices = app::parse_devices("sim:smoke", "").value();
  ro.world = std::move(*world);
  ro.maps = dir / "maps";
  ro.runs = dir / "runs";
  ro.teach.sync = false;
  auto rt = app::Runtime::make(config, std::move(ro), clock);
  EXPECT_TRUE(rt) << (rt ? "" : rt.error().message);
  return rt ? std::move(*rt) : nullptr;
}

// Idle (nothing runs, no input), the window redraws a few times a second, not at 60 Hz.
TEST(Gui, IdleWindowDrawsAFewFramesASecond) {
  test::Xvfb x;
  if (x.display().empty()) GTEST_SKIP() << x.why();
  ::setenv("DISPLAY", x.display().c_str(), 1);
  test::TempDir dir;
  SteadyClock clock;
  auto rt = smoke_runtime(dir, clock);
  ASSERT_TRUE(rt);
  GuiOptions o;
  o.frames = 8;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(run_gui(*rt, o));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // 8 frames at 4 Hz take 1.75 s after the first; the maps listing at the start may run a
  // frame or two at 60 Hz.
  EXPECT_GE(s, 1.2) << "8 idle frames in " << s << " s: not capped";
  EXPECT_LE(s, 5.0);
}

// When another client drives (a browser tab, through the runtime's control arbiter), this window
// says who, greys out every command, and its E-STOP still stops the robot. "Take control" then
// takes it over, and the tab is told.
TEST(Gui, AnotherClientDrivesThisWindowStillStopsThenTakesControl) {
  test::Xvfb x;
  if (x.display().empty()) GTEST_SKIP() << x.why();
  ::setenv("DISPLAY", x.display().c_str(), 1);
  test::TempDir dir;
  SteadyClock clock;
  auto rt = smoke_runtime(dir, clock);
  ASSERT_TRUE(rt);
  ASSERT_TRUE(rt->control().take("tab-a", false));
  auto script = parse_script("frames 3\nclick E-STOP\nuntil state estop 5\nclick Take control\nframes 3\n", "test");
  ASSERT_TRUE(script);
  GuiOptions o;
  o.script = std::move(*script);
  int frames = 0, start_enabled = 0, reset_enabled = 0;
  std::string control_watching, control_last;
  o.on_frame = [&](const FrameReport& f) {
    ++frames;
    rt->control().heard("tab-a");  // the tab is open and polling, however slow this build's frames are
    const bool estop = f.snapshot && f.snapshot->state == MissionState::estop;
    for (const ItemReport& i : f.items) {
      if (!estop && i.label == "Start teach" && i.enabled) ++start_enabled;
      if (!estop && i.label == "Reset" && i.enabled) ++reset_enabled;
      if (i.label == "control") (estop ? control_last : control_watching) = i.text;
    }
    return frames < 2000;
  };
  auto ran = run_gui(*rt, o);
  ASSERT_TRUE(ran) << ran.error().message;
  EXPECT_EQ(rt->snapshot()->state, MissionState::estop);
  EXPECT_EQ(start_enabled, 0);
  EXPECT_EQ(reset_enabled, 0);  // reset is a command like any other: the driver's
  EXPECT_NE(control_watching.find("'tab-a' drives"), std::string::npos) << control_watching;
  // Taken over: this window drives now, and the tab has been told.
  EXPECT_TRUE(rt->control().holds("desktop"));
  EXPECT_EQ(control_last, "Control: this window drives");
  EXPECT_EQ(rt->control().take_notice("tab-a").value_or(""), "control taken by 'desktop' (forced)");
  EXPECT_FALSE(rt->post_as("tab-a", app::ResetCommand{}));
}

TEST(Gui, TeachByTeleopThenRepeatThenEStopThroughImGuiInput) {
  test::Xvfb x;
  if (x.display().empty()) GTEST_SKIP() << x.why();
  ::setenv("DISPLAY", x.display().c_str(), 1);
  test::TempDir dir;
  SteadyClock clock;
  auto rt = smoke_runtime(dir, clock);
  ASSERT_TRUE(rt);

  // The `until` bounds only catch a hang: the simulator runs in real time, and under ASan on a
  // loaded machine it publishes a clock several times slower (4 nodes took over 15 s once).
  auto script = parse_script(R"(
    click filter
    type g_theta
    click repeat.g_theta
    type 0.005
    press enter
    frames 2
    release enter
    click Save
    click Start teach
    until state teaching 10
    press w
    until teleop 5
    until nodes 4 60
    release w
    frames 3
    click Stop teach
    until state idle 10
    click node 3
    frames 2
    click Start repeat
    until state repeating 60
    click E-STOP
    until state estop 5
    screenshot )" + (dir / "end.png").string() + "\n",
                             "test");
  ASSERT_TRUE(script) << script.error().message;

  GuiOptions o;
  o.script = std::move(*script);
  o.devices = "--source sim:smoke --base sim";
  o.config_path = dir / "cfg.yaml";
  std::uint64_t frames = 0;
  bool teleop_while_teaching = false, saw_repeating = false, saw_idle_after_teach = false;
  std::size_t max_teach_nodes = 0;
  std::set<std::string> clipped;
  bool state_line = false, estop_button = false;
  std::string last_state_line, node_info;
  int matched_checked = 0, matched_wrong = 0;
  const auto t0 = std::chrono::steady_clock::now();
  o.on_frame = [&](const FrameReport& f) {
    ++frames;
    const auto& s = *f.snapshot;
    if (s.state == MissionState::teaching) {
      max_teach_nodes = std::max(max_teach_nodes, s.nodes);
      teleop_while_teaching = teleop_while_teaching || s.teleop_active;
    }
    if (s.state == MissionState::idle && max_teach_nodes > 0) saw_idle_after_teach = true;
    if (s.state == MissionState::repeating) saw_repeating = true;
    if (f.frame > 2) {
      EXPECT_EQ(f.width, 1280);
      EXPECT_EQ(f.height, 800);
      for (const WindowReport& w : f.windows)
        if (w.scroll_max_x > 0.0f || w.scroll_max_y > 0.0f || w.x < 0 || w.y < 0 || w.x + w.w > 1280.5f || w.y + w.h > 800.5f)
          clipped.insert(w.name + " (scroll " + std::to_string(static_cast<int>(w.scroll_max_x)) + "," +
                         std::to_string(static_cast<int>(w.scroll_max_y)) + " at " + std::to_string(static_cast<int>(w.x)) + "," +
                         std::to_string(static_cast<int>(w.y)) + " size " + std::to_string(static_cast<int>(w.w)) + "x" +
                         std::to_string(static_cast<int>(w.h)) + ")");
    }
    for (const ItemReport& i : f.items) {
      state_line = state_line || (i.label == "state line" && i.w > 100 && i.enabled);
      estop_button = estop_button || (i.label == "E-STOP" && i.enabled && i.y + i.h <= 64.0f);
      if (i.label == "node info") node_info = i.text;
      // The matched teach frame shown is the window's best-scoring node's.
      if (i.label == "matched node" && !i.text.empty() && s.match && !s.match->matches.empty()) {
        std::size_t best = 0;
        for (std::size_t j = 1; j < s.match->matches.size(); ++j)
          if (s.match->matches[j].score > s.match->matches[best].score) best = j;
        ++matched_checked;
        if (i.text != std::to_string(s.match->nodes[best])) ++matched_wrong;
      }
    }
    last_state_line = f.state_line;
    return frames < 50000;  // the script ends it; this only bounds a hang
  };
  auto ran = run_gui(*rt, o);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(ran) << ran.error().message << "\nlast state line: " << last_state_line;

  EXPECT_TRUE(teleop_while_teaching) << "holding W never put a teleop command in force";
  EXPECT_GE(max_teach_nodes, 4u);
  EXPECT_TRUE(saw_idle_after_teach);
  EXPECT_TRUE(saw_repeating);
  EXPECT_EQ(rt->snapshot()->state, MissionState::estop);
  const auto maps = rt->maps();
  ASSERT_EQ(maps.size(), 1u);
  EXPECT_EQ(maps[0].name, "map-1");  // the name the Teach panel offered
  EXPECT_GE(maps[0].nodes, 4u);
  EXPECT_TRUE(maps[0].error.empty()) << maps[0].error;
  // Parameters: the live setting took through set_param, and Save wrote a config that loads.
  EXPECT_DOUBLE_EQ(rt->config().repeat.g_theta, 0.005);
  auto saved = app::load_config(dir / "cfg.yaml");
  ASSERT_TRUE(saved) << saved.error().message;
  EXPECT_DOUBLE_EQ(saved->repeat.g_theta, 0.005);
  EXPECT_GT(matched_checked, 0);
  EXPECT_EQ(matched_wrong, 0) << "of " << matched_checked;
  // The map browser: clicking node 3 on the route showed node 3.
  EXPECT_EQ(node_info.rfind("node 3", 0), 0u) << node_info;
  EXPECT_TRUE(state_line);
  EXPECT_TRUE(estop_button);
  EXPECT_NE(last_state_line.find("ESTOP"), std::string::npos) << last_state_line;
  std::string names;
  for (const std::string& n : clipped) names += " " + n;
  EXPECT_TRUE(clipped.empty()) << "clipped or scrolling:" << names;
  // The frame cap: no more than 60 frames a second even though Xvfb has no vsync.
  EXPECT_LE(static_cast<double>(frames) / wall_s, 64.0) << frames << " frames in " << wall_s << " s";
  const cv::Mat img = cv::imread((dir / "end.png").string(), cv::IMREAD_COLOR);
  EXPECT_EQ(img.cols, 1280);
  rt->shutdown();
}

// A refused start in the GUI: the localisation bar, the hypotheses with their stored frames beside
// the live frame, and "Start at node N" (localise_at) starts the repeat there.
TEST(Gui, ARefusedStartShowsTheHypothesesAndStartsWhereTheOperatorSays) {
  test::Xvfb x;
  if (x.display().empty()) GTEST_SKIP() << x.why();
  ::setenv("DISPLAY", x.display().c_str(), 1);
  test::TempDir dir;
  SteadyClock clock;
  app::Config config;
  config.localise.margin = 1.0;       // no margin is reachable: it refuses ...
  config.localise.max_creep_m = 0.5;  // ... after 0.5 m of creeping
  auto rt = smoke_runtime(dir, clock, config);
  ASSERT_TRUE(rt);
  // The `until` bounds only catch a hang: the simulator runs in real time, and under ASan on a
  // loaded machine it publishes a clock several times slower (4 nodes took over 15 s once).
  auto script = parse_script(R"(
    click Start teach
    until state teaching 10
    press w
    until nodes 6 60
    release w
    frames 3
    click Stop teach
    until state idle 10
    click Start repeat
    until state localising 20
    until refused 60
    screenshot )" + (dir / "refused.png").string() + R"(
    click start hypothesis 1
    until state repeating 10
    click E-STOP
    until state estop 5
)",
                             "test");
  ASSERT_TRUE(script) << script.error().message;
  GuiOptions o;
  o.script = std::move(*script);
  o.devices = "--source sim:smoke --base sim";
  bool saw_refused = false, saw_button = false, saw_hypothesis_frame = false, saw_repeating_after = false;
  std::string first_node;
  o.on_frame = [&](const FrameReport& f) {
    const auto& s = *f.snapshot;
    if (s.localisation && s.localisation->refused) saw_refused = true;
    for (const ItemReport& i : f.items) {
      if (i.label == "start hypothesis 1" && i.enabled && saw_refused) saw_button = true, first_node = i.text;
      if (i.label == "matched node" && s.localisation && !s.localisation->best.empty() && !i.text.empty())
        saw_hypothesis_frame = saw_hypothesis_frame || i.text == std::to_string(s.localisation->best.front().node);
    }
    if (saw_button && s.state == MissionState::repeating) saw_repeating_after = true;
    return f.frame < 50000;  // the script ends it; this only bounds a hang
  };
  auto ran = run_gui(*rt, o);
  ASSERT_TRUE(ran) << ran.error().message;
  EXPECT_TRUE(saw_refused);
  EXPECT_TRUE(saw_button) << "no enabled 'Start at node N' after the refusal";
  EXPECT_TRUE(saw_hypothesis_frame) << "the stored frame beside the live one is not the best hypothesis's";
  EXPECT_TRUE(saw_repeating_after);
  EXPECT_FALSE(first_node.empty());
  EXPECT_EQ(rt->snapshot()->state, MissionState::estop);
  const cv::Mat img = cv::imread((dir / "refused.png").string(), cv::IMREAD_COLOR);
  EXPECT_EQ(img.cols, 1280);
  std::error_code ec;
  fs::copy_file(dir / "refused.png", fs::path(EVTR_BINARY_DIR) / "screenshots" / "gui-refused-start.png", fs::copy_options::overwrite_existing, ec);
  rt->shutdown();
}

}  // namespace
}  // namespace evtr::ui
