#pragma once
// Private to the match module: FFTW plumbing shared by the FFT correlators.

#include <cstddef>
#include <mutex>

#include <fftw3.h>

namespace evtr::detail {

/// Throws std::invalid_argument unless width, height and candidates are all at least 1: the
/// correlators' constructors cannot return an Error (Matcher::make validates before).
void check_size(const char* who, int width, int height, int candidates);

/// FFTW's planner (plan creation and destruction) is not thread-safe; every call into it holds this.
std::mutex& fftw_planner_mutex() noexcept;

/// Smallest even 2^a 3^b 5^c >= n: lengths FFTW's codelets handle fastest (even: r2c halves cleanly).
int fast_fft_length(int n) noexcept;

/// The fast path's minimum FFT length, L >= 1.5 w + 1 (DESIGN.md; one more than needed, see below).
inline int min_padded_length(int width) noexcept { return width + (width + 1) / 2 + 1; }

/// The exact minimum padded width for correlating over |d| <= w/2 (w/2 rounded down): the linear
/// result spans |d| <= w-1, so a period of w + w/2 keeps its wrap out. The paper-faithful
/// correlators use it, so that they are not handed a needlessly large (or awkward) transform.
inline int min_exact_length(int width) noexcept { return width + width / 2; }

/// Planner effort: MEASURE while a transform is small enough to measure quickly, else ESTIMATE,
/// so that no construction takes long (the big ones are the paper-faithful 2D transforms).
unsigned plan_flags(std::size_t points) noexcept;

/// An fftwf_malloc'd, zero-filled float array (SIMD-aligned as FFTW's execute functions require).
class FftwBuffer {
 public:
  FftwBuffer() = default;
  /// n zeroed floats; throws std::bad_alloc when memory runs out (constructors only).
  explicit FftwBuffer(std::size_t n);
  ~FftwBuffer();
  FftwBuffer(FftwBuffer&& o) noexcept : p_(o.p_), n_(o.n_) { o.p_ = nullptr; o.n_ = 0; }
  FftwBuffer& operator=(FftwBuffer&& o) noexcept;
  FftwBuffer(const FftwBuffer&) = delete;
  FftwBuffer& operator=(const FftwBuffer&) = delete;

  /// The floats.
  float* data() noexcept { return p_; }
  /// The floats, read-only.
  const float* data() const noexcept { return p_; }
  /// Number of floats.
  std::size_t size() const noexcept { return n_; }
  /// The same memory as interleaved complex numbers (size() / 2 of them).
  fftwf_complex* complex() noexcept { return reinterpret_cast<fftwf_complex*>(p_); }
  /// Sets every float to zero (after planning with FFTW_MEASURE, which scribbles on the arrays).
  void zero() noexcept;

 private:
  float* p_ = nullptr;
  std::size_t n_ = 0;
};

/// Owns an fftwf_plan; destroys it under the planner mutex.
class FftwPlan {
 public:
  FftwPlan() = default;
  explicit FftwPlan(fftwf_plan p) noexcept : p_(p) {}
  ~FftwPlan();
  FftwPlan(FftwPlan&& o) noexcept : p_(o.p_) { o.p_ = nullptr; }
  FftwPlan& operator=(FftwPlan&& o) noexcept;
  FftwPlan(const FftwPlan&) = delete;
  FftwPlan& operator=(const FftwPlan&) = delete;

  /// The plan, for fftwf_execute*.
  fftwf_plan get() const noexcept { return p_; }
  /// False when FFTW could not plan.
  explicit operator bool() const noexcept { return p_ != nullptr; }

 private:
  fftwf_plan p_ = nullptr;
};

}  // namespace evtr::detail
