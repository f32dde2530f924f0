// Repeat in the simulator: the stepped runtime. One thread, virtual time. Each control step the
// simulator advances by one period; the events (or conventional frames) of that period go
// through the framer in time order; a frame starts a match when the matcher is free, otherwise
// it waits in a single newest-wins slot; a match completes after its latency (measured compute
// time, or fixed) and only then corrects the goal, with the odometry pose of that moment. At the
// end of the step the goal advances and the controller computes the next command. The repeat
// itself is the RepeatPipeline; this file is the stepped driver and its ground-truth observer.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "evtr/app/framing.hpp"
#include "evtr/app/logs.hpp"
#include "evtr/app/observer.hpp"
#include "evtr/app/repeat_pipeline.hpp"
#include "evtr/app/run_recorder.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/app/variants.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/metrics/nearest.hpp"
#include "evtr/metrics/xte.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

namespace {

// A match in flight: started on a frame, completes at t_done.
struct InFlight {
  bool active = false;
  TimeUs frame_us = 0;
  TimeUs t_done_us = 0;
  double latency_us = 0.0;
  std::vector<std::uint32_t> window;
  std::vector<CandidateMatch> matches;
};

// The stepped driver's matching: frames go to global localisation or, while repeating, to the
// matcher, which is busy for each match's latency in virtual time; a frame that arrives while it
// is busy waits in a single newest-wins slot. Matches are applied when they complete, with the
// odometry pose of that moment (interpolated within the control period prev -> cur).
class SteppedMatching {
 public:
  SteppedMatching(RepeatPipeline& pipe, const LatencyModel& latency, Geometry frame, bool subpixel, SimRepeatResult& res,
                  RunRecorder& recorder)
      : pipe_(pipe), latency_(latency), subpixel_(subpixel), res_(res), recorder_(recorder),
        pending_{frame.width, frame.height,
                 std::vector<std::uint8_t>(static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(frame.height), 0)} {
    flight_.window.reserve(64);
  }

  // The odometry readings at the start and the end of the control period being framed.
  void set_period(const OdometrySample& prev, const OdometrySample& cur) noexcept { prev_ = prev, cur_ = cur; }

  // One frame of the period: to global localisation, or offered to the matcher.
  Result<void> frame(const RepeatFrame& f) {
    ++res_.frames;
    if (pipe_.localising()) {
      if (auto ok = pipe_.localise(f, detail::interpolate(prev_, cur_, f.t_us)); !ok) return ok;
      if (pipe_.repeating()) localised_ = true;
      return {};
    }
    if (!pipe_.repeating()) return {};
    if (auto ok = complete_until(f.t_us); !ok) return ok;
    if (!pipe_.repeating()) return {};
    if (!flight_.active) return start(f, f.t_us);
    if (has_pending_) ++res_.skipped_frames;
    if (f.gray == nullptr) std::copy_n(f.events.data, pending_.data.size(), pending_.data.begin());
    else pending_gray_ = *f.gray;
    pending_us_ = f.t_us;
    has_pending_ = true;
    return {};
  }

  // Completes every match due by t_us, starting the waiting frame after each.
  Result<void> complete_until(TimeUs t_us) {
    while (flight_.active && flight_.t_done_us <= t_us) {
      const TimeUs done = flight_.t_done_us;
      apply();
      if (!pipe_.repeating()) {
        has_pending_ = false;
        break;
      }
      if (has_pending_) {
        has_pending_ = false;
        const bool gray = uses_gray(pipe_.method());
        const RepeatFrame f{gray ? FrameView{} : pending_.view(), gray ? &pending_gray_ : nullptr, pending_us_};
        if (auto ok = start(f, std::max(done, pending_us_)); !ok) return ok;
      }
    }
    return {};
  }

  // True once global localisation started the repeat during framing (the observer's node
  // tracker then searches the whole route again).
  bool take_localised() noexcept { return std::exchange(localised_, false); }

  std::int64_t corrections = 0;

