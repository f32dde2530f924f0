// evtr eval, run as a user runs it: a teach and a repeat of the smoke world recorded here with
// `evtr sim record`, a map built with `evtr map build`, and the repeat replayed against it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "evtr/app/framing.hpp"
#include "evtr/app/logs.hpp"
#include "evtr/app/repeat_pipeline.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/events/file_writer.hpp"
#include "evtr/frames/binning.hpp"
#include "built_once.hpp"
#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// The recordings are made once for the suite: two runs of the smoke world's route, cut short.
class EvalCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    // Recorded and mapped once per build of evtr (each test runs in its own process under ctest);
    // the suite's directory links to them.
    const fs::path data = test::built_once("eval-smoke", EVTR_CLI, [](const fs::path& p) {
      for (const auto& [name, seed] : {std::pair{"teach", 1}, std::pair{"repeat", 2}}) {
        const auto r = run_cli("sim record --world " + q(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml") +
                               " --max-seconds 6 --speed 1.0 --no-frames --seed " + std::to_string(seed) + " --out " +
                               q(p / name));
        // Cut short, the route is not finished (exit 1), but the dataset up to there is complete.
        if (!fs::exists(p / name / "events.raw") || !fs::exists(p / name / "groundtruth.csv")) {
          std::fprintf(stderr, "%s%s", r.out.c_str(), r.err.c_str());
          return false;
        }
      }
      const auto r = run_cli("map build --events " + q(p / "teach/events.raw") + " --odom " + q(p / "teach/odometry.csv") +
                             " --groundtruth " + q(p / "teach/groundtruth.csv") + " --copy-inputs --out " + q(p / "map"));
      if (r.exit_code != 0) std::fprintf(stderr, "%s%s", r.out.c_str(), r.err.c_str());
      return r.exit_code == 0;
    });
    ASSERT_FALSE(data.empty()) << "could not record the smoke datasets";
    for (const char* name : {"teach", "repeat", "map"}) fs::create_directory_symlink(data / name, d() / name);
    eval_ = std::make_unique<CliResult>(run_cli(args("out") + " --gt " + q(d() / "repeat/groundtruth.csv")));
  }
  static void TearDownTestSuite() {
    eval_.reset();
    dir_.reset();
  }

  static const fs::path& d() { return dir_->path(); }

  // The eval command line of the repeat with output directory `out` (inside the suite's dir).
  static std::string args(const std::string& out, const std::string& events = "", const std::string& odom = "",
                          const std::string& map = "") {
    return "eval --map " + q(map.empty() ? d() / "map" : fs::path(map)) + " --events " +
           q(events.empty() ? d() / "repeat/events.raw" : fs::path(events)) + " --odom " +
           q(odom.empty() ? d() / "repeat/odometry.csv" : fs::path(odom)) + " --out " + q(d() / out);
  }

  // Asserts one "evtr: error: ..." line naming `name`, exit code 1.
  static void expect_error(const CliResult& r, const std::string& name) {
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_EQ(r.err.rfind("evtr: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }

  static std::unique_ptr<TempDir> dir_;
  static std::unique_ptr<CliResult> eval_;
};

std::unique_ptr<TempDir> EvalCli::dir_;
std::unique_ptr<CliResult> EvalCli::eval_;

TEST_F(EvalCli, ReplaysTheRepeatAgainstTheMap) {
  ASSERT_TRUE(eval_);
  ASSERT_EQ(eval_->exit_code, 0) << eval_->out << eval_->err;
  std::printf("%s", eval_->out.c_str());
  EXPECT_NE(eval_->out.find("frames matched"), std::string::npos) << eval_->out;
  EXPECT_EQ(std::count(eval_->out.begin(), eval_->out.end(), '\n'), 1) << "one paragraph: " << eval_->out;

  const json j = json::parse(slurp(d() / "out/summary.json"));
  const json nodes = json::parse(run_cli("map info --json " + q(d() / "map")).out)["nodes"];
  EXPECT_EQ(j["nodes"], nodes);
  EXPECT_GT(j["frames"].get<int>(), 100);
  EXPECT_GT(j["matched_frames"].get<int>(), j["frames"].get<int>() / 2);
  EXPECT_LE(j["matched_frames"].get<int>(), j["frames"].get<int>());
  EXPECT_EQ(j["global_localisation"], "matched");
  EXPECT_EQ(j["global_refusals"], 0);
  // The same rules as sim repeat: it decides after 0.3 m of driving (1.5 nodes), at the node the
  // robot has reached by then.
  EXPECT_LE(j["start_node"].get<int>(), 2);
  EXPECT_NE(j["localisation"].get<std::string>().find("started"), std::string::npos) << j["localisation"];
  EXPECT_GT(j["corrections"].get<int>(), 0);
  EXPECT_NEAR(j["correction_fraction"].get<double>(),
              j["corrections"].get<double>() / j["matched_frames"].get<double>(), 1e-9);
  EXPECT_GT(j["correction_rate_hz"].get<double>(), 0.0);
  EXPECT_GT(j["best_score_mean"].get<double>(), 0.3);
  EXPECT_GT(j["best_score_median"].get<double>(), 0.3);
  EXPECT_GT(j["match_latency_us_p50"].get<double>(), 0.0);
  EXPECT_GE(j["match_latency_us_p99"].get<double>(), j["match_latency_us_p50"].get<double>());
  // The repeat drove the same route for the same time: the goal chain got far along it.
  EXPECT_GT(j["goal_index_end"].get<int>(), nodes.get<int>() / 2);
  // Both runs were driven on ground truth: the repeat stays on the teach path and the goal
  // index follows the node nearest the robot.
  EXPECT_LT(j["xte_mean_m"].get<double>(), 0.1);
  EXPECT_LT(j["xte_max_m"].get<double>(), 0.3);
  EXPECT_GT(j["xte_samples"].get<int>(), 10);
  EXPECT_EQ(j["goal_index_error_frames"], j["matched_frames"]);
  EXPECT_GT(j["goal_index_within_one_fraction"].get<double>(), 0.8);
  EXPECT_LT(j["goal_index_error_mean"].get<double>(), 1.5);  // the goal is the node ahead: 1 is on track

  // matches.csv: a header and one line per matched frame, candidates as node:offset_px:score.
  std::ifstream csv(d() / "out/matches.csv");
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "t_us,x_m,y_m,yaw_rad,goal_index,best_node,best_score,dtheta_rad,drho,u,applied,candidates");
  int rows = 0;
  long long last_t = -1;
  while (std::getline(csv, line)) {
    ++rows;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string s; std::getline(ss, s, ',');) f.push_back(s);
    ASSERT_EQ(f.size(), 12u) << line;
    const long long t = std::stoll(f[0]);
    EXPECT_GE(t, last_t);
    last_t = t;
    const int goal = std::stoi(f[4]);
    std::stringstream cs(f[11]);
    int candidates = 0;
    bool best_seen = false;
    for (std::string c; std::getline(cs, c, ';');) {
      ++candidates;
      int node = -1, offset = 0;
      double score = -1;
      ASSERT_EQ(std::sscanf(c.c_str(), "%d:%d:%lf", &node, &offset, &score), 3) << c;
      EXPECT_LE(std::abs(node - goal), 4) << line;
      EXPECT_LE(std::abs(offset), 40) << line;
      if (std::to_string(node) == f[5]) best_seen = true;
    }
    EXPECT_GE(candidates, 5) << line;
    EXPECT_LE(candidates, 9) << line;
    EXPECT_TRUE(best_seen) << line;
  }
  EXPECT_EQ(rows, j["matched_frames"].get<int>());
  EXPECT_FALSE(fs::exists(d() / "out/matches.csv.partial"));
  EXPECT_FALSE(fs::exists(d() / "out/summary.json.partial"));
}

