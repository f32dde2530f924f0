#pragma once
// Small helpers shared by the simulated teach and repeat: atomic text files and odometry
// interpolation between two control steps.

#include <filesystem>
#include <string>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/control/robot_base.hpp"

namespace evtr::app::detail {

/// Writes `text` to path.partial, then renames it onto `path`.
Result<void> write_text_atomic(const std::filesystem::path& path, const std::string& text);

/// The odometry pose at t_us, interpolated between two readings (a before b); clamped to them.
Pose2 interpolate(const OdometrySample& a, const OdometrySample& b, TimeUs t_us) noexcept;

}  // namespace evtr::app::detail
