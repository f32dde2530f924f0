#include "evtr/app/plots.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>
#include <string_view>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <plplot.h>

namespace evtr::app {

namespace {

// PLplot's state (current stream, abort handler) is process-wide; this mutex serialises every
// plot from the first PLplot call to the last.
std::mutex& plplot_mutex() {
  static std::mutex m;
  return m;
}

// Messages PLplot reports through plabort while the current plot is drawn (guarded by
// plplot_mutex). Without a handler PLplot would print them on stderr.
std::string& abort_message() {
  static std::string message;
  return message;
}

void on_plplot_abort(const char* message) {
  if (abort_message().empty()) abort_message() = message != nullptr ? message : "unknown error";
}

// Okabe-Ito (colour-blind safe), reordered so the first colours are the most distinct, then a few
// darker extras; the first series is usually the reference, so it gets black.
constexpr std::array<Rgb, 10> kPalette{{
    {0, 0, 0},        // black
    {230, 159, 0},    // orange
    {0, 114, 178},    // blue
    {0, 158, 115},    // bluish green
    {213, 94, 0},     // vermillion
    {204, 121, 167},  // reddish purple
    {86, 180, 233},   // sky blue
    {150, 130, 20},   // dark yellow
    {120, 60, 160},   // purple
    {110, 110, 110},  // grey
}};

// cmap0 indices this module uses; series colours start at kFirstSeries.
constexpr PLINT kBackground = 0;
constexpr PLINT kForeground = 1;
constexpr PLINT kGrid = 2;
constexpr PLINT kMuted = 3;
constexpr PLINT kFirstSeries = 4;

// pllsty patterns (PLplot's built-in set) for each Dash; the legend can only show these.
PLINT pattern(Dash d) {
  switch (d) {
    case Dash::solid: return 1;
    case Dash::dashed: return 4;
    case Dash::dotted: return 2;
    case Dash::dash_dot: return 5;
  }
  return 1;
}

constexpr std::array<Dash, 4> kDashCycle{Dash::solid, Dash::dashed, Dash::dash_dot, Dash::dotted};

// '#' starts a PLplot text escape; a literal one is written twice.
std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    out += c;
    if (c == '#') out += '#';
  }
  return out;
}

// Visible characters of a UTF-8 string (for estimating text widths).
std::size_t glyphs(std::string_view text) {
  return static_cast<std::size_t>(std::count_if(text.begin(), text.end(),
                                                [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; }));
}

// A closed data interval, grown to include values.
struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
  double span() const { return hi - lo; }
};

// Pads a data range for display: a fraction of the span on each free side, or a unit-ish width
// around a single value so that PLplot gets a valid, visible window.
Range padded(Range r, std::optional<double> fixed_lo, std::optional<double> fixed_hi, double fraction) {
  if (r.empty()) r = Range{0.0, 1.0};
  if (fixed_lo) r.lo = std::min(*fixed_lo, r.hi);
  if (fixed_hi) r.hi = std::max(*fixed_hi, r.lo);
  const double scale = std::max({std::abs(r.lo), std::abs(r.hi), 1e-300});
  if (r.span() <= 1e-9 * scale) {
    const double half = std::abs(r.hi) > 0.0 ? 0.1 * std::abs(r.hi) : 1.0;
    if (!fixed_lo) r.lo -= half;
    if (!fixed_hi) r.hi += half;
    if (r.span() <= 0.0) r.hi = r.lo + 2.0 * half;
    return r;
  }
  const double pad = fraction * r.span();
  if (!fixed_lo) r.lo -= pad;
  if (!fixed_hi) r.hi += pad;
  return r;
}

// The page geometry of the current stream, for converting character heights to viewport
// fractions.
struct Page {
  double width_mm = 1.0;
  double height_mm = 1.0;
  double char_mm = 1.0;  // height of the current characters
};

Page page_geometry() {
  PLFLT x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  plgspa(&x0, &x1, &y0, &y1);
  PLFLT def = 0, ht = 0;
  plgchr(&def, &ht);
  return Page{std::max(1e-6, x1 - x0), std::max(1e-6, y1 - y0), std::max(1e-6, double(ht))};
}

