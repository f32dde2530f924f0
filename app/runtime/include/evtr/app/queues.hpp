#pragma once
/// The runtime's queues (DESIGN.md section 4, docs/runtime.md). Every queue between threads is
/// one of three types, named by what it does when the consumer falls behind:
/// - NewestSlot: one slot, a new item replaces a waiting one (counted as dropped). Frames for
///   the matcher: an old frame is worth nothing once a newer one exists.
/// - DropRing: a bounded ring; a full ring refuses the new item and counts it. Data that may be
///   shed under overload but whose loss must show (camera events from a device callback).
/// - MustKeepQueue: bounded; a full queue blocks the producer until there is room, and a closed
///   one fails. Nothing is ever dropped (teach nodes, recordings).
/// All are thread-safe for one producer and one consumer (a mutex guards the items and counters).

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

namespace evtr::app {

/// What a queue reports in the runtime's snapshot.
struct QueueStats {
  std::string name;            ///< "frames", "nodes", ...
  std::string policy;          ///< "newest-wins", "drop-counted", "must-keep"
  std::size_t depth = 0;       ///< items waiting now
  std::size_t capacity = 0;    ///< most items it holds
  std::uint64_t pushed = 0;    ///< items offered so far
  std::uint64_t dropped = 0;   ///< items lost so far (replaced, or refused when full)
};

/// One slot; put() replaces a waiting item. Items are swapped in and out, so a producer and a
/// consumer that keep their buffers allocate nothing per item.
template <class T>
class NewestSlot {
 public:
  /// A slot named `name`; `initial` sizes the buffer that the first put() swaps out.
  explicit NewestSlot(std::string name, T initial = T{}) : name_(std::move(name)), slot_(std::move(initial)) {}

  /// Swaps `item` into the slot; `item` gets the slot's old buffer. A waiting item is dropped.
  void put_swap(T& item) {
    {
      std::lock_guard lock(mutex_);
      std::swap(slot_, item);
      if (full_) ++dropped_;
      full_ = true;
      ++pushed_;
    }
    cv_.notify_one();
  }
  /// Waits up to `timeout` for an item and swaps it into `out`; false on timeout or close().
  bool take_swap(T& out, std::chrono::microseconds timeout) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, timeout, [&] { return full_ || closed_; }) || !full_) return false;
    std::swap(slot_, out);
    full_ = false;
    return true;
  }
  /// Wakes the consumer for good (shutdown).
  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  /// The counters.
  QueueStats stats() const {
    std::lock_guard lock(mutex_);
    return {name_, "newest-wins", full_ ? 1u : 0u, 1, pushed_, dropped_};
  }

 private:
  std::string name_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  T slot_;
  bool full_ = false;
  bool closed_ = false;
  std::uint64_t pushed_ = 0, dropped_ = 0;
};

/// A bounded ring that refuses (and counts) items when full.
template <class T>
class DropRing {
 public:
  /// A ring of at most `capacity` (>= 1) items.
  DropRing(std::string name, std::size_t capacity) : name_(std::move(name)), capacity_(capacity < 1 ? 1 : capacity) {}

  /// Adds an item; false (and counted as dropped) when the ring is full.
  bool push(T item) {
    {
      std::lock_guard lock(mutex_);
      ++pushed_;
      if (items_.size() >= capacity_) {
        ++dropped_;
        return false;
      }
      items_.push_back(std::move(item));
    }
    cv_.notify_one();
    return true;
  }
  /// Waits up to `timeout` for the oldest item; none on timeout or once closed and empty.
  std::optional<T> pop(std::chrono::microseconds timeout) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, timeout, [&] { return !items_.empty() || closed_; }) || items_.empty()) return std::nullopt;
    T out = std::move(items_.front());
    items_.pop_front();
    return out;
  }
  /// Wakes the consumer; items already in the ring can still be popped.
  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  /// The counters.
  QueueStats stats() const {
    std::lock_guard lock(mutex_);
    return {name_, "drop-counted", items_.size(), capacity_, pushed_, dropped_};
  }

 private:
  std::string name_;
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<T> items_;
  bool closed_ = false;
  std::uint64_t pushed_ = 0, dropped_ = 0;
};

/// A bounded queue that never drops: a full queue blocks the producer, a closed one refuses.
template <class T>
class MustKeepQueue {
 public:
  /// A queue of at most `capacity` (>= 1) items.
  MustKeepQueue(std::string name, std::size_t capacity) : name_(std::move(name)), capacity_(capacity < 1 ? 1 : capacity) {}

  /// Adds an item, waiting while the queue is full; false only when the queue was closed (the
  /// item was not taken: the caller must fail loudly, never carry on as if it were stored).
  bool push(T item) {
    std::unique_lock lock(mutex_);
    space_.wait(lock, [&] { return items_.size() < capacity_ || closed_; });
    if (closed_) return false;
    items_.push_back(std::move(item));
    ++pushed_;
    lock.unlock();
    ready_.notify_one();
    return true;
  }
  /// Waits up to `timeout` for the oldest item; none on timeout or once closed and drained.
  std::optional<T> pop(std::chrono::microseconds timeout) {
    std::unique_lock lock(mutex_);
    if (!ready_.wait_for(lock, timeout, [&] { return !items_.empty() || closed_; }) || items_.empty()) return std::nullopt;
    T out = std::move(items_.front());
    items_.pop_front();
    lock.unlock();
    space_.notify_one();
    return out;
  }
  /// Refuses further pushes and wakes both sides; items already queued can still be popped.
  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
    space_.notify_all();
  }
  /// The counters (dropped is always 0).
  QueueStats stats() const {
    std::lock_guard lock(mutex_);
    return {name_, "must-keep", items_.size(), capacity_, pushed_, 0};
  }
  /// True once close() was called and every item was popped (the consumer may stop).
  bool drained() const {
    std::lock_guard lock(mutex_);
    return closed_ && items_.empty();
  }

 private:
  std::string name_;
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<T> items_;
  bool closed_ = false;
  std::uint64_t pushed_ = 0;
};

}  // namespace evtr::app
