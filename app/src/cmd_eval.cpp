// evtr eval: open-loop replay of a recorded repeat against a map (docs/eval.md). The events go
// through the map's framer, every frame is matched against the localiser's search window and the
// localiser shifts its goal chain on the recorded odometry; nothing is driven.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "evtr/app/framing.hpp"
#include "evtr/app/logs.hpp"
#include "evtr/app/repeat_pipeline.hpp"
#include "evtr/common/log.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/match/matcher.hpp"
#include "evtr/metrics/nearest.hpp"
#include "evtr/metrics/summary.hpp"
#include "evtr/metrics/xte.hpp"
#include "evtr/repeat/localiser.hpp"
#include "progress.hpp"

namespace evtr::cli {

namespace {

namespace fs = std::filesystem;

// Frames this close outside the odometry log are skipped (log sampling); further out is an error.
constexpr TimeUs kOdometrySlackUs = 100'000;

struct EvalOptions {
  std::string map, events, odom, gt, out;
  bool force = false;
};

const char* state_name(LocaliserState s) {
  switch (s) {
    case LocaliserState::idle: return "idle";
    case LocaliserState::repeating: return "repeating";
    case LocaliserState::lost: return "lost";
    case LocaliserState::finished: return "finished";
  }
  return "?";
}

// Writes `text` to path.partial and renames it into place.
Result<void> write_file(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".partial";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return fail(ErrorCode::io, tmp.string() + ": cannot create");
    f << text;
    f.flush();
    if (!f) return fail(ErrorCode::io, tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return fail(ErrorCode::io, fmt::format("{}: cannot rename into place: {}", path.string(), ec.message()));
  return {};
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

// The replay driver: the recorded events, framed as the map was, go through the repeat pipeline
// with the recorded odometry; the pipeline's commands are computed but drive nothing (the base
// is the recording). Matches apply at once, at their frame's pose.
class Replay {
 public:
  Replay(const EvalOptions& opt, const TopometricMap& map, const std::vector<app::OdomSample>& odom,
         const std::vector<app::OdomSample>* gt, app::RepeatPipeline pipe)
      : opt_(opt), map_(map), odom_(odom), gt_(gt), pipe_(std::move(pipe)) {}

  // One frame from the framer.
  Result<void> on_frame(FrameView frame, TimeUs t_us) {
    ++frames_;
    if (first_frame_us_ < 0) first_frame_us_ = t_us;
    const TimeUs dt_us = last_frame_us_ >= 0 ? t_us - last_frame_us_ : 0;
    last_frame_us_ = t_us;
    const auto pose = app::pose_at(odom_, t_us);
    if (!pose) {
      const TimeUs gap = t_us < odom_.front().t_us ? odom_.front().t_us - t_us : t_us - odom_.back().t_us;
      if (gap > kOdometrySlackUs)
        return fail(ErrorCode::invalid_argument,
                    fmt::format("{}: covers t = {:.3f} .. {:.3f} s but {} has a frame at {:.3f} s: the odometry must "
                                "cover the events' time span",
                                opt_.odom, to_seconds(odom_.front().t_us), to_seconds(odom_.back().t_us), opt_.events,
                                to_seconds(t_us)));
      ++outside_;
      return {};
    }
    if (pipe_.state() == MissionState::idle)
      if (auto ok = pipe_.start(*pose, t_us); !ok) return ok;
    // The recording is the base: the command is not driven, but the pipeline's rules run on it
    // (global localisation gives up after creeping localise.max_creep_m, as in a live run; the replay
    // then tries again from where the recording is).
    (void)pipe_.command(OdometrySample{t_us, *pose, 0.0, 0.0}, t_us, to_seconds(dt_us));
    if (pipe_.refused()) {
      ++refusals_;
      logger("repeat")->warn("global localisation at t = {:.2f} s: {}; trying again", to_seconds(t_us), pipe_.reason());
      if (auto ok = pipe_.start(*pose, t_us); !ok) return ok;
    }
    if (pipe_.state() == MissionState::lost)
      if (auto ok = pipe_.resume(*pose, t_us); !ok) return ok;  // an operator who always resumes
    switch (pipe_.state()) {
      case MissionState::localising: return localise(frame, *pose, t_us);
      case MissionState::repeating: return track(frame, *pose, t_us);
      default: return {};
    }
  }

  // Opens matches.csv.partial; rows are streamed so long recordings need no memory for them.
  Result<void> open_csv(const fs::path& path) {
    csv_path_ = path;
    csv_.open(path.string() + ".partial", std::ios::binary | std::ios::trunc);
    if (!csv_) return fail(ErrorCode::io, path.string() + ".partial: cannot create");
    csv_ << "t_us,x_m,y_m,yaw_rad,goal_index,best_node,best_score,dtheta_rad,drho,u,applied,candidates\n";
    return {};
  }

  Result<void> close_csv() {
    csv_.flush();
    if (!csv_) return fail(ErrorCode::io, csv_path_.string() + ".partial: write failed");
    csv_.close();
    std::error_code ec;
    fs::rename(csv_path_.string() + ".partial", csv_path_, ec);
    if (ec) return fail(ErrorCode::io, fmt::format("{}: cannot rename into place: {}", csv_path_.string(), ec.message()));
    return {};
  }

  void discard_csv() {
    if (csv_.is_open()) csv_.close();
    std::error_code ec;
    fs::remove(csv_path_.string() + ".partial", ec);
  }

  // Localisation started the repeat at least once.
  bool started() const { return start_node_.has_value(); }
  // Why global localisation has not started the repeat (its last decision).
  std::string not_started() const {
    return pipe_.global_fix().frames > 0 ? pipe_.global_fix().describe() : std::string("no frame was scored");
  }

  nlohmann::json summary(const std::optional<double>& xte_mean, const XteStats* xte) {
    using nlohmann::json;
    std::vector<double> lat = latencies_us_;
    std::vector<double> scores = scores_;
    const double p50 = percentile_nearest_rank(lat, 50.0);
    const double p99 = percentile_nearest_rank(lat, 99.0);
    const double median = percentile_nearest_rank(scores, 50.0);
    const double span_s = matched_ > 1 ? to_seconds(last_matched_us_ - first_matched_us_) : 0.0;
    json j{{"map", opt_.map},
           {"events", opt_.events},
           {"odometry", opt_.odom},
           {"groundtruth", opt_.gt.empty() ? json(nullptr) : json(opt_.gt)},
           {"nodes", map_.nodes.size()},
           {"frames", frames_},
           {"frames_outside_odometry", outside_},
           {"duration_s", frames_ > 1 ? to_seconds(last_frame_us_ - first_frame_us_) : 0.0},
           {"global_localisation", start_node_ ? "matched" : "none"},
           {"global_refusals", refusals_},
           {"localisation", localisation_},
           {"start_node", start_node_ ? json(*start_node_) : json(nullptr)},
           {"start_score", start_node_ ? json(start_score_) : json(nullptr)},
           {"start_t_s", start_node_ ? json(to_seconds(start_us_)) : json(nullptr)},
           {"matched_frames", matched_},
           {"corrections", corrections_},
           {"correction_fraction", matched_ > 0 ? static_cast<double>(corrections_) / static_cast<double>(matched_) : 0.0},
           {"correction_rate_hz", span_s > 0 ? static_cast<double>(corrections_) / span_s : 0.0},
           {"best_score_mean", mean(scores_)},
           {"best_score_median", median},
           {"match_latency_us_p50", p50},
           {"match_latency_us_p99", p99},
           {"lost_events", lost_events_},
           {"goal_index_end", started() ? json(pipe_.localiser().goal().index) : json(nullptr)},
           {"final_state", state_name(pipe_.localiser().state())}};
    if (xte) {
      j["xte_mean_m"] = *xte_mean;
      j["xte_std_m"] = xte->std_m;
      j["xte_max_m"] = xte->max_m;
      j["xte_samples"] = xte->count;
      std::vector<double> e = goal_errors_;
      j["goal_index_error_frames"] = e.size();
      j["goal_index_error_mean"] = mean(e);
      j["goal_index_error_max"] = e.empty() ? 0.0 : *std::max_element(e.begin(), e.end());
      const auto within = std::count_if(e.begin(), e.end(), [](double x) { return x <= 1.0; });
      j["goal_index_within_one_fraction"] = e.empty() ? 0.0 : static_cast<double>(within) / static_cast<double>(e.size());
    } else {
      for (const char* k : {"xte_mean_m", "xte_std_m", "xte_max_m", "xte_samples", "goal_index_error_frames",
                            "goal_index_error_mean", "goal_index_error_max", "goal_index_within_one_fraction"})
        j[k] = nullptr;
    }
    return j;
  }

  // Teach node positions in the world, for the goal-index error: the teach ground-truth sample
  // nearest in time to each node.
  Result<void> set_teach_nodes(const std::vector<app::OdomSample>& teach_gt) {
    std::vector<Eigen::Vector2d> pts;
    for (const auto& n : map_.nodes) {
      auto it = std::lower_bound(teach_gt.begin(), teach_gt.end(), n.t_us,
                                 [](const app::OdomSample& s, TimeUs t) { return s.t_us < t; });
      if (it == teach_gt.end()) --it;
      else if (it != teach_gt.begin() && n.t_us - (it - 1)->t_us < it->t_us - n.t_us) --it;
      pts.emplace_back(it->pose.x_m, it->pose.y_m);
    }
    auto index = NearestPointIndex::make(pts);
    if (!index) return std::unexpected(index.error());
    node_index_ = std::move(*index);
    return {};
  }

  std::uint64_t frames() const { return frames_; }
  std::uint64_t matched() const { return matched_; }

 private:
  Result<void> localise(FrameView frame, const Pose2& pose, TimeUs t_us) {
    if (auto ok = pipe_.localise({frame, nullptr, t_us}, pose); !ok) return ok;
    if (pipe_.repeating() && !start_node_) {
      start_node_ = pipe_.start_node();
      start_us_ = t_us;
      start_score_ = pipe_.global_fix().score;
      localisation_ = pipe_.localisation();
    }
    return {};
  }

  Result<void> track(FrameView frame, const Pose2& pose, TimeUs t_us) {
    const auto window = pipe_.window();
    win_.assign(window.begin(), window.end());
    const auto t0 = std::chrono::steady_clock::now();
    if (auto ok = pipe_.matcher().match({frame, nullptr, t_us}, win_, out_); !ok) return ok;
    latencies_us_.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    const app::AppliedMatch a = pipe_.apply(win_, out_, pose, t_us);
    const Correction& c = a.correction;
    pipe_.advance_passed(pose);
    ++matched_;
    if (first_matched_us_ < 0) first_matched_us_ = t_us;
    last_matched_us_ = t_us;
    if (c.applied) ++corrections_;
    if (pipe_.state() == MissionState::lost) ++lost_events_;
    double best = 0.0;
    std::uint32_t best_node = win_.empty() ? 0 : win_[0];
    for (std::size_t i = 0; i < out_.size(); ++i)
      if (out_[i].score > best) {
        best = out_[i].score;
        best_node = win_[i];
      }
    scores_.push_back(best);
    fmt::memory_buffer row;
    fmt::format_to(std::back_inserter(row), "{},{:.4f},{:.4f},{:.5f},{},{},{:.4f},{:.5f},{:.4f},{:.4f},{},", t_us,
                   pose.x_m, pose.y_m, pose.yaw_rad, a.goal, best_node, best, c.dtheta_rad, c.drho, c.u,
                   c.applied ? 1 : 0);
    for (std::size_t i = 0; i < out_.size(); ++i)
      fmt::format_to(std::back_inserter(row), "{}{}:{}:{:.4f}", i ? ";" : "", win_[i], out_[i].offset_px, out_[i].score);
    row.push_back('\n');
    csv_.write(row.data(), static_cast<std::streamsize>(row.size()));
    if (gt_ && node_index_) {
      if (const auto truth = app::pose_at(*gt_, t_us)) {
        const auto hit = node_index_->nearest({truth->x_m, truth->y_m});
        goal_errors_.push_back(std::abs(static_cast<double>(a.goal) - static_cast<double>(hit.index)));
      }
    }
    return {};
  }

  const EvalOptions& opt_;
  const TopometricMap& map_;
  const std::vector<app::OdomSample>& odom_;
  const std::vector<app::OdomSample>* gt_;
  app::RepeatPipeline pipe_;
  std::optional<NearestPointIndex> node_index_;
  std::ofstream csv_;
  fs::path csv_path_;
  std::vector<CandidateMatch> out_;
  std::vector<std::uint32_t> win_;
  std::vector<double> latencies_us_, scores_, goal_errors_;
  std::uint64_t frames_ = 0, outside_ = 0, matched_ = 0, corrections_ = 0, lost_events_ = 0, refusals_ = 0;
  TimeUs first_frame_us_ = -1, last_frame_us_ = -1, first_matched_us_ = -1, last_matched_us_ = -1;
  TimeUs start_us_ = 0;
  std::optional<std::size_t> start_node_;
  double start_score_ = 0.0;
  std::string localisation_;
};

int run_eval(const EvalOptions& opt, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  const app::Config& c = *config;

  // The output directory is checked first, so a long replay does not end in a refusal.
  const fs::path out(opt.out);
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec))
      return report({ErrorCode::invalid_argument, opt.out + ": exists and is not a directory"});
    if (!fs::is_empty(out, ec) && !opt.force)
      return report({ErrorCode::invalid_argument, opt.out + ": not empty (use --force to overwrite its results)"});
  }

