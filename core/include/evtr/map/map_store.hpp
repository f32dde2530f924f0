#pragma once
/// The map on disk (docs/map-format.md): a directory with map.yaml, nodes.csv and frames/*.png,
/// written crash-safely node by node, loaded whole, and validated with every problem reported.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/events/event.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/map/map_node.hpp"

namespace evtr {

/// The map format version this build writes and reads.
inline constexpr int kMapFormatVersion = 1;

/// Which event window made the map's frames.
enum class FrameWindow : std::uint8_t { count, time };

/// Optional files beside the map, as recorded in map.yaml (relative to the map directory, or
/// absolute when they live elsewhere); empty when absent.
struct MapFiles {
  std::string teach_events;  ///< the teach's events (teach.raw), so the map can be rebuilt
  std::string odometry;      ///< odometry log (odometry.csv)
  std::string groundtruth;   ///< ground-truth log (groundtruth.csv)
};

/// Everything map.yaml says about how the map was made.
struct MapParameters {
  int format_version = kMapFormatVersion;   ///< format of the directory
  Geometry sensor = kImx636Geometry;        ///< sensor size of the teach camera
  int binning = 4;                          ///< sensor pixels per frame pixel
  Geometry frame{320, 180};                 ///< frame size (sensor / binning)
  FrameWindow window = FrameWindow::count;  ///< count (the method) or time (the ablation)
  std::int64_t n_events = 100'000;          ///< N of the count window
  std::int64_t stride_events = 1'000;       ///< M of the count window
  std::int64_t time_window_us = 33'000;     ///< duration of the time window
  std::int64_t time_stride_us = 1'000;      ///< stride of the time window
  FrameValues values = FrameValues::zero_one;  ///< pixel values the teach used for matching
  int compress = 8;                         ///< C_k used for matching
  double fov_rad = 1.2217304763960306;      ///< horizontal field of view (70 deg)
  double delta_d_m = 0.2;                   ///< Delta_d of the teach
  double delta_alpha_rad = 0.2617993877991494;  ///< Delta_alpha of the teach (15 deg)
  bool complete = false;                    ///< the teach finished (false: interrupted or still running)
  std::uint32_t node_count = 0;             ///< nodes when complete (0 while incomplete)
  MapFiles files;                           ///< optional logs beside the map
};

/// A loaded map: the parameters, the nodes in route order and one frame per node.
struct TopometricMap {
  MapParameters parameters;        ///< from map.yaml
  std::vector<MapNode> nodes;      ///< nodes[i].id == i
  std::vector<BinaryFrame> frames; ///< frames[i] belongs to nodes[i]

  /// Route length: sum of the distances between consecutive nodes.
  double length_m() const noexcept;
  /// Number of turning nodes.
  std::size_t turning_nodes() const noexcept;
};

/// How bad a map problem is: errors make a map unloadable, warnings do not.
enum class IssueSeverity : std::uint8_t { warning, error };

/// One problem found in a map directory.
struct MapIssue {
  IssueSeverity severity = IssueSeverity::error;  ///< warning or error
  std::string file;                               ///< path of the file (map dir / name)
  int line = 0;                                   ///< 1-based line; 0 when it concerns the whole file
  std::string message;                            ///< what is wrong, one line

  /// "file:line: error: message" (no ":line" when line is 0).
  std::string to_string() const;
};

/// Everything validate_map() found.
struct MapReport {
  std::vector<MapIssue> issues;  ///< in the order found
  std::size_t nodes = 0;         ///< nodes that load
  bool complete = false;         ///< map.yaml says complete: true and the counts agree