// One PLplot stream writing a PNG: created fresh, made current, ended (and the previous current
// stream restored) on destruction. Caller holds plplot_mutex.
class Stream {
 public:
  Stream(const std::filesystem::path& file, int width_px, int height_px) {
    plgstrm(&previous_);
    plmkstrm(&mine_);
    plsdev("pngcairo");
    plsfnam(file.c_str());
    // 90 dpi, the cairo driver's own default, so PLplot's millimetre sizes stay as designed.
    plspage(90.0, 90.0, width_px, height_px, 0, 0);
    plscolbg(255, 255, 255);
    plinit();
    plscmap0n(16);
    plscol0(kBackground, 255, 255, 255);
    plscol0(kForeground, 0, 0, 0);
    plscol0(kGrid, 215, 215, 215);
    plscol0(kMuted, 90, 90, 90);
    // About 15 px characters at 1200x900, growing with larger images but never below 13 px.
    PLFLT def = 0, ht = 0;
    plgchr(&def, &ht);
    const double area_scale = std::sqrt(double(width_px) * double(height_px) / (1200.0 * 900.0));
    const double target_mm = std::clamp(15.0 * area_scale, 13.0, 48.0) / 90.0 * 25.4;
    char_scale_ = target_mm / std::max(1e-6, double(def));
    plschr(0.0, char_scale_);
    pladv(0);
  }
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;
  ~Stream() {
    plend1();
    plsstrm(previous_);
  }

  // Sets the character height to `factor` times the base size.
  void text_size(double factor) const { plschr(0.0, char_scale_ * factor); }

  // The base character scale (plschr's factor for normal text).
  double scale() const { return char_scale_; }

 private:
  PLINT previous_ = 0;
  PLINT mine_ = 0;
  double char_scale_ = 1.0;
};

// Sets cmap0 entry `index` and returns it.
PLINT colour_index(PLINT index, Rgb c) {
  plscol0(index, c.r, c.g, c.b);
  return index;
}

// The cmap0 size needed for n series colours.
void reserve_colours(std::size_t n) { plscmap0n(std::max<PLINT>(16, kFirstSeries + static_cast<PLINT>(n))); }

// Validates the image size and the target and opens the ".partial" file (so that an unwritable
// path is an error here, not PLplot's exit).
Result<std::filesystem::path> prepare(const std::filesystem::path& png, int width_px, int height_px) {
  if (png.empty()) return fail(ErrorCode::invalid_argument, "plot: empty output path");
  if (width_px < 200 || height_px < 150 || width_px > 8000 || height_px > 8000)
    return fail(ErrorCode::invalid_argument,
                fmt::format("{}: plot size {}x{} px outside 200x150 .. 8000x8000", png.string(), width_px, height_px));
  std::filesystem::path partial = png;
  partial += ".partial";
  std::FILE* f = std::fopen(partial.c_str(), "wb");
  if (f == nullptr)
    return fail(ErrorCode::io, fmt::format("{}: cannot write: {}", partial.string(), std::strerror(errno)));
  std::fclose(f);
  return partial;
}

// Renames the finished ".partial" file to its final name, or removes it when drawing failed.
Result<void> finish(const std::filesystem::path& partial, const std::filesystem::path& png) {
  std::error_code ec;
  if (!abort_message().empty()) {
    std::filesystem::remove(partial, ec);
    return fail(ErrorCode::io, fmt::format("{}: PLplot: {}", png.string(), abort_message()));
  }
  const auto size = std::filesystem::file_size(partial, ec);
  if (ec || size == 0) {
    std::filesystem::remove(partial, ec);
    return fail(ErrorCode::io, fmt::format("{}: PLplot wrote no image", png.string()));
  }
  std::filesystem::rename(partial, png, ec);
  if (ec) {
    std::filesystem::remove(partial, ec);
    return fail(ErrorCode::io, fmt::format("{}: cannot rename from .partial: {}", png.string(), ec.message()));
  }
  return {};
}

// What the legend shows for one entry.
struct LegendEntry {
  std::string text;
  PLINT opt = PL_LEGEND_LINE;
  PLINT colour = kForeground;
  PLINT line_style = 1;
  double line_width = 1.0;
  std::string symbol;
};

