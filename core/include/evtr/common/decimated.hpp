#pragma once
/// A stream thinned to a bounded, evenly spaced series (the data of a plot of a run of any
/// length).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace evtr {

/// Keeps every k-th item of a stream, at most `capacity` of them: when full, every other kept
/// item is dropped and k doubles. The kept items stay evenly spaced over the whole stream, and
/// every item is kept while the stream is shorter than the capacity. Memory is reserved at
/// construction and never grows.
template <class T>
class Decimated {
 public:
  /// At most `capacity` items (at least 2).
  explicit Decimated(std::size_t capacity = 4096) : capacity_(std::max<std::size_t>(2, capacity)) { items_.reserve(capacity_); }

  /// The next item of the stream.
  void push(const T& item) {
    const std::uint64_t i = seen_++;
    if (i % stride_ == 0) {
      if (items_.size() == capacity_) {  // keep the items at multiples of twice the stride
        std::size_t w = 0;
        for (std::size_t r = 0; r < items_.size(); r += 2) items_[w++] = items_[r];
        items_.resize(w);
        stride_ *= 2;
      }
      if (i % stride_ == 0) {
        items_.push_back(item);
        last_kept_ = true;
      } else {
        last_kept_ = false;
      }
    } else {
      last_kept_ = false;
    }
    last_ = item;
  }
  /// The kept items, then the stream's last item when it was not kept (so a series ends where
  /// the stream did).
  std::vector<T> series() const {
    std::vector<T> out(items_);
    if (last_ && !last_kept_) out.push_back(*last_);
    return out;
  }
  /// Items pushed so far.
  std::uint64_t seen() const noexcept { return seen_; }
  /// One item kept per this many pushed.
  std::uint64_t stride() const noexcept { return stride_; }

 private:
  std::size_t capacity_;
  std::vector<T> items_;
  std::optional<T> last_;
  bool last_kept_ = false;
  std::uint64_t seen_ = 0;
  std::uint64_t stride_ = 1;
};

}  // namespace evtr
