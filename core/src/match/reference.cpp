// The paper's correlation (Eq. 4), per candidate: P_j = IFFT2( FFT2(T_j padded) . FFT2(R flipped) ),
// then the row of zero vertical shift. The flip turns the convolution that the pointwise product
// computes into the correlation we want.
//
// With R*(a, b) = R(h-1-a, w-1-b) (zero for b >= w) and both arrays h x W (W >= w + w/2 + 1), the
// circular convolution at row h-1 and column v is sum_{r,x} T(r, x) R(r, x + w-1-v): P(d) sits at
// v = w-1-d. Vertically no padding is needed: row h-1 pairs every row with itself and never wraps.
// Horizontally the linear result spans v in [0, 2w-2], so W >= w + w/2 keeps |d| <= w/2 clean:
// the wrapped copies of v = w-1-d land at v +- W, outside [0, 2w-2] for |d| <= w/2.
#include <cassert>
#include <stdexcept>

#include "evtr/match/correlation.hpp"
#include "fftw_support.hpp"

namespace evtr {

struct ReferenceCorrelator::Impl {
  int w = 0, h = 0;
  int padded = 0;  // W: padded width of both 2D transforms
  int bins = 0;    // W / 2 + 1 complex columns of the r2c output
  detail::FftwBuffer teach_in, repeat_in, teach_spec, repeat_spec, result;
  detail::FftwPlan forward, inverse;

  Impl(int width, int height) : w(width), h(height) {
    detail::check_size("ReferenceCorrelator", w, h, 1);
    padded = detail::fast_fft_length(detail::min_exact_length(w));
    bins = padded / 2 + 1;
    const auto real_n = static_cast<std::size_t>(h) * static_cast<std::size_t>(padded);
    const auto spec_n = 2 * static_cast<std::size_t>(h) * static_cast<std::size_t>(bins);
    teach_in = detail::FftwBuffer(real_n);
    repeat_in = detail::FftwBuffer(real_n);
    teach_spec = detail::FftwBuffer(spec_n);
    repeat_spec = detail::FftwBuffer(spec_n);
    result = detail::FftwBuffer(real_n);
    {
      std::lock_guard lock(detail::fftw_planner_mutex());
      const unsigned flags = detail::plan_flags(real_n);
      forward = detail::FftwPlan(fftwf_plan_dft_r2c_2d(h, padded, teach_in.data(), teach_spec.complex(), flags | FFTW_PRESERVE_INPUT));
      // c2r overwrites its input: fine, the product is rebuilt for every candidate.
      inverse = detail::FftwPlan(fftwf_plan_dft_c2r_2d(h, padded, teach_spec.complex(), result.data(), flags));
    }
    if (!forward || !inverse) throw std::runtime_error("ReferenceCorrelator: FFTW could not plan");
    // Measuring scribbles on the arrays; the padding must be zero.
    teach_in.zero();
    repeat_in.zero();
  }
};

ReferenceCorrelator::ReferenceCorrelator(int width, int height) : impl_(std::make_unique<Impl>(width, height)) {}
ReferenceCorrelator::~ReferenceCorrelator() = default;

void ReferenceCorrelator::correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach,
                                    CorrelationCurves& out) {
  Impl& m = *impl_;
  const int w = m.w, h = m.h, pw = m.padded;
  out.resize(w, static_cast<int>(teach.size()));
  assert(repeat.width == w && repeat.height == h);
  if (repeat.width != w || repeat.height != h) return;
  const int half = out.half;
  const auto stride = static_cast<std::size_t>(pw);
  // The biaxially flipped repeat frame, in the first w columns (the rest stays zero).
  for (int r = 0; r < h; ++r) {
    const float* src = repeat.row(h - 1 - r).data();
    float* dst = m.repeat_in.data() + static_cast<std::size_t>(r) * stride;
    for (int b = 0; b < w; ++b) dst[b] = src[w - 1 - b];
  }
  const float norm = 1.0f / (static_cast<float>(h) * static_cast<float>(pw));
  const std::size_t spec_n = static_cast<std::size_t>(h) * static_cast<std::size_t>(m.bins);
  for (std::size_t j = 0; j < teach.size(); ++j) {
    const FloatImage& t = *teach[j];
    assert(t.width == w && t.height == h);
    if (t.width != w || t.height != h) continue;
    for (int r = 0; r < h; ++r) {
      const float* src = t.row(r).data();
      float* dst = m.teach_in.data() + static_cast<std::size_t>(r) * stride;
      for (int x = 0; x < w; ++x) dst[x] = src[x];
    }
    // Both transforms per candidate, as Eq. 4 is written.
    fftwf_execute_dft_r2c(m.forward.get(), m.teach_in.data(), m.teach_spec.complex());
    fftwf_execute_dft_r2c(m.forward.get(), m.repeat_in.data(), m.repeat_spec.complex());
    fftwf_complex* a = m.teach_spec.complex();
    const fftwf_complex* b = m.repeat_spec.complex();
    for (std::size_t k = 0; k < spec_n; ++k) {
      const float re = a[k][0] * b[k][0] - a[k][1] * b[k][1];
      const float im = a[k][0] * b[k][1] + a[k][1] * b[k][0];
      a[k][0] = re;
      a[k][1] = im;
    }
    fftwf_execute_dft_c2r(m.inverse.get(), a, m.result.data());
    const float* row = m.result.data() + static_cast<std::size_t>(h - 1) * stride;
    auto curve = out.curve(static_cast<int>(j));
    for (int d = -half; d <= half; ++d) curve[static_cast<std::size_t>(d + half)] = row[w - 1 - d] * norm;
  }
}

}  // namespace evtr