  auto map = load_map(opt.map);
  if (!map) return report(map.error());
  const MapParameters& p = map->parameters;
  if (map->nodes.empty()) return report({ErrorCode::format, opt.map + ": the map has no nodes"});

  auto odom = app::read_odometry(opt.odom);
  if (!odom) return report(odom.error());

  std::optional<std::vector<app::OdomSample>> gt, teach_gt;
  if (!opt.gt.empty()) {
    auto g = app::read_odometry(opt.gt);
    if (!g) return report(g.error());
    gt = std::move(*g);
    if (p.files.groundtruth.empty())
      return report({ErrorCode::invalid_argument,
                     (fs::path(opt.map) / "map.yaml").string() +
                         ": no teach ground truth (files.groundtruth) to evaluate --gt against; build the map with "
                         "--groundtruth"});
    fs::path teach_path = p.files.groundtruth;
    if (teach_path.is_relative()) teach_path = fs::path(opt.map) / teach_path;
    auto t = app::read_odometry(teach_path);
    if (!t) return report(t.error());
    teach_gt = std::move(*t);
  }

  auto stream = std::make_unique<std::ifstream>(opt.events, std::ios::binary);
  if (!*stream) return report({ErrorCode::not_found, opt.events + ": cannot open events file"});
  auto source = open_event_stream(std::move(stream), opt.events, file_kind_from_path(opt.events), c.open_options());
  if (!source) return report(source.error());
  EventSource& src = **source;
  if (src.geometry() != p.sensor)
    return report({ErrorCode::invalid_argument,
                   fmt::format("{}: sensor {}x{} does not match the map's {}x{} ({}): frames would not have the map's "
                               "{}x{} size",
                               opt.events, src.geometry().width, src.geometry().height, p.sensor.width, p.sensor.height,
                               (fs::path(opt.map) / "map.yaml").string(), p.frame.width, p.frame.height)});
  auto binning = Binning::make(src.geometry(), p.binning);
  if (!binning) return report(binning.error());
  if (binning->frame() != p.frame)
    return report({ErrorCode::invalid_argument,
                   fmt::format("{}: binning {} makes {}x{} frames but the map's are {}x{}", opt.events, p.binning,
                               binning->frame().width, binning->frame().height, p.frame.width, p.frame.height)});

