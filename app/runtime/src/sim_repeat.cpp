// Repeat in the simulator: the stepped runtime. One thread, virtual time. Each control step the
// simulator advances by one period; the events (or conventional frames) of that period go
// through the framer in time order; a frame starts a match when the matcher is free, otherwise
// it waits in a single newest-wins slot; a match completes after its latency (measured compute
// time, or fixed) and only then corrects the goal, with the odometry pose of that moment. At the
// end of the step the goal advances and the controller computes the next command.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "evtr/app/sim_runs.hpp"
#include "evtr/baseline/ncc.hpp"
#include "evtr/baseline/preprocess.hpp"
#include "evtr/control/polar_controller.hpp"
#include "evtr/control/sliding_mode_controller.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/frames/png.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/match/matcher.hpp"
#include "evtr/metrics/nearest.hpp"
#include "evtr/metrics/xte.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

const char* method_name(RepeatMethod m) noexcept {
  switch (m) {
    case RepeatMethod::event: return "event";
    case RepeatMethod::event_time: return "event-time";
    case RepeatMethod::odom: return "odom";
    case RepeatMethod::dallosto: return "dallosto";
    case RepeatMethod::nourizadeh: return "nourizadeh";
  }
  return "?";
}

Result<RepeatMethod> parse_method(const std::string& name) {
  for (RepeatMethod m : all_methods())
    if (name == method_name(m)) return m;
  return fail(ErrorCode::invalid_argument,
              "unknown method '" + name + "' (expected event, event-time, odom, dallosto or nourizadeh)");
}

std::vector<RepeatMethod> all_methods() {
  return {RepeatMethod::event, RepeatMethod::event_time, RepeatMethod::odom, RepeatMethod::dallosto,
          RepeatMethod::nourizadeh};
}

namespace {

// Reads a t_us,x_m,y_m,... log (ground truth) into track samples.
Result<std::vector<TrackSample>> read_track(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return fail(ErrorCode::not_found, path.string() + ": cannot open");
  std::string line;
  std::getline(in, line);
  if (line.rfind("t_us,x_m,y_m", 0) != 0) return fail(ErrorCode::format, path.string() + ":1: expected a t_us,x_m,y_m header");
  std::vector<TrackSample> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    TrackSample s;
    char* end = nullptr;
    s.t_us = std::strtoll(line.c_str(), &end, 10);
    bool ok = end != nullptr && *end == ',';
    if (ok) s.x_m = std::strtod(end + 1, &end);
    ok = ok && *end == ',';
    if (ok) s.y_m = std::strtod(end + 1, &end);
    ok = ok && (*end == ',' || *end == '\0') && std::isfinite(s.x_m) && std::isfinite(s.y_m);
    if (!ok) return fail(ErrorCode::format, fmt::format("{}:{}: malformed sample", path.string(), line_no));
    out.push_back(s);
  }
  if (out.size() < 2) return fail(ErrorCode::format, path.string() + ": fewer than two samples");
  return out;
}

// Ground-truth position at a time, interpolated in a time-ordered track.
Eigen::Vector2d track_at(std::span<const TrackSample> track, TimeUs t_us) {
  auto it = std::lower_bound(track.begin(), track.end(), t_us, [](const TrackSample& s, TimeUs t) { return s.t_us < t; });
  if (it == track.begin()) return {track.front().x_m, track.front().y_m};
  if (it == track.end()) return {track.back().x_m, track.back().y_m};
  const TrackSample& b = *it;
  const TrackSample& a = *(it - 1);
  const double f = b.t_us > a.t_us ? static_cast<double>(t_us - a.t_us) / static_cast<double>(b.t_us - a.t_us) : 1.0;
  return {a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m)};
}

// The teach node nearest a position, searched around the previous answer (routes that pass
// close to themselves must not jump to another stretch).
class NodeTracker {
 public:
  explicit NodeTracker(std::vector<Eigen::Vector2d> nodes) : nodes_(std::move(nodes)) {}
  std::int64_t nearest(const Eigen::Vector2d& p) {
    const auto n = static_cast<std::int64_t>(nodes_.size());
    if (last_ < 0) {  // first query: the whole route
      double best = 1e300;
      for (std::int64_t i = 0; i < n; ++i)
        if (const double d = (nodes_[static_cast<std::size_t>(i)] - p).squaredNorm(); d < best) best = d, last_ = i;
      return last_;
    }
    const std::int64_t lo = std::max<std::int64_t>(0, last_ - kWindow), hi = std::min<std::int64_t>(n - 1, last_ + kWindow);
    double best = 1e300;
    std::int64_t arg = last_;
    for (std::int64_t i = lo; i <= hi; ++i)
      if (const double d = (nodes_[static_cast<std::size_t>(i)] - p).squaredNorm(); d < best) best = d, arg = i;
    last_ = arg;
    return arg;
  }
  void reset_to(std::int64_t i) { last_ = i; }

