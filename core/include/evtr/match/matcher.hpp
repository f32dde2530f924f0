#pragma once
/// The matcher users call: binary frames in, per-candidate offsets, scores and angles out.
/// It applies the value mapping and row compression, then correlates with the chosen method.

#include <memory>
#include <span>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/match/correlation.hpp"

namespace evtr {

/// Which correlation implementation a Matcher uses.
enum class CorrelationMethod { fast, reference, concatenated, naive };

/// Matcher parameters (defaults: the paper's Table III).
struct MatchConfig {
  int compress = 8;                          ///< C_k: columns summed per compressed column (1 = none)
  FrameValues values = FrameValues::zero_one;  ///< value of active / inactive pixels
  double fov_rad = 1.2217304763960306;       ///< horizontal field of view (70 deg)
  bool subpixel = false;                     ///< theta from the sub-pixel offset instead of the integer one
  CorrelationMethod method = CorrelationMethod::fast;  ///< implementation
  int max_candidates = 64;                   ///< most candidates per match (2s+1 for the localiser)
  /// The fast method's FFTW plans by timing (FFTW_MEASURE: the fastest, but which plan wins may
  /// differ from run to run, and with it the last bits of every score); false plans without
  /// timing (FFTW_ESTIMATE: the same plan and bit-identical results on every run, for
  /// deterministic simulator runs).
  bool measure_plans = true;
};

/// The match of the repeat frame against one candidate.
struct CandidateMatch {
  int offset_px = 0;          ///< d_j in compressed columns
  double offset_subpx = 0.0;  ///< parabolic sub-pixel d_j, compressed columns
  double rho = 0.0;           ///< max of P_j
  double score = 0.0;         ///< rho / sqrt(|R|^2 |T_j|^2)
  double theta_rad = 0.0;     ///< FOV * d_j / w (sub-pixel d_j when config.subpixel)
};

/// A teach frame prepared for matching (compressed values and cached spectrum). Immutable.
struct PreparedTeach {
  FloatImage image;        ///< compressed values
  TeachSpectrum spectrum;  ///< row spectra (fast method only)
};

/// Binary frames in, matches out. Single-threaded; one per matcher thread.
class Matcher {
 public:
  /// Validates the config against the frame size (w x h binary frames).
  static Result<Matcher> make(const MatchConfig& config, int frame_width, int frame_height);
  Matcher(Matcher&&) noexcept;
  Matcher& operator=(Matcher&&) noexcept;
  ~Matcher();

  /// Compresses a teach frame and caches its spectrum; done once per map node. Thread-safe: may
  /// run on another thread (e.g. the teach recorder's) while this matcher matches.
  Result<PreparedTeach> prepare(FrameView teach) const;

  /// Matches a repeat frame against prepared candidates; fills `out` (one per candidate) and,
  /// if `curves` is given, the full curves. Errors on a frame of the wrong size or too many candidates.
  Result<void> match(FrameView repeat, std::span<const PreparedTeach* const> candidates,
                     std::vector<CandidateMatch>& out, CorrelationCurves* curves = nullptr);

  /// Width of the compressed frames (the unit of offsets).
  int compressed_width() const noexcept;
  /// The configuration.
  const MatchConfig& config() const noexcept;

 private:
  struct Impl;
  explicit Matcher(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace evtr
