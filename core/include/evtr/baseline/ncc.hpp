#pragma once
/// Dall'Osto et al.'s image matcher (reference/baselines.md; QVPR/teach-repeat,
/// image_processing.py: xcorr_match_images / normxcorr2_horizontal_sweep), used by the
/// Dall'Osto and Nourizadeh baselines. The teach image is zero-padded horizontally by
/// floor(W/2) on each side and the full-height query swept across it in 'valid' mode:
/// 2 floor(W/2) + 1 offsets, each scored by the Pearson correlation of the query with the
/// W-wide window of the padded teach image (padding zeros included, as theirs).
///
/// Offsets follow the event matcher (evtr/match): d > 0 means the query (repeat) view is shifted
/// right of the teach view, Q(r, x + d) = T(r, x). Their `offset = argmax - (len - 1) / 2` has the
/// opposite sign (it is the teach column under query column 0): d = -offset. Curves are stored
/// in CorrelationCurves with element i = NCC at d = i - floor(W/2), results as CandidateMatch,
/// so the localiser consumes either matcher.

#include <cstddef>
#include <numbers>
#include <span>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/match/correlation.hpp"
#include "evtr/match/matcher.hpp"

namespace evtr {

/// NCC matcher parameters.
struct NccConfig {
  int width = 115;  ///< W: columns of the (patch-normalised) images
  int height = 44;  ///< rows
  double fov_rad = 70.0 * std::numbers::pi / 180.0;  ///< horizontal field of view of the camera
  bool subpixel = false;    ///< theta from the parabolic sub-pixel offset (theirs: the integer one)
  /// Reproduce QVPR/teach-repeat's denominator exactly: its running sums leave out each window's
  /// first column (an off-by-one in running_horizontal_sum_patch), which also makes the value
  /// depend on the constant it adds to make the padded teach image positive. Off: exact Pearson.
  bool teach_repeat_window_sums = false;
  int max_candidates = 64;  ///< most candidates per match (2 sr + 1 for the localiser)
};

/// A teach image prepared for the sweep: the image and its column sums. Immutable.
struct NccTeach {
  FloatImage image;               ///< patch-normalised teach image
  std::vector<double> col_sum;    ///< prefix sums of the column sums (width + 1), for window sums
  std::vector<double> col_sq_sum; ///< prefix sums of the column sums of squares
  double positive_shift = 0.0;    ///< -min(0, min value): the constant theirs adds to make the padded image positive
};

/// Per-offset Pearson NCC by direct two-pass recomputation of every window; O(S h W^2) with large
/// constants. For tests and benchmarks only. All images must share a size.
void naive_ncc(const FloatImage& query, std::span<const FloatImage* const> teach, CorrelationCurves& out);

/// Dall'Osto et al.'s NCC sweep: running sums for the window statistics, a vectorised
/// multiply-add sweep (offsets in registers) for the cross term. Single-threaded; one per
/// matcher thread.
class NccMatcher {
 public:
  /// Validates the config and sizes the buffers.
  static Result<NccMatcher> make(const NccConfig& config = {});

  /// Prepares a patch-normalised teach image (once per map node). Errors for the wrong size.
  /// Thread-safe (touches no matcher state).
  Result<NccTeach> prepare(const FloatImage& teach) const;

  /// Matches a patch-normalised query against the candidates: one CandidateMatch each (offset
  /// d, max NCC as rho and as score, theta = FOV * d / W) and, if `curves` is given, the curves.
  /// Errors for sizes that differ from the config or too many candidates. Allocation-free once
  /// `out` and `curves` have capacity.
  Result<void> match(const FloatImage& query, std::span<const NccTeach* const> candidates,
                     std::vector<CandidateMatch>& out, CorrelationCurves* curves = nullptr);

  /// The configuration.
  const NccConfig& config() const noexcept { return config_; }

 private:
  explicit NccMatcher(const NccConfig& config);
  // The NCC curve of the prepared query against one candidate (curve in d order).
  void sweep(const NccTeach& teach, std::span<float> curve) noexcept;

  NccConfig config_;
  int half_ = 0;                // floor(W / 2)
  int vectors_ = 0;             // 8-float vectors covering the 2 half + 1 offsets
  int padded_width_ = 0;        // row stride of padded_: W + 8 vectors_
  std::vector<float> query0_;   // query minus its mean
  double query_sum0_ = 0.0;     // sum of query0_ (0 up to rounding)
  double query_energy_ = 0.0;   // sum of query0_^2
  std::vector<float> padded_;   // teach rows with half zeros either side
  std::vector<double> cross_;   // cross terms per offset, all rows
  CorrelationCurves curves_;    // scratch when the caller wants no curves
};

/// The candidate nodes [goal - sr, goal + sr] clamped to a map of `count` nodes (Dall'Osto et al.'s
/// search range): [first, last). Empty when count is 0.
struct NodeRange {
  std::size_t first = 0;  ///< first node searched
  std::size_t last = 0;   ///< one past the last node searched
};

/// The search window around `goal` (clamped to the map).
NodeRange search_window(std::size_t goal, std::size_t sr, std::size_t count) noexcept;

}  // namespace evtr