 private:
  Result<void> start(const RepeatFrame& f, TimeUs start_us) {
    const auto win = pipe_.window();
    flight_.window.assign(win.begin(), win.end());
    const auto t0 = std::chrono::steady_clock::now();
    if (auto ok = pipe_.matcher().match(f, flight_.window, flight_.matches); !ok) return ok;
    const double took_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    ++res_.matches;
    recorder_.latency(took_us);
    flight_.latency_us = latency_.measured ? took_us : latency_.fixed_us;
    flight_.frame_us = f.t_us;
    flight_.t_done_us = start_us + std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(flight_.latency_us)));
    flight_.active = true;
    return {};
  }

  void apply() {
    const TimeUs t_c = flight_.t_done_us;
    recorder_.best(flight_.matches);  // the frame statistics of result.json
    const AppliedMatch a = pipe_.apply(flight_.window, flight_.matches, detail::interpolate(prev_, cur_, t_c), t_c);
    flight_.active = false;
    if (!a.used || !a.correction.applied) return;
    ++corrections;
    CorrectionRow& row = row_;  // reused: its candidates keep their capacity
    row.frame_us = flight_.frame_us;
    row.t_us = t_c;
    row.latency_us = flight_.latency_us;
    row.goal = a.goal;
    row.correction = a.correction;
    row.candidates.clear();
    for (std::size_t i = 0; i < a.window.size(); ++i)
      row.candidates.push_back({a.window[i], subpixel_ ? a.matches[i].offset_subpx : a.matches[i].offset_px * 1.0,
                                a.matches[i].score, a.matches[i].rho});
    recorder_.correction(row);
  }

  RepeatPipeline& pipe_;
  LatencyModel latency_;
  bool subpixel_ = false;
  SimRepeatResult& res_;
  RunRecorder& recorder_;
  CorrectionRow row_;
  InFlight flight_;
  BinaryFrame pending_;        // the newest frame waiting for the matcher (event methods)
  GrayFrame pending_gray_;     // the same for the NCC baselines
  bool has_pending_ = false;
  TimeUs pending_us_ = 0;
  bool localised_ = false;
  OdometrySample prev_, cur_;
};

}  // namespace

namespace {
// The teach's ground truth, and its pose at each node's time.
Result<void> read_map_truth(SimMap& out, const fs::path& file) {
  auto truth = read_odometry(file);
  if (!truth) return std::unexpected(truth.error());
  if (truth->size() < 2) return fail(ErrorCode::format, file.string() + ": fewer than two samples");
  out.truth = to_track(*truth);
  out.node_truth.reserve(out.map.nodes.size());
  for (const MapNode& n : out.map.nodes) {
    const auto pose = pose_at(*truth, n.t_us);
    if (!pose) return fail(ErrorCode::format, fmt::format("{}: does not cover node {} (t = {} us)", file.string(), n.id, n.t_us));
    out.node_truth.push_back(*pose);
  }
  return {};
}
}  // namespace

Result<SimMap> load_sim_map(const fs::path& dir) {
  SimMap out;
  out.dir = dir;
  const fs::path sim_yaml = dir / "sim.yaml";
  std::error_code ec;
  if (!fs::exists(sim_yaml, ec))
    return fail(ErrorCode::not_found, sim_yaml.string() + ": missing: not a map from `evtr sim teach` (sim repeat needs the world it was taught in)");
  try {
    const YAML::Node y = YAML::LoadFile(sim_yaml.string());
    out.route = y["route"].as<std::string>();
    out.teach_seed = y["teach_seed"].as<std::uint64_t>();
    out.teach_speed_mps = y["teach_speed_mps"].as<double>();
  } catch (const std::exception& e) {
    return fail(ErrorCode::format, sim_yaml.string() + ": " + e.what());
  }
  auto world = sim::load_world(dir / "world.yaml");
  if (!world) return std::unexpected(world.error());
  out.world = std::move(*world);
  if (out.world.find_route(out.route) == nullptr)
    return fail(ErrorCode::format, (dir / "world.yaml").string() + ": has no route '" + out.route + "' named in sim.yaml");
  auto map = load_map(dir);
  if (!map) return std::unexpected(map.error());
  out.map = std::move(*map);
  if (!out.map.parameters.complete) return fail(ErrorCode::state, dir.string() + ": the teach did not finish (map.yaml complete: false)");
  if (auto ok = read_map_truth(out, dir / "groundtruth.csv"); !ok) return std::unexpected(ok.error());
  return out;
}

Result<SimMap> load_repeat_map(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir / "sim.yaml", ec)) return load_sim_map(dir);
  SimMap out;
  out.dir = dir;
  auto map = load_map(dir);
  if (!map) return std::unexpected(map.error());
  out.map = std::move(*map);
  if (!out.map.parameters.complete) return fail(ErrorCode::state, dir.string() + ": the teach did not finish (map.yaml complete: false)");
  if (const std::string& g = out.map.parameters.files.groundtruth; !g.empty()) {
    const fs::path file = fs::path(g).is_absolute() ? fs::path(g) : dir / g;
    if (fs::exists(file, ec))
      if (auto ok = read_map_truth(out, file); !ok) return std::unexpected(ok.error());
  }
  return out;
}

