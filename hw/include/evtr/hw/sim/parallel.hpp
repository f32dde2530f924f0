#pragma once
/// A two-way fork-join for the simulator's per-step work: the calling thread runs part 0 and one
/// persistent worker runs part 1. The parts write disjoint data, so results do not depend on
/// whether the worker exists (datasets stay byte-identical with one or two threads).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

namespace evtr::sim {

/// Owned by the Simulator; the worker thread lives as long as this object and only runs the
/// job handed to run(). The mutex protects the job hand-over (generation counters).
class ForkJoin2 {
 public:
  /// With `threaded` false, run() calls both parts on the calling thread.
  explicit ForkJoin2(bool threaded);
  ~ForkJoin2();
  ForkJoin2(const ForkJoin2&) = delete;
  ForkJoin2& operator=(const ForkJoin2&) = delete;

  /// Calls f(0) here and f(1) on the worker, and returns when both are done. Allocation-free.
  template <class F>
  void run(F& f) noexcept {
    if (!worker_.joinable()) {
      f(0);
      f(1);
      return;
    }
    fn_ = [](void* ctx, int part) { (*static_cast<F*>(ctx))(part); };
    ctx_ = &f;
    start();
    f(0);
    wait();
  }

  /// True when a worker thread exists.
  bool threaded() const noexcept { return worker_.joinable(); }

 private:
  void start() noexcept;
  void wait() noexcept;
  void loop() noexcept;

  void (*fn_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
  std::atomic<std::uint64_t> posted_{0};
  std::atomic<std::uint64_t> finished_{0};
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::condition_variable cv_;
  std::thread worker_;
};

}  // namespace evtr::sim
