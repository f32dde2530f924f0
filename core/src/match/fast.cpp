// The default correlator. Only horizontal shifts are searched, so P_j is a sum over rows of 1D
// cross-correlations, and by linearity a sum of row spectra:
//   P_j(d) = IFFT_L( sum_r FFT_L(R_r) . conj(FFT_L(T_j,r)) )(d mod L),
// exact for |d| <= w/2 because L >= 1.5 w + 1 keeps the circular wrap (linear support |d| <= w-1)
// out of that range.
//
// Rows go in pairs: with H = ceil(h/2), z_p = R_p + i R_{p+H} and u_p = T_p + i T_{p+H} (a missing
// row is zero), the complex correlation sum_x z_p(x + d) conj(u_p(x)) has as its real part the
// sum of the two rows' correlations. So
//   P_j(d) = Re IFFT_L( sum_p FFT_L(z_p) . conj(FFT_L(u_p)) )(d mod L) / L:
// H complex FFTs instead of h real ones (FFTW's complex codelets are SIMD, its split-format real
// ones are not: about 5x faster at L = 64), and H L bins per candidate instead of h (L/2 + 1):
// the same work, but L = 64 bins fill whole vectors where L/2 + 1 = 33 left 7 of 40 lanes idle.
// A match costs H forward complex FFTs of the repeat rows, S H L complex multiply-adds and S
// inverse FFTs.
//
// Spectra are split re/im, one row of L bins (padded with zeros to whole 8-float vectors) per row
// pair, so the multiply-add over rows runs on whole vectors with a block of bins in registers.
#include <algorithm>
#include <cassert>
#include <cstring>
#include <span>
#include <stdexcept>
#include <vector>

#include "evtr/match/correlation.hpp"
#include "fftw_support.hpp"

namespace evtr {

namespace {

// GCC vector extension: portable SIMD (AVX with -march, two SSE halves without). Without AVX,
// g++ warns that passing 32-byte vectors by value changes the ABI; these helpers have internal
// linkage and are inlined, so no ABI boundary exists.
#pragma GCC diagnostic ignored "-Wpsabi"
typedef float v8 __attribute__((vector_size(32)));
constexpr std::size_t kLanes = 8;
constexpr std::size_t kMaxBlock = 6;  // vectors per block: 2 x 6 accumulators + operands fit 16 registers

inline v8 load(const float* p) noexcept {
  v8 v;
  std::memcpy(&v, p, sizeof v);  // unaligned: the cached spectra live in std::vector
  return v;
}

inline void store(float* p, v8 v) noexcept { std::memcpy(p, &v, sizeof v); }

// acc(k) += sum_p Z(p, k) conj(U(p, k)) over `rows` pairs, for K vectors of bins starting at the
// given column; `first` starts the sums at zero instead of loading them.
template <std::size_t K>
void multiply_add_block(const float* zre, const float* zim, const float* ure, const float* uim, int rows,
                        std::size_t stride, bool first, float* acc_re, float* acc_im) noexcept {
  v8 sum_re[K], sum_im[K];
  for (std::size_t q = 0; q < K; ++q) {
    sum_re[q] = first ? v8{} : load(acc_re + q * kLanes);
    sum_im[q] = first ? v8{} : load(acc_im + q * kLanes);
  }
  for (int r = 0; r < rows; ++r) {
    const std::size_t o = static_cast<std::size_t>(r) * stride;
    for (std::size_t q = 0; q < K; ++q) {
      const std::size_t i = o + q * kLanes;
      const v8 a = load(zre + i), b = load(zim + i), c = load(ure + i), d = load(uim + i);
      // (a + ib)(c - id) = (ac + bd) + i(bc - ad), as four terms so that each becomes one FMA
      // into the sum (written as one expression, it compiles to a multiply, an FMA and an add).
      sum_re[q] += a * c;
      sum_re[q] += b * d;
      sum_im[q] += b * c;
      sum_im[q] -= a * d;
    }
  }
  for (std::size_t q = 0; q < K; ++q) {
    store(acc_re + q * kLanes, sum_re[q]);
    store(acc_im + q * kLanes, sum_im[q]);
  }
}

using BlockFn = void (*)(const float*, const float*, const float*, const float*, int, std::size_t, bool, float*,
                         float*) noexcept;
constexpr BlockFn kBlocks[kMaxBlock + 1] = {nullptr,
                                           multiply_add_block<1>,
                                           multiply_add_block<2>,
                                           multiply_add_block<3>,
                                           multiply_add_block<4>,
                                           multiply_add_block<5>,
                                           multiply_add_block<6>};

// Bytes of repeat spectrum (re and im) per pass over the candidates: the block stays in L1 while
// every candidate's rows stream past it, instead of both coming from further out per candidate.
// A few percent at 40 x 180 (everything fits L2); more when the spectra do not fit L2.
constexpr std::size_t kL1Bytes = 16 * 1024;

}  // namespace

struct FastCorrelator::Impl {
  int w = 0, h = 0, max_candidates = 0;
  int pairs = 0;          // H = ceil(h / 2)
  int length = 0;         // L
  std::size_t stride = 0; // L rounded up to whole vectors
  // Split re/im pairs live in one allocation each, im at a fixed offset after re: FFTW's
  // new-array execution requires im - re to be the same as when planning (manual, "New-array
  // Execute Functions"; FFTW issue #380), which separate allocations do not guarantee.
  detail::FftwBuffer in;        // 2H x L: rows 0..H-1 (re), H..2H-1 (im), w values then zeros
  detail::FftwBuffer spectrum;  // 2 x H x stride: repeat pair spectra, re then im
  detail::FftwBuffer acc;       // S x 2 x stride: sums over pairs, per candidate re then im
  detail::FftwBuffer result;    // 2 x L: inverse transform, re then im
  detail::FftwPlan forward, inverse;
  std::vector<const TeachSpectrum*> valid;  // this match's candidates (capacity: max_candidates)
  TeachSpectrum zero;                       // stands in for a candidate of the wrong size

