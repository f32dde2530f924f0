#include <algorithm>

#include <fmt/format.h>

#include "evtr/hw/evk4/camera.hpp"

namespace evtr::evk4 {

Result<std::unique_ptr<LiveCamera>> LiveCamera::open(CameraOpener opener, const std::string& serial, const CameraSettings& settings,
                                                     const Clock& clock, LiveCameraOptions options) {
  if (auto ok = check(settings); !ok) return std::unexpected(ok.error());
  auto biases = effective_biases(settings);
  if (!biases) return std::unexpected(biases.error());
  std::unique_ptr<LiveCamera> cam(new LiveCamera(std::move(opener), serial, settings, *biases, clock, options));
  if (auto ok = cam->start_device(); !ok) return std::unexpected(ok.error());
  return cam;
}

LiveCamera::LiveCamera(CameraOpener opener, std::string serial, CameraSettings settings, Biases biases, const Clock& clock,
                       LiveCameraOptions options)
    : opener_(std::move(opener)),
      serial_(std::move(serial)),
      settings_(std::move(settings)),
      biases_(biases),
      clock_(clock),
      options_(options),
      sync_(options.sync_window_us) {}

LiveCamera::~LiveCamera() {
  if (device_) device_->stop();  // no callback after this
}

Result<void> LiveCamera::start_device() {
  auto device = opener_(serial_, settings_, biases_);
  if (!device) return std::unexpected(device.error());
  auto ring = std::make_unique<hw::PushedEventSource>("evk4 " + (*device)->info().serial, (*device)->info().geometry, Encoding::evt3,
                                                      options_.capacity_events);
  {
    std::lock_guard lock(mutex_);
    if (ring_) dropped_before_ += ring_->dropped();
    ring_ = std::move(ring);
    info_ = (*device)->info();
    why_lost_.clear();
  }
  sync_.reset();  // the device thread is not running: no race
  lost_.store(false);
  if (auto ok = (*device)->start([this](std::span<const Event> ev) { on_events(ev); }, [this](const std::string& why) { on_error(why); });
      !ok)
    return std::unexpected(ok.error());
  device_ = std::move(*device);
  connected_.store(true);
  return {};
}

void LiveCamera::on_events(std::span<const Event> events) {
  if (events.empty()) return;
  sync_.observe(events.back().t_us, clock_.now_us());
  mapped_.assign(events.begin(), events.end());
  for (Event& e : mapped_) e.t_us = sync_.to_host(e.t_us);
  ring_->push(mapped_);  // refused whole when full: counted by the ring
  received_.fetch_add(events.size(), std::memory_order_relaxed);
}

void LiveCamera::on_error(const std::string& why) {
  {
    std::lock_guard lock(mutex_);
    why_lost_ = why;
  }
  lost_.store(true);
  ring_->close();
}

void LiveCamera::take_until(TimeUs t_us, std::vector<Event>& out) {
  if (device_) {
    // Out of the ring only what fits beside the events still waiting: a runtime that falls
    // behind leaves the ring full, and the ring refuses (and counts) the camera's next batches,
    // instead of this side growing without bound.
    while (pending_.size() < options_.capacity_events) {
      read_buf_.resize(std::min<std::size_t>(1 << 16, options_.capacity_events - pending_.size()));
      auto r = ring_->read_for(read_buf_, std::chrono::microseconds(0), nullptr);
      if (!r || r->status != ReadStatus::data) break;
      pending_.insert(pending_.end(), read_buf_.begin(), read_buf_.begin() + static_cast<std::ptrdiff_t>(r->events));
    }
    if (lost_.load()) {  // everything it sent before going is in pending_
      device_->stop();
      device_.reset();
      connected_.store(false);
      next_retry_us_ = clock_.now_us() + options_.retry_us;
    }
  } else if (clock_.now_us() >= next_retry_us_) {
    if (auto ok = start_device(); ok) {
      reopened_.fetch_add(1);
    } else {
      std::lock_guard lock(mutex_);
      why_lost_ = ok.error().message;
      next_retry_us_ = clock_.now_us() + options_.retry_us;
    }
  }
  const auto end = std::upper_bound(pending_.begin(), pending_.end(), t_us, [](TimeUs t, const Event& e) { return t < e.t_us; });
  out.insert(out.end(), pending_.begin(), end);
  pending_.erase(pending_.begin(), end);
}

std::uint64_t LiveCamera::dropped() const noexcept {
  std::lock_guard lock(mutex_);
  return dropped_before_ + (ring_ ? ring_->dropped() : 0);
}

CameraInfo LiveCamera::info() const {
  std::lock_guard lock(mutex_);
  return info_;
}

std::map<std::string, std::string> LiveCamera::settings_in_force() const {
  const CameraInfo i = info();
  return describe(biases_, settings_, i.serial, i.firmware);
}

std::string LiveCamera::status() const {
  const std::uint64_t lost = dropped();
  const TimeUs now = clock_.now_us();
  const std::uint64_t n = received_.load(std::memory_order_relaxed);
  std::lock_guard lock(mutex_);
  const std::string name = "evk4 " + (info_.serial.empty() ? serial_ : info_.serial);
  if (!connected_.load())
    return fmt::format("{}: unplugged ({}); looking for it every {:g} s", name, why_lost_.empty() ? "gone" : why_lost_,
                       to_seconds(options_.retry_us));
  // A rate over the last second or more, updated by whoever asks (the snapshot does, often).
  if (rate_t0_us_ < 0) rate_t0_us_ = now, rate_n0_ = n;
  if (now - rate_t0_us_ >= 1'000'000) {
    rate_ev_s_ = static_cast<double>(n - rate_n0_) / to_seconds(now - rate_t0_us_);
    rate_t0_us_ = now;
    rate_n0_ = n;
  }
  return fmt::format("{}: {:.1f} Mev/s, {} dropped", name, rate_ev_s_ / 1e6, lost);
}

}  // namespace evtr::evk4
