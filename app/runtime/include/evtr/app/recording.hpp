#pragma once
/// Recording a run as it goes (docs/runtime.md, "Recording"): any devices, wrapped, write what
/// they deliver into a directory in exactly the layout `--source file:DIR` reads: events.raw
/// (EVT 3.0), odometry.csv and, when the devices have ground truth, groundtruth.csv. So every
/// teach and repeat, on the simulator or a robot, becomes a dataset for `evtr eval`,
/// `evtr map build` and the replay.
///
/// The tap is on the source thread, before the framer and the frame slot (the queues that may
/// drop): each step's events, with the base's newest odometry reading and the truth of that
/// moment, go into a must-keep queue, and a writer thread of its own writes them. A full queue
/// blocks the source (the time it waited is counted); a failed write ends the run with its error.
/// Nothing is dropped.

#include <cstdint>
#include <filesystem>
#include <memory>

#include "evtr/app/devices.hpp"
#include "evtr/common/result.hpp"

namespace evtr::app {

/// What a recording holds so far.
struct RecordingStats {
  std::uint64_t events = 0;       ///< events written
  std::uint64_t odometry = 0;     ///< odometry.csv rows
  std::uint64_t truth = 0;        ///< groundtruth.csv rows
  std::uint64_t chunks = 0;       ///< steps queued
  double source_blocked_s = 0.0;  ///< how long the source waited for the writer (full queue)
};

/// Devices that record what they deliver (see the file comment). Thread contract: as Devices;
/// finish() and stats() from any thread once step_to() is no longer called.
class RecordingDevices final : public Devices {
 public:
  /// Wraps `inner`, recording into `dir` (created; a directory that already holds events.raw is
  /// refused unless `overwrite`). Errors name the directory.
  static Result<std::unique_ptr<RecordingDevices>> make(std::unique_ptr<Devices> inner, const std::filesystem::path& dir,
                                                        bool overwrite = false);
  /// Finishes the recording if finish() was not called (a write error is then only logged).
  ~RecordingDevices() override;

  /// The inner devices' step, each step's events queued for the writer before `sink` sees them.
  /// Errors: the inner devices', or the recording's (a failed write: the run ends with it).
  Result<void> step_to(TimeUs t_us, const EventSink& sink) override;
  TimeUs now_us() const noexcept override { return inner_->now_us(); }
  bool ended() const noexcept override { return inner_->ended(); }
  bool paced() const noexcept override { return inner_->paced(); }
  bool driven() const noexcept override { return inner_->driven(); }
  RobotBase& base() noexcept override { return inner_->base(); }
  std::optional<GroundTruth> truth() const override { return inner_->truth(); }
  Geometry sensor() const noexcept override { return inner_->sensor(); }
  std::string camera_status() const override;
  std::string base_status() const override { return inner_->base_status(); }

  /// Writes what is queued and closes the files; later calls return the same result. Errors: a
  /// write failed (the message names the file).
  Result<RecordingStats> finish();
  /// The counters so far.
  RecordingStats stats() const;
  /// The recording's directory.
  const std::filesystem::path& dir() const noexcept { return dir_; }
  /// The devices inside.
  Devices& inner() noexcept { return *inner_; }

 private:
  struct Writer;
  RecordingDevices(std::unique_ptr<Devices> inner, std::filesystem::path dir, std::unique_ptr<Writer> writer);

  std::unique_ptr<Devices> inner_;
  std::filesystem::path dir_;
  std::unique_ptr<Writer> writer_;
};

}  // namespace evtr::app