// The replay and the stepped runs share the pipeline's global localisation: the recording's own
// frames, handed straight to a RepeatPipeline as the stepped driver hands them (each frame while
// localising, at its interpolated odometry pose), decide exactly what `evtr eval` decided: the same
// node, after the same frames, with the same scores.
TEST_F(EvalCli, LocalisesLikeTheSteppedDriverOnTheSameFrames) {
  ASSERT_TRUE(eval_);
  ASSERT_EQ(eval_->exit_code, 0) << eval_->err;
  const json j = json::parse(slurp(d() / "out/summary.json"));
  auto map = load_map(d() / "map");
  ASSERT_TRUE(map) << map.error().message;
  auto odom = app::read_odometry(d() / "repeat/odometry.csv");
  ASSERT_TRUE(odom) << odom.error().message;
  app::RepeatPipelineOptions po;
  po.prior = StartPrior::anywhere;  // as evtr eval: where a recording starts is not known
  app::MethodFrames frames;
  frames.events = map->frames;
  const app::Config config;
  auto pipe = app::RepeatPipeline::make(*map, frames, config, po);
  ASSERT_TRUE(pipe) << pipe.error().message;
  auto src = open_event_file(d() / "repeat/events.raw");
  ASSERT_TRUE(src) << src.error().message;
  auto binning = Binning::make((*src)->geometry(), map->parameters.binning);
  ASSERT_TRUE(binning);
  std::vector<Event> buf(1 << 16);
  bool started = false;
  TimeUs start_us = -1;
  auto ran = app::with_map_framer(map->parameters, *binning, [&](auto& framer) -> Result<void> {
    while (!pipe->repeating()) {
      auto n = (*src)->read(buf);
      if (!n) return std::unexpected(n.error());
      if (*n == 0) return {};
      std::span<const Event> rest(buf.data(), *n);
      while (!rest.empty() && !pipe->repeating()) {
        rest = rest.subspan(framer.push(rest));
        if (!framer.frame_ready()) continue;
        const TimeUs t = framer.frame_time_us();
        const auto pose = app::pose_at(*odom, t);
        if (!pose) continue;
        if (!started) {
          if (auto ok = pipe->start(*pose, t); !ok) return ok;
          started = true;
        }
        if (auto ok = pipe->localise({framer.frame(), nullptr, t}, *pose); !ok) return ok;
        if (pipe->repeating()) start_us = t;
      }
    }
    return {};
  });
  ASSERT_TRUE(ran) << ran.error().message;
  ASSERT_TRUE(pipe->repeating());
  EXPECT_EQ(j["start_node"].get<std::size_t>(), *pipe->start_node());
  EXPECT_EQ(j["localisation"].get<std::string>(), pipe->localisation());
  EXPECT_NEAR(j["start_t_s"].get<double>(), to_seconds(start_us), 1e-9);
}

