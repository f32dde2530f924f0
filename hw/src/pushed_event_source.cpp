#include "evtr/hw/pushed_event_source.hpp"

#include <algorithm>

namespace evtr::hw {

PushedEventSource::PushedEventSource(std::string name, Geometry geometry, Encoding encoding, std::size_t capacity)
    : name_(std::move(name)), geometry_(geometry), encoding_(encoding), ring_(std::max<std::size_t>(1, capacity)) {}

bool PushedEventSource::push(std::span<const Event> events) {
  {
    std::lock_guard lock(mutex_);
    if (closed_ || error_) return false;
    if (events.size() > ring_.size() - size_) {
      dropped_.fetch_add(events.size(), std::memory_order_relaxed);
      return false;
    }
    for (const Event& e : events) ring_[(head_ + size_++) % ring_.size()] = e;
  }
  cv_.notify_one();
  return true;
}

void PushedEventSource::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

void PushedEventSource::fail(Error error) {
  {
    std::lock_guard lock(mutex_);
    if (!error_) error_ = std::move(error);
  }
  cv_.notify_all();
}

std::size_t PushedEventSource::take(std::span<Event> out) {
  const std::size_t n = std::min(out.size(), size_);
  for (std::size_t i = 0; i < n; ++i) out[i] = ring_[(head_ + i) % ring_.size()];
  head_ = (head_ + n) % ring_.size();
  size_ -= n;
  stats_.events += n;
  return n;
}

Result<TimedRead> PushedEventSource::finish(std::span<Event> out) {
  if (at_end_) return TimedRead{0, ReadStatus::end};
  if (out.empty()) return TimedRead{0, ReadStatus::no_data};  // changes nothing
  if (size_ > 0) return TimedRead{take(out), ReadStatus::data};
  if (error_) {
    at_end_ = true;
    return std::unexpected(*error_);
  }
  if (closed_ && size_ == 0) {
    at_end_ = true;
    return TimedRead{0, ReadStatus::end};
  }
  return TimedRead{0, ReadStatus::no_data};
}

Result<TimedRead> PushedEventSource::read_for(std::span<Event> out, std::chrono::microseconds timeout,
                                              const std::atomic<bool>* cancel) {
  std::unique_lock lock(mutex_);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const auto ready = [&] { return at_end_ || size_ > 0 || closed_ || error_.has_value(); };
  // The cancel flag belongs to the caller and wakes nobody: it is looked at every millisecond.
  while (!out.empty() && !ready() && !(cancel != nullptr && cancel->load(std::memory_order_relaxed))) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) break;
    cv_.wait_for(lock, std::min<std::chrono::steady_clock::duration>(deadline - now, std::chrono::milliseconds(1)), ready);
  }
  return finish(out);
}

Result<std::size_t> PushedEventSource::read(std::span<Event> out) {
  std::unique_lock lock(mutex_);
  if (!out.empty()) cv_.wait(lock, [&] { return at_end_ || size_ > 0 || closed_ || error_.has_value(); });
  auto r = finish(out);
  if (!r) return std::unexpected(r.error());
  return r->events;
}

}  // namespace evtr::hw