 private:
  static constexpr std::int64_t kWindow = 25;
  std::vector<Eigen::Vector2d> nodes_;
  std::int64_t last_ = -1;
};

bool uses_events(RepeatMethod m) { return m == RepeatMethod::event || m == RepeatMethod::event_time; }
bool uses_gray(RepeatMethod m) { return m == RepeatMethod::dallosto || m == RepeatMethod::nourizadeh; }

// The per-method matcher: event frames through the FFT matcher, or conventional frames through
// Dall'Osto's preprocessing and NCC. Teach frames are prepared once.
class MethodMatcher {
 public:
  static Result<MethodMatcher> make(const SimMap& m, const Config& config, RepeatMethod method) {
    MethodMatcher mm;
    mm.method_ = method;
    const std::size_t n = m.map.nodes.size();
    if (uses_events(method)) {
      MatchConfig mc = config.match_config();
      mc.values = m.map.parameters.values;
      mc.compress = m.map.parameters.compress;
      mc.fov_rad = m.map.parameters.fov_rad;
      mc.max_candidates = 64;
      auto matcher = Matcher::make(mc, m.map.parameters.frame.width, m.map.parameters.frame.height);
      if (!matcher) return std::unexpected(matcher.error());
      mm.event_.emplace(std::move(*matcher));
      mm.teach_.reserve(n);
      for (std::size_t i = 0; i < n; ++i) {
        BinaryFrame frame;
        if (method == RepeatMethod::event) {
          frame = m.map.frames[i];
        } else {
          const fs::path file = m.dir / "time" / fmt::format("{:06d}.png", i);
          auto f = read_frame_png(file);
          if (!f) return fail(f.error().code, file.string() + ": " + f.error().message + " (a map from `evtr sim teach` has time/)");
          frame = std::move(*f);
        }
        auto prepared = mm.event_->prepare(frame.view());
        if (!prepared) return std::unexpected(prepared.error());
        mm.teach_.push_back(std::move(*prepared));
      }
    } else if (uses_gray(method)) {
      auto pre = NccPreprocessor::make();
      if (!pre) return std::unexpected(pre.error());
      mm.pre_.emplace(std::move(*pre));
      auto ncc = NccMatcher::make();
      if (!ncc) return std::unexpected(ncc.error());
      mm.ncc_.emplace(std::move(*ncc));
      mm.ncc_teach_.reserve(n);
      for (std::size_t i = 0; i < n; ++i) {
        const fs::path file = m.dir / "gray" / fmt::format("{:06d}.png", i);
        cv::Mat img = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
        if (img.empty()) return fail(ErrorCode::not_found, file.string() + ": cannot read the conventional teach frame (a map from `evtr sim teach` has gray/)");
        GrayFrame g{0, img.cols, img.rows, std::vector<std::uint8_t>(img.data, img.data + img.total())};
        FloatImage norm;
        if (auto ok = mm.pre_->process(g, norm); !ok) return std::unexpected(ok.error());
        auto prepared = mm.ncc_->prepare(norm);
        if (!prepared) return std::unexpected(prepared.error());
        mm.ncc_teach_.push_back(std::move(*prepared));
      }
    }
    return mm;
  }

  // Matches one frame against `nodes`; returns the compute time in microseconds.
  Result<double> match_event(FrameView frame, std::span<const std::uint32_t> nodes, std::vector<CandidateMatch>& out) {
    const auto t0 = std::chrono::steady_clock::now();
    if (auto ok = in_chunks(nodes, teach_, ptrs_, out, [&](auto ptrs, auto& part) { return event_->match(frame, ptrs, part); }); !ok)
      return std::unexpected(ok.error());
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  }

  // The same for a conventional frame (preprocessing included in the time).
  Result<double> match_gray(const GrayFrame& frame, std::span<const std::uint32_t> nodes,
                            std::vector<CandidateMatch>& out) {
    const auto t0 = std::chrono::steady_clock::now();
    if (auto ok = pre_->process(frame, query_); !ok) return std::unexpected(ok.error());
    if (auto ok = in_chunks(nodes, ncc_teach_, ncc_ptrs_, out, [&](auto ptrs, auto& part) { return ncc_->match(query_, ptrs, part); }); !ok)
      return std::unexpected(ok.error());
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  }