  // Matching uses the map's settings (what its frames were made for); the rest comes from config.
  // The method is event VT&R with the map's own window kind.
  app::RepeatPipelineOptions po;
  po.method = p.window == FrameWindow::count ? app::RepeatMethod::event : app::RepeatMethod::event_time;
  po.speed_mps = std::min(c.control.speed_mps, c.control.limits.v_max_mps);
  // Where a recording starts on the route is not known (and each retry is wherever it has got to).
  po.prior = StartPrior::anywhere;
  app::MethodFrames frames;
  frames.events = map->frames;
  auto pipe = app::RepeatPipeline::make(*map, frames, c, po);
  if (!pipe) return report({pipe.error().code, opt.map + ": " + pipe.error().message});

  fs::create_directories(out, ec);
  if (ec) return report({ErrorCode::io, fmt::format("{}: cannot create: {}", opt.out, ec.message())});

  Replay replay(opt, *map, *odom, gt ? &*gt : nullptr, std::move(*pipe));
  if (teach_gt)
    if (auto ok = replay.set_teach_nodes(*teach_gt); !ok) return report(ok.error());
  if (auto ok = replay.open_csv(out / "matches.csv"); !ok) return report(ok.error());

  const auto file_bytes = fs::file_size(opt.events, ec);
  Progress progress("eval", ec ? 0 : file_bytes);
  std::vector<Event> buffer(1 << 16);
  auto run = [&](auto& framer) -> Result<void> {
    for (;;) {
      auto n = src.read(buffer);
      if (!n) return std::unexpected(n.error());
      if (*n == 0) return {};
      std::span<const Event> rest(buffer.data(), *n);
      while (!rest.empty()) {
        rest = rest.subspan(framer.push(rest));
        if (framer.frame_ready())
          if (auto ok = replay.on_frame(framer.frame(), framer.frame_time_us()); !ok) return ok;
      }
      progress.update(src.stats().bytes);
    }
  };
  Result<void> ran = app::with_map_framer(p, *binning, run);
  progress.done();
  if (ran && replay.frames() == 0)
    ran = fail(ErrorCode::invalid_argument,
               fmt::format("{}: no frame: fewer events than the map's window needs ({} events)", opt.events,
                           src.stats().events));
  if (ran && !replay.started())
    ran = fail(ErrorCode::invalid_argument,
               fmt::format("{}: global localisation never started the repeat: {}", opt.events, replay.not_started()));
  if (!ran) {
    replay.discard_csv();
    return report(ran.error());
  }
  if (auto ok = replay.close_csv(); !ok) return report(ok.error());

