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

}  // namespace

struct RunRecorder::Impl {
  Impl(fs::path d, detail::CsvStream t, detail::CsvStream c, RunEvaluator e)
      : dir(std::move(d)), trajectory(std::move(t)), corrections(std::move(c)), evaluator(std::move(e)),
        latencies(dir, "match latencies"), best_rhos(dir, "best rho"), best_scores(dir, "best scores"), xte(dir, "XTE") {}
  fs::path dir;
  detail::CsvStream trajectory, corrections;
  RunEvaluator evaluator;
  SpilledValues latencies, best_rhos, best_scores, xte;
  Decimated<TrajectoryRow> trajectory_series{kSeries};
  Decimated<CorrectionRow> correction_series{kSeries};
  std::optional<Error> error;  // the first sample the evaluation refused
};

RunRecorder::RunRecorder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RunRecorder::RunRecorder(RunRecorder&&) noexcept = default;
RunRecorder& RunRecorder::operator=(RunRecorder&&) noexcept = default;
RunRecorder::~RunRecorder() = default;

Result<RunRecorder> RunRecorder::make(const fs::path& dir, std::span<const TrackSample> teach_truth, std::uint32_t laps) {
  if (dir.empty()) return fail(ErrorCode::invalid_argument, "run directory: none given");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return fail(ErrorCode::io, dir.string() + ": cannot create directory: " + ec.message());
  auto evaluator = RunEvaluator::make(teach_truth, {}, laps);
  if (!evaluator) return std::unexpected(evaluator.error());
  auto trajectory = detail::CsvStream::open(dir / "trajectory.csv", kTrajectoryHeader);
  if (!trajectory) return std::unexpected(trajectory.error());
  auto corrections = detail::CsvStream::open(dir / "corrections.csv", kCorrectionsHeader);
  if (!corrections) return std::unexpected(corrections.error());
  return RunRecorder(std::make_unique<Impl>(dir, std::move(*trajectory), std::move(*corrections), std::move(*evaluator)));
}

const fs::path& RunRecorder::dir() const noexcept { return impl_->dir; }

void RunRecorder::trajectory(const TrajectoryRow& t) noexcept {
  Impl& m = *impl_;
  fmt::format_to(std::back_inserter(m.trajectory.buffer()), "{},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{},{:.5f},{:.5f},{:.5f},{},{:.4f},{:.4f}\n",
                 t.t_us, t.odom.x_m, t.odom.y_m, t.odom.yaw_rad, t.truth.x_m, t.truth.y_m, t.truth.yaw_rad, t.goal,
                 t.goal_odom.x_m, t.goal_odom.y_m, t.goal_odom.yaw_rad, t.nearest, t.v_mps, t.w_radps);
  m.trajectory.row_done();
  m.trajectory_series.push(t);
  if (m.error) return;
  auto x = m.evaluator.add({t.t_us, t.truth.x_m, t.truth.y_m});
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
  auto ev = m.evaluator.finish(outcome, corrections, *p50, *p99,
                               [&](const std::function<void(double)>& f) { return m.xte.replay(f); });
  if (!ev) return std::unexpected(ev.error());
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
