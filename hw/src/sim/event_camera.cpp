#include "evtr/hw/sim/event_camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace evtr::sim {

Result<EventCamera> EventCamera::make(Geometry sensor, int render_width, int render_height,
                                      const EventCameraConfig& config) {
  if (render_width <= 0 || render_height <= 0 || sensor.width <= 0 || sensor.height <= 0)
    return fail(ErrorCode::invalid_argument, "event camera: sizes must be positive");
  if (sensor.width % render_width != 0 || sensor.height % render_height != 0 ||
      sensor.width / render_width != sensor.height / render_height)
    return fail(ErrorCode::invalid_argument, "event camera: the sensor (" + std::to_string(sensor.width) + "x" +
                                                 std::to_string(sensor.height) + ") must be the same integer multiple of the render size (" +
                                                 std::to_string(render_width) + "x" + std::to_string(render_height) + ") in both directions");
  if (!(config.c_pos > 0) || !(config.c_neg > 0) || config.c_sigma < 0 || config.c_min <= 0 || config.refractory_us < 0 ||
      config.leak_hz < 0 || config.shot_noise_hz < 0 || !(config.log_eps > 0))
    return fail(ErrorCode::invalid_argument, "event camera: thresholds must be > 0, rates and sigma >= 0");
  EventCamera cam;
  cam.config_ = config;
  cam.sensor_ = sensor;
  cam.w_ = render_width;
  cam.h_ = render_height;
  cam.k_ = sensor.width / render_width;
  cam.kk_ = static_cast<std::size_t>(cam.k_) * static_cast<std::size_t>(cam.k_);
  const std::size_t n = static_cast<std::size_t>(render_width) * static_cast<std::size_t>(render_height);
  const std::size_t ns = n * cam.kk_;
  cam.l_prev_.assign(n, 0.0f);
  cam.l_new_.assign(n, 0.0f);
  cam.lo_.assign(n, 0.0f);
  cam.hi_.assign(n, 0.0f);
  cam.state_ = PageBuffer<float>(3 * ns);
  cam.last_ = PageBuffer<TimeUs>(ns);
  cam.reset_last();
  Rng fpn(hash_mix(config.seed, 0xF1E1D));
  const std::size_t kk = cam.kk_;
  for (std::size_t i = 0; i < ns; ++i) {  // the same draws, in the same order, as one C+ / C- pair per pixel
    float* block = cam.state_.data() + (i / kk) * 3 * kk;
    block[kk + i % kk] = static_cast<float>(std::max(config.c_min, config.c_pos + config.c_sigma * fpn.normal()));
    block[2 * kk + i % kk] = static_cast<float>(std::max(config.c_min, config.c_neg + config.c_sigma * fpn.normal()));
  }
  cam.noise_rng_ = Rng(hash_mix(config.seed, 0x5407));
  for (auto& pt : cam.parts_) {
    pt.scratch.reserve(1 << 16);
    pt.due.reserve(static_cast<std::size_t>(render_width));
  }
  cam.counts_.reserve(1 << 16);
  return cam;
}

std::size_t EventCamera::block_major(std::uint32_t x, std::uint32_t y) const noexcept {
  const auto k = static_cast<std::uint32_t>(k_);
  const std::size_t p = static_cast<std::size_t>(y / k) * static_cast<std::size_t>(w_) + (x / k);
  return p * kk_ + static_cast<std::size_t>((y % k) * k + (x % k));
}

void EventCamera::reset_last() noexcept {
  std::fill(last_.data(), last_.data() + last_.size(), std::numeric_limits<TimeUs>::min() / 2);  // never fired
}