// The legend's width as a fraction of the subpage, estimated from its longest label (PLplot
// cannot measure text before drawing it).
double legend_width_fraction(const std::vector<LegendEntry>& entries, const Page& page, double sample_fraction) {
  std::size_t longest = 0;
  for (const auto& e : entries) longest = std::max(longest, glyphs(e.text));
  const double text_mm = 0.64 * page.char_mm * static_cast<double>(longest);
  return sample_fraction + (text_mm + 2.5 * page.char_mm) / page.width_mm;
}

// Draws the legend outside the viewport's top-right corner, on a white background with a frame.
void draw_legend(const std::vector<LegendEntry>& entries, double sample_fraction, const Page& page,
                 double text_scale) {
  if (entries.empty()) return;
  const auto n = static_cast<PLINT>(entries.size());
  std::vector<PLINT> opts, text_colours, box_colours, box_patterns, line_colours, line_styles, symbol_colours,
      symbol_numbers;
  std::vector<PLFLT> box_scales, box_widths, line_widths, symbol_scales;
  std::vector<std::string> texts, symbols;
  for (const auto& e : entries) {
    opts.push_back(e.opt);
    text_colours.push_back(kForeground);
    box_colours.push_back(e.colour);
    box_patterns.push_back(0);
    box_scales.push_back(0.8);
    box_widths.push_back(1.0);
    line_colours.push_back(e.colour);
    line_styles.push_back(e.line_style);
    line_widths.push_back(e.line_width);
    symbol_colours.push_back(e.colour);
    symbol_scales.push_back(0.65);
    symbol_numbers.push_back(1);
    texts.push_back(escape(e.text));
    symbols.push_back(e.symbol.empty() ? std::string(" ") : e.symbol);
  }
  std::vector<const char*> text_ptrs, symbol_ptrs;
  for (const auto& t : texts) text_ptrs.push_back(t.c_str());
  for (const auto& s : symbols) symbol_ptrs.push_back(s.c_str());
  PLFLT w = 0, h = 0;
  // In the subpage's right margin (reserved by set_viewport), level with the top of the frame
  // (one subpage per page, so normalised device and subpage coordinates agree).
  PLFLT vx0 = 0, vx1 = 0, vy0 = 0, vy1 = 0;
  plgvpd(&vx0, &vx1, &vy0, &vy1);
  const double gap = 0.8 * page.char_mm / page.width_mm;
  pllsty(1);
  pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
           PL_POSITION_RIGHT | PL_POSITION_TOP | PL_POSITION_INSIDE | PL_POSITION_SUBPAGE, gap, 1.0 - vy1,
           sample_fraction, kBackground, kMuted, 1, 0, 0, n, opts.data(), 1.0, text_scale, 2.0, 0.0, text_colours.data(),
           text_ptrs.data(), box_colours.data(), box_patterns.data(), box_scales.data(), box_widths.data(),
           line_colours.data(), line_styles.data(), line_widths.data(), symbol_colours.data(), symbol_scales.data(),
           symbol_numbers.data(), symbol_ptrs.data());
}

// Sets the viewport leaving room for tick labels, axis labels and title, and `right` (a subpage
// fraction) for the legend.
void set_viewport(const Page& page, double right) {
  const double cw = page.char_mm / page.width_mm;
  const double ch = page.char_mm / page.height_mm;
  const double left = 8.0 * cw;
  const double bottom = 5.0 * ch;
  const double top = 4.0 * ch;
  const double gap = right > 0.0 ? 3.0 * cw : 2.0 * cw;
  plvpor(left, std::max(left + 0.2, 1.0 - right - gap), bottom, 1.0 - top);
}

// Grid (light, behind the data) and the frame with ticks and numbers.
void draw_grid(const char* x_grid, const char* y_grid) {
  plcol0(kGrid);
  pllsty(1);
  plwidth(1.0);
  plbox(x_grid, 0.0, 0, y_grid, 0.0, 0);
}

void draw_frame(const char* x_opts, const char* y_opts) {
  plcol0(kForeground);
  pllsty(1);
  plwidth(1.2);
  plbox(x_opts, 0.0, 0, y_opts, 0.0, 0);
}

void draw_labels(const Stream& stream, const std::string& title, const std::string& x_label,
                 const std::string& y_label) {
  plcol0(kForeground);
  stream.text_size(1.05);
  plmtex("b", 3.3, 0.5, 0.5, escape(x_label).c_str());
  plmtex("l", 6.0, 0.5, 0.5, escape(y_label).c_str());
  stream.text_size(1.3);
  plmtex("t", 1.4, 0.5, 0.5, escape(title).c_str());
  stream.text_size(1.0);
}