 private:
  // Matches in batches of the matchers' 64-candidate limit (global localisation matches every node).
  template <class Teach, class Fn>
  Result<void> in_chunks(std::span<const std::uint32_t> nodes, const std::vector<Teach>& teach,
                         std::vector<const Teach*>& ptrs, std::vector<CandidateMatch>& out, Fn&& match) {
    out.clear();
    for (std::size_t at = 0; at < nodes.size(); at += 64) {
      const std::size_t k = std::min<std::size_t>(64, nodes.size() - at);
      ptrs.clear();
      for (std::size_t i = 0; i < k; ++i) ptrs.push_back(&teach[nodes[at + i]]);
      if (auto ok = match(std::span<const Teach* const>(ptrs), part_); !ok) return ok;
      out.insert(out.end(), part_.begin(), part_.end());
    }
    return {};
  }

  RepeatMethod method_ = RepeatMethod::event;
  std::vector<CandidateMatch> part_;
  std::optional<Matcher> event_;
  std::vector<PreparedTeach> teach_;
  std::vector<const PreparedTeach*> ptrs_;
  std::optional<NccPreprocessor> pre_;
  std::optional<NccMatcher> ncc_;
  std::vector<NccTeach> ncc_teach_;
  std::vector<const NccTeach*> ncc_ptrs_;
  FloatImage query_;
};

// A match in flight: started on a frame, completes at t_done.
struct InFlight {
  bool active = false;
  TimeUs frame_us = 0;
  TimeUs t_done_us = 0;
  double latency_us = 0.0;
  std::vector<std::uint32_t> window;
  std::vector<CandidateMatch> matches;
};

// The localiser parameters of a method: the event methods use the config's repeat section; the
// NCC baselines Dall'Osto et al.'s per-image gains at the conventional camera's rate.
LocaliserConfig method_localiser(const Config& config, RepeatMethod method, const SimMap& m, const Pose2& T_base_camera,
                                 double gray_rate_hz) {
  LocaliserConfig lc = config.localiser_config(m.map.parameters.delta_d_m, false);
  lc.T_base_camera = T_base_camera;
  if (uses_gray(method)) {
    const BaselineSection& b = config.baseline;
    lc.search_half_width = b.search_half_width;
    lc.g_theta = b.k_theta_per_image;
    lc.g_rho = b.k_rho_per_image;
    lc.paper_rate_hz = gray_rate_hz;
    lc.min_score = b.min_score;
    lc.threshold_on = AlongPathThreshold::score;
    lc.rho_bar = b.rho_bar;
    lc.global_min_score = b.global_min_score;
    lc.lost_score = b.lost_score;
    lc.relocalise_half_width = std::max(lc.relocalise_half_width, lc.search_half_width);
    lc.max_correction_dt_s = std::max(lc.max_correction_dt_s, 2.0 / gray_rate_hz);
  }
  return lc;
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
  auto truth = read_track(dir / "groundtruth.csv");
  if (!truth) return std::unexpected(truth.error());
  out.truth = std::move(*truth);
  return out;
}

Result<void> check_repeat_options(const SimRepeatOptions& options) {
  if (!(options.off_route_m >= 0.0)) return fail(ErrorCode::invalid_argument, "--off-route-m: must be >= 0 (0 disables the bound)");
  return {};
}

