#pragma once
/// The application's configuration: one struct per component with in-class defaults (the paper's
/// Table III), loaded from YAML. Unknown keys and out-of-range values are errors naming the key.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "evtr/common/result.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/match/matcher.hpp"

namespace evtr::app {

/// How events are read from files.
struct EventsConfig {
  std::size_t chunk_bytes = std::size_t{1} << 20;  ///< bytes read from a file at a time
  int csv_width = 1280;                             ///< sensor width assumed for CSV input (CSV has no header)
  int csv_height = 720;                             ///< sensor height assumed for CSV input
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
  bool subpixel = false;                               ///< angles from the parabolic sub-pixel offset
  CorrelationMethod method = CorrelationMethod::fast;  ///< fast | reference | concatenated | naive
};

/// Everything the application reads from a config file.
struct Config {
  std::string log_level = "info";  ///< trace, debug, info, warn, error, off
  EventsConfig events;             ///< file reading
  FramesConfig frames;             ///< event frames
  MatchSection match;              ///< matching

  /// The core matcher parameters these settings imply.
  MatchConfig match_config() const noexcept;
  /// The core file-open options these settings imply.
  OpenOptions open_options() const noexcept;
};

/// Parses YAML text; `name` is used in messages ("cfg.yaml: frames.binning: must be >= 1").
Result<Config> parse_config(const std::string& yaml_text, const std::string& name);

/// Loads a config file; missing keys keep their defaults.
Result<Config> load_config(const std::filesystem::path& path);

/// The config as YAML with a comment per field (what `evtr config dump` prints).
std::string dump_config(const Config& config);

/// Checks ranges and consistency; the message names the key.
Result<void> validate(const Config& config, const std::string& name);

}  // namespace evtr::app
