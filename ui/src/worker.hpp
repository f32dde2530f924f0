#pragma once
// The GUI's worker thread: whatever could block the UI thread (listing the maps folder, loading a
// map and decoding its frames, writing the config) runs here. A job returns an `apply` closure
// that the UI thread runs at its next frame, so results reach the UI's state on its own thread
// and nothing is shared but the two queues.

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace evtr::ui {

/// One worker thread. Owned by the UI thread; post() and drain() are called from it, the jobs
/// run on the worker; the destructor runs what is still queued, then joins. The mutex protects
/// both queues and the stop flag.
class Worker {
 public:
  /// What the UI thread runs with a job's result.
  using Apply = std::function<void()>;
  /// A job: runs on the worker, returns what the UI thread applies (may be empty).
  using Job = std::function<Apply()>;

  Worker() : thread_([this] { loop(); }) {}
  ~Worker() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  /// Queues a job.
  void post(Job job) {
    {
      std::lock_guard lock(mutex_);
      jobs_.push_back(std::move(job));
      ++pending_;
    }
    cv_.notify_one();
  }
  /// Runs the results that are ready (UI thread); returns how many.
  std::size_t drain() {
    std::vector<Apply> ready;
    {
      std::lock_guard lock(mutex_);
      ready.swap(done_);
    }
    for (Apply& a : ready)
      if (a) a();
    return ready.size();
  }
  /// Jobs queued, running or with results not yet drained.
  std::size_t pending() const {
    std::lock_guard lock(mutex_);
    return pending_;
  }

 private:
  void loop() {
    for (;;) {
      Job job;
      {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
        if (jobs_.empty()) return;  // stopping, and every job queued has run (a Save is never lost)
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      Apply apply = job();
      std::lock_guard lock(mutex_);
      done_.push_back(std::move(apply));
      --pending_;
    }
  }

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Job> jobs_;
  std::vector<Apply> done_;
  std::size_t pending_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace evtr::ui
