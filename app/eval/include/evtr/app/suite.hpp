#pragma once
/// The evaluation suites (docs/suite.md): `evtr sim table` (the paper's Table I: every world,
/// several repeats, every method) and `evtr sim ablation --kind velocity` (the paper's Fig. 4:
/// count against time windows at other repeat speeds than the teach's). A suite is a set of
/// independent tasks (one teach per map, then the repeats of that map) run on a few worker
/// threads, resumable (finished runs and maps are reused), and reported as results.csv,
/// results.md and PNG plots in one output directory.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "evtr/app/config.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/app/variants.hpp"
#include "evtr/common/result.hpp"

namespace evtr::app {

/// What a suite measures.
enum class SuiteKind : std::uint8_t {
  table,     ///< Table I: XTE and success of every method on every world
  velocity,  ///< Fig. 4: success of count and time windows at other repeat speeds
};

/// One world of the velocity ablation: taught once at one speed, repeated at several.
struct SpeedCase {
  std::string world;                    ///< world name
  double teach_speed_mps = 0.0;         ///< teach speed
  std::vector<double> repeat_speeds_mps;///< repeat speeds
};

/// Everything a suite run needs.
struct SuiteSpec {
  SuiteKind kind = SuiteKind::table;     ///< table or velocity ablation
  std::string name = "paper";            ///< suite name for the report ("paper", "smoke", "velocity")
  std::vector<std::string> worlds;       ///< table: world names (files worlds_dir/<name>.yaml)
  std::vector<SpeedCase> speeds;         ///< velocity: one entry per world (worlds is ignored)
  std::vector<MethodSpec> methods;       ///< methods (and variants), in table order
  int seeds = 3;                         ///< repeats per map, with seeds first_seed, first_seed + 1, ...
  std::uint64_t first_seed = 2;          ///< seed of the first repeat (2: the tuning seeds; 5: the held-out ones)
  std::uint64_t teach_seed = 1;          ///< seed of every teach
  std::filesystem::path worlds_dir;      ///< where the world files are
  std::filesystem::path out;             ///< output directory (created)
  Config config;                         ///< effective config of every teach and repeat
  int jobs = 2;                          ///< worker threads (each task is single-threaded)
  bool force = false;                    ///< redo everything (default: reuse finished maps and runs)
  bool plots = true;                     ///< draw the PNG plots
  std::string command_line;              ///< what produced it, for results.md
  /// Run only this task (a name from list_suite_tasks(): "teach indoor-1", "indoor-1 event s5")
  /// and write no report: one of many processes sharing `out` (docs/suite.md, "Across machines").
  std::string task;
};

/// The paper's Table I suite ("paper": six worlds, three repeats) or the CI one ("smoke": world
/// smoke, one repeat), with every method; worlds_dir, out and config are left to the caller.
Result<SuiteSpec> table_suite(const std::string& name);

/// The paper's velocity ablation (Fig. 4): indoor-1 taught at 0.33 m/s and repeated at 0.33, 0.66
/// and 1.00; outdoor-1 taught at 1.37 and repeated at 1.00, 1.50 and 1.68; methods event and
/// event-time, one repeat each.
SuiteSpec velocity_ablation();

/// A world of the report.
struct SuiteWorld {
  std::string name;              ///< world name
  std::string description;       ///< from the world file
  bool indoor = true;            ///< has a ceiling
  bool night = false;            ///< night lighting preset
  double length_m = 0.0;         ///< teach length (the route's nominal length until taught)
  double teach_speed_mps = 0.0;  ///< teach speed of its map (velocity: per SpeedCase)
};

/// One repeat of the report: the result.json fields the tables need, and all of them for the CSV.
struct SuiteRun {
  std::string world;               ///< world name
  std::string method;              ///< method label: the name, then ":variant" for a named variant
  std::uint64_t seed = 0;          ///< repeat seed
  double speed_mps = 0.0;          ///< repeat speed
  double teach_speed_mps = 0.0;    ///< teach speed
  bool success = false;            ///< result.json success
  std::string failure_reason;      ///< empty on success
  double length_fraction = 0.0;    ///< fraction of the route completed
  double xte_mean_m = 0.0;         ///< XTE mean
  double xte_std_m = 0.0;          ///< XTE population std
  double wall_s = 0.0;             ///< wall time of the run
  double best_rho_p50 = 0.0;       ///< result.json best_rho_p50 (0 when absent)
  double best_score_p50 = 0.0;     ///< result.json best_score_p50 (0 when absent)
  std::string detail;              ///< how it ended
  std::filesystem::path dir;       ///< run directory, relative to the suite's output directory
  bool reused = false;             ///< read back from an earlier suite run
  std::vector<std::pair<std::string, std::string>> fields;  ///< result.json, in order, values as CSV text
};

/// A task that could not run (an error, not a failed repeat).
struct SuiteError {
  std::string task;     ///< e.g. "teach indoor-2" or "indoor-2 event s3"
  std::string message;  ///< the error
};

/// What the report is made from.
struct SuiteReport {
  SuiteKind kind = SuiteKind::table;   ///< which layout
  std::string name;                    ///< suite name
  std::vector<std::string> methods;    ///< method labels (MethodSpec::label), in column order
  int seeds = 0;                       ///< repeats per map
  std::uint64_t first_seed = 2;        ///< the first repeat's seed
  std::vector<SuiteWorld> worlds;      ///< in row order
  std::vector<SpeedCase> speeds;       ///< velocity: the speeds of each world
  std::vector<SuiteRun> runs;          ///< every finished run
  std::vector<SuiteError> errors;      ///< every task that errored
  std::vector<std::string> plots;      ///< plot files, relative to the output directory
  std::string command_line;            ///< what produced it
  double wall_s = 0.0;                 ///< wall time of the suite run
};

/// results.md of a table suite: Table I, the per-method summary, the paper's targets, plots.
std::string table_markdown(const SuiteReport& report);

/// results.md of the velocity ablation: success per method and speed, targets, plots.
std::string ablation_markdown(const SuiteReport& report);

/// results.csv: one row per run, the union of the result.json keys as columns (first-seen
/// order), then run_dir; values quoted when they need it.
std::string results_csv(const std::vector<SuiteRun>& runs);

/// A Table I cell of one method on one world: "6.1 ± 2.0; ✗ 42%; 5.9 ± 1.8 (2/3)" (XTE mean ±
/// std in cm per repeat in seed order, failed repeats with the completed fraction; odom shows
/// the fraction of every repeat).
std::string table_cell(const std::vector<const SuiteRun*>& runs, bool fractions_only);

/// One finished task, for progress lines.
struct SuiteTaskDone {
  std::size_t index = 0;   ///< tasks finished so far (this one included)
  std::size_t total = 0;   ///< tasks in the suite
  std::string line;        ///< e.g. "indoor-2 event s3: success, XTE 6.1 cm, 41 s wall"
  bool error = false;      ///< the task errored
  double eta_s = -1.0;     ///< estimated wall time left (< 0: unknown)
};

/// Called from the worker threads, one call at a time, after every task.
using SuiteProgress = std::function<void(const SuiteTaskDone&)>;

/// What a suite run did.
struct SuiteOutcome {
  SuiteReport report;               ///< what results.md and results.csv show
  std::size_t teaches_run = 0;      ///< maps taught now
  std::size_t teaches_reused = 0;   ///< maps reused
  std::size_t runs_computed = 0;    ///< repeats run now
  std::size_t runs_reused = 0;      ///< repeats read back from result.json
  std::filesystem::path results_md; ///< DIR/results.md
};

/// The tasks of a suite that are left to do, for running them elsewhere (`sim table --list-tasks`).
struct SuiteTaskList {
  std::vector<std::string> ready;  ///< task names that can run now: every teach not done, the repeats of taught maps
  std::size_t waiting = 0;         ///< repeats whose map is not taught yet
  std::size_t done = 0;            ///< tasks already done in `out`
};

/// What is left of a suite in spec.out: prepares the directory and config.yaml as run_suite()
/// does (so every task then runs with the same config) and reads what is finished.
Result<SuiteTaskList> list_suite_tasks(const SuiteSpec& spec);

/// Runs a suite: teaches (or reuses) every map into out/maps/, repeats into out/runs/<world>/,
/// then writes out/config.yaml, results.csv, results.md and out/plots/. Task errors are
/// collected in the report (the suite goes on); the Result errors only when the output
/// directory cannot be prepared or the reports cannot be written, or when out/config.yaml
/// differs from the effective config and force is off (reused runs would not match).
Result<SuiteOutcome> run_suite(const SuiteSpec& spec, const SuiteProgress& progress = {});

}  // namespace evtr::app
