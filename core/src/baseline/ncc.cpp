#include "evtr/baseline/ncc.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "evtr/match/peak.hpp"

namespace evtr {

namespace {

std::size_t area(int w, int h) noexcept { return static_cast<std::size_t>(w) * static_cast<std::size_t>(h); }

// GCC vector extension, as in match/fast.cpp: g++ 12 at -O2 vectorises only loops that need no
// alias checks or epilogues, which this sweep does. The helpers are internal and inlined, so the
// ABI note about 32-byte vectors without AVX does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"
typedef float v8 __attribute__((vector_size(32)));
constexpr int kLanes = 8;
constexpr std::size_t kMaxBlock = 8;  // accumulators per block: 8 + broadcast + operand fit 16 registers

inline v8 load(const float* p) noexcept {
  v8 v;
  std::memcpy(&v, p, sizeof v);  // unaligned: consecutive x shift the window by one float
  return v;
}

// cross[i] += sum_x q(x) * t(x + i) for i in [0, 8 K): K vectors of offsets held in registers
// over the whole row (W products of values in [-1, 1] in float), then added to the double sums.
template <std::size_t K>
void sweep_block(const float* q, const float* t, int w, double* cross) noexcept {
  v8 sum[K];
  for (std::size_t k = 0; k < K; ++k) sum[k] = v8{};
  for (int x = 0; x < w; ++x) {
    const v8 qv = v8{} + q[x];
    const float* tx = t + x;
    for (std::size_t k = 0; k < K; ++k) sum[k] += qv * load(tx + k * kLanes);
  }
  for (std::size_t k = 0; k < K; ++k)
    for (int l = 0; l < kLanes; ++l) cross[k * kLanes + static_cast<std::size_t>(l)] += sum[k][l];
}

using BlockFn = void (*)(const float*, const float*, int, double*) noexcept;
constexpr std::array<BlockFn, kMaxBlock + 1> kBlocks = {nullptr,        &sweep_block<1>, &sweep_block<2>,
                                                        &sweep_block<3>, &sweep_block<4>, &sweep_block<5>,
                                                        &sweep_block<6>, &sweep_block<7>, &sweep_block<8>};

// Pearson correlation of two equally long sequences, two passes in double; 0 if either is flat.
double pearson(std::span<const double> a, std::span<const double> b) noexcept {
  double ma = 0.0, mb = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= static_cast<double>(a.size());
  mb /= static_cast<double>(b.size());
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - ma) * (b[i] - mb);
    aa += (a[i] - ma) * (a[i] - ma);
    bb += (b[i] - mb) * (b[i] - mb);
  }
  return aa > 0.0 && bb > 0.0 ? ab / std::sqrt(aa * bb) : 0.0;
}

}  // namespace

void naive_ncc(const FloatImage& query, std::span<const FloatImage* const> teach, CorrelationCurves& out) {
  const int w = query.width, h = query.height, half = w / 2;
  out.resize(w, static_cast<int>(teach.size()));
  std::vector<double> window(area(w, h)), q(area(w, h));
  for (std::size_t i = 0; i < q.size(); ++i) q[i] = query.data[i];
  for (std::size_t j = 0; j < teach.size(); ++j) {
    auto curve = out.curve(static_cast<int>(j));
    for (int d = -half; d <= half; ++d) {
      // Query column x lies over teach column x - d (Q(x + d) = T(x)); outside the teach: padding.
      for (int r = 0; r < h; ++r)
        for (int x = 0; x < w; ++x) {
          const int tx = x - d;
          window[area(w, r) + static_cast<std::size_t>(x)] = tx >= 0 && tx < w ? teach[j]->at(tx, r) : 0.0;
        }
      curve[static_cast<std::size_t>(d + half)] = static_cast<float>(pearson(window, q));
    }
  }
}