  std::optional<double> xte_mean;
  XteStats xte;
  if (gt) {
    const auto teach_track = app::to_track(*teach_gt), repeat_track = app::to_track(*gt);
    auto samples = cross_track_errors(teach_track, repeat_track);
    if (!samples) return report({samples.error().code, opt.gt + ": " + samples.error().message});
    xte = xte_stats(*samples);
    xte_mean = xte.mean_m;
  }
  const nlohmann::json j = replay.summary(xte_mean, gt ? &xte : nullptr);
  if (auto ok = write_file(out / "summary.json", j.dump(2) + "\n"); !ok) return report(ok.error());

  // The human summary: one paragraph.
  std::string text = fmt::format(
      "{}: replayed {} frames ({:.1f} s) of {} against {} ({} nodes). ", opt.out, j["frames"].get<std::uint64_t>(),
      j["duration_s"].get<double>(), opt.events, opt.map, map->nodes.size());
  text += fmt::format("Global localisation found node {} (mean score {:.3f}) at {:.2f} s", j["start_node"].get<std::size_t>(),
                      j["start_score"].get<double>(), j["start_t_s"].get<double>());
  if (j["global_refusals"].get<std::uint64_t>() > 0)
    text += fmt::format(" after {} refusals", j["global_refusals"].get<std::uint64_t>());
  text += ". ";
  text += fmt::format(
      "{} frames matched, {} corrections applied ({:.0f}% of matched frames, {:.1f} Hz); best score mean {:.3f}, "
      "median {:.3f}; match latency p50 {:.0f} us, p99 {:.0f} us. The goal chain ended at node {} of {} ({}",
      j["matched_frames"].get<std::uint64_t>(), j["corrections"].get<std::uint64_t>(),
      100.0 * j["correction_fraction"].get<double>(), j["correction_rate_hz"].get<double>(),
      j["best_score_mean"].get<double>(), j["best_score_median"].get<double>(), j["match_latency_us_p50"].get<double>(),
      j["match_latency_us_p99"].get<double>(), j["goal_index_end"].get<std::size_t>(), map->nodes.size() - 1,
      j["final_state"].get<std::string>());
  if (j["lost_events"].get<std::uint64_t>() > 0) text += fmt::format(", lost {} times", j["lost_events"].get<std::uint64_t>());
  text += ").";
  if (gt)
    text += fmt::format(
        " Against ground truth: XTE mean {:.3f} m (std {:.3f}, max {:.3f}); goal-index error mean {:.2f}, max {:.0f} "
        "nodes, within one node for {:.1f}% of matched frames.",
        xte.mean_m, xte.std_m, xte.max_m, j["goal_index_error_mean"].get<double>(),
        j["goal_index_error_max"].get<double>(), 100.0 * j["goal_index_within_one_fraction"].get<double>());
  if (j["frames_outside_odometry"].get<std::uint64_t>() > 0)
    text += fmt::format(" {} frames just outside the odometry log were skipped.", j["frames_outside_odometry"].get<std::uint64_t>());
  fmt::print("{}\n", text);
  return 0;
}

}  // namespace

void register_eval(CLI::App& app, Registry& registry) {
  auto o = std::make_shared<EvalOptions>();
  auto* cmd = app.add_subcommand(
      "eval", "Replay a recorded repeat against a map (open loop): matches, corrections, goal index, XTE");
  cmd->add_option("--map", o->map, "map directory")->required();
  cmd->add_option("--events", o->events, "repeat events (RAW, DAT or CSV)")->required();
  cmd->add_option("--odom", o->odom, "repeat odometry log: CSV with columns t_us,x_m,y_m,yaw_rad (others ignored)")
      ->required();
  cmd->add_option("--gt", o->gt, "repeat ground-truth log (same columns): adds XTE and the goal-index error");
  cmd->add_option("--out", o->out, "output directory (matches.csv, summary.json)")->required();
  cmd->add_flag("--force", o->force, "write into an existing non-empty output directory");
  cmd->footer("Outputs and their columns: docs/eval.md");
  cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_eval(*o, registry.global); }; });
}

}  // namespace evtr::cli
