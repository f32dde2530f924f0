#include "evtr/app/recording.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "evtr/app/queues.hpp"
#include "evtr/common/log.hpp"
#include "evtr/events/file_writer.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

namespace {

// A CSV file written as rows come, flushed every 64 KiB: not atomic, so a crash keeps the rows
// written before it (a recording is evidence, not a result).
class CsvFile {
 public:
  static Result<CsvFile> open(const fs::path& path, const char* header) {
    CsvFile f;
    f.path_ = path;
    f.file_ = std::fopen(path.c_str(), "wb");
    if (f.file_ == nullptr) return fail(ErrorCode::io, path.string() + ": cannot create");
    f.buffer_.append(std::string_view(header));
    return f;
  }
  CsvFile() = default;
  CsvFile(CsvFile&& o) noexcept : file_(o.file_), path_(std::move(o.path_)), buffer_(std::move(o.buffer_)) { o.file_ = nullptr; }
  CsvFile& operator=(CsvFile&&) = delete;
  ~CsvFile() {
    if (file_ != nullptr) std::fclose(file_);
  }
  fmt::memory_buffer& buffer() noexcept { return buffer_; }
  Result<void> row_done() { return buffer_.size() >= 64 * 1024 ? flush() : Result<void>{}; }
  Result<void> flush() {
    if (file_ != nullptr && buffer_.size() > 0 && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
      return fail(ErrorCode::io, path_.string() + ": write failed (disk full?)");
    buffer_.clear();
    return {};
  }
  Result<void> close() {
    auto ok = flush();
    if (file_ != nullptr && std::fclose(file_) != 0 && ok) ok = fail(ErrorCode::io, path_.string() + ": write failed on close");
    file_ = nullptr;
    return ok;
  }

 private:
  std::FILE* file_ = nullptr;
  fs::path path_;
  fmt::memory_buffer buffer_;
};

}  // namespace

struct RecordingDevices::Writer {
  struct Chunk {
    std::vector<Event> events;
    OdometrySample odometry;
    bool odometry_known = false;
    std::optional<Pose2> truth;
    TimeUs truth_us = 0;
  };

  MustKeepQueue<Chunk> queue{"recording", 64};
  std::unique_ptr<EventWriter> events;
  std::optional<CsvFile> odometry;
  std::optional<CsvFile> truth;
  TimeUs last_odometry_us = std::numeric_limits<TimeUs>::min(), last_truth_us = std::numeric_limits<TimeUs>::min();
  std::atomic<std::uint64_t> n_events{0}, n_odometry{0}, n_truth{0}, n_chunks{0};
  std::atomic<std::int64_t> blocked_us{0};
  mutable std::mutex mutex;  // guards error and finished
  std::optional<Error> error;
  std::optional<Result<RecordingStats>> finished;
  std::jthread thread;

  RecordingStats stats() const {
    return {n_events.load(), n_odometry.load(), n_truth.load(), n_chunks.load(), static_cast<double>(blocked_us.load()) * 1e-6};
  }

  Result<void> write(const Chunk& c) {
    if (!c.events.empty()) {
      if (auto ok = events->write(c.events); !ok) return ok;
      n_events.fetch_add(c.events.size(), std::memory_order_relaxed);
    }
    if (c.odometry_known && c.odometry.t_us > last_odometry_us) {
      const OdometrySample& o = c.odometry;
      fmt::format_to(std::back_inserter(odometry->buffer()), "{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", o.t_us, o.T_odom_base.x_m,
                     o.T_odom_base.y_m, o.T_odom_base.yaw_rad, o.v_mps, o.w_radps);
      last_odometry_us = o.t_us;
      n_odometry.fetch_add(1, std::memory_order_relaxed);
      if (auto ok = odometry->row_done(); !ok) return ok;
    }
    if (truth && c.truth && c.truth_us > last_truth_us) {
      fmt::format_to(std::back_inserter(truth->buffer()), "{},{:.6f},{:.6f},{:.6f}\n", c.truth_us, c.truth->x_m, c.truth->y_m,
                     c.truth->yaw_rad);
      last_truth_us = c.truth_us;
      n_truth.fetch_add(1, std::memory_order_relaxed);
      if (auto ok = truth->row_done(); !ok) return ok;
    }
    return {};
  }