NccMatcher::NccMatcher(const NccConfig& config) : config_(config), half_(config.width / 2) {
  // Offsets in whole vectors; each padded row holds the teach row after `half` zeros and enough
  // zeros after it that the last vector of the last column stays inside the row.
  vectors_ = (2 * half_ + 1 + kLanes - 1) / kLanes;
  padded_width_ = config.width + kLanes * vectors_;
  query0_.resize(area(config.width, config.height));
  padded_.assign(area(padded_width_, config.height), 0.0f);
  cross_.resize(static_cast<std::size_t>(kLanes * vectors_));
  curves_.resize(config.width, config.max_candidates);
}

Result<NccMatcher> NccMatcher::make(const NccConfig& config) {
  if (config.width < 1 || config.height < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("NCC matcher: size {} x {}", config.width, config.height));
  if (config.max_candidates < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("NCC matcher: max_candidates {}", config.max_candidates));
  if (!(config.fov_rad > 0.0) || !std::isfinite(config.fov_rad))
    return fail(ErrorCode::invalid_argument, fmt::format("NCC matcher: field of view {} rad", config.fov_rad));
  return NccMatcher(config);
}

Result<NccTeach> NccMatcher::prepare(const FloatImage& teach) const {
  if (teach.width != config_.width || teach.height != config_.height || teach.data.size() != area(teach.width, teach.height))
    return fail(ErrorCode::invalid_argument, fmt::format("NCC matcher: teach image is {} x {}, expected {} x {}",
                                                         teach.width, teach.height, config_.width, config_.height));
  NccTeach t;
  t.image = teach;
  const auto w = static_cast<std::size_t>(teach.width);
  t.col_sum.assign(w + 1, 0.0);
  t.col_sq_sum.assign(w + 1, 0.0);
  for (std::size_t x = 0; x < w; ++x) {
    double s1 = 0.0, s2 = 0.0;
    for (int r = 0; r < teach.height; ++r) {
      const double v = teach.row(r)[x];
      s1 += v;
      s2 += v * v;
    }
    t.col_sum[x + 1] = t.col_sum[x] + s1;
    t.col_sq_sum[x + 1] = t.col_sq_sum[x] + s2;
  }
  const float lowest = teach.data.empty() ? 0.0f : *std::min_element(teach.data.begin(), teach.data.end());
  t.positive_shift = lowest < 0.0f ? -static_cast<double>(lowest) : 0.0;
  return t;
}

void NccMatcher::sweep(const NccTeach& teach, std::span<float> curve) noexcept {
  const int w = config_.width, h = config_.height, len = 2 * half_ + 1;
  const auto n = static_cast<double>(area(w, h));
  std::fill(cross_.begin(), cross_.end(), 0.0);
  for (int r = 0; r < h; ++r) {
    // The teach row in the middle of its zero padding (the padding columns are never written).
    float* padded = padded_.data() + area(padded_width_, r);
    std::copy_n(teach.image.row(r).data(), w, padded + half_);
    // cross[i] = sum_x q0(r, x) * Tpad(r, x + i): window i starts at padded column i.
    const float* q = query0_.data() + area(w, r);
    for (int v = 0; v < vectors_;) {
      const int k = std::min(static_cast<int>(kMaxBlock), vectors_ - v);
      kBlocks[static_cast<std::size_t>(k)](q, padded + v * kLanes, w, cross_.data() + v * kLanes);
      v += k;
    }
  }
  for (int i = 0; i < len; ++i) {
    // Window i covers teach columns [i - half, i - half + W), clipped to the image; the padding
    // adds nothing to the sums but counts in n.
    const auto a = static_cast<std::size_t>(std::max(0, i - half_)), b = static_cast<std::size_t>(std::min(w, i - half_ + w));
    const double s1 = teach.col_sum[b] - teach.col_sum[a];
    // Pearson: sum (T - mean_T) (Q - mean_Q). Q is already centred; the mean_T term removes what
    // the float rounding of the centred query leaves of its sum.
    const double num = cross_[static_cast<std::size_t>(i)] - s1 / n * query_sum0_;
    // Their cumsum[W - 1 + i] - cumsum[i] sums padded columns i + 1 .. i + W - 1 (still over n).
    const std::size_t va = config_.teach_repeat_window_sums ? static_cast<std::size_t>(std::clamp(i + 1 - half_, 0, w)) : a;
    const std::size_t vb = std::max(va, b);
    double v1 = teach.col_sum[vb] - teach.col_sum[va];
    double v2 = teach.col_sq_sum[vb] - teach.col_sq_sum[va];
    if (config_.teach_repeat_window_sums) {
      // Over W - 1 columns the value is no longer shift invariant: add theirs (padding included).
      const double c = teach.positive_shift, m = static_cast<double>(h) * static_cast<double>(w - 1);
      v2 += 2.0 * c * v1 + c * c * m;
      v1 += c * m;
    }
    const double var = v2 - v1 * v1 / n;
    const double den2 = var * query_energy_;
    // Flat teach window or flat query: theirs divides by zero (NaN, or +-inf); no correlation here.
    const double ncc = den2 > 0.0 ? num / std::sqrt(den2) : 0.0;
    // Their offset i - half is the teach column under query column 0; ours is its negative.
    curve[static_cast<std::size_t>(len - 1 - i)] = static_cast<float>(ncc);
  }
}