  std::size_t in_half() const noexcept { return static_cast<std::size_t>(pairs) * static_cast<std::size_t>(length); }
  std::size_t spectrum_half() const noexcept { return static_cast<std::size_t>(pairs) * stride; }
  float* zre() noexcept { return spectrum.data(); }
  float* zim() noexcept { return spectrum.data() + spectrum_half(); }

  Impl(int width, int height, int max_s, bool measure) : w(width), h(height), max_candidates(max_s) {
    const unsigned effort = measure ? FFTW_MEASURE : FFTW_ESTIMATE;
    detail::check_size("FastCorrelator", w, h, max_candidates);
    pairs = (h + 1) / 2;
    length = detail::fast_fft_length(detail::min_padded_length(w));
    stride = (static_cast<std::size_t>(length) + kLanes - 1) / kLanes * kLanes;
    in = detail::FftwBuffer(2 * in_half());
    spectrum = detail::FftwBuffer(2 * spectrum_half());
    acc = detail::FftwBuffer(2 * stride * static_cast<std::size_t>(max_candidates));
    result = detail::FftwBuffer(2 * static_cast<std::size_t>(length));
    {
      std::lock_guard lock(detail::fftw_planner_mutex());
      // Small 1D transforms: measuring takes tens of milliseconds, once per size (FFTW keeps the
      // wisdom, so later correlators of the same size plan at once).
      fftwf_iodim dim{length, 1, 1};
      fftwf_iodim rows{pairs, length, static_cast<int>(stride)};
      forward = detail::FftwPlan(fftwf_plan_guru_split_dft(1, &dim, 1, &rows, in.data(), in.data() + in_half(), zre(),
                                                           zim(), effort | FFTW_PRESERVE_INPUT));
      // The split interface only transforms forwards; swapping re and im of input and output
      // gives the backward transform.
      const auto l = static_cast<std::size_t>(length);
      inverse = detail::FftwPlan(fftwf_plan_guru_split_dft(1, &dim, 0, nullptr, acc_im(0), acc_re(0),
                                                           result.data() + l, result.data(), effort));
    }
    if (!forward || !inverse) throw std::runtime_error("FastCorrelator: FFTW could not plan");
    // Measuring scribbles on the arrays: the padding columns, rows and bins must be zero.
    in.zero();
    spectrum.zero();
    valid.reserve(static_cast<std::size_t>(max_candidates));
    zero.width = w;
    zero.height = h;
    zero.re.assign(spectrum_half(), 0.0f);
    zero.im.assign(spectrum_half(), 0.0f);
  }

  float* acc_re(int j) noexcept { return acc.data() + 2 * stride * static_cast<std::size_t>(j); }
  float* acc_im(int j) noexcept { return acc_re(j) + stride; }

