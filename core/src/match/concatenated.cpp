// The paper's III-E2: the S candidates, each zero-padded to a block of B = w + w/2 columns,
// side by side in one h x W frame (W >= S B); one 2D FFT of it, one of the flipped repeat frame
// (in the first w columns of an equally wide frame), one pointwise product, one inverse.
//
// Block j's linear convolution with the flipped frame spans columns [jB, jB + 2w-2], and P_j(d)
// sits at column jB + w-1-d of row h-1 (see reference.cpp for the flip and the vertical argument).
// B >= w + w/2 keeps the neighbouring blocks out of |d| <= w/2, and W >= S B keeps the
// circular wrap of the last block out of the first.
//
// The concatenated frame is rebuilt and transformed on every match, because the window of
// candidates moves along the route. Plans and buffers depend on S, so they are made on the first
// match with S candidates and kept.
#include <cassert>
#include <stdexcept>
#include <vector>

#include "evtr/match/correlation.hpp"
#include "fftw_support.hpp"

namespace evtr {

namespace {

struct Layout {
  int total = 0;  // W
  int bins = 0;   // W / 2 + 1
  detail::FftwBuffer teach_in, repeat_in, teach_spec, repeat_spec, result;
  detail::FftwPlan forward, inverse;
};

}  // namespace

struct ConcatenatedCorrelator::Impl {
  int w = 0, h = 0, max_candidates = 0;
  int block = 0;                                // B
  std::vector<std::unique_ptr<Layout>> layouts;  // by S; made on first use

  Layout& layout(int s) {
    auto& slot = layouts[static_cast<std::size_t>(s)];
    if (slot) return *slot;
    auto l = std::make_unique<Layout>();
    l->total = detail::fast_fft_length(s * block);
    l->bins = l->total / 2 + 1;
    const auto real_n = static_cast<std::size_t>(h) * static_cast<std::size_t>(l->total);
    const auto spec_n = 2 * static_cast<std::size_t>(h) * static_cast<std::size_t>(l->bins);
    l->teach_in = detail::FftwBuffer(real_n);
    l->repeat_in = detail::FftwBuffer(real_n);
    l->teach_spec = detail::FftwBuffer(spec_n);
    l->repeat_spec = detail::FftwBuffer(spec_n);
    l->result = detail::FftwBuffer(real_n);
    {
      std::lock_guard lock(detail::fftw_planner_mutex());
      const unsigned flags = detail::plan_flags(real_n);
      l->forward = detail::FftwPlan(fftwf_plan_dft_r2c_2d(h, l->total, l->teach_in.data(), l->teach_spec.complex(), flags | FFTW_PRESERVE_INPUT));
      l->inverse = detail::FftwPlan(fftwf_plan_dft_c2r_2d(h, l->total, l->teach_spec.complex(), l->result.data(), flags));
    }
    if (!l->forward || !l->inverse) throw std::runtime_error("ConcatenatedCorrelator: FFTW could not plan");
    l->teach_in.zero();
    l->repeat_in.zero();
    slot = std::move(l);
    return *slot;
  }
};

ConcatenatedCorrelator::ConcatenatedCorrelator(int width, int height, int max_candidates)
    : impl_(std::make_unique<Impl>()) {
  detail::check_size("ConcatenatedCorrelator", width, height, max_candidates);
  impl_->w = width;
  impl_->h = height;
  impl_->max_candidates = max_candidates;
  impl_->block = detail::min_exact_length(width);
  impl_->layouts.resize(static_cast<std::size_t>(max_candidates) + 1);
}

ConcatenatedCorrelator::~ConcatenatedCorrelator() = default;

void ConcatenatedCorrelator::correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach,
                                       CorrelationCurves& out) {
  Impl& m = *impl_;
  const int w = m.w, h = m.h;
  const int s = static_cast<int>(teach.size());
  out.resize(w, s);
  assert(repeat.width == w && repeat.height == h && s <= m.max_candidates);
  if (repeat.width != w || repeat.height != h || s > m.max_candidates || s == 0) return;
  Layout& l = m.layout(s);
  const auto stride = static_cast<std::size_t>(l.total);
  for (int j = 0; j < s; ++j) {
    const FloatImage& t = *teach[static_cast<std::size_t>(j)];
    assert(t.width == w && t.height == h);
    const bool ok = t.width == w && t.height == h;  // a misfit candidate stays a zero block
    for (int r = 0; r < h; ++r) {
      float* dst = l.teach_in.data() + static_cast<std::size_t>(r) * stride + static_cast<std::size_t>(j * m.block);
      const float* src = ok ? t.row(r).data() : nullptr;
      for (int x = 0; x < w; ++x) dst[x] = ok ? src[x] : 0.0f;
    }
  }
  for (int r = 0; r < h; ++r) {
    const float* src = repeat.row(h - 1 - r).data();
    float* dst = l.repeat_in.data() + static_cast<std::size_t>(r) * stride;
    for (int b = 0; b < w; ++b) dst[b] = src[w - 1 - b];
  }
  fftwf_execute_dft_r2c(l.forward.get(), l.teach_in.data(), l.teach_spec.complex());
  fftwf_execute_dft_r2c(l.forward.get(), l.repeat_in.data(), l.repeat_spec.complex());
  fftwf_complex* a = l.teach_spec.complex();
  const fftwf_complex* b = l.repeat_spec.complex();
  const std::size_t spec_n = static_cast<std::size_t>(h) * static_cast<std::size_t>(l.bins);
  for (std::size_t k = 0; k < spec_n; ++k) {
    const float re = a[k][0] * b[k][0] - a[k][1] * b[k][1];
    const float im = a[k][0] * b[k][1] + a[k][1] * b[k][0];
    a[k][0] = re;
    a[k][1] = im;
  }
  fftwf_execute_dft_c2r(l.inverse.get(), a, l.result.data());
  const float norm = 1.0f / (static_cast<float>(h) * static_cast<float>(l.total));
  const float* row = l.result.data() + static_cast<std::size_t>(h - 1) * stride;
  const int half = out.half;
  for (int j = 0; j < s; ++j) {
    auto curve = out.curve(j);
    const int base = j * m.block + w - 1;
    for (int d = -half; d <= half; ++d) curve[static_cast<std::size_t>(d + half)] = row[base - d] * norm;
  }
}

}  // namespace evtr
