#pragma once
/// One small plot widget of ours on ImGui's draw list (ImPlot is not packaged in Debian): lines,
/// markers, a vertical marker line (the chosen peak), and axes with "nice" ticks. The pure parts
/// (tick choice, data <-> pixel mapping) are separate so they can be tested without a window.

#include <span>
#include <string>
#include <vector>

#include <imgui.h>

namespace evtr::ui {

/// Ticks for one axis: values on a 1, 2 or 5 times 10^k grid that lie in [lo, hi].
struct Ticks {
  std::vector<double> values;  ///< ascending, inside [lo, hi]
  double step = 0.0;           ///< distance between neighbours
};

/// At most `max_ticks` (>= 2) nice ticks inside [lo, hi]; a degenerate range (lo == hi, or not
/// finite) gives one tick at lo (none when lo is not finite).
Ticks nice_ticks(double lo, double hi, int max_ticks);

/// A tick's label with as many decimals as the step needs ("0.25", "-40", "1e+06").
std::string tick_label(double value, double step);

/// Maps a data interval onto a pixel interval, linearly (p1 < p0 is fine: the y axis grows up).
struct AxisMap {
  double d0 = 0.0;  ///< data at p0
  double d1 = 1.0;  ///< data at p1
  float p0 = 0.0f;  ///< pixel of d0
  float p1 = 1.0f;  ///< pixel of d1

  /// The pixel of data value d (d0 when the data interval is empty).
  float to_px(double d) const noexcept;
  /// The data value at pixel p (d0 when the pixel interval is empty).
  double to_data(float p) const noexcept;
};

/// [min, max] of the finite values in `ys` padded by `pad` of the span either side; {0, 1} when
/// none is finite, {v - 0.5, v + 0.5} when all are equal.
std::pair<double, double> data_range(std::span<const float> ys, double pad);

/// One curve of a plot.
struct PlotLine {
  std::span<const float> ys;  ///< y values at x = x0 + i * dx
  double x0 = 0.0;            ///< x of ys[0]
  double dx = 1.0;            ///< x step
  ImU32 color = IM_COL32(255, 255, 255, 255);  ///< line colour
  float thickness = 1.5f;     ///< line width, pixels
  bool markers = false;       ///< a dot on every sample
};

/// A vertical line at x (the chosen peak), drawn over the curves.
struct PlotMarker {
  double x = 0.0;                                ///< where
  ImU32 color = IM_COL32(255, 210, 0, 255);      ///< its colour
};

/// What one plot shows.
struct PlotSpec {
  std::vector<PlotLine> lines;      ///< curves
  std::vector<PlotMarker> markers;  ///< vertical lines
  bool auto_x = true;               ///< x range from the curves (else x_min .. x_max)
  double x_min = 0.0, x_max = 1.0;  ///< fixed x range
  bool auto_y = true;               ///< y range from the curves (else y_min .. y_max)
  double y_min = 0.0, y_max = 1.0;  ///< fixed y range
  std::string x_label;              ///< under the x axis
};

/// Draws a plot of `size` pixels at the cursor (an ImGui item: hover and clipping work as for
/// any widget). Call on the UI thread between NewFrame and Render.
void plot(const char* id, ImVec2 size, const PlotSpec& spec);

}  // namespace evtr::ui
