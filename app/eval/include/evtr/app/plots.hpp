#pragma once
/// PNG plots for run and suite reports (trajectories, errors along the route, success rates), drawn
/// with PLplot's cairo driver so that each plot is readable without the CSV beside it: title, axis
/// labels with units, a legend outside the data, a grid and padded automatic ranges.
///
/// Thread safety: PLplot keeps global state (current stream, error handlers), so every write_* call
/// holds one process-wide mutex for its whole duration and draws on a fresh PLplot stream that it
/// ends before returning. Calls from several threads are safe; they run one after the other.

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"

namespace evtr::app {

/// An sRGB colour, 0-255 per channel.
struct Rgb {
  std::uint8_t r = 0;  ///< red
  std::uint8_t g = 0;  ///< green
  std::uint8_t b = 0;  ///< blue
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

/// How a line is dashed.
enum class Dash { solid, dashed, dotted, dash_dot };

/// Optional overrides of a series' automatic look (colour and dash cycle with the series index).
struct PlotStyle {
  std::optional<Rgb> colour;    ///< default: the palette entry for the series index
  std::optional<Dash> dash;     ///< default: solid for the first series, then cycling
  double line_width_px = 0.0;   ///< 0: the default width (2.5 px at 1200 px wide)
};

/// One line of a line plot; NaN points break the line and are skipped.
struct Series {
  std::string label;      ///< legend text, e.g. "teach (ground truth)"
  std::vector<double> x;  ///< abscissae, same length as y
  std::vector<double> y;  ///< ordinates
  PlotStyle style;        ///< look overrides
};

/// A labelled point drawn as a symbol and listed in the legend (e.g. route start and end).
struct Marker {
  std::string label;  ///< legend text, e.g. "start"
  double x = 0.0;     ///< position in data units
  double y = 0.0;     ///< position in data units
};

/// A line plot: several series on shared axes.
struct LinePlot {
  std::string title;            ///< top line
  std::string x_label;          ///< with units, e.g. "x [m]"
  std::string y_label;          ///< with units, e.g. "y [m]"
  std::vector<Series> series;   ///< drawn in order, the first at the bottom
  std::vector<Marker> markers;  ///< drawn on top of the series
  bool equal_aspect = false;    ///< one metre is as long on both axes (trajectories)
  int width_px = 1200;          ///< image width
  int height_px = 900;          ///< image height
  std::optional<double> y_min;  ///< fixes the bottom of the y range (e.g. 0 for errors)
  std::optional<double> y_max;  ///< fixes the top of the y range
};

/// One series of a bar plot: one value per group; NaN means no bar ("n/a").
struct BarSeries {
  std::string label;           ///< legend text, e.g. the method's name
  std::vector<double> values;  ///< one per group of the plot, same order
  std::optional<Rgb> colour;   ///< default: the palette entry for the series index
};

/// A grouped bar plot: one group per x category, one bar per series in each group.
struct BarPlot {
  std::string title;               ///< top line
  std::string x_label;             ///< what the groups are, e.g. "repeat speed"
  std::string y_label;             ///< with units, e.g. "success rate [%]"
  std::vector<std::string> groups;  ///< category names along x, e.g. "0.5 m/s"
  std::vector<BarSeries> series;    ///< bars, left to right within each group
  std::optional<double> y_min;      ///< default 0 (or the smallest value when negative)
  std::optional<double> y_max;      ///< default: the largest value plus headroom; 100 for percentages
  int value_decimals = 0;           ///< decimals of the value printed above each bar; < 0: none
  std::string value_suffix;         ///< appended to printed values, e.g. "%"
  int width_px = 1200;              ///< image width
  int height_px = 900;              ///< image height
};

/// The colour the n-th series gets when its style sets none (a colour-blind-safe palette).
Rgb palette_colour(std::size_t index) noexcept;

/// Writes a line plot as PNG to `png` (via `png` + ".partial", renamed on success). Fails with
/// invalid_argument when no series has a finite point or sizes are inconsistent, io when the
/// file cannot be written.
Result<void> write_line_plot(const std::filesystem::path& png, const LinePlot& plot);

/// Writes a grouped bar plot as PNG to `png` (via `png` + ".partial"). Fails with invalid_argument
/// when there are no groups, no series, no finite value or a series has the wrong length, io when
/// the file cannot be written.
Result<void> write_bar_plot(const std::filesystem::path& png, const BarPlot& plot);

}  // namespace evtr::app
