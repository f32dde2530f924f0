#pragma once
/// The application's configuration: one struct per component with in-class defaults (the paper's
/// Table III), loaded from YAML. Unknown keys and out-of-range values are errors naming the key.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "evtr/common/result.hpp"
#include "evtr/control/polar_controller.hpp"
#include "evtr/control/sliding_mode_controller.hpp"
#include "evtr/control/velocity_limits.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/hw/evk4/settings.hpp"
#include "evtr/hw/scout/driver.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/map/teach_recorder.hpp"
#include "evtr/match/matcher.hpp"
#include "evtr/repeat/global_localiser.hpp"
#include "evtr/repeat/localiser.hpp"

namespace evtr::app {

/// How events are read from files.
struct EventsConfig {
  std::size_t chunk_bytes = std::size_t{1} << 20;  ///< bytes read from a file at a time
  int csv_width = 1280;                             ///< sensor width assumed for CSV input (CSV has no header)
  int csv_height = 720;                             ///< sensor height assumed for CSV input
};

/// When the teach stores a map node (paper III-B, Table III).
struct TeachSection {
  double delta_d_m = 0.2;         ///< Delta_d: distance since the last node
  double delta_alpha_deg = 15.0;  ///< Delta_alpha: heading change since the last node
};

/// Which event window makes frames.
enum class WindowKind { count, time };

/// How events become binary frames (paper III-A).
struct FramesConfig {
  int binning = 4;                            ///< sensor pixels per frame pixel in each direction (1280x720 -> 320x180)
  WindowKind window = WindowKind::count;      ///< count: the method; time: the ablation
  std::int64_t n_events = 100'000;            ///< N: events per count window
  std::int64_t stride_events = 1'000;         ///< M: events the count window advances by
  std::int64_t time_window_us = 33'000;       ///< duration of a time window
  std::int64_t time_stride_us = 1'000;        ///< stride of a time window
  FrameValues values = FrameValues::zero_one; ///< active/inactive pixel values for correlation
};

/// How frames are matched (paper III-C2, III-E).
struct MatchSection {
  int compress = 8;                                    ///< C_k: columns summed per compressed column (1 = none)
  double fov_deg = 70.0;                               ///< horizontal field of view of the lens
  bool subpixel = true;                                ///< angles from the parabolic sub-pixel offset (docs/results.md)
  CorrelationMethod method = CorrelationMethod::fast;  ///< fast | reference | concatenated | naive
};

/// How the repeat localises and corrects (paper III-C; docs/repeat.md). Delta_d and whether the
/// route is circular come from the map.
struct RepeatSection {
  int search_half_width = 4;                ///< s: nodes matched on either side of the goal
  double g_theta = 6e-3;                    ///< lateral gain per correction (paper: 1.5e-3; docs/results.md); applied per second as g * paper_rate_hz
  double g_rho = 1e-2;                      ///< along-path gain per correction (paper: 1.5e-5; docs/results.md)
  double paper_rate_hz = 300.0;             ///< correction rate the paper's gains belong to
  double max_correction_dt_s = 0.1;         ///< longest time one correction integrates over
  double lookahead_fraction = 0.65;         ///< a goal is reached within this times Delta_d
  double goal_heading_tolerance_deg = 5.0;  ///< and with the heading within this
  double turning_tolerance_m = 0.1;         ///< turning and final goals are reached within this distance
  double camera_x_m = 0.2;                  ///< camera position on the base, forwards
  double camera_y_m = 0.0;                  ///< camera position on the base, to the left
  double min_score = 0.1;                   ///< no correction below this best normalised score
  AlongPathThreshold threshold_on = AlongPathThreshold::peak;  ///< score | raw | relative | peak: what rho_bar applies to (docs/results.md)
  double rho_bar = 0.02;                    ///< along-path threshold: Eq. 8's noise floor, or peak's margin over the window mean
  double global_min_score = 0.3;            ///< global localisation refuses below this best score
  int relocalise_half_width = 20;           ///< nodes searched either side when resuming from lost
  double lost_score = 0.08;                 ///< below this best score the robot may be lost ...
  double lost_distance_m = 1.0;             ///< ... after travelling this far
  bool turn_correction = false;             ///< correct the heading at turning goals from the goal node's offset (our addition; off: docs/results.md)
  double min_correction_speed_mps = 0.1;    ///< below this speed corrections integrate proportionally less time (our addition)
  bool driven_past = true;                  ///< a goal the base drove past counts as reached whatever the heading (our addition)
};

/// The localiser of the NCC baselines (Dall'Osto et al.'s localiser.py: per-image gains at the
/// conventional camera's rate; docs/baselines.md).
struct BaselineSection {
  int search_half_width = 5;        ///< sr: nodes searched either side of the goal (their launch files: 3; the fair sweep chose 5)
  double k_theta_per_image = 0.03;  ///< K_theta: lateral gain per image (theirs 0.01; the fair sweep chose 0.03, docs/results.md)
  double k_rho_per_image = 0.01;    ///< K_p: along-path gain per image
  double min_score = 0.1;           ///< no correction below this NCC (theirs: 0.1)
  double rho_bar = 0.1;             ///< along-path NCC threshold (theirs: 0.1)
  double global_min_score = 0.3;    ///< global localisation refuses below this NCC
  double lost_score = 0.05;         ///< below this best NCC the robot may be lost (our addition)
  double lookahead_m = 0.6;         ///< the controller drives to the point this far ahead of a goal, which is reached within this of it (localiser.py: 0.65 x 0.2 m = 0.13; the fair sweep chose 0.6)
  double goal_heading_tolerance_deg = 5.0;  ///< and with the heading within this (localiser.py: 5)
};

/// Global localisation at a repeat's start and after lost, for every method (docs/repeat.md,
/// "Starting").
struct LocaliseSection {
  double start_radius_m = 3.0;      ///< at-start and near priors: hypotheses within this of the node, along the route (and in space on closed routes)
  double speed_mps = 0.15;          ///< creep speed (event methods)
  double min_creep_m = 0.3;         ///< creep at least this far before deciding (event methods)
  double max_creep_m = 15.0;        ///< creep at most this far while the hypotheses do not separate, then refuse (event methods)
  double step_m = 0.02;             ///< score one frame per this much creeping
  bool turn_test = true;            ///< turn in place where a hypothesis in the running turns, to confirm or refute it (event methods)
  double turn_radps = 0.3;          ///< turn rate of that test
  double margin = 0.02;             ///< the best hypothesis must beat every rival by this mean score
  double anywhere_margin = 0.04;    ///< ... by this with the whole route as hypotheses, over its first anywhere_margin_m of creeping (more rivals: a high one by chance over few frames)
  double anywhere_margin_m = 1.0;   ///< see anywhere_margin
  double anywhere_late_margin = 0.025;  ///< ... and by this after that (what is left are the route's look-alikes)
  int exclusion_nodes = 3;          ///< hypotheses this close to the best along the route are not rivals
  double rival_distance_m = 1.0;    ///< nor are those that put the robot this close to the best's place ...
  double rival_heading_deg = 45.0;  ///< ... heading within this of it
  double gray_timeout_s = 2.0;      ///< the NCC baselines (which do not creep) refuse after this long
};

/// Which controller drives the repeat.
enum class ControllerKind { smc, polar };

/// How the base is driven to the goals.
struct ControlSection {
  ControllerKind controller = ControllerKind::smc;  ///< smc (the paper's) | polar (Dall'Osto's)
  double speed_mps = 0.5;                           ///< repeat speed (the paper ran 0.3-1.7 m/s)
  VelocityLimits limits;                            ///< speed and acceleration limits (Scout Mini)
  bool brake_for_stops = true;                      ///< cap the speed to what stops the base at the next stop goal (our addition)
  PolarConfig polar;                                ///< polar controller gains (speed_mps is set from above)
  SmcConfig smc;                                    ///< sliding mode controller (speed_mps is set from above)
};

/// Everything the application reads from a config file.
struct Config {
  std::string log_level = "info";  ///< trace, debug, info, warn, error, off
  EventsConfig events;             ///< file reading
  FramesConfig frames;             ///< event frames
  MatchSection match;              ///< matching
  TeachSection teach;              ///< teach node spacing
  RepeatSection repeat;            ///< repeat localiser
  BaselineSection baseline;        ///< localiser of the NCC baselines
  LocaliseSection localise;        ///< global localisation
  ControlSection control;          ///< controllers
  scout::ScoutOptions scout;       ///< the Scout Mini driver (its base_limits: see scout_options())
  evk4::CameraSettings camera;     ///< the EVK4: biases, ROI, event rate control

