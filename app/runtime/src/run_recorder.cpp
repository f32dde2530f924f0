#include "evtr/app/run_recorder.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <optional>
#include <system_error>

#include <fmt/format.h>

#include "evtr/app/spilled_values.hpp"
#include "evtr/common/decimated.hpp"
#include "evtr/metrics/run_evaluator.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTrajectoryHeader =
    "t_us,odom_x_m,odom_y_m,odom_yaw_rad,gt_x_m,gt_y_m,gt_yaw_rad,goal,goal_x_m,goal_y_m,goal_yaw_rad,nearest_node,"
    "v_cmd_mps,w_cmd_radps\n";
constexpr const char* kCorrectionsHeader =
    "frame_t_us,t_us,latency_us,goal,applied,u,best_node,best_score,dtheta_rad,drho,rotation_rad,shift_m,candidates\n";

// Most points a plot's series keeps.
constexpr std::size_t kSeries = 4096;

// The evaluation of a run without ground truth: the mission's verdict, no XTE (zero, and
// result.json writes null), the correction rate over the trajectory's span. The progress along
// the route is the observer's (RepeatObserver::summarise).
Result<RunEvaluation> without_truth(const RunOutcome& outcome, std::int64_t corrections, double p50, double p99, double route_m,
                                    TimeUs first_us, TimeUs last_us) {
  if (corrections < 0) return fail(ErrorCode::invalid_argument, fmt::format("run evaluation: {} corrections", corrections));
  RunEvaluation ev;
  ev.teach_length_m = route_m;
  ev.duration_s = first_us < 0 ? 0.0 : to_seconds(last_us - first_us);
  RunSummary& s = ev.summary;
  const Verdict verdict = judge(outcome);
  s.success = verdict.success;
  s.failure_reason = verdict.failure_reason;
  s.length_fraction = s.success ? 1.0 : 0.0;
  s.corrections = corrections;
  s.correction_rate_hz = ev.duration_s > 0.0 ? static_cast<double>(corrections) / ev.duration_s : 0.0;
  s.match_latency_us_p50 = p50;
  s.match_latency_us_p99 = p99;
  return ev;
}

}  // namespace

struct RunRecorder::Impl {
  Impl(fs::path d, detail::CsvStream t, detail::CsvStream c, std::optional<RunEvaluator> e, double route)
      : dir(std::move(d)), trajectory(std::move(t)), corrections(std::move(c)), evaluator(std::move(e)), route_m(route),
        latencies(dir, "match latencies"), best_rhos(dir, "best rho"), best_scores(dir, "best scores"), xte(dir, "XTE") {}
  fs::path dir;
  detail::CsvStream trajectory, corrections;
  std::optional<RunEvaluator> evaluator;  // none without ground truth
  double route_m = 0.0;                   // the route's length when there is no evaluator
  TimeUs first_us = -1, last_us = 0;      // the trajectory's time span (the correction rate without an evaluator)
  SpilledValues latencies, best_rhos, best_scores, xte;
  Decimated<TrajectoryRow> trajectory_series{kSeries};
  Decimated<CorrectionRow> correction_series{kSeries};
  std::optional<Error> error;  // the first sample the evaluation refused
};

RunRecorder::RunRecorder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RunRecorder::RunRecorder(RunRecorder&&) noexcept = default;
RunRecorder& RunRecorder::operator=(RunRecorder&&) noexcept = default;
RunRecorder::~RunRecorder() = default;

Result<RunRecorder> RunRecorder::make(const fs::path& dir, std::span<const TrackSample> teach_truth, std::uint32_t laps,
                                      double route_m) {
  if (dir.empty()) return fail(ErrorCode::invalid_argument, "run directory: none given");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return fail(ErrorCode::io, dir.string() + ": cannot create directory: " + ec.message());
  std::optional<RunEvaluator> evaluator;
  if (!teach_truth.empty()) {
    auto made = RunEvaluator::make(teach_truth, {}, laps);
    if (!made) return std::unexpected(made.error());
    evaluator.emplace(std::move(*made));
  } else if (laps == 0) {
    return fail(ErrorCode::invalid_argument, "run evaluation: laps 0");
  }
  auto trajectory = detail::CsvStream::open(dir / "trajectory.csv", kTrajectoryHeader);
  if (!trajectory) return std::unexpected(trajectory.error());
  auto corrections = detail::CsvStream::open(dir / "corrections.csv", kCorrectionsHeader);
  if (!corrections) return std::unexpected(corrections.error());
  return RunRecorder(
      std::make_unique<Impl>(dir, std::move(*trajectory), std::move(*corrections), std::move(evaluator), route_m));
}