sim::SimConfig repeat_sim_config(const SimRepeatOptions& options) {
  sim::SimConfig sc;
  sc.seed = options.seed;
  sc.events = uses_events(options.method);
  sc.gray = uses_gray(options.method);
  sc.gray_rate_hz = options.gray_rate_hz;
  if (options.odom_scale) sc.robot.odom_scale = *options.odom_scale;
  return sc;
}

RepeatPipelineOptions pipeline_options(const SimMap& map, const SimRepeatOptions& options, double speed_mps,
                                       const sim::SimConfig& sc) {
  RepeatPipelineOptions po;
  // One lap is the route from its start to its end, as on an open route; more go round.
  po.laps = options.laps;
  if (options.laps > 1) {
    const RouteClosure closure = map_closure(map);
    if (closure.closed) {  // otherwise check() refuses the laps
      po.circular = true;
      po.T_last_first = closure.T_last_first;
    }
  }
  po.method = options.method;
  po.speed_mps = speed_mps;
  po.global_localisation = options.global_localisation;
  po.prior = options.prior;
  po.prior_node = options.prior_node;
  po.start_node = options.start_node;
  po.T_base_camera = sc.camera.T_base_camera();
  po.gray_rate_hz = sc.gray_rate_hz;
  // A fixed latency makes a run deterministic only if the matcher's results are too.
  po.measure_plans = options.latency.measured;
  return po;
}

Result<void> check_repeat_options(const SimRepeatOptions& options) {
  if (!(options.off_route_m >= 0.0)) return fail(ErrorCode::invalid_argument, "--off-route-m: must be >= 0 (0 disables the bound)");
  if (options.laps < 1) return fail(ErrorCode::invalid_argument, "--laps: must be at least 1");
  if (!(options.gray_rate_hz > 0.0 && options.gray_rate_hz <= 1000.0))
    return fail(ErrorCode::invalid_argument, "--gray-rate-hz: must be in (0, 1000]");
  return {};
}

RouteClosure map_closure(const SimMap& m) {
  if (!m.node_truth.empty()) return route_closure(m.node_truth, m.map.parameters.delta_d_m, m.map.parameters.delta_alpha_rad);
  // No ground truth (taught on the robot): the nodes' odometry, which must close within the same bounds.
  std::vector<Pose2> poses;
  poses.reserve(m.map.nodes.size());
  for (const MapNode& n : m.map.nodes) poses.push_back(n.T_odom_base);
  return route_closure(poses, m.map.parameters.delta_d_m, m.map.parameters.delta_alpha_rad);
}

void set_start_fields(const RepeatPipeline& pipe, SimRepeatResult& res) {
  const RepeatPipelineOptions& o = pipe.options();
  const bool localised = o.method != RepeatMethod::odom && o.global_localisation && !o.start_node;
  if (!localised) return;
  res.start_prior = o.prior == StartPrior::near ? fmt::format("near:{}", o.prior_node) : std::string(to_string(o.prior));
  res.start_fix = pipe.start_fix();
}

Result<void> check_repeat_options(const SimRepeatOptions& options, const SimMap& m) {
  if (auto ok = check_repeat_options(options); !ok) return ok;
  const std::size_t n = m.map.nodes.size();
  if (options.start_node && *options.start_node >= n)
    return fail(ErrorCode::invalid_argument, fmt::format("--start-node {}: the map has {} nodes (0 to {})", *options.start_node, n, n - 1));
  if (options.prior == StartPrior::near && options.prior_node >= n)
    return fail(ErrorCode::invalid_argument, fmt::format("--start-prior near:{}: the map has {} nodes (0 to {})", options.prior_node, n, n - 1));
  if (options.laps > 1) {
    const RouteClosure c = map_closure(m);
    if (!c.closed)
      return fail(ErrorCode::invalid_argument,
                  fmt::format("--laps {}: the route of {} does not close on itself: {}; laps need a closed route (docs/repeat.md)",
                              options.laps, m.dir.string(), c.why));
  }
  return {};
}

