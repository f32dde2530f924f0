#pragma once
/// An event camera whose driver delivers events on a thread of its own (a camera SDK's callback,
/// such as OpenEB's for the EVK4), as an EventSource (docs/runtime.md, "Devices"). The device's
/// thread push()es each batch; the runtime's source thread reads them with read_for(), which
/// waits at most a timeout and stops waiting when cancelled, so an unplugged camera leaves it
/// with "no data yet" (not the end of the stream) instead of blocking it for good.
/// Between the two is a bounded ring of events with DropRing's policy (queues.hpp): a batch that
/// does not fit is refused and counted, so a reader that falls behind sheds data and the loss shows.
/// Thread contract: push(), close() and fail() from the device's thread; read(), read_for(),
/// at_end(), stats() and take_triggers() from the reader's; dropped() from any.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "evtr/events/event_source.hpp"

namespace evtr::hw {

class PushedEventSource final : public EventSource {
 public:
  /// A source named `name` (for messages: "evk4:00050423") of `geometry`, holding up to
  /// `capacity` events (at least 1) between the device and the reader.
  PushedEventSource(std::string name, Geometry geometry, Encoding encoding, std::size_t capacity);

  /// Device thread: appends `events` (in time order) when they all fit, and wakes the reader;
  /// otherwise the batch is refused whole and counted in dropped(). False when refused, or
  /// after close() or fail().
  bool push(std::span<const Event> events);
  /// Device thread: no more events will come; the reader gets what is queued, then the end.
  void close();
  /// Device thread: the device failed; the reader gets what is queued, then `error` (which ends
  /// the stream).
  void fail(Error error);

  Geometry geometry() const noexcept override { return geometry_; }
  Encoding encoding() const noexcept override { return encoding_; }
  /// Blocks until there are events or the stream ends (0 only at the end).
  Result<std::size_t> read(std::span<Event> out) override;
  /// Waits at most `timeout` (polling `cancel` every millisecond) for events: ReadStatus::data
  /// with what there was, no_data when the timeout passed or `cancel` was set first, end once
  /// the device closed the stream and everything queued was read.
  Result<TimedRead> read_for(std::span<Event> out, std::chrono::microseconds timeout, const std::atomic<bool>* cancel) override;
  bool at_end() const noexcept override { return at_end_; }
  SourceStats stats() const noexcept override { return stats_; }
  void take_triggers(std::vector<TriggerEvent>&) override {}  ///< no triggers on this path
  const std::string& name() const noexcept override { return name_; }

  /// Events refused because the ring was full (any thread).
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  // Moves up to out.size() queued events to `out` (mutex_ held); 0 when none is queued.
  std::size_t take(std::span<Event> out);
  // What read_for() returns once the wait is over (mutex_ held).
  Result<TimedRead> finish(std::span<Event> out);

  std::string name_;
  Geometry geometry_;
  Encoding encoding_;
  mutable std::mutex mutex_;  // guards ring_, head_, size_, closed_, error_
  std::condition_variable cv_;
  std::vector<Event> ring_;
  std::size_t head_ = 0, size_ = 0;
  bool closed_ = false;
  std::optional<Error> error_;
  std::atomic<std::uint64_t> dropped_{0};
  // Reader only.
  bool at_end_ = false;
  SourceStats stats_;
};

}  // namespace evtr::hw