// Unicode glyphs for markers, drawn with plstring (centred on the point).
constexpr std::array<const char*, 5> kMarkerGlyphs{"●", "■", "▲", "◆", "✚"};

}  // namespace

Rgb palette_colour(std::size_t index) noexcept { return kPalette[index % kPalette.size()]; }

Result<void> write_line_plot(const std::filesystem::path& png, const LinePlot& plot) {
  Range xr, yr;
  for (const auto& s : plot.series) {
    if (s.x.size() != s.y.size())
      return fail(ErrorCode::invalid_argument, fmt::format("{}: series '{}' has {} x but {} y values", png.string(),
                                                           s.label, s.x.size(), s.y.size()));
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        xr.add(s.x[i]);
        yr.add(s.y[i]);
      }
    }
  }
  if (xr.empty()) return fail(ErrorCode::invalid_argument, fmt::format("{}: no finite data to plot", png.string()));
  for (const auto& m : plot.markers) {
    if (std::isfinite(m.x) && std::isfinite(m.y)) {
      xr.add(m.x);
      yr.add(m.y);
    }
  }
  auto partial = prepare(png, plot.width_px, plot.height_px);
  if (!partial) return std::unexpected(partial.error());

  std::lock_guard lock(plplot_mutex());
  abort_message().clear();
  plsabort(on_plplot_abort);
  {
    Stream stream(*partial, plot.width_px, plot.height_px);
    reserve_colours(plot.series.size());
    const double default_width = 2.5 * plot.width_px / 1200.0;

    std::vector<LegendEntry> legend;
    for (std::size_t i = 0; i < plot.series.size(); ++i) {
      const auto& s = plot.series[i];
      // Series with no line to show are flagged in the legend (no data, or dots only).
      std::size_t finite = 0, segments = 0;
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        const bool ok = std::isfinite(s.x[k]) && std::isfinite(s.y[k]);
        if (ok && k > 0 && std::isfinite(s.x[k - 1]) && std::isfinite(s.y[k - 1])) ++segments;
        if (ok) ++finite;
      }
      LegendEntry e;
      e.text = finite == 0 ? s.label + " (no data)" : s.label;
      if (finite > 0 && segments == 0) {
        e.opt = PL_LEGEND_SYMBOL;
        e.symbol = "●";
      }
      e.colour = colour_index(kFirstSeries + static_cast<PLINT>(i), s.style.colour.value_or(palette_colour(i)));
      e.line_style = pattern(s.style.dash.value_or(kDashCycle[i % kDashCycle.size()]));
      e.line_width = s.style.line_width_px > 0.0 ? s.style.line_width_px : default_width;
      if (!s.label.empty()) legend.push_back(e);
    }
    for (std::size_t i = 0; i < plot.markers.size(); ++i) {
      if (plot.markers[i].label.empty()) continue;
      LegendEntry e;
      e.text = plot.markers[i].label;
      e.opt = PL_LEGEND_SYMBOL;
      e.colour = kForeground;
      e.symbol = kMarkerGlyphs[i % kMarkerGlyphs.size()];
      legend.push_back(e);
    }

    const Page page = page_geometry();
    const double sample = 0.06;
    const double right = legend.empty() ? 0.0 : std::min(0.45, legend_width_fraction(legend, page, sample));
    set_viewport(page, right);

    Range x = padded(xr, std::nullopt, std::nullopt, 0.04);
    Range y = padded(yr, plot.y_min, plot.y_max, 0.05);
    if (plot.equal_aspect) {
      // Grow one range so that a data unit has the same length on both axes.
      PLFLT vx0 = 0, vx1 = 0, vy0 = 0, vy1 = 0;
      plgvpd(&vx0, &vx1, &vy0, &vy1);
      // Normalised device coordinates map linearly to the image's pixels.
      const double w_px = (vx1 - vx0) * plot.width_px;
      const double h_px = (vy1 - vy0) * plot.height_px;
      const double px_per_unit = std::min(w_px / x.span(), h_px / y.span());
      const double cx = 0.5 * (x.lo + x.hi), cy = 0.5 * (y.lo + y.hi);
      const double hx = 0.5 * w_px / px_per_unit, hy = 0.5 * h_px / px_per_unit;
      x = Range{cx - hx, cx + hx};
      y = Range{cy - hy, cy + hy};
    }
    plwind(x.lo, x.hi, y.lo, y.hi);
    draw_grid("g", "g");

    for (std::size_t i = 0; i < plot.series.size(); ++i) {
      const auto& s = plot.series[i];
      const PLINT colour = kFirstSeries + static_cast<PLINT>(i);
      const double width = s.style.line_width_px > 0.0 ? s.style.line_width_px : default_width;
      plcol0(colour);
      pllsty(pattern(s.style.dash.value_or(kDashCycle[i % kDashCycle.size()])));
      plwidth(width);
      // Finite runs are drawn as lines; an isolated point as a dot so that it stays visible.
      std::vector<PLFLT> rx, ry;
      auto flush = [&] {
        if (rx.size() >= 2) {
          plline(static_cast<PLINT>(rx.size()), rx.data(), ry.data());
        } else if (rx.size() == 1) {
          pllsty(1);
          plstring(1, rx.data(), ry.data(), "●");
          pllsty(pattern(s.style.dash.value_or(kDashCycle[i % kDashCycle.size()])));
        }
        rx.clear();
        ry.clear();
      };
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        if (std::isfinite(s.x[k]) && std::isfinite(s.y[k])) {
          rx.push_back(s.x[k]);
          ry.push_back(s.y[k]);
        } else {
          flush();
        }
      }
      flush();
    }
    pllsty(1);
    plwidth(1.0);
    plcol0(kForeground);
    for (std::size_t i = 0; i < plot.markers.size(); ++i) {
      const auto& m = plot.markers[i];
      if (!std::isfinite(m.x) || !std::isfinite(m.y)) continue;
      PLFLT mx = m.x, my = m.y;
      stream.text_size(1.3);
      plstring(1, &mx, &my, kMarkerGlyphs[i % kMarkerGlyphs.size()]);
      stream.text_size(1.0);
    }

    draw_frame("bcnst", "bcnstv");
    draw_labels(stream, plot.title, plot.x_label, plot.y_label);
    draw_legend(legend, sample, page, stream.scale());
  }
  plsabort(nullptr);
  return finish(*partial, png);
}

