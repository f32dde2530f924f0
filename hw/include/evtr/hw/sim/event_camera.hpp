#pragma once
/// The event camera model after ESIM and v2e (shared/reference/event-simulation.md): per-pixel
/// log-intensity threshold crossings with linear interpolation in time between renders,
/// fixed-pattern C+ / C-, refractory period, leak and shot noise.
///
/// Renders are coarser than the sensor (e.g. 320x180 for the 1280x720 IMX636): each render
/// pixel feeds a k x k block of sensor pixels, each with its own thresholds, reference level and
/// refractory state, so event counts and rates are those of the full sensor. A block is only
/// visited when its render pixel leaves the band in which none of its sensor pixels can fire,
/// which keeps the per-render cost at one log and two compares per render pixel.

#include <bit>
#include <cstdint>
#include <span>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"
#include "evtr/events/event.hpp"
#include "evtr/hw/sim/page_buffer.hpp"
#include "evtr/hw/sim/rng.hpp"

namespace evtr::sim {

/// Parameters of the event camera model (log units are natural-log intensity).
struct EventCameraConfig {
  double c_pos = 0.2;             ///< mean ON threshold (v2e's default)
  double c_neg = 0.2;             ///< mean OFF threshold
  double c_sigma = 0.03;          ///< per-pixel fixed-pattern standard deviation of each threshold
  double c_min = 0.01;            ///< thresholds are clamped to at least this
  TimeUs refractory_us = 100;     ///< a pixel fires at most once in this time (events inside are dropped)
  double leak_hz = 0.02;          ///< leak ON events per pixel per second (v2e's reference drift)
  double shot_noise_hz = 0.01;    ///< shot noise events per pixel per second (either polarity)
  double log_eps = 0.001;         ///< L = ln(eps + I), intensity I in [0, 1]
  std::uint64_t seed = 1;         ///< fixed pattern and noise seed

  /// Daylight / artificial light preset.
  static EventCameraConfig day() noexcept { return {}; }
  /// Night preset: noisier thresholds, more leak and ten times the shot noise (0.1 Hz per
  /// pixel is already 0.09 Mev/s on the IMX636, several percent of a 100,000-event window).
  static EventCameraConfig night() noexcept {
    EventCameraConfig c;
    c.c_sigma = 0.05;
    c.leak_hz = 0.05;
    c.shot_noise_hz = 0.1;
    return c;
  }
};

/// Counters of the model.
struct EventCameraStats {
  std::uint64_t signal = 0;          ///< threshold-crossing events emitted
  std::uint64_t noise = 0;           ///< shot-noise and leak events emitted
  std::uint64_t refractory_dropped = 0;  ///< events suppressed by the refractory period
};

/// ln(x) for x > 0 (normal floats) to about 3e-5: the model takes one per render pixel per
/// step, and this form vectorises where std::log does not.
inline float fast_ln(float x) noexcept {
  const std::uint32_t b = std::bit_cast<std::uint32_t>(x);
  const float e = static_cast<float>(static_cast<int>((b >> 23) & 0xffu) - 127);
  const float m = std::bit_cast<float>((b & 0x007fffffu) | 0x3f800000u);
  const float t = (m - 1.0f) / (m + 1.0f);
  const float t2 = t * t;
  const float p = 2.0f * t * (1.0f + t2 * (1.0f / 3.0f + t2 * (1.0f / 5.0f + t2 * (1.0f / 7.0f))));
  return e * 0.69314718f + p;
}

/// The simulated sensor. Single-threaded; allocation-free after the first steps (warm-up).
class EventCamera {
 public:
  /// `sensor` must be an integer multiple k of the render size in both directions.
  static Result<EventCamera> make(Geometry sensor, int render_width, int render_height,
                                  const EventCameraConfig& config);

  /// Sets every pixel's reference to the log intensity of `linear` at time t_us (no events).
  void reset(std::span<const float> linear, TimeUs t_us) noexcept;

  /// Advances to t_us with the new render `linear`, appending the events of (previous time,
  /// t_us] to `out` in time order. t_us must be after the previous time.
  void step(std::span<const float> linear, TimeUs t_us, std::vector<Event>& out);

  /// step() in two halves for two threads: detect() the threshold crossings of the render
  /// columns [c0, c1) into part 0 or 1 (disjoint column ranges may run concurrently), then
  /// finish() once on one thread: noise, ordering, clock. Same events as step().
  void detect(std::span<const float> linear, TimeUs t_us, int c0, int c1, int part) noexcept;
  /// See detect().
  void finish(TimeUs t_us, std::vector<Event>& out);

  /// Sensor geometry.
  Geometry geometry() const noexcept { return sensor_; }
  /// Sensor pixels per render pixel along each axis.
  int block() const noexcept { return k_; }
  /// Counters so far.
  const EventCameraStats& stats() const noexcept { return stats_; }
  /// Time of the last reset() or step().
  TimeUs time_us() const noexcept { return t_us_; }
  /// The configuration.
  const EventCameraConfig& config() const noexcept { return config_; }

 private:
  EventCamera() = default;
  // Per-thread output of a step (parts 0 and 1: columns; part 2: noise).
  struct Part {
    std::vector<Event> scratch;
    std::vector<std::uint32_t> due;  // render pixels of the current row that must be visited
    std::uint64_t signal = 0, noise = 0, dropped = 0;
  };
  void process_block(std::size_t p, float l0, float l1, TimeUs t0, TimeUs dt, Part& pt) noexcept;
  void reset_last() noexcept;
  bool emit(std::size_t sensor_index_block_major, TimeUs t, bool on, Part& pt) noexcept;
  bool emit_at(std::size_t i, std::uint32_t x, std::uint32_t y, TimeUs t, bool on, Part& pt) noexcept {
    if (t - last_[i] < config_.refractory_us) {
      ++pt.dropped;
      return false;
    }
    last_[i] = t;
    pt.scratch.push_back(Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), static_cast<std::uint8_t>(on ? 1 : 0)});
    return true;
  }
  void add_noise(TimeUs t0, TimeUs t1, Part& pt) noexcept;
  std::size_t block_major(std::uint32_t x, std::uint32_t y) const noexcept;

  EventCameraConfig config_;
  Geometry sensor_{};
  int w_ = 0, h_ = 0, k_ = 1;
  std::size_t kk_ = 1;
  TimeUs t_us_ = 0;
  std::vector<float> l_prev_, l_new_, lo_, hi_;   // per render pixel
  // Per sensor pixel, block-major, so one visit of render pixel p reads five adjacent cache
  // lines (k = 4): state_[p * 3kk ...] holds the block's reference levels, then its C+, then its
  // C-; last_[p * kk ...] each pixel's last event time.
  PageBuffer<float> state_;
  PageBuffer<TimeUs> last_;
  Part parts_[3];                                 // this step's events, unsorted
  std::vector<Event> sorted_;                     // this step's events, sorted (grows only)
  std::vector<std::uint32_t> counts_;             // counting sort buckets
  Rng noise_rng_{1};
  double next_shot_s_ = 0.0, next_leak_s_ = 0.0;
  EventCameraStats stats_;
};

}  // namespace evtr::sim