void EventCamera::reset(std::span<const float> linear, TimeUs t_us) noexcept {
  const auto eps = static_cast<float>(config_.log_eps);
  for (std::size_t p = 0; p < l_prev_.size(); ++p) {
    const float l = fast_ln(eps + std::max(0.0f, linear[p]));
    l_prev_[p] = l;
    float* ref = state_.data() + p * 3 * kk_;
    const float* cp = ref + kk_;
    const float* cm = ref + 2 * kk_;
    float lo = -1e30f, hi = 1e30f;
    for (std::size_t s = 0; s < kk_; ++s) {
      ref[s] = l;
      lo = std::max(lo, l - cm[s]);
      hi = std::min(hi, l + cp[s]);
    }
    lo_[p] = lo;
    hi_[p] = hi;
  }
  reset_last();
  t_us_ = t_us;
  const auto ns = static_cast<double>(last_.size());
  next_shot_s_ = to_seconds(t_us) + (config_.shot_noise_hz > 0 ? noise_rng_.exponential() / (config_.shot_noise_hz * ns) : 1e30);
  next_leak_s_ = to_seconds(t_us) + (config_.leak_hz > 0 ? noise_rng_.exponential() / (config_.leak_hz * ns) : 1e30);
}

bool EventCamera::emit(std::size_t i, TimeUs t, bool on, Part& pt) noexcept {
  const std::size_t p = i / kk_, s = i % kk_;
  const auto k = static_cast<std::size_t>(k_);
  return emit_at(i, static_cast<std::uint32_t>((p % static_cast<std::size_t>(w_)) * k + s % k),
                 static_cast<std::uint32_t>((p / static_cast<std::size_t>(w_)) * k + s / k), t, on, pt);
}

void EventCamera::process_block(std::size_t p, float l0, float l1, TimeUs t0, TimeUs dt, Part& pt) noexcept {
  const float dl = l1 - l0;
  const double inv = dl != 0.0f ? static_cast<double>(dt) / static_cast<double>(dl) : 0.0;
  const auto k = static_cast<std::uint32_t>(k_);
  const auto x0 = static_cast<std::uint32_t>(p % static_cast<std::size_t>(w_)) * k;
  const auto y0 = static_cast<std::uint32_t>(p / static_cast<std::size_t>(w_)) * k;
  const auto dtd = static_cast<double>(dt);
  float lo = -1e30f, hi = 1e30f;
  float* __restrict refs = state_.data() + p * 3 * kk_;
  const float* __restrict cps = refs + kk_;
  const float* __restrict cms = refs + 2 * kk_;
  std::size_t i = p * kk_;
  std::size_t s = 0;
  for (std::uint32_t sy = 0; sy < k; ++sy)
    for (std::uint32_t sx = 0; sx < k; ++sx, ++i, ++s) {
      float ref = refs[s];
      if (dl > 0.0f) {
        const float c = cps[s];
        while (l1 >= ref + c) {
          ref += c;
          const double off = std::clamp(static_cast<double>(ref - l0) * inv, 1.0, dtd);
          if (emit_at(i, x0 + sx, y0 + sy, t0 + static_cast<TimeUs>(off + 0.5), true, pt)) ++pt.signal;
        }
      } else if (dl < 0.0f) {
        const float c = cms[s];
        while (l1 <= ref - c) {
          ref -= c;
          const double off = std::clamp(static_cast<double>(ref - l0) * inv, 1.0, dtd);
          if (emit_at(i, x0 + sx, y0 + sy, t0 + static_cast<TimeUs>(off + 0.5), false, pt)) ++pt.signal;
        }
      }
      refs[s] = ref;
      lo = std::max(lo, ref - cms[s]);
      hi = std::min(hi, ref + cps[s]);
    }
  lo_[p] = lo;
  hi_[p] = hi;
}

void EventCamera::add_noise(TimeUs t0, TimeUs t1, Part& pt) noexcept {
  const double end_s = to_seconds(t1);
  const auto ns = static_cast<std::uint32_t>(last_.size());
  const auto sw = static_cast<std::uint32_t>(sensor_.width);
  auto draw = [&](double& next_s, double rate_per_pixel, bool leak) {
    if (rate_per_pixel <= 0) return;
    const double total = rate_per_pixel * static_cast<double>(ns);
    while (next_s <= end_s) {
      const TimeUs t = std::clamp<TimeUs>(static_cast<TimeUs>(std::ceil(next_s * 1e6)), t0 + 1, t1);
      const std::uint32_t pix = noise_rng_.below(ns);
      const bool on = leak ? true : (noise_rng_.next() >> 63) != 0;
      if (emit(block_major(pix % sw, pix / sw), t, on, pt)) ++pt.noise;
      next_s += noise_rng_.exponential() / total;
    }
  };
  draw(next_shot_s_, config_.shot_noise_hz, false);
  draw(next_leak_s_, config_.leak_hz, true);
}

