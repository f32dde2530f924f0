#include "run_io.hpp"

#include <algorithm>
#include <cstdio>
#include <system_error>

namespace evtr::app::detail {

Result<void> write_text_atomic(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".partial";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return fail(ErrorCode::io, tmp.string() + ": cannot create");
  const bool wrote = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !closed) {
    std::remove(tmp.c_str());
    return fail(ErrorCode::io, tmp.string() + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return fail(ErrorCode::io, path.string() + ": cannot rename into place: " + ec.message());
  return {};
}

Pose2 interpolate(const OdometrySample& a, const OdometrySample& b, TimeUs t_us) noexcept {
  if (b.t_us <= a.t_us || t_us >= b.t_us) return b.T_odom_base;
  if (t_us <= a.t_us) return a.T_odom_base;
  const double f = static_cast<double>(t_us - a.t_us) / static_cast<double>(b.t_us - a.t_us);
  const Pose2& p = a.T_odom_base;
  const Pose2& q = b.T_odom_base;
  return {p.x_m + f * (q.x_m - p.x_m), p.y_m + f * (q.y_m - p.y_m), wrap_angle(p.yaw_rad + f * wrap_angle(q.yaw_rad - p.yaw_rad))};
}

}  // namespace evtr::app::detail