  /// The core matcher parameters these settings imply.
  MatchConfig match_config() const noexcept;
  /// The core localiser parameters for a map with goal spacing Delta_d, circular or not.
  LocaliserConfig localiser_config(double goal_spacing_m, bool circular) const noexcept;
  /// The core global localisation parameters for a map with node spacing Delta_d, a method's
  /// min_score (repeat's or baseline's global_min_score), creeping (the event methods) or deciding
  /// on the first frame (the NCC baselines), circular or not.
  GlobalLocaliserConfig global_config(double node_spacing_m, double min_score, bool creeps, bool circular) const noexcept;
  /// The polar controller parameters (with the repeat speed).
  PolarConfig polar_config() const noexcept;
  /// The sliding mode controller parameters (with the repeat speed).
  SmcConfig smc_config() const noexcept;
  /// The core teach recorder parameters.
  TeachConfig teach_config() const noexcept;
  /// map.yaml's parameters for a teach with these settings on a sensor binned to `frame`
  /// (frames, matching and teach sections; the FOV is the match section's).
  MapParameters map_parameters(Geometry sensor, Geometry frame) const noexcept;
  /// The core file-open options these settings imply.
  OpenOptions open_options() const noexcept;
  /// The Scout driver's options: the scout section, and the controllers' limits as the base's.
  scout::ScoutOptions scout_options() const noexcept;
};

/// Parses YAML text; `name` is used in messages ("cfg.yaml: frames.binning: must be >= 1").
Result<Config> parse_config(const std::string& yaml_text, const std::string& name);

/// Loads a config file; missing keys keep their defaults.
Result<Config> load_config(const std::filesystem::path& path);

/// The config as YAML with a comment per field (what `evtr config dump` prints).
std::string dump_config(const Config& config);

/// Checks ranges and consistency; the message names the key.
Result<void> validate(const Config& config, const std::string& name);

/// `config` with one setting changed: `key` is the dotted path ("repeat.g_theta"), `value` its
/// YAML text ("0.004"). Read and checked by the same rules as a config file; errors name the key.
Result<Config> with_setting(const Config& config, const std::string& key, const std::string& value);

/// True for the settings a running repeat may change (set_param): the repeat and control
/// sections (gains, thresholds, limits).
bool live_setting(const std::string& key) noexcept;

}  // namespace evtr::app