Result<SimRepeatResult> sim_repeat(const SimMap& m, const Config& config, const SimRepeatOptions& options,
                                   const RunProgress& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (auto ok = validate(config, "config"); !ok) return std::unexpected(ok.error());
  const sim::Route* route = m.world.find_route(m.route);
  if (route == nullptr) return fail(ErrorCode::format, "map: no route '" + m.route + "' in its world");
  const RepeatMethod method = options.method;
  const double speed = options.speed_mps > 0.0 ? options.speed_mps : m.teach_speed_mps;
  if (!(speed > 0.0 && speed <= config.control.limits.v_max_mps))
    return fail(ErrorCode::invalid_argument, fmt::format("--speed: {} m/s is outside (0, {}] m/s", speed, config.control.limits.v_max_mps));

  sim::SimConfig sc;
  sc.seed = options.seed;
  sc.events = uses_events(method);
  sc.gray = uses_gray(method);
  if (options.odom_scale) sc.robot.odom_scale = *options.odom_scale;
  const Pose2 start = options.start.value_or(route->start);
  auto made = sim::Simulator::make(m.world, sc, start);
  if (!made) return std::unexpected(made.error());
  sim::Simulator& sim = **made;

  const LocaliserConfig lc = method_localiser(config, method, m, sc.camera.T_base_camera(), sc.gray_rate_hz);
  auto loc_made = Localiser::make(m.map.nodes, lc);
  if (!loc_made) return std::unexpected(loc_made.error());
  Localiser& loc = *loc_made;
  auto mm_made = MethodMatcher::make(m, config, method);
  if (!mm_made) return std::unexpected(mm_made.error());
  MethodMatcher& matcher = *mm_made;

  const Geometry frame_size = m.map.parameters.frame;
  auto binning = Binning::make(sc.sensor, m.map.parameters.binning);
  if (!binning) return std::unexpected(binning.error());
  if (binning->frame().width != frame_size.width || binning->frame().height != frame_size.height)
    return fail(ErrorCode::format, "map: frame size does not match the simulated sensor");
  std::optional<CountWindowFramer> count;
  std::optional<TimeWindowFramer> timed;
  if (method == RepeatMethod::event) {
    auto f = CountWindowFramer::make(*binning, static_cast<std::size_t>(m.map.parameters.n_events),
                                     static_cast<std::size_t>(m.map.parameters.stride_events));
    if (!f) return std::unexpected(f.error());
    count.emplace(std::move(*f));
  } else if (method == RepeatMethod::event_time) {
    auto f = TimeWindowFramer::make(*binning, m.map.parameters.time_window_us, m.map.parameters.time_stride_us);
    if (!f) return std::unexpected(f.error());
    timed.emplace(std::move(*f));
  }

  if (auto ok = check_repeat_options(options); !ok) return std::unexpected(ok.error());
  // The taught path (ground truth), for the off-route bound: a robot that wanders this far from
  // it, even in the open and even if it later comes back, would have needed an operator.
  auto teach_index = NearestPointIndex::make(positions(m.truth));
  if (!teach_index) return std::unexpected(teach_index.error());

  const bool polar = method == RepeatMethod::dallosto;
  PolarConfig pc = config.polar_config();
  pc.speed_mps = speed;
  SmcConfig smc_c = config.smc_config();
  smc_c.speed_mps = speed;
  PolarController polar_ctl(pc, config.control.limits);
  SlidingModeController smc(smc_c, config.control.limits);

  // Teach node positions in the world (ground truth at each node's time), for the goal-index check.
  std::vector<Eigen::Vector2d> node_truth;
  node_truth.reserve(m.map.nodes.size());
  for (const MapNode& n : m.map.nodes) node_truth.push_back(track_at(m.truth, n.t_us));
  NodeTracker tracker(node_truth);

  // Braking for stop goals: the arc length from each node to the next stop node (a turning node
  // or the end), so the speed can be capped to what stops the base there. Without it a repeat
  // faster than the teach overran the corners by the braking distance (v^2 / 2a: 0.33 m at
  // 1 m/s) and hit the wall after the turn.
  const std::size_t n_nodes = m.map.nodes.size();
  std::vector<double> to_stop_m(n_nodes, 0.0);
  for (std::size_t i = n_nodes - 1; i-- > 0;) {
    const bool next_stops = m.map.nodes[i + 1].kind == NodeKind::turning || i + 1 == n_nodes - 1;
    const double step = (m.map.nodes[i + 1].T_odom_base.t() - m.map.nodes[i].T_odom_base.t()).norm();
    to_stop_m[i] = step + (next_stops ? 0.0 : to_stop_m[i + 1]);
  }
  const double brake_mps2 = 0.5 * config.control.limits.a_max_mps2;
  constexpr double kArriveMps = 0.1;  // speed allowed at the stop goal itself (the controller ramps down from there)

  SimRepeatResult res;
  res.method = method_name(method);
  res.world = m.world.name;
  res.route = m.route;
  res.speed_mps = speed;
  res.teach_speed_mps = m.teach_speed_mps;
  res.seed = options.seed;
  res.teach_truth = m.truth;

  const double route_len = std::max(0.2, m.map.length_m());
  double turns = 0.0;
  for (const auto& st : route->steps) turns += st.is_turn ? std::fabs(st.turn_rad) : std::numbers::pi / 2;
  const double budget_s = options.max_duration_s > 0
                              ? options.max_duration_s
                              : 3.0 * (route_len / speed + turns / std::max(0.1, route->turn_radps)) + 60.0;
  const TimeUs end_us = from_seconds(budget_s);
  const TimeUs period = std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(1e6 / options.control_rate_hz)));
  const double dt_s = to_seconds(period);

  const bool subpixel = uses_events(method) && config.match.subpixel;
  std::vector<double> latencies;
  std::vector<double> best_rhos, best_scores;  // per match: the best candidate's rho and score
  std::vector<CandidateMatch> scratch;
  InFlight flight;
  flight.window.reserve(64);
  // The newest frame waiting for the matcher (event frames or conventional frames).
  BinaryFrame pending{frame_size.width, frame_size.height,
                      std::vector<std::uint8_t>(static_cast<std::size_t>(frame_size.width) * static_cast<std::size_t>(frame_size.height), 0)};
  GrayFrame pending_gray;
  bool has_pending = false;
  TimeUs pending_us = 0;
  OdometrySample prev = sim.odometry(), cur = sim.odometry();
  RunOutcome outcome;
  std::optional<Error> failure;
  bool localised = false;
  std::int64_t correction_count = 0;
  double goal_err_max = 0.0;
  std::uint64_t goal_err_n = 0, goal_err_ok = 0;

  auto start_match = [&](const std::uint8_t* event_data, const GrayFrame* gray, TimeUs frame_us, TimeUs start_us) {
    const auto win = loc.window();
    flight.window.assign(win.begin(), win.end());
    Result<double> took = event_data != nullptr
                              ? matcher.match_event({frame_size.width, frame_size.height, event_data}, flight.window, flight.matches)
                              : matcher.match_gray(*gray, flight.window, flight.matches);
    if (!took) {
      failure = took.error();
      return;
    }
    ++res.matches;
    latencies.push_back(*took);
    flight.latency_us = options.latency.measured ? *took : options.latency.fixed_us;
    flight.frame_us = frame_us;
    flight.t_done_us = start_us + std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(flight.latency_us)));
    flight.active = true;
  };

  auto apply = [&]() {
    const TimeUs t_c = flight.t_done_us;
    const Pose2 pose = detail::interpolate(prev, cur, t_c);
    if (!flight.matches.empty()) {  // the frame statistics of result.json
      const auto best = std::max_element(flight.matches.begin(), flight.matches.end(),
                                         [](const CandidateMatch& a, const CandidateMatch& b) { return a.score < b.score; });
      best_rhos.push_back(best->rho);
      best_scores.push_back(best->score);
    }
    // The goal may have moved on while the match ran: hand the localiser the matches of its
    // current window, or skip when a node of that window was not matched.
    const auto win = loc.window();
    bool same = win.size() == flight.window.size() && std::equal(win.begin(), win.end(), flight.window.begin());
    std::span<const CandidateMatch> use(flight.matches);
    if (!same) {
      scratch.clear();
      for (std::uint32_t node : win) {
        auto it = std::find(flight.window.begin(), flight.window.end(), node);
        if (it == flight.window.end()) break;
        scratch.push_back(flight.matches[static_cast<std::size_t>(it - flight.window.begin())]);
      }
      use = scratch.size() == win.size() ? std::span<const CandidateMatch>(scratch) : std::span<const CandidateMatch>();
    }
    CorrectionRow row;
    row.frame_us = flight.frame_us;
    row.t_us = t_c;
    row.latency_us = flight.latency_us;
    row.goal = loc.goal().index;
    if (!use.empty()) {
      loc.update(pose, t_c, use);
      row.correction = loc.last_correction();
      if (row.correction.applied) {
        ++correction_count;
        for (std::size_t i = 0; i < win.size(); ++i)
          row.candidates.push_back({win[i], subpixel ? use[i].offset_subpx : use[i].offset_px * 1.0, use[i].score, use[i].rho});
        res.corrections.push_back(std::move(row));
      }
    }
    flight.active = false;
  };

  // Completes every match due by t_us, starting the waiting frame after each.
  auto complete_until = [&](TimeUs t_us) {
    while (flight.active && flight.t_done_us <= t_us && !failure) {
      const TimeUs done = flight.t_done_us;
      apply();
      if (loc.state() != LocaliserState::repeating) {
        has_pending = false;
        break;
      }
      if (has_pending) {
        has_pending = false;
        start_match(uses_events(method) ? pending.data.data() : nullptr, &pending_gray, pending_us, std::max(done, pending_us));
      }
    }
  };

  // A new frame while repeating: match now when the matcher is free, else it waits (newest wins).
  // An event frame (event_data) or a conventional frame (gray) taken at t_f.
  auto offer = [&](const std::uint8_t* event_data, const GrayFrame* gray, TimeUs t_f) {
    complete_until(t_f);
    if (loc.state() != LocaliserState::repeating) return;
    if (!flight.active) {
      start_match(event_data, gray, t_f, t_f);
      return;
    }
    if (has_pending) ++res.skipped_frames;
    if (event_data != nullptr) std::copy_n(event_data, pending.data.size(), pending.data.begin());
    else pending_gray = *gray;
    pending_us = t_f;
    has_pending = true;
  };

  // Global localisation: every frame (at most one per `localise_step_m` of odometry) is matched
  // against every node, synchronously, while the robot creeps forwards. Hypothesis j ("the first
  // frame was taken at node j") collects the score of each later frame against node j + n, n the
  // nodes crept since (odometry / Delta_d). The robot starts at the best hypothesis once it has
  // crept localise_min_m, if its mean score reaches global_min_score and beats every hypothesis
  // more than 3 nodes away by global_margin; otherwise it keeps looking until localise_max_m.
  std::vector<CandidateMatch> global_matches;
  std::vector<double> hyp_sum(m.map.nodes.size(), 0.0);
  std::vector<CandidateMatch> hyp_matches(m.map.nodes.size());
  int hyp_frames = 0;
  Pose2 hyp_origin;
  double hyp_last_s = -1.0;
  std::string localise_message = "no frame yet";
  const double spacing = m.map.parameters.delta_d_m;
  auto try_localise = [&](const std::uint8_t* event_data, const GrayFrame* gray, TimeUs t_f) {
    const Pose2 pose = detail::interpolate(prev, cur, t_f);
    if (hyp_frames == 0) hyp_origin = pose;
    const double crept = (pose.t() - hyp_origin.t()).norm();
    if (hyp_frames > 0 && crept - hyp_last_s < options.localise_step_m) return;
    hyp_last_s = crept;
    const auto cands = loc.global_candidates();
    const std::vector<std::uint32_t> nodes(cands.begin(), cands.end());
    Result<double> took = event_data != nullptr
                              ? matcher.match_event({frame_size.width, frame_size.height, event_data}, nodes, global_matches)
                              : matcher.match_gray(*gray, nodes, global_matches);
    if (!took) {
      failure = took.error();
      return;
    }
    const auto n_crept = static_cast<std::size_t>(std::llround(crept / spacing));
    const std::size_t n = nodes.size();
    for (std::size_t j = 0; j < n; ++j) hyp_sum[j] += j + n_crept < n ? global_matches[j + n_crept].score : 0.0;
    ++hyp_frames;
    std::size_t best = 0;
    for (std::size_t j = 1; j < n; ++j)
      if (hyp_sum[j] > hyp_sum[best]) best = j;
    double second = -1e9;
    std::size_t second_at = 0;
    for (std::size_t j = 0; j < n; ++j)
      if ((j + 3 < best || j > best + 3) && hyp_sum[j] > second) second = hyp_sum[j], second_at = j;
    const double best_mean = hyp_sum[best] / hyp_frames;
    const double margin = n > 7 ? best_mean - second / hyp_frames : best_mean;
    const std::size_t now_node = std::min(n - 1, best + n_crept);
    localise_message = fmt::format("best node {} (mean score {:.3f} over {} frames), runner-up node {} ({:.3f}): ", now_node,
                                   best_mean, hyp_frames, std::min(n - 1, second_at + n_crept), best_mean - margin);
    const bool enough = crept >= options.localise_min_m || !uses_events(method);
    if (!enough) {
      localise_message += "still creeping";
      return;
    }
    if (best_mean < lc.global_min_score) {
      localise_message += fmt::format("below global_min_score {:.2f}", lc.global_min_score);
      return;
    }
    if (margin < options.global_margin) {
      localise_message += fmt::format("not distinct (margin {:.3f} < {:.3f})", margin, options.global_margin);
      return;
    }
    if (now_node + 1 >= n && !lc.circular) {
      localise_message += "that is the end of the route: nothing to repeat";
      return;
    }
    for (std::size_t i = 0; i < n; ++i) hyp_matches[i] = CandidateMatch{};
    hyp_matches[now_node].score = 1.0;
    auto at = loc.localise(nodes, hyp_matches, pose, t_f);
    if (at) {
      localised = true;
      res.start_node = static_cast<std::int64_t>(*at);
      res.localisation = localise_message + "started";
      tracker.reset_to(-1);
    } else {
      localise_message = at.error().message;
    }
  };

  if (method == RepeatMethod::odom || !options.global_localisation) {
    if (auto ok = loc.start(0, sim.odometry().T_odom_base, 0); !ok) return std::unexpected(ok.error());
    localised = true;
    res.start_node = 0;
  }

  double next_report = 0.0;
  TimeUs t = 0;
  VelocityCommand cmd{};
  const Pose2 odom_start = sim.odometry().T_odom_base;
  while (!failure) {
    const OdometrySample& o = sim.odometry();
    TrajectoryRow row;
    row.t_us = sim.now_us();
    row.odom = o.T_odom_base;
    row.truth = sim.truth();
    row.v_mps = cmd.v_mps;
    row.w_radps = cmd.w_radps;
    if (localised) {
      row.goal = static_cast<std::int64_t>(loc.goal().index);
      row.goal_odom = loc.goal().T_odom_goal;
      row.nearest = tracker.nearest(row.truth.t());
      if (loc.state() == LocaliserState::repeating) {
        // The robot is on the segment from goal k-1 to goal k: k-1 is its current node.
        const double err = std::fabs(static_cast<double>(row.goal - 1 - row.nearest));
        goal_err_max = std::max(goal_err_max, err);
        ++goal_err_n;
        if (err <= 1.0) ++goal_err_ok;
      }
    }
    res.trajectory.push_back(row);

    if (sim.collided()) {
      outcome.collided = true;
      res.detail = fmt::format("collision at t = {:.1f} s", to_seconds(sim.collision_us()));
      break;
    }
    if (localised && loc.state() == LocaliserState::repeating && options.off_route_m > 0.0) {
      const double off = teach_index->nearest(row.truth.t()).distance_m;
      if (off > options.off_route_m) {
        outcome.off_route = true;
        res.detail = fmt::format("left the taught path at t = {:.1f} s: {:.2f} m from it (bound {:.2f} m)", to_seconds(sim.now_us()), off,
                                 options.off_route_m);
        break;
      }
    }
    if (localised && loc.state() == LocaliserState::finished) {
      outcome.reached_end = true;
      res.detail = "reached the end of the route";
      break;
    }
    if (localised && loc.state() == LocaliserState::lost) {
      outcome.lost = true;
      res.detail = fmt::format("lost at t = {:.1f} s (best score below {:.2f} for {:.1f} m)", to_seconds(sim.now_us()),
                               lc.lost_score, lc.lost_distance_m);
      break;
    }
    if (t >= end_us) {
      outcome.timed_out = true;
      res.detail = fmt::format("timed out after {:.0f} s", budget_s);
      break;
    }

    // The command for the next period.
    if (!localised) {
      const double crept = (o.T_odom_base.t() - odom_start.t()).norm();
      const bool give_up = uses_events(method) ? crept > options.localise_max_m : sim.now_us() > from_seconds(2.0);
      if (give_up) {
        outcome.lost = true;
        res.detail = fmt::format("global localisation failed after creeping {:.2f} m: {}", crept, localise_message);
        res.localisation_failed = true;
        res.localisation = localise_message;
        break;
      }
      cmd = uses_events(method) ? VelocityCommand{options.localise_speed_mps, 0.0} : VelocityCommand{};
    } else {
      const Goal& g = loc.goal();
      cmd = polar ? polar_ctl.update(o.T_odom_base, g.T_odom_goal, g.stop, dt_s)
                  : smc.update(o.T_odom_base, g.T_odom_goal, g.stop, o.v_mps, o.w_radps, dt_s);
      const double d_stop = (g.T_odom_goal.t() - o.T_odom_base.t()).norm() + (g.stop ? 0.0 : to_stop_m[g.index]);
      const double v_cap = std::sqrt(kArriveMps * kArriveMps + 2.0 * brake_mps2 * d_stop);
      if (cmd.v_mps > v_cap) {
        // Keep the turn rate in proportion (the path's curvature), and the controllers' memory of
        // the command actually sent.
        cmd.w_radps *= v_cap / cmd.v_mps;
        cmd.v_mps = v_cap;
        if (polar) polar_ctl.reset(cmd);
        else smc.reset(cmd);
      }
    }
    sim.command(cmd);
    prev = sim.odometry();
    t += period;
    sim.advance_to(t);
    cur = sim.odometry();

    // Frames of this period, in time order.
    if (uses_events(method)) {
      auto& events = sim.pending_events();
      std::span<const Event> rest(events);
      while (!rest.empty() && !failure) {
        bool ready = false;
        FrameView f;
        TimeUs t_f = 0;
        if (count) {
          rest = rest.subspan(count->push(rest));
          ready = count->frame_ready();
          if (ready) f = count->frame(), t_f = count->frame_time_us();
        } else {
          rest = rest.subspan(timed->push(rest));
          ready = timed->frame_ready();
          if (ready) f = timed->frame(), t_f = timed->frame_time_us();
        }
        if (!ready) continue;
        ++res.frames;
        if (!localised) {
          try_localise(f.data, nullptr, t_f);
        } else if (loc.state() == LocaliserState::repeating) {
          offer(f.data, nullptr, t_f);
        }
      }
      events.clear();
    } else if (uses_gray(method)) {
      auto& grays = sim.pending_gray();
      while (!grays.empty() && !failure) {
        GrayFrame& g = grays.front();
        ++res.frames;
        if (!localised) try_localise(nullptr, &g, g.t_us);
        else if (loc.state() == LocaliserState::repeating) offer(nullptr, &g, g.t_us);
        grays.pop_front();
      }
    }
    if (localised && loc.state() == LocaliserState::repeating) {
      complete_until(t);
      loc.advance(cur.T_odom_base);
    }
    if (progress && localised) {
      const double frac = static_cast<double>(loc.goal().index) / static_cast<double>(m.map.nodes.size());
      if (frac >= next_report) {
        progress(frac);
        next_report = frac + 0.01;
      }
    }
  }
  if (failure) return std::unexpected(*failure);

  std::vector<TrackSample> repeat_truth;
  repeat_truth.reserve(res.trajectory.size());
  for (const auto& r : res.trajectory) repeat_truth.push_back({r.t_us, r.truth.x_m, r.truth.y_m});
  RunRecord rec;
  rec.teach = m.truth;
  rec.repeat = repeat_truth;
  rec.outcome = outcome;
  rec.corrections = correction_count;
  rec.match_latencies_us = latencies;
  auto ev = evaluate_run(rec);
  if (!ev) return std::unexpected(ev.error());
  res.evaluation = std::move(*ev);
  res.duration_s = to_seconds(sim.now_us());
  res.goal_index_error_max = goal_err_max;
  res.goal_index_within_one = goal_err_n > 0 ? static_cast<double>(goal_err_ok) / static_cast<double>(goal_err_n) : 0.0;
  res.best_rho_p50 = percentile_nearest_rank(best_rhos, 50.0);
  res.best_score_p50 = percentile_nearest_rank(best_scores, 50.0);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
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
  j["method"] = r.method;
  j["world"] = r.world;
  j["route"] = r.route;
  j["seed"] = r.seed;
  j["speed_mps"] = r.speed_mps;
  j["teach_speed_mps"] = r.teach_speed_mps;
  j["detail"] = r.detail;
  j["start_node"] = r.start_node;
  j["localisation"] = r.localisation;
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
  return j.dump(2) + "\n";
}