Result<SimRepeatResult> sim_repeat(const SimMap& m, const Config& effective, const SimRepeatOptions& options, const fs::path& out,
                                   const RunProgress& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (auto ok = validate(effective, "config"); !ok) return std::unexpected(ok.error());
  auto with_variant = variant_config(effective, options.method, options.variant);
  if (!with_variant) return std::unexpected(with_variant.error());
  const Config& config = *with_variant;
  const sim::Route* route = m.world.find_route(m.route);
  if (route == nullptr) return fail(ErrorCode::format, "map: no route '" + m.route + "' in its world");
  const RepeatMethod method = options.method;
  const double speed = options.speed_mps > 0.0 ? options.speed_mps : m.teach_speed_mps;
  if (auto ok = check_repeat_options(options, m); !ok) return std::unexpected(ok.error());

  const sim::SimConfig sc = repeat_sim_config(options);
  const RepeatPipelineOptions po = pipeline_options(m, options, speed, sc);
  if (auto ok = check(po, config); !ok) return std::unexpected(ok.error());
  auto frames = load_method_frames(m.map, m.dir, method);
  if (!frames) return std::unexpected(frames.error());

  const Pose2 start = options.start.value_or(route->start);
  auto made = sim::Simulator::make(m.world, sc, start);
  if (!made) return std::unexpected(made.error());
  sim::Simulator& sim = **made;
  auto pipe_made = RepeatPipeline::make(m.map, *frames, config, po);
  if (!pipe_made) return std::unexpected(pipe_made.error());
  RepeatPipeline& pipe = *pipe_made;

  const Geometry frame_size = m.map.parameters.frame;
  auto binning = Binning::make(sc.sensor, m.map.parameters.binning);
  if (!binning) return std::unexpected(binning.error());
  if (binning->frame().width != frame_size.width || binning->frame().height != frame_size.height)
    return fail(ErrorCode::format, "map: frame size does not match the simulated sensor");
  std::optional<MapFramer> framer;
  if (uses_events(method)) {
    auto f = MapFramer::make(m.map.parameters, *binning, method == RepeatMethod::event ? FrameWindow::count : FrameWindow::time);
    if (!f) return std::unexpected(f.error());
    framer.emplace(std::move(*f));
  }

  SimRepeatResult res;
  res.method = method_name(method);
  res.variant = options.variant;
  res.world = m.world.name;
  res.route = m.route;
  res.speed_mps = speed;
  res.teach_speed_mps = m.teach_speed_mps;
  res.seed = options.seed;
  res.teach_truth = m.truth;

  const double budget_s = repeat_budget_s(options.max_duration_s, *route, std::max(0.2, m.map.length_m()), speed, options.laps,
                                          localise_budget_s(config.localise));
  // The observer: ground truth, outside the pipeline.
  auto observer_made = RepeatObserver::make(m, options.off_route_m, budget_s, options.laps);
  if (!observer_made) return std::unexpected(observer_made.error());
  RepeatObserver& observer = *observer_made;
  const TimeUs period = std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(1e6 / options.control_rate_hz)));
  const double dt_s = to_seconds(period);

  auto recorder_made = RunRecorder::make(out, m.truth, options.laps);
  if (!recorder_made) return std::unexpected(recorder_made.error());
  RunRecorder& recorder = *recorder_made;
  SteppedMatching matching(pipe, options.latency, frame_size, uses_events(method) && config.match.subpixel, res, recorder);
  if (auto ok = pipe.start(sim.odometry().T_odom_base, 0); !ok) return std::unexpected(ok.error());

  double next_report = 0.0;
  TimeUs t = 0;
  VelocityCommand cmd{};
  while (true) {
    const OdometrySample& o = sim.odometry();
    if (observer.step({sim.now_us(), o, sim.truth(), sim.collided(), sim.collision_us(), cmd}, pipe, recorder, res)) break;

    // The command for the next period.
    const bool was_repeating = pipe.repeating();
    cmd = pipe.command(o, sim.now_us(), dt_s);
    // A turn test starts the repeat in command(), not with a frame: the start is checked the same.
    if (!was_repeating && pipe.repeating()) observer.on_localised();
    if (pipe.refused()) {
      observer.end({.not_localised = true});
      res.detail = pipe.reason();
      res.localisation_failed = true;
      break;
    }
    sim.command(cmd);
    const OdometrySample prev = sim.odometry();
    t += period;
    sim.advance_to(t);
    const OdometrySample cur = sim.odometry();
    matching.set_period(prev, cur);

    // Frames of this period, in time order.
    if (framer) {
      auto& events = sim.pending_events();
      std::span<const Event> rest(events);
      while (!rest.empty()) {
        rest = rest.subspan(framer->push(rest));
        if (!framer->frame_ready()) continue;
        if (auto ok = matching.frame({framer->frame(), nullptr, framer->frame_time_us()}); !ok) return std::unexpected(ok.error());
      }
      events.clear();
    } else if (uses_gray(method)) {
      auto& grays = sim.pending_gray();
      while (!grays.empty()) {
        if (auto ok = matching.frame({FrameView{}, &grays.front(), grays.front().t_us}); !ok) return std::unexpected(ok.error());
        grays.pop_front();
      }
    }
    if (matching.take_localised()) observer.on_localised();
    if (pipe.repeating()) {
      if (auto ok = matching.complete_until(t); !ok) return std::unexpected(ok.error());
      pipe.advance(cur.T_odom_base);
    }
    if (progress && pipe.start_node()) {
      const double frac = pipe.run_fraction();
      if (frac >= next_report) {
        progress(frac);
        next_report = frac + 0.01;
      }
    }
  }
  res.start_node = pipe.start_node() ? static_cast<std::int64_t>(*pipe.start_node()) : -1;
  res.localisation = pipe.localisation();
  set_start_fields(pipe, res);

  if (auto ok = recorder.finish(observer.outcome(), matching.corrections, res); !ok) return std::unexpected(ok.error());
  res.duration_s = to_seconds(sim.now_us());
  observer.summarise(res);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (auto ok = write_result_json(res, out); !ok) return std::unexpected(ok.error());
  if (progress) progress(1.0);
  return res;
}

