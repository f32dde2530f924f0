#pragma once
/// Pose logs beside recordings: odometry.csv and groundtruth.csv (t_us, x_m, y_m, yaw_rad; other
/// columns ignored), read whole and interpolated at event-frame times. Used by `evtr map build`
/// and `evtr eval`.

#include <filesystem>
#include <optional>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"

namespace evtr::app {

/// One sample of a pose log.
struct OdomSample {
  TimeUs t_us = 0;  ///< time of the sample
  Pose2 pose;       ///< pose at that time (odometry frame, or world frame for ground truth)
};

/// Reads a pose log by its header names (t_us, x_m, y_m, yaw_rad; other columns such as the
/// simulator's v_mps and w_radps are ignored). Repeated times keep the later sample. Errors name
/// the file and line: a missing column, an unreadable sample, time going back, no samples.
Result<std::vector<OdomSample>> read_odometry(const std::filesystem::path& path);

/// The pose at t by linear interpolation (yaw along the shorter way); none outside the log.
std::optional<Pose2> pose_at(const std::vector<OdomSample>& log, TimeUs t_us);

}  // namespace evtr::app
