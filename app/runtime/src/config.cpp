#include "evtr/app/config.hpp"

#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <type_traits>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace evtr::app {

namespace {

// Names of enum values as they appear in YAML.
std::string enum_name(WindowKind k) { return k == WindowKind::count ? "count" : "time"; }
std::string enum_name(FrameValues v) { return v == FrameValues::zero_one ? "zero_one" : "signed"; }
std::string enum_name(CorrelationMethod m) {
  switch (m) {
    case CorrelationMethod::fast: return "fast";
    case CorrelationMethod::reference: return "reference";
    case CorrelationMethod::concatenated: return "concatenated";
    case CorrelationMethod::naive: return "naive";
  }
  return "fast";
}

template <class E>
bool enum_parse(const std::string& s, E& out) {
  if constexpr (std::is_same_v<E, WindowKind>) {
    if (s == "count") { out = WindowKind::count; return true; }
    if (s == "time") { out = WindowKind::time; return true; }
  } else if constexpr (std::is_same_v<E, FrameValues>) {
    if (s == "zero_one") { out = FrameValues::zero_one; return true; }
    if (s == "signed") { out = FrameValues::signed_pm1; return true; }
  } else {
    for (auto m : {CorrelationMethod::fast, CorrelationMethod::reference, CorrelationMethod::concatenated,
                   CorrelationMethod::naive}) {
      if (s == enum_name(m)) { out = m; return true; }
    }
  }
  return false;
}

template <class E>
std::string enum_choices() {
  if constexpr (std::is_same_v<E, WindowKind>) return "count, time";
  else if constexpr (std::is_same_v<E, FrameValues>) return "zero_one, signed";
  else return "fast, reference, concatenated, naive";
}

// Reads the fields of one YAML map into a struct, remembering which keys it knew, so that the
// unknown ones can be reported with their full path.
class Reader {
 public:
  Reader(const YAML::Node& node, std::string path, const std::string& file, std::string& error)
      : node_(node), path_(std::move(path)), file_(file), error_(error) {}

  template <class T>
  void field(const char* key, T& value, const char* /*comment*/) {
    known_.insert(key);
    if (!error_.empty() || !node_ || !node_[key]) return;
    const YAML::Node v = node_[key];
    const std::string where = path_.empty() ? key : path_ + "." + key;
    try {
      if constexpr (std::is_enum_v<T>) {
        const auto s = v.as<std::string>();
        if (!enum_parse(s, value))
          error_ = fmt::format("{}: {}: '{}' is not one of {}", file_, where, s, enum_choices<T>());
      } else if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, std::string>) {
        value = v.as<T>();
      } else if constexpr (std::is_integral_v<T>) {
        const auto d = v.as<long long>();
        if (d < 0 && std::is_unsigned_v<T>) throw YAML::Exception(v.Mark(), "negative");
        value = static_cast<T>(d);
      } else {
        value = v.as<T>();
      }
    } catch (const YAML::Exception&) {
      error_ = fmt::format("{}: {}: cannot read '{}' as {}", file_, where, v.Scalar(), type_name<T>());
    }
  }

  template <class S>
  void section(const char* key, S& value, const char* /*comment*/) {
    known_.insert(key);
    if (!error_.empty() || !node_ || !node_[key]) return;
    const YAML::Node sub = node_[key];
    const std::string where = path_.empty() ? key : path_ + "." + key;
    if (!sub.IsMap()) {
      error_ = fmt::format("{}: {}: expected a map of settings", file_, where);
      return;
    }
    Reader r(sub, where, file_, error_);
    visit(value, r);
    r.finish();
  }

  void finish() {
    if (!error_.empty() || !node_) return;
    for (const auto& kv : node_) {
      const auto key = kv.first.as<std::string>();
      if (!known_.contains(key)) {
        std::string names;
        for (const auto& k : known_) names += (names.empty() ? "" : ", ") + k;
        error_ = fmt::format("{}: unknown key '{}' (known here: {})", file_,
                             path_.empty() ? key : path_ + "." + key, names);
        return;
      }
    }
  }

 private:
  template <class T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>) return "true/false";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else if constexpr (std::is_floating_point_v<T>) return "a number";
    else return "text";
  }

  YAML::Node node_;
  std::string path_;
  const std::string& file_;
  std::string& error_;
  std::set<std::string> known_;
};

// Writes the fields of a struct as commented YAML.
class Writer {
 public:
  explicit Writer(int indent) : indent_(indent) {}
  template <class T>
  void field(const char* key, const T& value, const char* comment) {
    std::string v;
    if constexpr (std::is_enum_v<T>) v = enum_name(value);
    else if constexpr (std::is_same_v<T, bool>) v = value ? "true" : "false";
    else if constexpr (std::is_same_v<T, std::string>) v = value;
    else v = fmt::format("{}", value);
    out_ << std::string(static_cast<std::size_t>(indent_), ' ') << key << ": " << v << "  # " << comment << "\n";
  }
  template <class S>
  void section(const char* key, const S& value, const char* comment) {
    out_ << std::string(static_cast<std::size_t>(indent_), ' ') << "# " << comment << "\n"
         << std::string(static_cast<std::size_t>(indent_), ' ') << key << ":\n";
    Writer w(indent_ + 2);
    visit(const_cast<S&>(value), w);
    out_ << w.str();
  }
  std::string str() const { return out_.str(); }

