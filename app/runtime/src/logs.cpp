#include "evtr/app/logs.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <fmt/format.h>

namespace evtr::app {

namespace fs = std::filesystem;

PoseColumns trajectory_truth_columns() { return {"t_us", "gt_x_m", "gt_y_m", "gt_yaw_rad"}; }

Result<std::vector<OdomSample>> read_odometry(const fs::path& path, const PoseColumns& columns) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::not_found, path.string() + ": cannot open odometry log");
  auto split = [](const std::string& line) {
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) {
      const auto a = f.find_first_not_of(" \t\r"), b = f.find_last_not_of(" \t\r");
      out.push_back(a == std::string::npos ? "" : f.substr(a, b - a + 1));
    }
    return out;
  };
  std::string line;
  if (!std::getline(in, line)) return fail(ErrorCode::format, path.string() + ":1: empty odometry log");
  const auto header = split(line);
  int col[4] = {-1, -1, -1, -1};
  const std::string names[4] = {columns.t, columns.x, columns.y, columns.yaw};
  for (std::size_t i = 0; i < header.size(); ++i)
    for (int k = 0; k < 4; ++k)
      if (header[i] == names[k]) col[k] = static_cast<int>(i);
  for (int k = 0; k < 4; ++k)
    if (col[k] < 0)
      return fail(ErrorCode::format, fmt::format("{}:1: the header has no column '{}' (needs {}, {}, {}, {})",
                                                 path.string(), names[k], names[0], names[1], names[2], names[3]));
  std::vector<OdomSample> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto f = split(line);
    OdomSample s;
    double v[3] = {};
    bool ok = true;
    for (int k = 0; k < 4 && ok; ++k) {
      const auto c = static_cast<std::size_t>(col[k]);
      if (c >= f.size()) { ok = false; break; }
      const std::string& t = f[c];
      const auto* end = t.data() + t.size();
      const auto r = k == 0 ? std::from_chars(t.data(), end, s.t_us) : std::from_chars(t.data(), end, v[k - 1]);
      ok = r.ec == std::errc() && r.ptr == end && !t.empty() && (k == 0 || std::isfinite(v[k - 1]));
    }
    if (!ok) return fail(ErrorCode::format, fmt::format("{}:{}: cannot read an odometry sample", path.string(), line_no));
    s.pose = Pose2{v[0], v[1], v[2]};
    if (!out.empty() && s.t_us < out.back().t_us)
      return fail(ErrorCode::format, fmt::format("{}:{}: t_us {} goes back (previous {})", path.string(), line_no,
                                                 s.t_us, out.back().t_us));
    if (!out.empty() && s.t_us == out.back().t_us) out.back() = s;
    else out.push_back(s);
  }
  if (out.empty()) return fail(ErrorCode::format, path.string() + ": no odometry samples");
  return out;
}

std::vector<TrackSample> to_track(std::span<const OdomSample> log) {
  std::vector<TrackSample> out;
  out.reserve(log.size());
  for (const auto& s : log) out.push_back({s.t_us, s.pose.x_m, s.pose.y_m});
  return out;
}

Result<std::vector<TrackSample>> read_track(const fs::path& path, const PoseColumns& columns) {
  auto log = read_odometry(path, columns);
  if (!log) return std::unexpected(log.error());
  return to_track(*log);
}

Eigen::Vector2d position_at(std::span<const TrackSample> track, TimeUs t_us) {
  if (track.empty()) return {0.0, 0.0};
  auto it = std::lower_bound(track.begin(), track.end(), t_us, [](const TrackSample& s, TimeUs t) { return s.t_us < t; });
  if (it == track.begin()) return {track.front().x_m, track.front().y_m};
  if (it == track.end()) return {track.back().x_m, track.back().y_m};
  const TrackSample& b = *it;
  const TrackSample& a = *(it - 1);
  const double f = b.t_us > a.t_us ? static_cast<double>(t_us - a.t_us) / static_cast<double>(b.t_us - a.t_us) : 1.0;
  return {a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m)};
}

std::optional<Pose2> pose_at(const std::vector<OdomSample>& log, TimeUs t_us) {
  if (log.empty() || t_us < log.front().t_us || t_us > log.back().t_us) return std::nullopt;
  const auto it = std::lower_bound(log.begin(), log.end(), t_us, [](const OdomSample& s, TimeUs t) { return s.t_us < t; });
  if (it->t_us == t_us || it == log.begin()) return it->pose;
  const OdomSample& a = *(it - 1);
  const OdomSample& b = *it;
  const double f = static_cast<double>(t_us - a.t_us) / static_cast<double>(b.t_us - a.t_us);
  return Pose2{a.pose.x_m + f * (b.pose.x_m - a.pose.x_m), a.pose.y_m + f * (b.pose.y_m - a.pose.y_m),
               wrap_angle(a.pose.yaw_rad + f * wrap_angle(b.pose.yaw_rad - a.pose.yaw_rad))};
}

}  // namespace evtr::app