  void loop() {
    bool failed = false;
    for (;;) {
      auto c = queue.pop(std::chrono::milliseconds(100));
      if (!c) {
        if (queue.drained()) return;
        continue;
      }
      if (failed) continue;  // drained, so that the source is never left waiting
      if (auto ok = write(*c); !ok) {
        std::lock_guard lock(mutex);
        error = ok.error();
        failed = true;
        queue.close();  // the source's next push fails, and the run ends with the error
      }
    }
  }
};

RecordingDevices::RecordingDevices(std::unique_ptr<Devices> inner, fs::path dir, std::unique_ptr<Writer> writer)
    : inner_(std::move(inner)), dir_(std::move(dir)), writer_(std::move(writer)) {}

Result<std::unique_ptr<RecordingDevices>> RecordingDevices::make(std::unique_ptr<Devices> inner, const fs::path& dir, bool overwrite) {
  if (inner == nullptr) return fail(ErrorCode::invalid_argument, "record: no devices");
  std::error_code ec;
  if (fs::exists(dir / "events.raw", ec) && !overwrite)
    return fail(ErrorCode::invalid_argument, dir.string() + ": already holds a recording (use --force to replace it)");
  fs::create_directories(dir, ec);
  if (ec) return fail(ErrorCode::io, fmt::format("{}: cannot create the recording directory: {}", dir.string(), ec.message()));
  auto w = std::make_unique<Writer>();
  WriterOptions wo;
  wo.atomic = false;  // a crash keeps what was written
  auto events = create_event_writer(dir / "events.raw", Encoding::evt3, inner->sensor(), wo);
  if (!events) return std::unexpected(events.error());
  w->events = std::move(*events);
  auto odometry = CsvFile::open(dir / "odometry.csv", "t_us,x_m,y_m,yaw_rad,v_mps,w_radps\n");
  if (!odometry) return std::unexpected(odometry.error());
  w->odometry.emplace(std::move(*odometry));
  if (inner->truth()) {
    auto truth = CsvFile::open(dir / "groundtruth.csv", "t_us,x_m,y_m,yaw_rad\n");
    if (!truth) return std::unexpected(truth.error());
    w->truth.emplace(std::move(*truth));
  } else {
    fs::remove(dir / "groundtruth.csv", ec);  // an old one would pair with the wrong events
  }
  Writer& writer = *w;
  w->thread = std::jthread([&writer] { writer.loop(); });
  return std::unique_ptr<RecordingDevices>(new RecordingDevices(std::move(inner), dir, std::move(w)));
}

RecordingDevices::~RecordingDevices() {
  {
    std::lock_guard lock(writer_->mutex);
    if (writer_->finished) return;  // finish() said how it went
  }
  if (auto done = finish(); !done) logger("runtime")->error("recording {}: {}", dir_.string(), done.error().message);
}

Result<void> RecordingDevices::step_to(TimeUs t_us, const EventSink& sink) {
  Writer& w = *writer_;
  bool refused = false;
  auto ok = inner_->step_to(t_us, [&](std::span<const Event> ev, const OdometrySpan& odometry) {
    if (!refused) {
      Writer::Chunk c;
      c.events.assign(ev.begin(), ev.end());
      // The base's own readings (50 Hz on the simulator and the Scout), not the span's
      // interpolation: the recording holds what the robot reported.
      if (auto reading = inner_->base().odometry(); reading && odometry.known) {
        c.odometry = *reading;
        c.odometry_known = true;
      }
      if (auto truth = inner_->truth()) {
        c.truth = truth->T_world_base;
        c.truth_us = inner_->now_us();
      }
      const auto t0 = std::chrono::steady_clock::now();
      refused = !w.queue.push(std::move(c));
      w.blocked_us.fetch_add(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count(),
                             std::memory_order_relaxed);
      if (!refused) w.n_chunks.fetch_add(1, std::memory_order_relaxed);
    }
    if (sink) sink(ev, odometry);
  });
  if (!ok) return ok;
  if (refused) {
    std::lock_guard lock(w.mutex);
    return fail(ErrorCode::io, fmt::format("recording {}: {}", dir_.string(), w.error ? w.error->message : "closed"));
  }
  return {};
}

std::string RecordingDevices::camera_status() const {
  const RecordingStats s = stats();
  return fmt::format("{}; recording {:.1f} M events to {}", inner_->camera_status(), static_cast<double>(s.events) / 1e6, dir_.string());
}

Result<RecordingStats> RecordingDevices::finish() {
  Writer& w = *writer_;
  {
    std::lock_guard lock(w.mutex);
    if (w.finished) return *w.finished;
  }
  w.queue.close();
  if (w.thread.joinable()) w.thread.join();
  std::lock_guard lock(w.mutex);
  Result<void> ok = w.error ? Result<void>(std::unexpected(*w.error)) : Result<void>{};
  if (auto closed = w.events->close(); !closed && ok) ok = closed;
  if (auto closed = w.odometry->close(); !closed && ok) ok = closed;
  if (w.truth)
    if (auto closed = w.truth->close(); !closed && ok) ok = closed;
  w.finished = ok ? Result<RecordingStats>(w.stats()) : Result<RecordingStats>(std::unexpected(ok.error()));
  return *w.finished;
}

RecordingStats RecordingDevices::stats() const { return writer_->stats(); }

}  // namespace evtr::app