Result<void> write_bar_plot(const std::filesystem::path& png, const BarPlot& plot) {
  if (plot.groups.empty()) return fail(ErrorCode::invalid_argument, fmt::format("{}: bar plot without groups", png.string()));
  if (plot.series.empty()) return fail(ErrorCode::invalid_argument, fmt::format("{}: bar plot without series", png.string()));
  Range vr;
  for (const auto& s : plot.series) {
    if (s.values.size() != plot.groups.size())
      return fail(ErrorCode::invalid_argument, fmt::format("{}: series '{}' has {} values for {} groups", png.string(),
                                                           s.label, s.values.size(), plot.groups.size()));
    for (double v : s.values) vr.add(v);
  }
  if (vr.empty()) return fail(ErrorCode::invalid_argument, fmt::format("{}: no finite data to plot", png.string()));
  auto partial = prepare(png, plot.width_px, plot.height_px);
  if (!partial) return std::unexpected(partial.error());

  std::lock_guard lock(plplot_mutex());
  abort_message().clear();
  plsabort(on_plplot_abort);
  {
    Stream stream(*partial, plot.width_px, plot.height_px);
    reserve_colours(plot.series.size());

    std::vector<LegendEntry> legend;
    for (std::size_t i = 0; i < plot.series.size(); ++i) {
      LegendEntry e;
      e.text = plot.series[i].label;
      e.opt = PL_LEGEND_COLOR_BOX;
      // The palette's first entry (black) is for reference lines; bars start at orange.
      e.colour = colour_index(kFirstSeries + static_cast<PLINT>(i), plot.series[i].colour.value_or(palette_colour(i + 1)));
      legend.push_back(e);
    }
    const Page page = page_geometry();
    const double sample = 0.035;
    set_viewport(page, std::min(0.45, legend_width_fraction(legend, page, sample)));

    // Bars start at zero (or the smallest negative value); the top leaves room for value labels.
    Range data = vr;
    data.add(0.0);
    const double lo = plot.y_min.value_or(data.lo);
    double hi = plot.y_max.value_or(data.hi);
    if (!(hi > lo)) hi = lo + (lo != 0.0 ? 0.1 * std::abs(lo) : 1.0);
    const double room = (plot.value_decimals >= 0 ? 0.08 : 0.03) * (hi - lo);
    const double top = plot.y_max ? hi + (plot.value_decimals >= 0 ? room : 0.0) : hi + room;
    const auto n_groups = static_cast<double>(plot.groups.size());
    const double x_lo = -0.55, x_hi = n_groups - 0.45;
    plwind(x_lo, x_hi, lo, top);
    draw_grid("", "g");

    const double group_width = 0.8;
    const double bar_width = group_width / static_cast<double>(plot.series.size());
    // Value labels shrink to fit their bar (estimated at 0.64 character heights per glyph).
    std::size_t longest = 1;
    for (const auto& s : plot.series)
      for (double v : s.values)
        if (std::isfinite(v)) longest = std::max(longest, glyphs(fmt::format("{:.{}f}{}", v, std::max(0, plot.value_decimals), plot.value_suffix)));
    PLFLT vx0 = 0, vx1 = 0, vy0 = 0, vy1 = 0;
    plgvpd(&vx0, &vx1, &vy0, &vy1);
    const double bar_mm = 0.92 * bar_width / (x_hi - x_lo) * (vx1 - vx0) * page.width_mm;
    const double label_size = std::clamp(0.9 * bar_mm / (0.64 * page.char_mm * double(longest)), 0.55, 1.0);
    for (std::size_t g = 0; g < plot.groups.size(); ++g) {
      for (std::size_t i = 0; i < plot.series.size(); ++i) {
        const double v = plot.series[i].values[g];
        const double x0 = static_cast<double>(g) - 0.5 * group_width + bar_width * static_cast<double>(i);
        const double x1 = x0 + bar_width * 0.92;
        const double xc = 0.5 * (x0 + x1);
        if (!std::isfinite(v)) {
          plcol0(kMuted);
          stream.text_size(0.8 * label_size);
          plptex(xc, lo + 0.015 * (hi - lo), 1.0, 0.0, 0.5, "n/a");
          stream.text_size(1.0);
          continue;
        }
        const double b = std::clamp(0.0, lo, top);
        const double t = std::clamp(v, lo, top);
        std::array<PLFLT, 4> px{x0, x1, x1, x0};
        std::array<PLFLT, 4> py{b, b, t, t};
        plcol0(kFirstSeries + static_cast<PLINT>(i));
        plfill(4, px.data(), py.data());
        plcol0(kMuted);
        plwidth(1.0);
        std::array<PLFLT, 5> ox{x0, x1, x1, x0, x0};
        std::array<PLFLT, 5> oy{b, b, t, t, b};
        plline(5, ox.data(), oy.data());
        if (plot.value_decimals >= 0) {
          plcol0(kForeground);
          stream.text_size(label_size);
          const std::string text = escape(fmt::format("{:.{}f}{}", v, plot.value_decimals, plot.value_suffix));
          const double ty = v >= 0.0 ? t + 0.012 * (hi - lo) : t - 0.012 * (hi - lo);
          plptex(xc, ty, 1.0, 0.0, 0.5, text.c_str());
          stream.text_size(1.0);
        }
      }
    }
    // A zero line when bars go below zero.
    if (lo < 0.0) {
      plcol0(kForeground);
      plwidth(1.2);
      std::array<PLFLT, 2> zx{x_lo, x_hi}, zy{0.0, 0.0};
      plline(2, zx.data(), zy.data());
    }

    draw_frame("bc", "bcnstv");
    plcol0(kForeground);
    for (std::size_t g = 0; g < plot.groups.size(); ++g) {
      const double f = (static_cast<double>(g) - x_lo) / (x_hi - x_lo);
      plmtex("b", 1.5, f, 0.5, escape(plot.groups[g]).c_str());
    }
    draw_labels(stream, plot.title, plot.x_label, plot.y_label);
    draw_legend(legend, sample, page, stream.scale());
  }
  plsabort(nullptr);
  return finish(*partial, png);
}

}  // namespace evtr::app