Result<void> write_repeat_outputs(const SimRepeatResult& r, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return fail(ErrorCode::io, dir.string() + ": cannot create directory: " + ec.message());
  std::string traj =
      "t_us,odom_x_m,odom_y_m,odom_yaw_rad,gt_x_m,gt_y_m,gt_yaw_rad,goal,goal_x_m,goal_y_m,goal_yaw_rad,nearest_node,"
      "v_cmd_mps,w_cmd_radps\n";
  for (const auto& t : r.trajectory)
    traj += fmt::format("{},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{},{:.5f},{:.5f},{:.5f},{},{:.4f},{:.4f}\n", t.t_us,
                        t.odom.x_m, t.odom.y_m, t.odom.yaw_rad, t.truth.x_m, t.truth.y_m, t.truth.yaw_rad, t.goal,
                        t.goal_odom.x_m, t.goal_odom.y_m, t.goal_odom.yaw_rad, t.nearest, t.v_mps, t.w_radps);
  std::string corr =
      "frame_t_us,t_us,latency_us,goal,applied,u,best_node,best_score,dtheta_rad,drho,rotation_rad,shift_m,candidates\n";
  for (const auto& c : r.corrections) {
    const Correction& k = c.correction;
    corr += fmt::format("{},{},{:.1f},{},{},{:.4f},{},{:.4f},{:.5f},{:.4f},{:.6f},{:.6f},", c.frame_us, c.t_us, c.latency_us,
                        c.goal, k.applied ? 1 : 0, k.u, k.best_node, k.best_score, k.dtheta_rad, k.drho, k.rotation_rad,
                        k.shift_m);
    for (std::size_t i = 0; i < c.candidates.size(); ++i)
      corr += fmt::format("{}{}:{:g}:{:.4f}:{:.6g}", i ? ";" : "", c.candidates[i].node, c.candidates[i].offset,
                          c.candidates[i].score, c.candidates[i].rho);
    corr += "\n";
  }
  for (auto ok : {detail::write_text_atomic(dir / "trajectory.csv", traj), detail::write_text_atomic(dir / "corrections.csv", corr),
                  detail::write_text_atomic(dir / "result.json", result_json(r))})
    if (!ok) return ok;
  return {};
}

}  // namespace evtr::app
