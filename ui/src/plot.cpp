// The plot widget (plot.hpp): axes, ticks and curves on ImGui's draw list.
#include "evtr/ui/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <tuple>

namespace evtr::ui {

Ticks nice_ticks(double lo, double hi, int max_ticks) {
  Ticks t;
  if (!std::isfinite(lo)) return t;
  if (!std::isfinite(hi) || hi <= lo || max_ticks < 2) {
    t.values.push_back(lo);
    return t;
  }
  // The smallest step of the 1-2-5 series that puts at most max_ticks ticks inside the range.
  const double raw = (hi - lo) / static_cast<double>(max_ticks - 1);
  const auto fits = [&](double s) { return std::floor(hi / s) - std::ceil(lo / s) + 1.0 <= static_cast<double>(max_ticks); };
  // From a decade below the raw step: with few ticks, a step under it can still fit (0.5 for
  // [-0.37, 0.81] and two ticks).
  double base = std::pow(10.0, std::floor(std::log10(raw)) - 1.0);
  double step = 0.0;
  for (int guard = 0; guard < 9 && step == 0.0; ++guard, base *= 10.0) {
    for (double m : {1.0, 2.0, 5.0}) {
      if (fits(m * base)) {
        step = m * base;
        break;
      }
    }
  }
  if (step == 0.0) step = hi - lo;
  t.step = step;
  const double first = std::ceil(lo / step);
  const double last = std::floor(hi / step);
  for (double k = first; k <= last; k += 1.0) {
    double v = k * step;
    if (std::abs(v) < step * 1e-9) v = 0.0;  // no "-0"
    t.values.push_back(v);
  }
  return t;
}

std::string tick_label(double value, double step) {
  char buf[32];
  const double mag = std::max(std::abs(value), std::abs(step));
  if (mag >= 1e6 || (mag > 0.0 && mag < 1e-4)) {
    std::snprintf(buf, sizeof buf, "%.3g", value);
  } else {
    const int decimals = step > 0.0 ? std::clamp(static_cast<int>(std::ceil(-std::log10(step) - 1e-9)), 0, 6) : 2;
    std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  }
  return buf;
}

float AxisMap::to_px(double d) const noexcept {
  if (d1 == d0) return p0;
  return p0 + static_cast<float>((d - d0) / (d1 - d0)) * (p1 - p0);
}

double AxisMap::to_data(float p) const noexcept {
  if (p1 == p0) return d0;
  return d0 + static_cast<double>((p - p0) / (p1 - p0)) * (d1 - d0);
}

std::pair<double, double> data_range(std::span<const float> ys, double pad) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (float y : ys) {
    if (!std::isfinite(y)) continue;
    lo = std::min(lo, static_cast<double>(y));
    hi = std::max(hi, static_cast<double>(y));
  }
  if (!std::isfinite(lo)) return {0.0, 1.0};
  if (hi == lo) return {lo - 0.5, hi + 0.5};
  const double p = (hi - lo) * pad;
  return {lo - p, hi + p};
}

void plot(const char* id, ImVec2 size, const PlotSpec& spec) {
  ImGui::PushID(id);
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("##plot", size);
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImU32 frame_col = ImGui::GetColorU32(ImGuiCol_FrameBg);
  const ImU32 axis_col = ImGui::GetColorU32(ImGuiCol_TextDisabled);
  const ImU32 text_col = ImGui::GetColorU32(ImGuiCol_Text);
  dl->AddRectFilled(origin, {origin.x + size.x, origin.y + size.y}, frame_col);

  // Ranges.
  double x0 = spec.x_min, x1 = spec.x_max, y0 = spec.y_min, y1 = spec.y_max;
  if (spec.auto_x) {
    x0 = std::numeric_limits<double>::infinity();
    x1 = -x0;
    for (const PlotLine& l : spec.lines) {
      if (l.ys.empty()) continue;
      const double a = l.x0, b = l.x0 + l.dx * static_cast<double>(l.ys.size() - 1);
      x0 = std::min({x0, a, b});
      x1 = std::max({x1, a, b});
    }
    if (!std::isfinite(x0)) { x0 = 0.0; x1 = 1.0; }
    if (x1 == x0) { x0 -= 0.5; x1 += 0.5; }
  }
  if (spec.auto_y) {
    std::vector<float> all;
    for (const PlotLine& l : spec.lines) all.insert(all.end(), l.ys.begin(), l.ys.end());
    std::tie(y0, y1) = data_range(all, 0.05);
  }

  // Room for the tick labels on the left and below.
  const float font = ImGui::GetFontSize();
  const float left = origin.x + 5.0f * font * 0.6f + 6.0f;
  const float right = origin.x + size.x - 4.0f;
  const float top = origin.y + 4.0f;
  const float bottom = origin.y + size.y - font - 4.0f - (spec.x_label.empty() ? 0.0f : font);
  const AxisMap mx{x0, x1, left, right};
  const AxisMap my{y0, y1, bottom, top};

  dl->AddLine({left, top}, {left, bottom}, axis_col);
  dl->AddLine({left, bottom}, {right, bottom}, axis_col);
  const int max_x_ticks = std::max(2, static_cast<int>((right - left) / (font * 4.0f)));
  const int max_y_ticks = std::max(2, static_cast<int>((bottom - top) / (font * 2.0f)));
  const Ticks tx = nice_ticks(x0, x1, max_x_ticks);
  for (double v : tx.values) {
    const float px = mx.to_px(v);
    dl->AddLine({px, bottom}, {px, bottom + 3.0f}, axis_col);
    const std::string s = tick_label(v, tx.step);
    const float w = ImGui::CalcTextSize(s.c_str()).x;
    dl->AddText({px - w * 0.5f, bottom + 3.0f}, text_col, s.c_str());
  }
  const Ticks ty = nice_ticks(y0, y1, max_y_ticks);
  for (double v : ty.values) {
    const float py = my.to_px(v);
    dl->AddLine({left - 3.0f, py}, {left, py}, axis_col);
    const std::string s = tick_label(v, ty.step);
    const float w = ImGui::CalcTextSize(s.c_str()).x;
    dl->AddText({left - 5.0f - w, py - font * 0.5f}, text_col, s.c_str());
  }
  if (!spec.x_label.empty()) {
    const float w = ImGui::CalcTextSize(spec.x_label.c_str()).x;
    dl->AddText({(left + right - w) * 0.5f, bottom + font + 3.0f}, axis_col, spec.x_label.c_str());
  }

  dl->PushClipRect({left, top}, {right + 1.0f, bottom + 1.0f}, true);
  std::vector<ImVec2> pts;
  for (const PlotLine& l : spec.lines) {
    pts.clear();
    for (std::size_t i = 0; i < l.ys.size(); ++i) {
      if (!std::isfinite(l.ys[i])) continue;
      pts.push_back({mx.to_px(l.x0 + l.dx * static_cast<double>(i)), my.to_px(l.ys[i])});
    }
    if (pts.size() >= 2) dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), l.color, ImDrawFlags_None, l.thickness);
    if (l.markers)
      for (const ImVec2& p : pts) dl->AddCircleFilled(p, 2.5f, l.color);
  }
  for (const PlotMarker& m : spec.markers) {
    const float px = mx.to_px(m.x);
    dl->AddLine({px, top}, {px, bottom}, m.color, 1.5f);
  }
  dl->PopClipRect();
  ImGui::PopID();
}

}  // namespace evtr::ui
