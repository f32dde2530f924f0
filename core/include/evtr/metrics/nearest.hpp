#pragma once
/// Nearest-neighbour search over a fixed set of planar points: a uniform grid with the points
/// bucketed per cell, searched in growing rings around the query's cell. Built once per teach run
/// (tens of thousands of ground-truth samples), then queried once per repeat sample.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "evtr/common/result.hpp"

namespace evtr {

/// The nearest point to a query.
struct NearestHit {
  std::size_t index = 0;    ///< index of the point in the set the index was built from
  double distance_m = 0.0;  ///< Euclidean distance to it
};

/// Exact nearest-neighbour queries (ties: the smallest index) over points fixed at construction.
/// Immutable after make(); queries are const, noexcept and allocation-free, so one index may be
/// shared read-only across threads.
class NearestPointIndex {
 public:
  /// Buckets the points. `cell_m` <= 0 picks a cell size from the extent and count (about one
  /// cell per point along a path). Errors for no points, non-finite coordinates or a grid that
  /// would need more than 2^26 cells (a cell_m far too small for the extent).
  static Result<NearestPointIndex> make(std::span<const Eigen::Vector2d> points, double cell_m = 0.0);

  /// The nearest point to `q` (any finite q, inside the grid or not; a NaN q gives a NaN distance).
  NearestHit nearest(const Eigen::Vector2d& q) const noexcept;

  /// Number of points.
  std::size_t size() const noexcept { return index_.size(); }
  /// The cell size in use.
  double cell_m() const noexcept { return cell_m_; }

 private:
  NearestPointIndex() = default;
  // Considers the points of cell (cx, cy), keeping the best so far.
  void scan_cell(std::int64_t cx, std::int64_t cy, const Eigen::Vector2d& q, double& best_d2,
                 std::size_t& best) const noexcept;

  double cell_m_ = 1.0;
  double inv_cell_ = 1.0;
  Eigen::Vector2d origin_{0.0, 0.0};  // lower-left corner of cell (0, 0)
  std::int64_t nx_ = 1, ny_ = 1;
  std::vector<std::uint32_t> cell_start_;  // nx * ny + 1 offsets into points_ / index_
  std::vector<Eigen::Vector2d> points_;    // points in cell order, for locality
  std::vector<std::size_t> index_;         // original index of points_[i]
};

}  // namespace evtr