TEST_F(EvalCli, RefusesANonEmptyOutputDirectoryWithoutForce) {
  ASSERT_TRUE(eval_);
  ASSERT_TRUE(fs::exists(d() / "out/summary.json"));
  auto r = run_cli(args("out"));
  expect_error(r, (d() / "out").string());
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  // Without --gt, the ground-truth fields are null.
  fs::create_directories(d() / "forced");
  std::ofstream(d() / "forced/old.txt") << "x";
  r = run_cli(args("forced") + " --force");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(slurp(d() / "forced/summary.json"));
  EXPECT_TRUE(j["xte_mean_m"].is_null());
  EXPECT_TRUE(j["goal_index_error_mean"].is_null());
  EXPECT_GT(j["matched_frames"].get<int>(), 0);
}

TEST_F(EvalCli, BadInputsGiveOneErrorLine) {
  ASSERT_TRUE(eval_);
  // Missing and corrupt map.
  expect_error(run_cli(args("e1", "", "", (d() / "nomap").string())), "nomap");
  fs::create_directories(d() / "badmap");
  std::ofstream(d() / "badmap/map.yaml") << "format_version: [oops\n";
  expect_error(run_cli(args("e2", "", "", (d() / "badmap").string())), "badmap");
  // Missing and corrupt events.
  expect_error(run_cli(args("e3", (d() / "none.raw").string())), "none.raw");
  std::ofstream(d() / "garbage.raw") << "% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n" << std::string(4096, '\xff');
  expect_error(run_cli(args("e4", (d() / "garbage.raw").string())), "garbage.raw");
  // Events of another sensor size.
  {
    std::vector<Event> events;
    for (int i = 0; i < 1000; ++i) events.push_back({i * 10, static_cast<std::uint16_t>(i % 640), 5, 1});
    auto w = create_event_writer(d() / "small.raw", Encoding::evt3, {640, 360});
    ASSERT_TRUE(w);
    ASSERT_TRUE((*w)->write(events));
    ASSERT_TRUE((*w)->close());
  }
  auto r = run_cli(args("e5", (d() / "small.raw").string()));
  expect_error(r, "small.raw");
  EXPECT_NE(r.err.find("640x360"), std::string::npos) << r.err;
  // Odometry: missing, a bad line, and a log that stops after 1 s.
  expect_error(run_cli(args("e6", "", (d() / "none.csv").string())), "none.csv");
  const std::string odom = slurp(d() / "repeat/odometry.csv");
  std::ofstream(d() / "badline.csv") << odom.substr(0, odom.find('\n', odom.size() / 2) + 1) << "12,abc,0,0\n";
  r = run_cli(args("e7", "", (d() / "badline.csv").string()));
  expect_error(r, "badline.csv");
  {
    std::ifstream in(d() / "repeat/odometry.csv");
    std::ofstream out(d() / "short.csv");
    std::string line;
    std::getline(in, line);
    out << line << "\n";
    while (std::getline(in, line) && std::stoll(line) <= 1'000'000) out << line << "\n";
  }
  r = run_cli(args("e8", "", (d() / "short.csv").string()));
  expect_error(r, "short.csv");
  EXPECT_NE(r.err.find("time span"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d() / "e8/matches.csv"));
  EXPECT_FALSE(fs::exists(d() / "e8/matches.csv.partial"));
  // --gt against a map without teach ground truth.
  ASSERT_EQ(run_cli("map build --events " + q(d() / "teach/events.raw") + " --odom " + q(d() / "teach/odometry.csv") +
                    " --out " + q(d() / "map-nogt") + " --n-events 20000 --stride 20000")
                .exit_code,
            0);
  r = run_cli(args("e9", "", "", (d() / "map-nogt").string()) + " --gt " + q(d() / "repeat/groundtruth.csv"));
  expect_error(r, "map.yaml");
  EXPECT_NE(r.err.find("groundtruth"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace evtr::test