std::string result_json(const SimRepeatResult& r) {
  nlohmann::ordered_json j;
  for (const SummaryField& f : summary_fields(r.evaluation.summary)) {
    std::visit(
        [&](const auto& v) {
          using V = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<V, std::monostate>) j[std::string(f.key)] = nullptr;
          else j[std::string(f.key)] = v;
        },
        f.value);
  }
  if (!r.has_truth)  // no ground truth: no XTE, rather than a zero that reads as a perfect run
    for (const char* key : {"xte_mean_m", "xte_std_m", "xte_max_m"}) j[key] = nullptr;
  j["method"] = r.method;
  j["variant"] = r.variant.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.variant);
  j["world"] = r.world;
  j["route"] = r.route;
  j["seed"] = r.seed;
  j["speed_mps"] = r.speed_mps;
  j["teach_speed_mps"] = r.teach_speed_mps;
  j["detail"] = r.detail;
  j["start_node"] = r.start_node;
  j["localisation"] = r.localisation;
  j["start_prior"] = r.start_prior;
  j["start_truth_node"] = r.start_truth_node;
  j["start_error_m"] = r.start_error_m ? nlohmann::json(*r.start_error_m) : nlohmann::json(nullptr);
  if (r.start_fix) {
    const GlobalFix& f = *r.start_fix;
    nlohmann::json best = nlohmann::json::array();
    for (std::size_t i = 0; i < f.top_count; ++i) best.push_back({{"node", f.top[i].node}, {"score", f.top[i].score}});
    j["start_fix"] = {{"status", to_string(f.status)}, {"node", f.node}, {"score", f.score}, {"margin", f.has_rival ? nlohmann::json(f.margin) : nlohmann::json(nullptr)},
                      {"runner_up_node", f.has_rival ? nlohmann::json(f.runner_up_node) : nlohmann::json(nullptr)},
                      {"frames", f.frames}, {"crept_m", f.crept_m}, {"hypotheses", f.hypotheses}, {"best", best}};
  } else {
    j["start_fix"] = nullptr;
  }
  j["teach_length_m"] = r.evaluation.teach_length_m;
  j["progress_m"] = r.evaluation.progress_m;
  j["travelled_m"] = r.evaluation.travelled_m;
  j["duration_s"] = r.duration_s;
  j["wall_s"] = r.wall_s;
  j["frames"] = r.frames;
  j["matches"] = r.matches;
  j["skipped_frames"] = r.skipped_frames;
  j["goal_index_error_max"] = r.goal_index_error_max;
  j["goal_index_within_one"] = r.goal_index_within_one;
  j["best_rho_p50"] = r.best_rho_p50;
  j["best_score_p50"] = r.best_score_p50;
  j["laps"] = r.laps;
  j["laps_completed"] = r.laps_completed;
  return j.dump(2) + "\n";
}

Result<void> write_result_json(const SimRepeatResult& r, const fs::path& dir) {
  return detail::write_text_atomic(dir / "result.json", result_json(r));
}

}  // namespace evtr::app
