#pragma once
// Progress lines on stderr for long work: shown on a terminal (or when EVTR_PROGRESS=1), at most
// a few times a second, and cleared when done, so pipes and logs stay clean.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "commands.hpp"

namespace evtr::cli {

/// A throttled "what: 42% (n of total)" line on stderr.
class Progress {
 public:
  /// `total` 0 means unknown (counts are shown without a percentage).
  Progress(std::string what, std::uint64_t total)
      : what_(std::move(what)), total_(total),
        enabled_(stderr_is_tty() || (std::getenv("EVTR_PROGRESS") && std::string(std::getenv("EVTR_PROGRESS")) == "1")) {}

  /// Reports `done` units; prints only if 250 ms passed since the last line.
  void update(std::uint64_t done) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(250)) return;
    last_ = now;
    shown_ = true;
    if (total_ > 0)
      std::fprintf(stderr, "\r%s: %5.1f%%", what_.c_str(), 100.0 * static_cast<double>(done) / static_cast<double>(total_));
    else
      std::fprintf(stderr, "\r%s: %llu", what_.c_str(), static_cast<unsigned long long>(done));
    std::fflush(stderr);
  }

  /// Clears the line.
  void done() {
    if (shown_) std::fprintf(stderr, "\r%*s\r", static_cast<int>(what_.size()) + 12, "");
    shown_ = false;
  }

 private:
  std::string what_;
  std::uint64_t total_;
  bool enabled_;
  bool shown_ = false;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace evtr::cli
