#pragma once
/// The long-lived runtime behind `evtr serve` and `evtr gui` (docs/runtime.md, "The long-lived
/// runtime"): it stays up between runs, takes every command of runtime_commands.hpp from any
/// front-end, and runs one teach or repeat at a time on the live drivers (LiveTeach, LiveRepeat)
/// with devices from the device grammar. Maps live in one maps folder (`--maps DIR`): teach_start
/// writes <maps>/<name>, repeat_start repeats one, and each repeat writes a new run directory under
/// the runs folder (never over an old one). Its snapshot is published at least 20 times a second,
/// also when nothing runs, with a sequence number that keeps counting across runs.

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "evtr/hw/clock.hpp"
#include "evtr/app/control.hpp"
#include "evtr/app/config.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/app/live_teach.hpp"
#include "evtr/app/runtime_commands.hpp"
#include "evtr/app/snapshot.hpp"

namespace evtr::app {

/// How the runtime runs.
struct RuntimeOptions {
  DeviceSpec devices;                    ///< --source / --base (parse_devices)
  std::optional<sim::World> world;       ///< the simulator's world (needed for a teach with --source sim:)
  std::filesystem::path maps = "maps";   ///< the maps folder (created)
  std::filesystem::path runs = "runs";   ///< each repeat writes <runs>/<map>-<n>, n the first free number (created)
  bool realtime = true;                  ///< --source file: paced by the clock (false: as fast as it goes)
  LiveTeachOptions teach;                ///< rates and safety timeouts of a teach (teleop and overwrite come with teach_start)
  LiveRepeatOptions repeat;              ///< rates and safety timeouts of a repeat (method, seed, laps come with repeat_start)
  double idle_rate_hz = 20.0;            ///< snapshot rate while nothing runs
  ControlOptions control;                ///< who drives: the arbiter every client goes through (post_as)
  /// Called on the runtime's thread when a repeat has ended, with its run directory (`evtr serve`
  /// draws the run's plots with it; the runtime itself links no plotting library).
  std::function<void(const SimRepeatResult&, const std::filesystem::path&)> on_repeat_done;
};

/// One map of the maps folder.
struct MapSummary {
  std::string name;          ///< its folder's name
  std::size_t nodes = 0;     ///< nodes
  double length_m = 0.0;     ///< path length (odometry)
  std::string world;         ///< the simulator's world it was taught in (empty: taught on devices)
  std::string route;         ///< its route
  std::string error;         ///< non-empty: the folder does not load as a map, and why
};

/// Errors for runtime options it cannot run with (rates, timeouts), named by their flags.
Result<void> check(const RuntimeOptions& options);

/// The long-lived runtime. Thread contract: every member may be called from any thread; the
/// runtime's own thread runs the teach or repeat (and their threads) and publishes the snapshot.
class Runtime {
 public:
  /// Starts the runtime (its thread, idle). Errors for options it cannot run with and a maps or
  /// runs folder it cannot create.
  static Result<std::unique_ptr<Runtime>> make(const Config& config, RuntimeOptions options, const Clock& clock);
  /// Aborts what runs (a teach keeps its map, a repeat writes its outputs) and joins.
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  /// Takes a command. Refused at once, with the reason, when it is not allowed now (ErrorCode::state:
  /// "pause: not allowed while idle"), names a bad or unknown map (invalid_argument, not_found), or
  /// has a bad value (invalid_argument); otherwise it is carried out in order (a run's control loop
  /// may still refuse it later, say when the state moved on meanwhile: then the snapshot's log says so).
  Result<void> post(RuntimeCommand command);
  /// post() from `client` (a browser tab, a script, the desktop GUI): a command that needs control
  /// (needs_control) is refused unless `client` holds it (ErrorCode::state naming who does, the
  /// server's 409). post() itself is for the process's own drivers and tests.
  Result<void> post_as(std::string_view client, RuntimeCommand command);
  /// Who drives: the one arbiter every client of this runtime goes through.
  ControlArbiter& control() noexcept;
  /// The newest snapshot (never null).
  std::shared_ptr<const RuntimeSnapshot> snapshot() const;
  /// The maps folder's maps, by name.
  std::vector<MapSummary> maps() const;
  /// The configuration with every set_param change so far.
  Config config() const;
  /// The maps folder.
  const std::filesystem::path& maps_dir() const noexcept;
  /// Aborts what runs and stops the runtime's thread (the destructor calls it; idempotent).
  void shutdown();

 private:
  struct Impl;
  explicit Runtime(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace evtr::app