  // acc_j = sum over row pairs of Z . conj(U_j), in passes of row pairs over all candidates and
  // register blocks of bins.
  void multiply_add(std::span<const TeachSpectrum* const> teach) noexcept {
    const std::size_t vectors = stride / kLanes;
    const std::size_t blocks = (vectors + kMaxBlock - 1) / kMaxBlock;
    const std::size_t per_block = (vectors + blocks - 1) / blocks;  // balanced: 8 -> 4 + 4
    const int rows_per_pass =
        static_cast<int>(std::max<std::size_t>(1, kL1Bytes / (2 * stride * sizeof(float))));
    for (int p0 = 0; p0 < pairs; p0 += rows_per_pass) {
      const int rows = std::min(rows_per_pass, pairs - p0);
      const std::size_t ro = static_cast<std::size_t>(p0) * stride;
      for (std::size_t j = 0; j < teach.size(); ++j) {
        const TeachSpectrum& t = *teach[j];
        float* const are = acc_re(static_cast<int>(j));
        float* const aim = acc_im(static_cast<int>(j));
        for (std::size_t v = 0; v < vectors;) {
          const std::size_t k = std::min(per_block, vectors - v);
          const std::size_t o = ro + v * kLanes;
          kBlocks[k](zre() + o, zim() + o, t.re.data() + o, t.im.data() + o, rows, stride, p0 == 0, are + v * kLanes,
                     aim + v * kLanes);
          v += k;
        }
      }
    }
  }
};

FastCorrelator::FastCorrelator(int width, int height, int max_candidates, bool measure_plans)
    : impl_(std::make_unique<Impl>(width, height, max_candidates, measure_plans)) {}

FastCorrelator::~FastCorrelator() = default;

int FastCorrelator::fft_length() const noexcept { return impl_->length; }

TeachSpectrum FastCorrelator::prepare(const FloatImage& teach) const {
  const Impl& m = *impl_;
  TeachSpectrum s;
  s.width = m.w;
  s.height = m.h;
  assert(teach.width == m.w && teach.height == m.h);
  const std::size_t n = m.spectrum_half();
  s.re.assign(n, 0.0f);
  s.im.assign(n, 0.0f);
  if (teach.width != m.w || teach.height != m.h) return s;  // correlates to zero
  double energy = 0.0;
  for (float v : teach.data) energy += static_cast<double>(v) * static_cast<double>(v);
  s.energy = energy;
  // Own buffers, not the correlator's: prepare() is const and may run beside correlate() on
  // another thread (new-array execution is FFTW's thread-safe call). FFTW-allocated with the
  // planned layout, because new-array execution needs the planning arrays' alignment and
  // re/im separations.
  detail::FftwBuffer in(2 * m.in_half());
  detail::FftwBuffer spec(2 * n);
  const auto len = static_cast<std::size_t>(m.length);
  for (int r = 0; r < m.h; ++r) std::copy_n(teach.row(r).data(), m.w, in.data() + static_cast<std::size_t>(r) * len);
  fftwf_execute_split_dft(m.forward.get(), in.data(), in.data() + m.in_half(), spec.data(), spec.data() + n);
  // FFTW writes L bins of each pair; the padding bins stay zero.
  for (int p = 0; p < m.pairs; ++p) {
    const std::size_t o = static_cast<std::size_t>(p) * m.stride;
    std::copy_n(spec.data() + o, m.length, s.re.data() + o);
    std::copy_n(spec.data() + n + o, m.length, s.im.data() + o);
  }
  return s;
}

void FastCorrelator::correlate(const FloatImage& repeat, std::span<const TeachSpectrum* const> teach,
                               CorrelationCurves& out) noexcept {
  Impl& m = *impl_;
  const int w = m.w, h = m.h;
  assert(static_cast<int>(teach.size()) <= m.max_candidates);
  const auto s = static_cast<int>(std::min(teach.size(), static_cast<std::size_t>(m.max_candidates)));
  out.resize(w, s);
  assert(repeat.width == w && repeat.height == h);
  if (repeat.width != w || repeat.height != h) return;
  // Row r goes to row r of the input: rows below H are the pairs' real parts, the rest their
  // imaginary parts.
  const auto len = static_cast<std::size_t>(m.length);
  for (int r = 0; r < h; ++r) std::copy_n(repeat.row(r).data(), w, m.in.data() + static_cast<std::size_t>(r) * len);
  fftwf_execute(m.forward.get());

  // Candidates that do not fit (wrong size: a precondition violation) get zero spectra, so that
  // the passes below need no checks.
  const std::size_t need = m.spectrum_half();
  m.valid.clear();
  for (int j = 0; j < s; ++j) {
    const TeachSpectrum* t = teach[static_cast<std::size_t>(j)];
    const bool ok = t->width == w && t->height == h && t->re.size() >= need && t->im.size() >= need;
    assert(ok);
    m.valid.push_back(ok ? t : &m.zero);
  }
  m.multiply_add(std::span<const TeachSpectrum* const>(m.valid));

  const int half = out.half;
  const float norm = 1.0f / static_cast<float>(m.length);
  const float* const y = m.result.data();  // real part of the inverse transform
  const auto len_f = static_cast<std::size_t>(m.length);
  for (int j = 0; j < s; ++j) {
    // Backward transform: re and im swapped in input and output (see the plan).
    fftwf_execute_split_dft(m.inverse.get(), m.acc_im(j), m.acc_re(j), m.result.data() + len_f, m.result.data());
    auto curve = out.curve(j);
    // P(d) is the circular result at d mod L: negative offsets wrap to the end.
    for (int d = -half; d < 0; ++d) curve[static_cast<std::size_t>(d + half)] = y[m.length + d] * norm;
    for (int d = 0; d <= half; ++d) curve[static_cast<std::size_t>(d + half)] = y[d] * norm;
  }
}

void FastCorrelator::correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach,
                               CorrelationCurves& out) {
  std::vector<TeachSpectrum> spectra;
  spectra.reserve(teach.size());
  for (const FloatImage* t : teach) spectra.push_back(prepare(*t));
  std::vector<const TeachSpectrum*> ptrs;
  ptrs.reserve(spectra.size());
  for (const auto& sp : spectra) ptrs.push_back(&sp);
  correlate(repeat, std::span<const TeachSpectrum* const>(ptrs), out);
}

}  // namespace evtr