void EventCamera::detect(std::span<const float> linear, TimeUs t_us, int c0, int c1, int part) noexcept {
  const TimeUs t0 = t_us_;
  const TimeUs dt = t_us - t0;
  if (dt <= 0) return;
  Part& pt = parts_[static_cast<std::size_t>(part)];
  pt.scratch.clear();
  const auto eps = static_cast<float>(config_.log_eps);
  const auto n = static_cast<std::size_t>(c1 - c0);
  float* __restrict ln = l_new_.data() + static_cast<std::size_t>(c0);  // this part's columns of the row
  for (int y = 0; y < h_; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(w_);
    const float* __restrict lin = linear.data() + row + static_cast<std::size_t>(c0);
    float* __restrict lrow = ln + row;
    for (std::size_t i = 0; i < n; ++i) lrow[i] = fast_ln(eps + std::max(0.0f, lin[i]));
    // Find the blocks to visit and prefetch their state (scattered over tens of MB: the misses
    // were most of the model's cost), then visit them in pixel order.
    pt.due.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t p = row + static_cast<std::size_t>(c0) + i;
      const float l1 = lrow[i];
      if (l1 > hi_[p] || l1 < lo_[p]) {
        pt.due.push_back(static_cast<std::uint32_t>(p));
        const char* st = reinterpret_cast<const char*>(state_.data() + p * 3 * kk_);
        for (std::size_t b = 0; b < 3 * kk_ * sizeof(float); b += 64) __builtin_prefetch(st + b, 1);
        const char* la = reinterpret_cast<const char*>(last_.data() + p * kk_);
        for (std::size_t b = 0; b < kk_ * sizeof(TimeUs); b += 64) __builtin_prefetch(la + b, 1);
      } else {
        l_prev_[p] = l1;
      }
    }
    for (const std::uint32_t p : pt.due) {
      process_block(p, l_prev_[p], l_new_[p], t0, dt, pt);
      l_prev_[p] = l_new_[p];
    }
  }
}

void EventCamera::finish(TimeUs t_us, std::vector<Event>& out) {
  const TimeUs t0 = t_us_;
  const TimeUs dt = t_us - t0;
  if (dt <= 0) return;
  Part& noise = parts_[2];
  noise.scratch.clear();
  add_noise(t0, t_us, noise);
  t_us_ = t_us;
  for (Part& pt : parts_) {
    stats_.signal += pt.signal;
    stats_.noise += pt.noise;
    stats_.refractory_dropped += pt.dropped;
    pt.signal = pt.noise = pt.dropped = 0;
  }

  // Counting sort by timestamp: O(events + dt), stable, so equal times keep the order of the
  // parts (left columns, right columns, noise) and, within a part, pixel order.
  const auto buckets = static_cast<std::size_t>(dt) + 1;
  counts_.assign(buckets + 1, 0u);
  std::size_t total = 0;
  for (const Part& pt : parts_) {
    for (const Event& e : pt.scratch) ++counts_[static_cast<std::size_t>(e.t_us - t0)];
    total += pt.scratch.size();
  }
  std::uint32_t sum = 0;
  for (auto& c : counts_) {
    const std::uint32_t v = c;
    c = sum;
    sum += v;
  }
  if (sorted_.size() < total) sorted_.resize(total);
  for (const Part& pt : parts_)
    for (const Event& e : pt.scratch) sorted_[counts_[static_cast<std::size_t>(e.t_us - t0)]++] = e;
  out.insert(out.end(), sorted_.begin(), sorted_.begin() + static_cast<std::ptrdiff_t>(total));
}

void EventCamera::step(std::span<const float> linear, TimeUs t_us, std::vector<Event>& out) {
  detect(linear, t_us, 0, w_, 0);
  finish(t_us, out);
}

}  // namespace evtr::sim
