#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "evtr/events/file_reader.hpp"
#include "evtr/hw/sim/operator.hpp"
#include "evtr/hw/sim/recorder.hpp"
#include "evtr/hw/sim/simulator.hpp"
#include "evtr/hw/sim/world.hpp"

namespace {

namespace fs = std::filesystem;
using namespace evtr::sim;

World smoke() {
  auto w = load_world(fs::path(EVTR_SOURCE_DIR) / "assets" / "worlds" / "smoke.yaml");
  EXPECT_TRUE(w.has_value()) << w.error().message;
  return *w;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("evtr_sim_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

TEST(Operator, DrivesTheSmokeRouteOnGroundTruthWithoutCollision) {
  const World w = smoke();
  SimConfig cfg;
  cfg.events = false;
  cfg.gray = false;
  auto sim = Simulator::make(w, cfg, w.routes[0].start);
  ASSERT_TRUE(sim.has_value());
  ScriptedOperator op(w.routes[0]);
  evtr::TimeUs t = 0;
  while (!op.done() && !(*sim)->collided() && t < 120'000'000) {
    (*sim)->command(op.update((*sim)->truth()));
    t += 20'000;
    (*sim)->advance_to(t);
  }
  EXPECT_TRUE(op.done());
  EXPECT_FALSE((*sim)->collided());
  const auto& end = w.routes[0].steps.back().point;
  EXPECT_NEAR((*sim)->truth().x_m, end.x(), 0.05);
  EXPECT_NEAR((*sim)->truth().y_m, end.y(), 0.05);
}

TEST(Operator, InPlaceTurnOfAFullCircle) {
  auto w = parse_world(R"(
format: evtr-world/1
name: spin
walls: [{from: [-5, 3], to: [5, 3]}]
routes:
  r: {start: [0, 0, 0], turn_radps: 0.8, steps: [{turn_deg: 360}, [2, 0]]}
)",
                       "spin.yaml");
  ASSERT_TRUE(w.has_value());
  SimConfig cfg;
  cfg.events = cfg.gray = false;
  auto sim = Simulator::make(*w, cfg, w->routes[0].start);
  ScriptedOperator op(w->routes[0]);
  double max_w = 0.0;
  evtr::TimeUs t = 0;
  while (!op.done() && t < 60'000'000) {
    const auto cmd = op.update((*sim)->truth());
    max_w = std::max(max_w, cmd.w_radps);
    (*sim)->command(cmd);
    t += 20'000;
    (*sim)->advance_to(t);
  }
  ASSERT_TRUE(op.done());
  EXPECT_NEAR(max_w, 0.8, 1e-9);
  EXPECT_NEAR((*sim)->truth().x_m, 2.0, 0.05);
  EXPECT_NEAR((*sim)->truth().y_m, 0.0, 0.05);
}

TEST(Record, SameSeedGivesByteIdenticalDatasets) {
  const World w = smoke();
  SimConfig cfg;
  cfg.seed = 7;
  RecordOptions ro;
  ro.max_duration_s = 2.5;
  const fs::path a = temp_dir("a"), b = temp_dir("b"), c = temp_dir("c");
  auto ra = record_route(w, w.routes[0], cfg, ro, a);
  ASSERT_TRUE(ra.has_value()) << ra.error().message;
  auto rb = record_route(w, w.routes[0], cfg, ro, b);
  ASSERT_TRUE(rb.has_value()) << rb.error().message;
  EXPECT_GT(ra->events, 100'000u);
  EXPECT_EQ(ra->frames, 76u);  // 30 Hz, frames at 0 .. 2.5 s
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    ASSERT_TRUE(fs::exists(b / rel)) << rel;
    EXPECT_TRUE(slurp(e.path()) == slurp(b / rel)) << rel << " differs";
    ++files;
  }
  EXPECT_GT(files, 80u);
  for (const char* f : {"events.raw", "odometry.csv", "groundtruth.csv", "frames.csv", "world.yaml", "params.yaml", "summary.yaml"})
    EXPECT_TRUE(fs::exists(a / f)) << f;

  // One thread instead of two: the same bytes (the halves write disjoint data).
  SimConfig one = cfg;
  one.threads = cfg.threads == 1 ? 2 : 1;
  ASSERT_TRUE(record_route(w, w.routes[0], one, ro, c).has_value());
  EXPECT_TRUE(slurp(a / "events.raw") == slurp(c / "events.raw"));
  EXPECT_TRUE(slurp(a / "odometry.csv") == slurp(c / "odometry.csv"));

  // Another seed: other noise, other bytes.
  cfg.seed = 8;
  ASSERT_TRUE(record_route(w, w.routes[0], cfg, ro, c).has_value());
  EXPECT_NE(slurp(a / "events.raw"), slurp(c / "events.raw"));

  // The events file reads back with the core reader, in the sensor's geometry and in order.
  auto src = evtr::open_event_file(a / "events.raw");
  ASSERT_TRUE(src.has_value()) << src.error().message;
  EXPECT_EQ((*src)->geometry(), evtr::kImx636Geometry);
  std::vector<evtr::Event> buf(1 << 16);
  std::uint64_t n = 0;
  evtr::TimeUs last = 0;
  for (;;) {
    auto got = (*src)->read(buf);
    ASSERT_TRUE(got.has_value()) << got.error().message;
    if (*got == 0) break;
    for (std::size_t i = 0; i < *got; ++i) {
      ASSERT_GE(buf[i].t_us, last);
      last = buf[i].t_us;
    }
    n += *got;
  }
  EXPECT_EQ(n, ra->events);
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

TEST(Adapters, EventSourceGraySourceAndBaseDriveTheClock) {
  const World w = smoke();
  SimConfig cfg;
  auto sim = Simulator::make(w, cfg, w.routes[0].start);
  ASSERT_TRUE(sim.has_value());
  SimBase base(**sim);
  ASSERT_TRUE(base.command({0.5, 0.1}).has_value());
  // The clock lands exactly on the requested times, so commands apply when they should.
  for (evtr::TimeUs t : {37, 20'000, 20'051, 33'400}) {
    (*sim)->advance_to(t);
    EXPECT_EQ((*sim)->now_us(), t);
  }
  SimEventSource events(**sim, 500'000);
  std::vector<evtr::Event> buf(4096);
  std::uint64_t n = 0;
  evtr::TimeUs last = 0;
  while (true) {
    auto got = events.read(buf);
    ASSERT_TRUE(got.has_value());
    if (*got == 0) break;
    for (std::size_t i = 0; i < *got; ++i) {
      ASSERT_GE(buf[i].t_us, last);
      last = buf[i].t_us;
    }
    n += *got;
  }
  EXPECT_TRUE(events.at_end());
  EXPECT_GT(n, 50'000u);
  EXPECT_EQ(events.stats().events, n);
  EXPECT_GE((*sim)->now_us(), 500'000);
  auto odo = base.odometry();
  ASSERT_TRUE(odo.has_value());
  EXPECT_GT(odo->T_odom_base.x_m, 0.05);
  EXPECT_EQ(odo->t_us % 20'000, 0);
  SimGraySource gray(**sim, 1'000'000);
  evtr::GrayFrame f;
  int frames = 0;
  while (true) {
    auto got = gray.read(f);
    ASSERT_TRUE(got.has_value());
    if (!*got) break;
    EXPECT_EQ(f.width, 320);
    EXPECT_EQ(f.data.size(), 320u * 180u);
    ++frames;
  }
  EXPECT_GE(frames, 15);  // frames at 0 .. 1 s, 30 Hz
}

}  // namespace

namespace {

struct PaperWorld {
  const char* file;
  double length_m;
  bool night;
};

// The paper's six trajectories (indoor 65 / 100 / 200 m, outdoor 120 / 223 / 381 m, the last at
// night) plus the smoke world: the taught route must be drivable on ground truth.
TEST(ShippedWorlds, PaperRoutesHaveTheirLengthsAndCanBeTaughtWithoutCollision) {
  const PaperWorld worlds[] = {{"smoke", 17, false},      {"indoor-1", 65, false},  {"indoor-2", 100, false},
                               {"indoor-3", 200, false},  {"outdoor-1", 120, false}, {"outdoor-2", 223, false},
                               {"outdoor-3", 381, true}};
  for (const auto& pw : worlds) {
    auto w = load_world(fs::path(EVTR_SOURCE_DIR) / "assets" / "worlds" / (std::string(pw.file) + ".yaml"));
    ASSERT_TRUE(w.has_value()) << w.error().message;
    const Route& r = w->routes.front();
    EXPECT_NEAR(r.length_m(), pw.length_m, 0.02 * pw.length_m) << pw.file;
    EXPECT_EQ(w->lighting.night, pw.night) << pw.file;
    SimConfig cfg;
    cfg.events = cfg.gray = false;
    auto sim = Simulator::make(*w, cfg, r.start);
    ASSERT_TRUE(sim.has_value()) << sim.error().message;
    ScriptedOperator op(r);
    evtr::TimeUs t = 0;
    while (!op.done() && !(*sim)->collided() && t < 1'000'000'000) {
      (*sim)->command(op.update((*sim)->truth()));
      t += 20'000;
      (*sim)->advance_to(t);
    }
    EXPECT_TRUE(op.done()) << pw.file;
    EXPECT_FALSE((*sim)->collided()) << pw.file << " collided at " << (*sim)->truth().x_m << ", " << (*sim)->truth().y_m;
    EXPECT_NEAR((*sim)->robot().distance_m(), r.length_m(), 0.02 * r.length_m() + 0.2) << pw.file;
  }
}

}  // namespace

namespace {

// A still robot facing a tree: with wind the canopy's texture moves and makes signal events;
// without wind only noise remains.
TEST(Wind, SwayingCanopiesMakeEventsForAStillCamera) {
  auto signal_events = [](const char* wind) {
    std::string yaml = std::string(R"(
format: evtr-world/1
name: tree
)") + wind + R"(
walls: [{from: [30, -30], to: [30, 30], height_m: 5}]
props:
  - {type: tree, center: [5, 0], height_m: 6, canopy_base_m: 0.5}
routes:
  r: {start: [0, 0, 0], steps: [[1, 0]]}
)";
    auto w = parse_world(yaml, "tree.yaml");
    EXPECT_TRUE(w.has_value()) << w.error().message;
    SimConfig cfg;
    cfg.gray = false;
    cfg.max_step_us = 2000;  // a still camera would otherwise render at the 30 Hz minimum
    auto sim = Simulator::make(*w, cfg, w->routes[0].start);
    (*sim)->advance_to(1'000'000);
    return (*sim)->event_camera()->stats().signal;
  };
  EXPECT_EQ(signal_events(""), 0u);
  EXPECT_GT(signal_events("wind: {sway_m: 0.03, frequency_hz: 0.8}"), 10'000u);
}

}  // namespace