 private:
  int indent_;
  std::ostringstream out_;
};

}  // namespace

// The single list of settings: names, members and one-line comments, shared by reading and dumping.
template <class V>
void visit(EventsConfig& c, V& v) {
  v.field("chunk_bytes", c.chunk_bytes, "bytes read from a file at a time");
  v.field("csv_width", c.csv_width, "sensor width assumed for CSV input");
  v.field("csv_height", c.csv_height, "sensor height assumed for CSV input");
}
template <class V>
void visit(FramesConfig& c, V& v) {
  v.field("binning", c.binning, "sensor pixels per frame pixel in each direction");
  v.field("window", c.window, "count (the method) or time (the ablation)");
  v.field("n_events", c.n_events, "N: events per count window");
  v.field("stride_events", c.stride_events, "M: events the count window advances by");
  v.field("time_window_us", c.time_window_us, "duration of a time window");
  v.field("time_stride_us", c.time_stride_us, "stride of a time window");
  v.field("values", c.values, "zero_one ({0,1}) or signed ({-1,+1}) pixel values");
}
template <class V>
void visit(MatchSection& c, V& v) {
  v.field("compress", c.compress, "C_k: columns summed per compressed column (1 = none)");
  v.field("fov_deg", c.fov_deg, "horizontal field of view of the lens, degrees");
  v.field("subpixel", c.subpixel, "angles from the parabolic sub-pixel offset");
  v.field("method", c.method, "fast, reference, concatenated or naive");
}
template <class V>
void visit(Config& c, V& v) {
  v.field("log_level", c.log_level, "trace, debug, info, warn, error or off");
  v.section("events", c.events, "reading recordings");
  v.section("frames", c.frames, "event frames (paper III-A)");
  v.section("match", c.match, "frame matching (paper III-C, III-E)");
}

MatchConfig Config::match_config() const noexcept {
  MatchConfig m;
  m.compress = match.compress;
  m.values = frames.values;
  m.fov_rad = match.fov_deg * std::numbers::pi / 180.0;
  m.subpixel = match.subpixel;
  m.method = match.method;
  return m;
}

OpenOptions Config::open_options() const noexcept {
  OpenOptions o;
  o.chunk_bytes = events.chunk_bytes;
  o.csv_geometry = {events.csv_width, events.csv_height};
  return o;
}

Result<void> validate(const Config& c, const std::string& name) {
  auto bad = [&](const char* key, const std::string& why) {
    return fail(ErrorCode::invalid_argument, fmt::format("{}: {}: {}", name, key, why));
  };
  static const std::set<std::string> levels{"trace", "debug", "info", "warn", "error", "critical", "off"};
  if (!levels.contains(c.log_level)) return bad("log_level", "'" + c.log_level + "' is not a log level");
  if (c.events.chunk_bytes < 16 || c.events.chunk_bytes > (std::size_t{1} << 30))
    return bad("events.chunk_bytes", "must be between 16 and 2^30");
  if (c.events.csv_width < 1 || c.events.csv_width > 65535) return bad("events.csv_width", "must be 1..65535");
  if (c.events.csv_height < 1 || c.events.csv_height > 65535) return bad("events.csv_height", "must be 1..65535");
  if (c.frames.binning < 1 || c.frames.binning > 64) return bad("frames.binning", "must be 1..64");
  if (c.frames.n_events < 1 || c.frames.n_events > 100'000'000) return bad("frames.n_events", "must be 1..1e8");
  if (c.frames.stride_events < 1 || c.frames.stride_events > c.frames.n_events)
    return bad("frames.stride_events", "must be 1..n_events");
  if (c.frames.time_window_us < 1) return bad("frames.time_window_us", "must be >= 1");
  if (c.frames.time_stride_us < 1 || c.frames.time_stride_us > c.frames.time_window_us)
    return bad("frames.time_stride_us", "must be 1..time_window_us");
  if (c.match.compress < 1 || c.match.compress > 320) return bad("match.compress", "must be 1..320");
  if (!(c.match.fov_deg > 0.0 && c.match.fov_deg < 360.0)) return bad("match.fov_deg", "must be in (0, 360)");
  return {};
}

Result<Config> parse_config(const std::string& yaml_text, const std::string& name) {
  Config config;
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return fail(ErrorCode::format, fmt::format("{}: line {}: {}", name, e.mark.line + 1, e.msg));
  }
  if (root.IsNull()) return config;  // an empty file means all defaults
  if (!root.IsMap()) return fail(ErrorCode::format, name + ": expected a map of settings at the top level");
  std::string error;
  Reader reader(root, "", name, error);
  visit(config, reader);
  reader.finish();
  if (!error.empty()) return fail(ErrorCode::invalid_argument, error);
  if (auto ok = validate(config, name); !ok) return std::unexpected(ok.error());
  return config;
}

Result<Config> load_config(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::not_found, fmt::format("{}: cannot open config file", path.string()));
  std::ostringstream text;
  text << in.rdbuf();
  return parse_config(text.str(), path.string());
}

std::string dump_config(const Config& config) {
  Writer w(0);
  visit(const_cast<Config&>(config), w);
  return "# evtr configuration (defaults: the paper's Table III)\n" + w.str();
}

}  // namespace evtr::app