Result<void> NccMatcher::match(const FloatImage& query, std::span<const NccTeach* const> candidates,
                               std::vector<CandidateMatch>& out, CorrelationCurves* curves) {
  const int w = config_.width, h = config_.height;
  if (query.width != w || query.height != h || query.data.size() != area(w, h))
    return fail(ErrorCode::invalid_argument,
                fmt::format("NCC matcher: query is {} x {}, expected {} x {}", query.width, query.height, w, h));
  if (candidates.size() > static_cast<std::size_t>(config_.max_candidates))
    return fail(ErrorCode::invalid_argument,
                fmt::format("NCC matcher: {} candidates, at most {}", candidates.size(), config_.max_candidates));
  for (std::size_t j = 0; j < candidates.size(); ++j) {
    const NccTeach* t = candidates[j];
    if (t == nullptr || t->image.width != w || t->image.height != h || t->image.data.size() != area(w, h) ||
        t->col_sum.size() != static_cast<std::size_t>(w) + 1 || t->col_sq_sum.size() != static_cast<std::size_t>(w) + 1)
      return fail(ErrorCode::invalid_argument, fmt::format("NCC matcher: candidate {} is not a prepared {} x {} image", j, w, h));
  }

  double sum = 0.0;
  for (const float v : query.data) sum += v;
  const double mean = sum / static_cast<double>(query.data.size());
  query_sum0_ = 0.0;
  query_energy_ = 0.0;
  for (std::size_t i = 0; i < query.data.size(); ++i) {
    const float v = static_cast<float>(query.data[i] - mean);
    query0_[i] = v;
    query_sum0_ += v;
    query_energy_ += static_cast<double>(v) * v;
  }

  CorrelationCurves& c = curves != nullptr ? *curves : curves_;
  c.resize(w, static_cast<int>(candidates.size()));
  out.resize(candidates.size());
  for (std::size_t j = 0; j < candidates.size(); ++j) {
    const auto curve = c.curve(static_cast<int>(j));
    sweep(*candidates[j], curve);
    const Peak p = find_peak(curve, c.half);
    CandidateMatch& m = out[j];
    m.offset_px = p.offset_px;
    m.offset_subpx = p.offset_subpx;
    m.rho = p.rho;
    m.score = p.rho;  // NCC is normalised already
    m.theta_rad = offset_to_angle(config_.subpixel ? p.offset_subpx : static_cast<double>(p.offset_px), w, config_.fov_rad);
  }
  return {};
}

NodeRange search_window(std::size_t goal, std::size_t sr, std::size_t count) noexcept {
  if (count == 0) return {};
  goal = std::min(goal, count - 1);
  return {goal > sr ? goal - sr : 0, std::min(count, goal + sr + 1)};
}

}  // namespace evtr