const fs::path& RunRecorder::dir() const noexcept { return impl_->dir; }

void RunRecorder::trajectory(const TrajectoryRow& t) noexcept {
  Impl& m = *impl_;
  auto out = std::back_inserter(m.trajectory.buffer());
  fmt::format_to(out, "{},{:.5f},{:.5f},{:.5f},", t.t_us, t.odom.x_m, t.odom.y_m, t.odom.yaw_rad);
  if (t.has_truth) fmt::format_to(out, "{:.5f},{:.5f},{:.5f},", t.truth.x_m, t.truth.y_m, t.truth.yaw_rad);
  else fmt::format_to(out, ",,,");  // no ground truth: empty columns
  fmt::format_to(out, "{},{:.5f},{:.5f},{:.5f},{},{:.4f},{:.4f}\n", t.goal, t.goal_odom.x_m, t.goal_odom.y_m, t.goal_odom.yaw_rad,
                 t.nearest, t.v_mps, t.w_radps);
  m.trajectory.row_done();
  m.trajectory_series.push(t);
  if (m.first_us < 0) m.first_us = t.t_us;
  m.last_us = t.t_us;
  if (m.error || !m.evaluator || !t.has_truth) return;
  auto x = m.evaluator->add({t.t_us, t.truth.x_m, t.truth.y_m});
  if (!x) m.error = x.error();
  else m.xte.add(x->xte_m);
}

void RunRecorder::correction(const CorrectionRow& c) noexcept {
  Impl& m = *impl_;
  auto out = std::back_inserter(m.corrections.buffer());
  const Correction& k = c.correction;
  fmt::format_to(out, "{},{},{:.1f},{},{},{:.4f},{},{:.4f},{:.5f},{:.4f},{:.6f},{:.6f},", c.frame_us, c.t_us, c.latency_us, c.goal,
                 k.applied ? 1 : 0, k.u, k.best_node, k.best_score, k.dtheta_rad, k.drho, k.rotation_rad, k.shift_m);
  for (std::size_t i = 0; i < c.candidates.size(); ++i)
    fmt::format_to(out, "{}{}:{:g}:{:.4f}:{:.6g}", i ? ";" : "", c.candidates[i].node, c.candidates[i].offset, c.candidates[i].score,
                   c.candidates[i].rho);
  m.corrections.buffer().push_back('\n');
  m.corrections.row_done();
  m.correction_series.push(CorrectionRow{c.frame_us, c.t_us, c.latency_us, c.goal, c.correction, {}});
}

void RunRecorder::latency(double latency_us) noexcept { impl_->latencies.add(latency_us); }

void RunRecorder::best(std::span<const CandidateMatch> matches) noexcept {
  if (matches.empty()) return;
  const auto best = std::max_element(matches.begin(), matches.end(),
                                     [](const CandidateMatch& a, const CandidateMatch& b) { return a.score < b.score; });
  impl_->best_rhos.add(best->rho);
  impl_->best_scores.add(best->score);
}

Result<void> RunRecorder::finish(const RunOutcome& outcome, std::int64_t corrections, SimRepeatResult& res) {
  Impl& m = *impl_;
  if (auto ok = m.trajectory.close(); !ok) return ok;
  if (auto ok = m.corrections.close(); !ok) return ok;
  if (m.error) return std::unexpected(*m.error);
  auto p50 = m.latencies.percentile(50.0);
  if (!p50) return std::unexpected(p50.error());
  auto p99 = m.latencies.percentile(99.0);
  if (!p99) return std::unexpected(p99.error());
  Result<RunEvaluation> ev = m.evaluator ? m.evaluator->finish(outcome, corrections, *p50, *p99,
                                                               [&](const std::function<void(double)>& f) { return m.xte.replay(f); })
                                         : without_truth(outcome, corrections, *p50, *p99, m.route_m, m.first_us, m.last_us);
  if (!ev) return std::unexpected(ev.error());
  res.has_truth = m.evaluator.has_value();
  auto rho = m.best_rhos.percentile(50.0);
  if (!rho) return std::unexpected(rho.error());
  auto score = m.best_scores.percentile(50.0);
  if (!score) return std::unexpected(score.error());
  res.evaluation = std::move(*ev);
  res.best_rho_p50 = *rho;
  res.best_score_p50 = *score;
  res.trajectory_series = m.trajectory_series.series();
  res.correction_series = m.correction_series.series();
  return {};
}

}  // namespace evtr::app
