#pragma once
/// A run's per-match and per-step values (match latencies, best scores, XTE) kept exactly in
/// bounded memory, so that result.json's percentiles and standard deviation of a run of any
/// length are the figures a run that kept every value would give (DESIGN.md section 4: memory
/// is bounded however long a run).

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"

namespace evtr::app {

/// A stream of doubles: the newest (up to `buffer`) in memory, the others in a scratch file in
/// `dir`, opened when the buffer first fills and unlinked at once (it goes when closed, crash or
/// not). Gives every value back in order (replay) and exact nearest-rank percentiles: without a
/// file by nth_element, as percentile_nearest_rank(); with one by a radix selection over the
/// values' order-preserving 64-bit keys, 16 bits per pass over the file, until the values left
/// fit in memory. Memory: the buffer, and at the end a 512 KiB histogram. Single-threaded.
class SpilledValues {
 public:
  /// Values for `what` (named in errors), spilled to `dir` beyond `buffer` values (at least 1).
  SpilledValues(std::filesystem::path dir, std::string what, std::size_t buffer = kBuffer);
  SpilledValues(SpilledValues&&) noexcept = default;
  SpilledValues& operator=(SpilledValues&&) noexcept = default;

  /// One more value. A write that fails is kept as the error every later call returns.
  void add(double value) noexcept;
  /// Values added.
  std::uint64_t size() const noexcept { return spilled_ + buffer_.size(); }
  /// Values written to the scratch file so far.
  std::uint64_t spilled() const noexcept { return spilled_; }
  /// The nearest-rank p-th percentile (p in [0, 100]; 0 for no values): the value at
  /// nearest_rank_index(size(), p) in sorted order. Errors when the scratch file failed.
  Result<double> percentile(double p);
  /// Calls `f` with every value, in the order added. Errors when the scratch file failed.
  Result<void> replay(const std::function<void(double)>& f);

  /// Values kept in memory by default (256 KiB).
  static constexpr std::size_t kBuffer = 32768;

 private:
  struct Close {
    void operator()(std::FILE* f) const noexcept { std::fclose(f); }
  };
  Result<void> scan(const std::function<void(double)>& f);
  std::filesystem::path dir_;
  std::string what_;
  std::size_t capacity_;
  std::vector<double> buffer_;
  std::unique_ptr<std::FILE, Close> file_;
  std::uint64_t spilled_ = 0;
  std::optional<Error> error_;
};

}  // namespace evtr::app
