#include "evtr/hw/sim/parallel.hpp"

#include <chrono>

namespace evtr::sim {

namespace {
// Steps come every few hundred microseconds; a short spin avoids a futex round trip per step,
// the blocking wait after it keeps an idle simulator from burning a core.
constexpr auto kSpin = std::chrono::microseconds(50);

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}
}  // namespace

ForkJoin2::ForkJoin2(bool threaded) {
  if (threaded && std::thread::hardware_concurrency() >= 2) worker_ = std::thread([this] { loop(); });
}

ForkJoin2::~ForkJoin2() {
  if (!worker_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    stop_.store(true);
  }
  cv_.notify_all();
  worker_.join();
}

void ForkJoin2::start() noexcept {
  {
    std::lock_guard lock(mutex_);
    posted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_all();
}

void ForkJoin2::wait() noexcept {
  const std::uint64_t target = posted_.load(std::memory_order_relaxed);
  const auto until = std::chrono::steady_clock::now() + kSpin;
  while (finished_.load(std::memory_order_acquire) != target) {
    if (std::chrono::steady_clock::now() < until) {
      cpu_relax();
      continue;
    }
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return finished_.load(std::memory_order_acquire) == target; });
  }
}

void ForkJoin2::loop() noexcept {
  std::uint64_t seen = 0;
  for (;;) {
    const auto until = std::chrono::steady_clock::now() + kSpin;
    while (posted_.load(std::memory_order_acquire) == seen && !stop_.load(std::memory_order_relaxed)) {
      if (std::chrono::steady_clock::now() < until) {
        cpu_relax();
        continue;
      }
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [&] { return posted_.load(std::memory_order_acquire) != seen || stop_.load(); });
    }
    if (stop_.load()) return;
    seen = posted_.load(std::memory_order_acquire);
    fn_(ctx_, 1);
    {
      std::lock_guard lock(mutex_);
      finished_.store(seen, std::memory_order_release);
    }
    cv_.notify_all();
  }
}

}  // namespace evtr::sim
