#include "evtr/map/map_store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <system_error>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "evtr/frames/png.hpp"

namespace evtr {

namespace fs = std::filesystem;

namespace {

constexpr const char* kNodesHeader = "id,t_us,x_m,y_m,yaw_rad,kind";
constexpr double kRadPerDeg = std::numbers::pi / 180.0;

std::string os_error(int err) { return std::error_code(err, std::generic_category()).message(); }

Result<void> write_all(int fd, const std::string& text, const fs::path& path) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(ErrorCode::io, fmt::format("{}: write failed: {}", path.string(), os_error(errno)));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return {};
}

Result<void> sync_fd(int fd, const fs::path& path) {
  if (::fsync(fd) != 0) return fail(ErrorCode::io, fmt::format("{}: fsync failed: {}", path.string(), os_error(errno)));
  return {};
}

// Syncs a file or directory by path (for files written through other APIs, e.g. the PNG writer).
Result<void> sync_path(const fs::path& path, bool directory) {
  const int fd = ::open(path.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC);
  if (fd < 0) return fail(ErrorCode::io, fmt::format("{}: cannot open to sync: {}", path.string(), os_error(errno)));
  auto ok = sync_fd(fd, path);
  ::close(fd);
  return ok;
}

// Writes `text` to `path` so that readers see either the old file or the whole new one.
Result<void> write_atomic(const fs::path& path, const std::string& text, bool sync) {
  const fs::path tmp = path.string() + ".partial";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail(ErrorCode::io, fmt::format("{}: cannot create: {}", tmp.string(), os_error(errno)));
  auto ok = write_all(fd, text, tmp);
  if (ok && sync) ok = sync_fd(fd, tmp);
  ::close(fd);
  if (!ok) return ok;
  if (::rename(tmp.c_str(), path.c_str()) != 0)
    return fail(ErrorCode::io, fmt::format("{}: cannot rename into place: {}", path.string(), os_error(errno)));
  if (sync) return sync_path(path.parent_path().empty() ? fs::path(".") : path.parent_path(), true);
  return {};
}

std::string yaml_quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

const char* window_name(FrameWindow w) { return w == FrameWindow::count ? "count" : "time"; }
const char* values_name(FrameValues v) { return v == FrameValues::zero_one ? "zero_one" : "signed"; }
const char* kind_name(NodeKind k) { return k == NodeKind::normal ? "normal" : "turning"; }

// Problems of a parameter set, each with the map.yaml key it concerns.
std::vector<std::pair<std::string, std::string>> parameter_problems(const MapParameters& p) {
  std::vector<std::pair<std::string, std::string>> out;
  auto bad = [&](const char* key, std::string why) { out.emplace_back(key, std::move(why)); };
  if (p.sensor.width < 1 || p.sensor.width > 65535) bad("sensor.width", "must be 1..65535");
  if (p.sensor.height < 1 || p.sensor.height > 65535) bad("sensor.height", "must be 1..65535");
  if (p.binning < 1 || p.binning > 64) bad("frames.binning", "must be 1..64");
  if (p.frame.width < 1) bad("frames.width", "must be >= 1");
  if (p.frame.height < 1) bad("frames.height", "must be >= 1");
  if (out.empty()) {
    if (p.frame.width != p.sensor.width / p.binning)
      bad("frames.width", fmt::format("{} disagrees with sensor.width / binning = {} / {} = {}", p.frame.width,
                                      p.sensor.width, p.binning, p.sensor.width / p.binning));
    if (p.frame.height != p.sensor.height / p.binning)
      bad("frames.height", fmt::format("{} disagrees with sensor.height / binning = {} / {} = {}", p.frame.height,
                                       p.sensor.height, p.binning, p.sensor.height / p.binning));
  }
  if (p.n_events < 1) bad("frames.n_events", "must be >= 1");
  if (p.stride_events < 1 || p.stride_events > p.n_events) bad("frames.stride_events", "must be 1..n_events");
  if (p.time_window_us < 1) bad("frames.time_window_us", "must be >= 1");
  if (p.time_stride_us < 1 || p.time_stride_us > p.time_window_us) bad("frames.time_stride_us", "must be 1..time_window_us");
  if (p.compress < 1 || (p.frame.width >= 1 && p.compress > p.frame.width)) bad("match.compress", "must be 1..frames.width");
  if (!(p.fov_rad > 0.0 && p.fov_rad < 2.0 * std::numbers::pi)) bad("match.fov_deg", "must be in (0, 360)");
  if (!(p.delta_d_m > 0.0) || !std::isfinite(p.delta_d_m)) bad("teach.delta_d_m", "must be > 0");
  if (!(p.delta_alpha_rad > 0.0) || !std::isfinite(p.delta_alpha_rad)) bad("teach.delta_alpha_deg", "must be > 0");
  return out;
}

template <class T>
bool parse_number(std::string_view s, T& out) {
  if (s.empty()) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

// What scanning a map directory found; shared by validate_map, read_map_nodes and load_map.
class Scanner {
 public:
  Scanner(const fs::path& dir, bool frames) : dir_(dir), frames_(frames) {}

  void run() {
    if (!read_yaml()) return;
    read_nodes();
    if (frames_) read_frames();
    finish();
  }

  MapReport report;
  TopometricMap map;

 private:
  void issue(IssueSeverity s, const std::string& rel, int line, std::string message) {
    report.issues.push_back({s, rel.empty() ? dir_.string() : (dir_ / rel).string(), line, std::move(message)});
  }
  void error(const std::string& rel, int line, std::string message) { issue(IssueSeverity::error, rel, line, std::move(message)); }
  void warning(const std::string& rel, int line, std::string message) { issue(IssueSeverity::warning, rel, line, std::move(message)); }

  static int line_of(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

  // Reads `key` of a map node into `out`, reporting a missing or unreadable value.
  template <class T>
  bool get(const YAML::Node& parent, const std::string& prefix, const char* key, T& out) {
    const std::string full = prefix.empty() ? key : prefix + "." + key;
    known_[prefix].insert(key);
    const YAML::Node v = parent[key];
    if (!v) {
      error("map.yaml", line_of(parent), fmt::format("missing key '{}'", full));
      return false;
    }
    lines_[full] = line_of(v);
    try {
      if constexpr (std::is_same_v<T, std::uint32_t>) {
        const auto x = v.as<long long>();
        if (x < 0 || x > 0xFFFFFFFFLL) throw YAML::Exception(v.Mark(), "range");
        out = static_cast<std::uint32_t>(x);
      } else if constexpr (std::is_same_v<T, int>) {
        const auto x = v.as<long long>();
        if (x < -1'000'000'000LL || x > 1'000'000'000LL) throw YAML::Exception(v.Mark(), "range");
        out = static_cast<int>(x);
      } else {
        out = v.as<T>();
      }
    } catch (const YAML::Exception&) {
      error("map.yaml", line_of(v), fmt::format("{}: cannot read '{}'", full, v.IsScalar() ? v.Scalar() : "(not a value)"));
      return false;
    }
    return true;
  }

  YAML::Node section(const YAML::Node& root, const char* key) {
    known_[""].insert(key);
    const YAML::Node s = root[key];
    if (!s) {
      error("map.yaml", line_of(root), fmt::format("missing section '{}'", key));
      return YAML::Node();
    }
    if (!s.IsMap()) {
      error("map.yaml", line_of(s), fmt::format("'{}' must be a map", key));
      return YAML::Node();
    }
    return s;
  }

  void unknown_keys(const YAML::Node& node, const std::string& prefix) {
    if (!node || !node.IsMap()) return;
    for (const auto& kv : node) {
      const auto key = kv.first.Scalar();
      if (!known_[prefix].contains(key))
        warning("map.yaml", line_of(kv.first), fmt::format("unknown key '{}' (ignored)", prefix.empty() ? key : prefix + "." + key));
    }
  }

  bool read_yaml() {
    const fs::path path = dir_ / "map.yaml";
    std::error_code ec;
    if (!fs::is_directory(dir_, ec)) {
      error("", 0, fs::exists(dir_, ec) ? "not a directory" : "no such map directory");
      return false;
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      error("map.yaml", 0, "missing: not a map directory (or the teach was killed before its first write)");
      return false;
    }
    std::ostringstream text;
    text << in.rdbuf();
    YAML::Node root;
    try {
      root = YAML::Load(text.str());
    } catch (const YAML::Exception& e) {
      error("map.yaml", e.mark.line + 1, fmt::format("not valid YAML: {}", e.msg));
      return false;
    }
    if (!root.IsMap()) {
      error("map.yaml", 0, "expected a map of parameters at the top level");
      return false;
    }
    MapParameters& p = map.parameters;
    p = MapParameters{};
    const std::size_t errors_before = report.errors();
    if (!get(root, "", "format_version", p.format_version)) return false;
    if (p.format_version != kMapFormatVersion) {
      error("map.yaml", lines_["format_version"],
            fmt::format("unknown format version {} (this evtr reads version {})", p.format_version, kMapFormatVersion));
      return false;
    }
    get(root, "", "complete", p.complete);
    get(root, "", "node_count", p.node_count);
    if (auto s = section(root, "sensor")) {
      get(s, "sensor", "width", p.sensor.width);
      get(s, "sensor", "height", p.sensor.height);
      unknown_keys(s, "sensor");
    }
    if (auto s = section(root, "frames")) {
      get(s, "frames", "binning", p.binning);
      get(s, "frames", "width", p.frame.width);
      get(s, "frames", "height", p.frame.height);
      std::string window, values;
      if (get(s, "frames", "window", window)) {
        if (window == "count") p.window = FrameWindow::count;
        else if (window == "time") p.window = FrameWindow::time;
        else error("map.yaml", lines_["frames.window"], fmt::format("frames.window: '{}' is not count or time", window));
      }
      get(s, "frames", "n_events", p.n_events);
      get(s, "frames", "stride_events", p.stride_events);
      get(s, "frames", "time_window_us", p.time_window_us);
      get(s, "frames", "time_stride_us", p.time_stride_us);
      if (get(s, "frames", "values", values)) {
        if (values == "zero_one") p.values = FrameValues::zero_one;
        else if (values == "signed") p.values = FrameValues::signed_pm1;
        else error("map.yaml", lines_["frames.values"], fmt::format("frames.values: '{}' is not zero_one or signed", values));
      }
      unknown_keys(s, "frames");
    }
    if (auto s = section(root, "match")) {
      double fov_deg = 0.0;
      get(s, "match", "compress", p.compress);
      if (get(s, "match", "fov_deg", fov_deg)) p.fov_rad = fov_deg * kRadPerDeg;
      unknown_keys(s, "match");
    }
    if (auto s = section(root, "teach")) {
      double alpha_deg = 0.0;
      get(s, "teach", "delta_d_m", p.delta_d_m);
      if (get(s, "teach", "delta_alpha_deg", alpha_deg)) p.delta_alpha_rad = alpha_deg * kRadPerDeg;
      unknown_keys(s, "teach");
    }
    known_[""].insert("files");
    if (const YAML::Node f = root["files"]) {
      if (!f.IsMap()) {
        error("map.yaml", line_of(f), "'files' must be a map");
      } else {
        auto optional_file = [&](const char* key, std::string& out) {
          known_["files"].insert(key);
          if (!f[key]) return;
          if (!get(f, "files", key, out) || out.empty()) return;
          std::error_code fe;
          const fs::path fp = fs::path(out).is_absolute() ? fs::path(out) : dir_ / out;
          if (!fs::exists(fp, fe))
            warning("map.yaml", lines_[std::string("files.") + key], fmt::format("files.{}: {} does not exist", key, fp.string()));
        };
        optional_file("teach_events", p.files.teach_events);
        optional_file("odometry", p.files.odometry);
        optional_file("groundtruth", p.files.groundtruth);
        unknown_keys(f, "files");
      }
    }
    unknown_keys(root, "");
    if (report.errors() != errors_before) {
      geometry_ok_ = false;
      return true;  // nodes.csv can still be checked
    }
    for (const auto& [key, why] : parameter_problems(p)) {
      if (key == "frames.width" || key == "frames.height" || key.starts_with("sensor.")) geometry_ok_ = false;
      const auto it = lines_.find(key);
      error("map.yaml", it == lines_.end() ? 0 : it->second, fmt::format("{}: {}", key, why));
    }
    return true;
  }

  void read_nodes() {
    std::ifstream in(dir_ / "nodes.csv", std::ios::binary);
    if (!in) {
      error("nodes.csv", 0, "missing");
      return;
    }
    std::ostringstream buf;
    buf << in.rdbuf();
    const std::string text = buf.str();
    std::size_t pos = 0;
    int line_no = 0;
    std::int64_t prev_t = 0;
    bool have_prev = false;
    long long prev_id = -1;
    while (pos < text.size()) {
      const std::size_t nl = text.find('\n', pos);
      ++line_no;
      const bool torn = nl == std::string::npos;
      std::string_view line(text.data() + pos, (torn ? text.size() : nl) - pos);
      pos = torn ? text.size() : nl + 1;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line_no == 1) {
        if (torn || line != kNodesHeader)
          error("nodes.csv", 1, fmt::format("header must be '{}'", kNodesHeader));
        continue;
      }
      if (torn) {
        // A write killed mid-line: the line was never complete, so it is not a node.
        if (map.parameters.complete)
          error("nodes.csv", line_no, "last line has no end of line although map.yaml says complete: true");
        else
          warning("nodes.csv", line_no, "torn last line (the teach was interrupted while writing it): ignored");
        break;
      }
      std::vector<std::string_view> f;
      std::size_t start = 0;
      while (true) {
        const std::size_t c = line.find(',', start);
        f.push_back(line.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
        if (c == std::string_view::npos) break;
        start = c + 1;
      }
      if (f.size() != 6) {
        error("nodes.csv", line_no, fmt::format("expected 6 fields ({}), found {}", kNodesHeader, f.size()));
        continue;
      }
      MapNode node;
      const char* bad = nullptr;
      if (!parse_number(f[0], node.id)) bad = "id";
      else if (!parse_number(f[1], node.t_us)) bad = "t_us";
      else if (!parse_number(f[2], node.T_odom_base.x_m) || !std::isfinite(node.T_odom_base.x_m)) bad = "x_m";
      else if (!parse_number(f[3], node.T_odom_base.y_m) || !std::isfinite(node.T_odom_base.y_m)) bad = "y_m";
      else if (!parse_number(f[4], node.T_odom_base.yaw_rad) || !std::isfinite(node.T_odom_base.yaw_rad)) bad = "yaw_rad";
      else if (f[5] == "normal") node.kind = NodeKind::normal;
      else if (f[5] == "turning") node.kind = NodeKind::turning;
      else bad = "kind";
      if (bad) {
        const std::size_t i = std::string_view(bad) == "id" ? 0 : std::string_view(bad) == "t_us" ? 1
                              : std::string_view(bad) == "x_m" ? 2 : std::string_view(bad) == "y_m" ? 3
                              : std::string_view(bad) == "yaw_rad" ? 4 : 5;
        error("nodes.csv", line_no, fmt::format("{}: cannot read '{}'{}", bad, f[i], i == 5 ? " (normal or turning)" : ""));
        continue;
      }
      const long long id = node.id;
      if (id <= prev_id)
        error("nodes.csv", line_no, fmt::format("id {} does not increase (previous id {})", id, prev_id));
      else if (id != prev_id + 1)
        error("nodes.csv", line_no, fmt::format("id {} skips ids (expected {})", id, prev_id + 1));
      if (have_prev && node.t_us < prev_t)
        error("nodes.csv", line_no, fmt::format("t_us {} goes back (previous {})", node.t_us, prev_t));
      prev_id = std::max(prev_id, id);
      prev_t = node.t_us;
      have_prev = true;
      node_lines_.push_back(line_no);
      map.nodes.push_back(node);
    }
    if (line_no == 0) error("nodes.csv", 1, fmt::format("empty: the header '{}' is missing", kNodesHeader));
  }

  void read_frames() {
    std::set<std::uint32_t> ids;
    for (std::size_t i = 0; i < map.nodes.size(); ++i) {
      const MapNode& n = map.nodes[i];
      ids.insert(n.id);
      const std::string rel = frame_file_name(n.id);
      std::error_code ec;
      if (!fs::is_regular_file(dir_ / rel, ec)) {
        error(rel, 0, fmt::format("missing frame of node {} (nodes.csv line {})", n.id, node_lines_[i]));
        map.frames.emplace_back();
        continue;
      }
      auto frame = read_frame_png(dir_ / rel);
      if (!frame) {
        error(rel, 0, fmt::format("unreadable frame of node {}: {}", n.id, frame.error().message));
        map.frames.emplace_back();
        continue;
      }
      if (geometry_ok_ && (frame->width != map.parameters.frame.width || frame->height != map.parameters.frame.height))
        error(rel, 0, fmt::format("frame is {}x{} but map.yaml says {}x{} (frames.width line {})", frame->width,
                                  frame->height, map.parameters.frame.width, map.parameters.frame.height,
                                  lines_["frames.width"]));
      map.frames.push_back(std::move(*frame));
    }
    std::error_code ec;
    if (!fs::is_directory(dir_ / "frames", ec)) {
      if (!map.nodes.empty()) error("frames", 0, "missing directory");
      return;
    }
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_ / "frames", ec)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    const bool complete = map.parameters.complete;
    for (const auto& name : names) {
      const std::string rel = "frames/" + name;
      std::uint32_t id = 0;
      const bool png = name.size() >= 10 && name.ends_with(".png") && parse_number(std::string_view(name).substr(0, name.size() - 4), id);
      if (png) {
        if (ids.contains(id)) continue;
        // The frame of the node being written when the teach stopped: its line never made it.
        if (!complete && id == map.nodes.size())
          warning(rel, 0, "frame without a node in nodes.csv (an interrupted node write): ignored");
        else
          error(rel, 0, "frame without a node in nodes.csv");
      } else if (name.ends_with(".partial")) {
        if (complete) error(rel, 0, "leftover temporary file in a complete map");
        else warning(rel, 0, "leftover temporary file of an interrupted node write: ignored");
      } else {
        warning(rel, 0, "unexpected file (ignored)");
      }
    }
  }

  void finish() {
    const MapParameters& p = map.parameters;
    if (p.complete && p.node_count != map.nodes.size())
      error("map.yaml", lines_["node_count"],
            fmt::format("node_count is {} but nodes.csv has {} nodes", p.node_count, map.nodes.size()));
    if (!p.complete)
      warning("map.yaml", lines_["complete"],
              fmt::format("incomplete teach (complete: false): the map holds the {} nodes written before it stopped",
                          map.nodes.size()));
    report.nodes = report.errors() == 0 ? map.nodes.size() : 0;
    report.complete = p.complete && report.errors() == 0;
  }

  fs::path dir_;
  bool frames_;
  bool geometry_ok_ = true;  // map.yaml's frame size is usable for checking the frames
  std::map<std::string, std::set<std::string>> known_;  // keys read per section, for unknown-key warnings
  std::map<std::string, int> lines_;                    // "frames.width" -> line in map.yaml
  std::vector<int> node_lines_;                         // nodes.csv line of each parsed node
};

Result<TopometricMap> scan_or_fail(const fs::path& dir, bool frames) {
  Scanner s(dir, frames);
  s.run();
  const auto errors = s.report.errors();
  if (errors == 0) return std::move(s.map);
  const MapIssue* first = nullptr;
  for (const auto& i : s.report.issues)
    if (i.severity == IssueSeverity::error) { first = &i; break; }
  // Without the severity: the caller's "error:" prefix says it already.
  std::string message = first->line > 0 ? fmt::format("{}:{}: {}", first->file, first->line, first->message)
                                        : fmt::format("{}: {}", first->file, first->message);
  if (errors > 1) message += fmt::format(" (and {} more errors: evtr map validate {})", errors - 1, dir.string());
  return fail(ErrorCode::format, std::move(message));
}

}  // namespace

double TopometricMap::length_m() const noexcept {
  double sum = 0.0;
  for (std::size_t i = 1; i < nodes.size(); ++i) sum += (nodes[i].T_odom_base.t() - nodes[i - 1].T_odom_base.t()).norm();
  return sum;
}

std::size_t TopometricMap::turning_nodes() const noexcept {
  std::size_t n = 0;
  for (const auto& node : nodes) n += node.kind == NodeKind::turning ? 1 : 0;
  return n;
}

std::string MapIssue::to_string() const {
  const char* sev = severity == IssueSeverity::error ? "error" : "warning";
  if (line > 0) return fmt::format("{}:{}: {}: {}", file, line, sev, message);
  return fmt::format("{}: {}: {}", file, sev, message);
}

std::size_t MapReport::errors() const noexcept {
  std::size_t n = 0;
  for (const auto& i : issues) n += i.severity == IssueSeverity::error ? 1 : 0;
  return n;
}

std::size_t MapReport::warnings() const noexcept { return issues.size() - errors(); }

MapReport validate_map(const fs::path& dir) {
  Scanner s(dir, true);
  s.run();
  return std::move(s.report);
}

Result<TopometricMap> read_map_nodes(const fs::path& dir) { return scan_or_fail(dir, false); }

Result<TopometricMap> load_map(const fs::path& dir) { return scan_or_fail(dir, true); }

std::string frame_file_name(std::uint32_t id) { return fmt::format("frames/{:06d}.png", id); }

std::string map_yaml(const MapParameters& p) {
  std::string s;
  s += "# evtr topometric map (docs/map-format.md)\n";
  s += fmt::format("format_version: {}\n", p.format_version);
  s += fmt::format("complete: {}  # false while teaching or after an interrupted teach\n", p.complete);
  s += fmt::format("node_count: {}  # nodes in nodes.csv when complete\n", p.node_count);
  s += fmt::format("sensor: {{width: {}, height: {}}}\n", p.sensor.width, p.sensor.height);
  s += "frames:\n";
  s += fmt::format("  binning: {}\n  width: {}\n  height: {}\n", p.binning, p.frame.width, p.frame.height);
  s += fmt::format("  window: {}\n  n_events: {}\n  stride_events: {}\n", window_name(p.window), p.n_events, p.stride_events);
  s += fmt::format("  time_window_us: {}\n  time_stride_us: {}\n", p.time_window_us, p.time_stride_us);
  s += fmt::format("  values: {}\n", values_name(p.values));
  // Degrees to 12 digits: 15 deg reads as "15", not as the 14.999999999999998 that rad -> deg gives.
  s += fmt::format("match:\n  compress: {}\n  fov_deg: {:.12g}\n", p.compress, p.fov_rad / kRadPerDeg);
  s += fmt::format("teach:\n  delta_d_m: {}\n  delta_alpha_deg: {:.12g}\n", p.delta_d_m, p.delta_alpha_rad / kRadPerDeg);
  const MapFiles& f = p.files;
  if (!f.teach_events.empty() || !f.odometry.empty() || !f.groundtruth.empty()) {
    s += "files:\n";
    if (!f.teach_events.empty()) s += "  teach_events: " + yaml_quote(f.teach_events) + "\n";
    if (!f.odometry.empty()) s += "  odometry: " + yaml_quote(f.odometry) + "\n";
    if (!f.groundtruth.empty()) s += "  groundtruth: " + yaml_quote(f.groundtruth) + "\n";
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// MapWriter

Result<MapWriter> MapWriter::create(const fs::path& dir, const MapParameters& parameters, MapWriterOptions options) {
  if (const auto problems = parameter_problems(parameters); !problems.empty())
    return fail(ErrorCode::invalid_argument,
                fmt::format("{}: map parameter {}: {}", dir.string(), problems.front().first, problems.front().second));
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) return fail(ErrorCode::invalid_argument, dir.string() + ": exists and is not a directory");
    if (!fs::is_empty(dir, ec)) {
      // Only ever delete what is recognisably a map, whatever --force says.
      if (!options.overwrite || !fs::exists(dir / "map.yaml", ec))
        return fail(ErrorCode::invalid_argument,
                    dir.string() + (options.overwrite ? ": is not empty and not a map directory; not replacing it"
                                                      : ": exists and is not empty (replace it with --force)"));
      fs::remove_all(dir, ec);
      if (ec) return fail(ErrorCode::io, fmt::format("{}: cannot remove the old map: {}", dir.string(), ec.message()));
    }
  }
  fs::create_directories(dir / "frames", ec);
  if (ec) return fail(ErrorCode::io, fmt::format("{}: cannot create directory: {}", dir.string(), ec.message()));

  MapWriter w;
  w.dir_ = dir;
  w.parameters_ = parameters;
  w.parameters_.format_version = kMapFormatVersion;
  w.parameters_.complete = false;
  w.parameters_.node_count = 0;
  w.options_ = std::move(options);
  const fs::path nodes = dir / "nodes.csv";
  w.nodes_fd_ = ::open(nodes.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (w.nodes_fd_ < 0) return fail(ErrorCode::io, fmt::format("{}: cannot create: {}", nodes.string(), os_error(errno)));
  if (auto ok = write_all(w.nodes_fd_, std::string(kNodesHeader) + "\n", nodes); !ok) return std::unexpected(ok.error());
  if (w.options_.sync)
    if (auto ok = sync_fd(w.nodes_fd_, nodes); !ok) return std::unexpected(ok.error());
  if (!w.options_.config_yaml.empty())
    if (auto ok = write_atomic(dir / "config.yaml", w.options_.config_yaml, w.options_.sync); !ok)
      return std::unexpected(ok.error());
  // map.yaml last: its presence says the header and frames/ exist.
  if (auto ok = write_atomic(dir / "map.yaml", map_yaml(w.parameters_), w.options_.sync); !ok) return std::unexpected(ok.error());
  const fs::path frames = dir / "frames";
  w.frames_fd_ = ::open(frames.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (w.frames_fd_ < 0) return fail(ErrorCode::io, fmt::format("{}: cannot open: {}", frames.string(), os_error(errno)));
  return w;
}

MapWriter::MapWriter(MapWriter&& o) noexcept
    : dir_(std::move(o.dir_)), parameters_(std::move(o.parameters_)), options_(std::move(o.options_)),
      nodes_fd_(std::exchange(o.nodes_fd_, -1)), frames_fd_(std::exchange(o.frames_fd_, -1)), count_(o.count_),
      finished_(o.finished_) {}

MapWriter& MapWriter::operator=(MapWriter&& o) noexcept {
  if (this != &o) {
    close_fds();
    dir_ = std::move(o.dir_);
    parameters_ = std::move(o.parameters_);
    options_ = std::move(o.options_);
    nodes_fd_ = std::exchange(o.nodes_fd_, -1);
    frames_fd_ = std::exchange(o.frames_fd_, -1);
    count_ = o.count_;
    finished_ = o.finished_;
  }
  return *this;
}

MapWriter::~MapWriter() { close_fds(); }

void MapWriter::close_fds() noexcept {
  if (nodes_fd_ >= 0) ::close(nodes_fd_);
  if (frames_fd_ >= 0) ::close(frames_fd_);
  nodes_fd_ = frames_fd_ = -1;
}

Result<void> MapWriter::append(const MapNode& node, FrameView frame) {
  if (finished_) return fail(ErrorCode::state, dir_.string() + ": map already finished");
  if (nodes_fd_ < 0) return fail(ErrorCode::state, dir_.string() + ": an earlier write failed; the map ends at node " + std::to_string(count_));
  if (node.id != count_)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: node id {} but the next node is {}", dir_.string(), node.id, count_));
  if (frame.width != parameters_.frame.width || frame.height != parameters_.frame.height || frame.data == nullptr)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: frame is {}x{} but the map's frames are {}x{}", dir_.string(),
                                                         frame.width, frame.height, parameters_.frame.width,
                                                         parameters_.frame.height));
  const auto step = [&](AppendStep s) {
    if (options_.on_step) options_.on_step(node.id, s);
  };
  step(AppendStep::begin);
  const std::string rel = frame_file_name(node.id);
  const fs::path final_path = dir_ / rel;
  const fs::path tmp = final_path.string() + ".partial";
  if (auto ok = write_frame_png(frame, tmp); !ok) return ok;
  if (options_.sync)
    if (auto ok = sync_path(tmp, false); !ok) return ok;
  step(AppendStep::frame_temp);
  if (::rename(tmp.c_str(), final_path.c_str()) != 0)
    return fail(ErrorCode::io, fmt::format("{}: cannot rename into place: {}", final_path.string(), os_error(errno)));
  if (options_.sync)
    if (auto ok = sync_fd(frames_fd_, dir_ / "frames"); !ok) return ok;
  step(AppendStep::frame_renamed);
  // One write() of the whole line: a kill leaves the line whole or (on power loss) torn at the end.
  const std::string line = fmt::format("{},{},{},{},{},{}\n", node.id, node.t_us, node.T_odom_base.x_m,
                                       node.T_odom_base.y_m, node.T_odom_base.yaw_rad, kind_name(node.kind));
  auto ok = write_all(nodes_fd_, line, dir_ / "nodes.csv");
  if (ok && options_.sync) ok = sync_fd(nodes_fd_, dir_ / "nodes.csv");
  if (!ok) {
    close_fds();  // a half-written line must stay the last one
    return ok;
  }
  ++count_;
  step(AppendStep::line_synced);
  return {};
}

Result<void> MapWriter::finish() {
  if (finished_) return {};
  if (nodes_fd_ < 0) return fail(ErrorCode::state, dir_.string() + ": an earlier write failed; the map stays incomplete");
  MapParameters p = parameters_;
  p.complete = true;
  p.node_count = count_;
  if (auto ok = write_atomic(dir_ / "map.yaml", map_yaml(p), options_.sync); !ok) return ok;
  parameters_ = p;
  finished_ = true;
  close_fds();
  return {};
}

}  // namespace evtr
