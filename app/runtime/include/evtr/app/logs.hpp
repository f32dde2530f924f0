#pragma once
/// Pose logs: odometry.csv and groundtruth.csv beside recordings and maps (t_us, x_m, y_m,
/// yaw_rad; other columns ignored) and the ground-truth columns of a run's trajectory.csv, read
/// whole and interpolated. The one module that reads them (map build, eval, sim repeat, the suite).

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"
#include "evtr/metrics/xte.hpp"

namespace evtr::app {

/// One sample of a pose log.
struct OdomSample {
  TimeUs t_us = 0;  ///< time of the sample
  Pose2 pose;       ///< pose at that time (odometry frame, or world frame for ground truth)
};

/// The header names of a log's time and pose columns.
struct PoseColumns {
  std::string t = "t_us";        ///< time, microseconds
  std::string x = "x_m";         ///< x
  std::string y = "y_m";         ///< y
  std::string yaw = "yaw_rad";   ///< heading
};

/// trajectory.csv's ground-truth columns (t_us, gt_x_m, gt_y_m, gt_yaw_rad).
PoseColumns trajectory_truth_columns();

/// Reads a pose log by its header names (other columns, such as the simulator's v_mps and
/// w_radps, are ignored). Repeated times keep the later sample. Errors name the file and line: a
/// missing column, an unreadable sample, time going back, no samples.
Result<std::vector<OdomSample>> read_odometry(const std::filesystem::path& path, const PoseColumns& columns = {});

/// The positions of a log, for the cross-track error.
std::vector<TrackSample> to_track(std::span<const OdomSample> log);

/// Reads a log's positions (read_odometry, then to_track).
Result<std::vector<TrackSample>> read_track(const std::filesystem::path& path, const PoseColumns& columns = {});

/// The pose at t by linear interpolation (yaw along the shorter way); none outside the log.
std::optional<Pose2> pose_at(const std::vector<OdomSample>& log, TimeUs t_us);

/// The position at t by linear interpolation in a time-ordered track, clamped to its ends.
Eigen::Vector2d position_at(std::span<const TrackSample> track, TimeUs t_us);

}  // namespace evtr::app