  /// Number of errors.
  std::size_t errors() const noexcept;
  /// Number of warnings.
  std::size_t warnings() const noexcept;
};

/// Checks a map directory and reports every problem with its file and line: map.yaml (syntax,
/// unknown format version, missing or out-of-range parameters, frame size inconsistent with
/// sensor / binning), nodes.csv (header, malformed lines, ids not counting up from 0, time going
/// back, node count disagreeing with a complete map.yaml), frames (missing, unreadable, wrong
/// size, orphans). A torn last line of nodes.csv and the leftovers of an interrupted node write
/// are warnings (incomplete teach), so a map left by a crash loads up to its last complete node.
MapReport validate_map(const std::filesystem::path& dir);

/// Reads map.yaml and nodes.csv only (no frames): for listings and `evtr map info`. Errors on
/// the first problem that makes them unreadable; tolerates what validate_map() calls warnings.
Result<TopometricMap> read_map_nodes(const std::filesystem::path& dir);

/// Loads the whole map; errors name the first problem and how many more validate_map() reports.
Result<TopometricMap> load_map(const std::filesystem::path& dir);

/// The steps of MapWriter::append(), for hooks in crash tests.
enum class AppendStep : std::uint8_t {
  begin,          ///< nothing of the node written yet
  frame_temp,     ///< frame written and synced under its temporary name
  frame_renamed,  ///< frame renamed into place and the directory synced; no nodes.csv line yet
  line_synced,    ///< the nodes.csv line written and synced: the node is complete
};

/// Options for creating a map directory.
struct MapWriterOptions {
  bool overwrite = false;   ///< replace an existing map directory (otherwise it must not exist or be empty)
  bool sync = true;         ///< fsync files and directories (off only for throwaway maps in tests)
  std::string config_yaml;  ///< the effective application config, saved as config.yaml (empty: none)
  /// Called at every step of append(); lets crash tests stop the writer at an exact point.
  std::function<void(std::uint32_t id, AppendStep step)> on_step;
};

/// Writes a map directory node by node. Crash-safe: map.yaml (complete: false) and the nodes.csv
/// header exist before the first node; each node's frame is written under a temporary name,
/// synced and renamed before its nodes.csv line is appended and synced, so a process killed at
/// any point leaves a map that loads up to the last complete node. finish() rewrites map.yaml
/// atomically with complete: true. Single-threaded: owned by the thread that stores nodes.
class MapWriter {
 public:
  /// Creates the directory, map.yaml (complete: false), nodes.csv (header), frames/ and
  /// config.yaml (when given). Errors when the parameters are inconsistent or the directory
  /// holds files and overwrite is off.
  static Result<MapWriter> create(const std::filesystem::path& dir, const MapParameters& parameters,
                                  MapWriterOptions options = {});
  /// Takes over the open files; `other` is left closed.
  MapWriter(MapWriter&& other) noexcept;
  /// Closes this writer's files (leaving its map as it is) and takes over `other`'s.
  MapWriter& operator=(MapWriter&& other) noexcept;
  /// Not copyable: one writer per map directory.
  MapWriter(const MapWriter&) = delete;
  /// Not copyable: one writer per map directory.
  MapWriter& operator=(const MapWriter&) = delete;
  /// Closes the files; a map not finished stays complete: false (an interrupted teach).
  ~MapWriter();

  /// Appends a node; node.id must equal nodes() and the frame must have the map's frame size.
  Result<void> append(const MapNode& node, FrameView frame);

  /// Records optional files in map.yaml (written by finish()).
  void set_files(const MapFiles& files) { parameters_.files = files; }

  /// Marks the map complete (map.yaml rewritten atomically with the node count); later appends are errors.
  Result<void> finish();

  /// Nodes written so far.
  std::uint32_t nodes() const noexcept { return count_; }
  /// The map directory.
  const std::filesystem::path& dir() const noexcept { return dir_; }
  /// The parameters as they will be written.
  const MapParameters& parameters() const noexcept { return parameters_; }

 private:
  MapWriter() = default;
  void close_fds() noexcept;
  std::filesystem::path dir_;
  MapParameters parameters_;
  MapWriterOptions options_;
  int nodes_fd_ = -1;   // nodes.csv, O_APPEND
  int frames_fd_ = -1;  // frames/ directory, for syncing renames
  std::uint32_t count_ = 0;
  bool finished_ = false;
};

/// map.yaml text for these parameters (what MapWriter writes).
std::string map_yaml(const MapParameters& parameters);

/// The frame file of a node, relative to the map directory: "frames/000042.png".
std::string frame_file_name(std::uint32_t id);

}  // namespace evtr
