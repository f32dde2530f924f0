#include "fftw_support.hpp"

#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

namespace evtr::detail {

void check_size(const char* who, int width, int height, int candidates) {
  if (width < 1 || height < 1 || candidates < 1)
    throw std::invalid_argument(std::string(who) + ": frames of " + std::to_string(width) + "x" + std::to_string(height) +
                                " and " + std::to_string(candidates) + " candidates");
}

std::mutex& fftw_planner_mutex() noexcept {
  static std::mutex m;
  return m;
}

int fast_fft_length(int n) noexcept {
  for (int len = n < 2 ? 2 : n + (n & 1);; len += 2) {
    int r = len;
    for (int f : {2, 3, 5})
      while (r % f == 0) r /= f;
    if (r == 1) return len;
  }
}

unsigned plan_flags(std::size_t points) noexcept {
  constexpr std::size_t kMeasureLimit = std::size_t{1} << 20;
  return points <= kMeasureLimit ? FFTW_MEASURE : FFTW_ESTIMATE;
}

FftwBuffer::FftwBuffer(std::size_t n) : n_(n) {
  p_ = fftwf_alloc_real(n == 0 ? 1 : n);
  if (p_ == nullptr) throw std::bad_alloc();
  zero();
}

FftwBuffer::~FftwBuffer() { fftwf_free(p_); }

FftwBuffer& FftwBuffer::operator=(FftwBuffer&& o) noexcept {
  if (this != &o) {
    fftwf_free(p_);
    p_ = o.p_;
    n_ = o.n_;
    o.p_ = nullptr;
    o.n_ = 0;
  }
  return *this;
}

void FftwBuffer::zero() noexcept {
  if (n_ > 0) std::memset(p_, 0, n_ * sizeof(float));
}

FftwPlan::~FftwPlan() {
  if (p_ != nullptr) {
    std::lock_guard lock(fftw_planner_mutex());
    fftwf_destroy_plan(p_);
  }
}

FftwPlan& FftwPlan::operator=(FftwPlan&& o) noexcept {
  if (this != &o) {
    if (p_ != nullptr) {
      std::lock_guard lock(fftw_planner_mutex());
      fftwf_destroy_plan(p_);
    }
    p_ = o.p_;
    o.p_ = nullptr;
  }
  return *this;
}

}  // namespace evtr::detail
