#pragma once
/// Horizontal cross-correlation of a repeat frame against teach frames (paper III-C2):
///   P_j(d) = sum_rows sum_x R(r, x + d) * T_j(r, x),  d in [-w/2, w/2]  (w/2 rounded down),
/// with both frames zero outside [0, w). d > 0: the repeat view is shifted right of the teach view.
/// Four implementations give the same P_j: naive (spatial, tests and benchmarks only), reference
/// (the paper's per-candidate 2D FFT), concatenated (paper III-E2), and fast (row spectra with
/// cached teach spectra; the default).

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include "evtr/frames/frame.hpp"

namespace evtr {

/// The correlation curves of one repeat frame against S candidates, stored flat.
struct CorrelationCurves {
  int half = 0;        ///< curves cover d = -half .. +half (half = width / 2)
  int candidates = 0;  ///< S
  std::vector<float> values;  ///< S * (2 * half + 1); curve j at [j * (2 half + 1)]

  /// Number of offsets per curve.
  int length() const noexcept { return 2 * half + 1; }
  /// Curve j: element i is P_j(i - half).
  std::span<const float> curve(int j) const noexcept {
    return {values.data() + static_cast<std::size_t>(j) * static_cast<std::size_t>(length()), static_cast<std::size_t>(length())};
  }
  /// Mutable curve j.
  std::span<float> curve(int j) noexcept {
    return {values.data() + static_cast<std::size_t>(j) * static_cast<std::size_t>(length()), static_cast<std::size_t>(length())};
  }
  /// Sizes the storage for S candidates of width w (keeps capacity).
  void resize(int width, int s) {
    half = width / 2;
    candidates = s;
    values.assign(static_cast<std::size_t>(s) * static_cast<std::size_t>(2 * half + 1), 0.0f);
  }
};

/// Spatial double loop; O(S h w^2). For tests and benchmarks only. All frames must share a size.
void naive_correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach,
                     CorrelationCurves& out);

/// The paper's form, per candidate: 2D FFT of the horizontally zero-padded teach frame and of the
/// flipped repeat frame, pointwise product, inverse 2D FFT, row of zero vertical shift.
/// FFTW plans are made once for the frame size. Single-threaded; not thread-safe.
class ReferenceCorrelator {
 public:
  /// Plans for frames of this size. Throws (std::invalid_argument for sizes below 1, or when
  /// memory or FFTW planning fails): construct at start-up; Matcher::make reports an Error instead.
  ReferenceCorrelator(int width, int height);
  ~ReferenceCorrelator();
  ReferenceCorrelator(const ReferenceCorrelator&) = delete;
  ReferenceCorrelator& operator=(const ReferenceCorrelator&) = delete;

  /// Correlates `repeat` against each teach frame; all frames must be width x height.
  void correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach, CorrelationCurves& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The paper's III-E2: all candidates zero-padded and concatenated side by side into one frame,
/// one forward and one inverse 2D FFT (plus the repeat frame's), results cropped per candidate.
/// Single-threaded; not thread-safe.
class ConcatenatedCorrelator {
 public:
  /// Prepares for up to `max_candidates` frames of this size; the plans for S candidates are made
  /// (FFTW_MEASURE, seconds for wide frames) on the first match with S. Throws as ReferenceCorrelator's.
  ConcatenatedCorrelator(int width, int height, int max_candidates);
  ~ConcatenatedCorrelator();
  ConcatenatedCorrelator(const ConcatenatedCorrelator&) = delete;
  ConcatenatedCorrelator& operator=(const ConcatenatedCorrelator&) = delete;

  /// Correlates `repeat` against up to max_candidates teach frames of the planned size. The first
  /// match with a given candidate count plans (and may throw like the constructor).
  void correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach, CorrelationCurves& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The row spectra of one teach frame, computed once per map node and reused for every match.
/// Rows are transformed in pairs (row p as real part, row p + ceil(h/2) as imaginary part; see
/// FastCorrelator). Immutable after FastCorrelator::prepare(); may be shared read-only across threads.
struct TeachSpectrum {
  int width = 0;          ///< frame width the spectrum was made for
  int height = 0;         ///< frame height
  double energy = 0.0;    ///< sum of squared values, for the normalised score
  std::vector<float> re;  ///< ceil(height / 2) row pairs * L bins (padded to whole vectors), real parts, pair-major
  std::vector<float> im;  ///< same layout, imaginary parts
};

/// The default: because only horizontal shifts are searched, P_j is the inverse 1D FFT (length
/// L >= 1.5 w + 1) of sum_r FFT(R_r) * conj(FFT(T_j,r)). Rows are packed in pairs as the real and
/// imaginary parts of complex rows, whose correlation's real part is the sum of both rows'.
/// Teach spectra are cached by the caller; a match costs ceil(h/2) forward complex FFTs,
/// S*ceil(h/2)*L complex multiply-adds and S inverse FFTs.
/// Plans and buffers are made in the constructor; correlate() does not allocate once `out` has
/// capacity. Single-threaded; not thread-safe (one per matcher thread).
class FastCorrelator {
 public:
  /// Plans for frames of this size and up to `max_candidates` candidates per match (tens of
  /// milliseconds). Throws as ReferenceCorrelator's.
  FastCorrelator(int width, int height, int max_candidates = 64, bool measure_plans = true);
  ~FastCorrelator();
  FastCorrelator(const FastCorrelator&) = delete;
  FastCorrelator& operator=(const FastCorrelator&) = delete;

  /// The row spectra of a teach frame (width x height). Thread-safe: may run on other threads
  /// while this correlator correlates (it uses its own buffers and FFTW's new-array execution).
  TeachSpectrum prepare(const FloatImage& teach) const;

  /// Correlates against cached spectra (at most max_candidates). noexcept: hot path.
  void correlate(const FloatImage& repeat, std::span<const TeachSpectrum* const> teach,
                 CorrelationCurves& out) noexcept;

  /// Convenience for tests and one-off matches: prepares the spectra, then correlates.
  void correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach, CorrelationCurves& out);

  /// The FFT length L in use.
  int fft_length() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace evtr
