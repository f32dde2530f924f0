#include "evtr/match/matcher.hpp"

#include <cmath>
#include <cstring>
#include <exception>
#include <optional>

#include <fmt/format.h>

#include "evtr/frames/compression.hpp"
#include "evtr/match/peak.hpp"

namespace evtr {

namespace {

typedef float v8 __attribute__((vector_size(32)));

// Sum of squares on the per-match path: a plain double loop is one long chain of dependent adds
// (about 5 us for 40 x 180). Compressed values are integers of at most C_k in magnitude, so
// float lanes add them exactly (each lane stays far below 2^24 for any realistic frame); the
// lanes are combined in double.
double energy_of(const FloatImage& image) noexcept {
  const float* p = image.data.data();
  const std::size_t n = image.data.size();
  v8 acc[4] = {};
  std::size_t i = 0;
  for (; i + 32 <= n; i += 32)
    for (std::size_t q = 0; q < 4; ++q) {
      v8 v;
      std::memcpy(&v, p + i + 8 * q, sizeof v);
      acc[q] += v * v;
    }
  double e = 0.0;
  for (std::size_t q = 0; q < 4; ++q)
    for (std::size_t l = 0; l < 8; ++l) e += static_cast<double>(acc[q][l]);
  for (; i < n; ++i) e += static_cast<double>(p[i]) * static_cast<double>(p[i]);
  return e;
}

}  // namespace

struct Matcher::Impl {
  MatchConfig config;
  int width = 0, height = 0;  // binary frames
  int cw = 0;                 // compressed width
  std::optional<FastCorrelator> fast;
  std::optional<ReferenceCorrelator> reference;
  std::optional<ConcatenatedCorrelator> concatenated;
  // Per-match scratch, sized in make(), so that a match does not allocate.
  FloatImage repeat;
  CorrelationCurves curves;
  std::vector<const TeachSpectrum*> spectra;
  std::vector<const FloatImage*> images;
};

Matcher::Matcher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Matcher::Matcher(Matcher&&) noexcept = default;
Matcher& Matcher::operator=(Matcher&&) noexcept = default;
Matcher::~Matcher() = default;

Result<Matcher> Matcher::make(const MatchConfig& config, int frame_width, int frame_height) {
  if (frame_width < 1 || frame_height < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("matcher: frame size {}x{} is empty", frame_width, frame_height));
  if (config.compress < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("matcher: compression C_k = {} must be at least 1", config.compress));
  if (config.compress > frame_width)
    return fail(ErrorCode::invalid_argument, fmt::format("matcher: compression C_k = {} is wider than the {}-column frame",
                                                         config.compress, frame_width));
  if (config.max_candidates < 1)
    return fail(ErrorCode::invalid_argument,
                fmt::format("matcher: max_candidates = {} must be at least 1", config.max_candidates));
  if (!std::isfinite(config.fov_rad) || config.fov_rad <= 0.0)
    return fail(ErrorCode::invalid_argument, fmt::format("matcher: field of view {} rad must be positive", config.fov_rad));
  switch (config.method) {
    case CorrelationMethod::fast:
    case CorrelationMethod::reference:
    case CorrelationMethod::concatenated:
    case CorrelationMethod::naive: break;
    default: return fail(ErrorCode::invalid_argument, "matcher: unknown correlation method");
  }
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->width = frame_width;
  impl->height = frame_height;
  impl->cw = frame_width / config.compress;
  const int cw = impl->cw, h = frame_height, s = config.max_candidates;
  // The correlators throw only when FFTW cannot plan or memory runs out; that is a run-time
  // failure of make(), not an exception for the caller.
  try {
    switch (config.method) {
      case CorrelationMethod::fast: impl->fast.emplace(cw, h, s, config.measure_plans); break;
      case CorrelationMethod::reference: impl->reference.emplace(cw, h); break;
      case CorrelationMethod::concatenated: impl->concatenated.emplace(cw, h, s); break;
      case CorrelationMethod::naive: break;
    }
    impl->repeat.reset(cw, h);
    impl->curves.resize(cw, s);
    impl->spectra.reserve(static_cast<std::size_t>(s));
    impl->images.reserve(static_cast<std::size_t>(s));
  } catch (const std::exception& e) {
    return fail(ErrorCode::state, fmt::format("matcher: cannot set up the correlator for {}x{}: {}", cw, h, e.what()));
  }
  return Matcher(std::move(impl));
}

int Matcher::compressed_width() const noexcept { return impl_->cw; }
const MatchConfig& Matcher::config() const noexcept { return impl_->config; }

Result<PreparedTeach> Matcher::prepare(FrameView teach) const {
  const Impl& m = *impl_;
  if (teach.width != m.width || teach.height != m.height || teach.data == nullptr)
    return fail(ErrorCode::invalid_argument, fmt::format("matcher: teach frame is {}x{}, expected {}x{}", teach.width,
                                                         teach.height, m.width, m.height));
  PreparedTeach p;
  compress_into(teach, m.config.compress, m.config.values, p.image);
  if (m.fast) {
    p.spectrum = m.fast->prepare(p.image);
  } else {
    // Other methods correlate the images; the spectrum carries only what the score needs.
    p.spectrum.width = p.image.width;
    p.spectrum.height = p.image.height;
    p.spectrum.energy = energy_of(p.image);
  }
  return p;
}

Result<void> Matcher::match(FrameView repeat, std::span<const PreparedTeach* const> candidates,
                            std::vector<CandidateMatch>& out, CorrelationCurves* curves) {
  Impl& m = *impl_;
  if (repeat.width != m.width || repeat.height != m.height || repeat.data == nullptr)
    return fail(ErrorCode::invalid_argument, fmt::format("matcher: repeat frame is {}x{}, expected {}x{}", repeat.width,
                                                         repeat.height, m.width, m.height));
  if (candidates.size() > static_cast<std::size_t>(m.config.max_candidates))
    return fail(ErrorCode::invalid_argument, fmt::format("matcher: {} candidates, at most {} configured",
                                                         candidates.size(), m.config.max_candidates));
  const bool need_spectrum = m.fast.has_value();
  for (std::size_t j = 0; j < candidates.size(); ++j) {
    const PreparedTeach* c = candidates[j];
    if (c == nullptr || c->image.width != m.cw || c->image.height != m.height ||
        c->spectrum.width != m.cw || c->spectrum.height != m.height ||
        (need_spectrum && c->spectrum.re.empty()))
      return fail(ErrorCode::invalid_argument,
                  fmt::format("matcher: candidate {} was not prepared by a matcher of this configuration", j));
  }

  compress_into(repeat, m.config.compress, m.config.values, m.repeat);
  const double repeat_energy = energy_of(m.repeat);
  CorrelationCurves& c = curves != nullptr ? *curves : m.curves;
  if (m.fast) {
    m.spectra.clear();
    for (const PreparedTeach* p : candidates) m.spectra.push_back(&p->spectrum);
    m.fast->correlate(m.repeat, std::span<const TeachSpectrum* const>(m.spectra), c);
  } else {
    m.images.clear();
    for (const PreparedTeach* p : candidates) m.images.push_back(&p->image);
    const std::span<const FloatImage* const> images(m.images);
    // The concatenated correlator plans on the first match with a new candidate count, which
    // can fail (memory); no exception may leave core.
    try {
      if (m.reference)
        m.reference->correlate(m.repeat, images, c);
      else if (m.concatenated)
        m.concatenated->correlate(m.repeat, images, c);
      else
        naive_correlate(m.repeat, images, c);
    } catch (const std::exception& e) {
      return fail(ErrorCode::state, fmt::format("matcher: correlation failed: {}", e.what()));
    }
  }

  out.resize(candidates.size());
  for (std::size_t j = 0; j < candidates.size(); ++j) {
    const Peak peak = find_peak(c.curve(static_cast<int>(j)), c.half);
    CandidateMatch& cm = out[j];
    cm.offset_px = peak.offset_px;
    cm.offset_subpx = peak.offset_subpx;
    cm.rho = peak.rho;
    cm.score = normalised_score(peak.rho, repeat_energy, candidates[j]->spectrum.energy);
    cm.theta_rad = offset_to_angle(m.config.subpixel ? peak.offset_subpx : peak.offset_px, m.cw, m.config.fov_rad);
  }
  return {};
}

}  // namespace evtr
