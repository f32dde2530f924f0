#include "evtr/metrics/nearest.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace evtr {

namespace {

constexpr std::int64_t kMaxCells = std::int64_t{1} << 26;

// Cell coordinate of a value; clamped before the conversion so that far-away queries stay defined.
std::int64_t cell_of(double v, double origin, double inv_cell) noexcept {
  const double c = std::floor((v - origin) * inv_cell);
  if (std::isnan(c)) return 0;  // the conversion of NaN would be undefined
  return static_cast<std::int64_t>(std::clamp(c, -1e15, 1e15));
}

}  // namespace

Result<NearestPointIndex> NearestPointIndex::make(std::span<const Eigen::Vector2d> points, double cell_m) {
  if (points.empty()) return fail(ErrorCode::invalid_argument, "nearest-point index: no points");
  if (points.size() >= std::numeric_limits<std::uint32_t>::max())
    return fail(ErrorCode::invalid_argument, fmt::format("nearest-point index: {} points is too many", points.size()));
  Eigen::Vector2d lo = points[0], hi = points[0];
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d& p = points[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()))
      return fail(ErrorCode::invalid_argument, fmt::format("nearest-point index: point {} is not finite", i));
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d extent = hi - lo;
  const double n = static_cast<double>(points.size());
  if (!(cell_m > 0.0)) {
    // About four cells per point over the bounding box, but never thinner than eight points'
    // worth of a straight path: a route is a curve, not an area, so neither term alone fits both
    // a long corridor and a winding campus loop.
    cell_m = std::max(std::sqrt(extent.x() * extent.y() / (4.0 * n)), 8.0 * std::max(extent.x(), extent.y()) / n);
    if (!(cell_m > 0.0)) cell_m = 1.0;  // all points coincide
  }
  if (!std::isfinite(cell_m)) return fail(ErrorCode::invalid_argument, "nearest-point index: cell size is not finite");
  const double cells_x = std::floor(extent.x() / cell_m) + 1.0, cells_y = std::floor(extent.y() / cell_m) + 1.0;
  if (cells_x * cells_y > static_cast<double>(kMaxCells))
    return fail(ErrorCode::invalid_argument,
                fmt::format("nearest-point index: cell size {} m over a {} x {} m extent needs too many cells", cell_m,
                            extent.x(), extent.y()));

  NearestPointIndex index;
  index.cell_m_ = cell_m;
  index.inv_cell_ = 1.0 / cell_m;
  index.origin_ = lo;
  index.nx_ = static_cast<std::int64_t>(cells_x);
  index.ny_ = static_cast<std::int64_t>(cells_y);
  const auto cells = static_cast<std::size_t>(index.nx_ * index.ny_);

  // Counting sort of the points by cell (row-major cells).
  std::vector<std::uint32_t> cell_of_point(points.size());
  index.cell_start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::int64_t cx = std::clamp(cell_of(points[i].x(), lo.x(), index.inv_cell_), std::int64_t{0}, index.nx_ - 1);
    const std::int64_t cy = std::clamp(cell_of(points[i].y(), lo.y(), index.inv_cell_), std::int64_t{0}, index.ny_ - 1);
    cell_of_point[i] = static_cast<std::uint32_t>(cy * index.nx_ + cx);
    ++index.cell_start_[cell_of_point[i] + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) index.cell_start_[c + 1] += index.cell_start_[c];
  std::vector<std::uint32_t> fill(index.cell_start_.begin(), index.cell_start_.end() - 1);
  index.points_.resize(points.size());
  index.index_.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::uint32_t slot = fill[cell_of_point[i]]++;
    index.points_[slot] = points[i];
    index.index_[slot] = i;
  }
  return index;
}

void NearestPointIndex::scan_cell(std::int64_t cx, std::int64_t cy, const Eigen::Vector2d& q, double& best_d2,
                                  std::size_t& best) const noexcept {
  const auto c = static_cast<std::size_t>(cy * nx_ + cx);
  for (std::uint32_t i = cell_start_[c]; i < cell_start_[c + 1]; ++i) {
    const double d2 = (points_[i] - q).squaredNorm();
    if (d2 < best_d2 || (d2 == best_d2 && index_[i] < best)) {
      best_d2 = d2;
      best = index_[i];
    }
  }
}

NearestHit NearestPointIndex::nearest(const Eigen::Vector2d& q) const noexcept {
  // NaN compares false with every distance: no point would ever be taken.
  if (std::isnan(q.x()) || std::isnan(q.y())) return {0, std::numeric_limits<double>::quiet_NaN()};
  const std::int64_t cx = cell_of(q.x(), origin_.x(), inv_cell_), cy = cell_of(q.y(), origin_.y(), inv_cell_);
  // Rings closer than the grid hold no cells: start at the first one that touches it.
  const std::int64_t gap_x = std::max({std::int64_t{0}, -cx, cx - (nx_ - 1)});
  const std::int64_t gap_y = std::max({std::int64_t{0}, -cy, cy - (ny_ - 1)});
  // Cell assignment and the bound below round differently near cell edges; the margin keeps
  // the early stop conservative.
  const double margin = 1e-9 * (cell_m_ + std::abs(q.x()) + std::abs(q.y()));
  double best_d2 = std::numeric_limits<double>::infinity();
  std::size_t best = std::numeric_limits<std::size_t>::max();
  for (std::int64_t r = std::max(gap_x, gap_y);; ++r) {
    const std::int64_t x0 = cx - r, x1 = cx + r, y0 = cy - r, y1 = cy + r;
    const std::int64_t xa = std::max(x0, std::int64_t{0}), xb = std::min(x1, nx_ - 1);
    const std::int64_t ya = std::max(y0 + 1, std::int64_t{0}), yb = std::min(y1 - 1, ny_ - 1);
    if (r == 0) {
      scan_cell(cx, cy, q, best_d2, best);
    } else {
      for (const std::int64_t y : {y0, y1})
        if (y >= 0 && y < ny_)
          for (std::int64_t x = xa; x <= xb; ++x) scan_cell(x, y, q, best_d2, best);
      for (const std::int64_t x : {x0, x1})
        if (x >= 0 && x < nx_)
          for (std::int64_t y = ya; y <= yb; ++y) scan_cell(x, y, q, best_d2, best);
    }
    if (x0 <= 0 && x1 >= nx_ - 1 && y0 <= 0 && y1 >= ny_ - 1) break;  // the whole grid is searched
    // Every unsearched point lies outside the block of rings 0..r: at least this far from q.
    const double bound = std::min({q.x() - (origin_.x() + static_cast<double>(x0) * cell_m_),
                                   origin_.x() + static_cast<double>(x1 + 1) * cell_m_ - q.x(),
                                   q.y() - (origin_.y() + static_cast<double>(y0) * cell_m_),
                                   origin_.y() + static_cast<double>(y1 + 1) * cell_m_ - q.y()}) -
                         margin;
    if (bound > 0.0 && best_d2 < bound * bound) break;
  }
  return {best, std::sqrt(best_d2)};
}

}  // namespace evtr
