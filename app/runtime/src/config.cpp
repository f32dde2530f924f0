#include "evtr/app/config.hpp"

#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <type_traits>
#include <utility>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace evtr::app {

// Sections that are core or hw structs (namespaces evtr, evtr::scout) are not found by argument-dependent lookup from
// Reader / Writer, so they are declared before them.
template <class V>
void visit(VelocityLimits& c, V& v);
template <class V>
void visit(PolarConfig& c, V& v);
template <class V>
void visit(SmcConfig& c, V& v);
template <class V>
void visit(scout::ScoutOptions& c, V& v);
template <class V>
void visit(evk4::CameraSettings& c, V& v);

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
std::string enum_name(AlongPathThreshold t) {
  return t == AlongPathThreshold::score ? "score" : t == AlongPathThreshold::raw ? "raw" : t == AlongPathThreshold::relative ? "relative" : "peak";
}
std::string enum_name(ControllerKind k) { return k == ControllerKind::smc ? "smc" : "polar"; }
std::string enum_name(scout::OdometryFeed f) { return f == scout::OdometryFeed::wheels ? "wheels" : "motion_state"; }

template <class E>
bool enum_parse(const std::string& s, E& out) {
  if constexpr (std::is_same_v<E, WindowKind>) {
    if (s == "count") { out = WindowKind::count; return true; }
    if (s == "time") { out = WindowKind::time; return true; }
  } else if constexpr (std::is_same_v<E, FrameValues>) {
    if (s == "zero_one") { out = FrameValues::zero_one; return true; }
    if (s == "signed") { out = FrameValues::signed_pm1; return true; }
  } else if constexpr (std::is_same_v<E, AlongPathThreshold>) {
    if (s == "score") { out = AlongPathThreshold::score; return true; }
    if (s == "raw") { out = AlongPathThreshold::raw; return true; }
    if (s == "relative") { out = AlongPathThreshold::relative; return true; }
    if (s == "peak") { out = AlongPathThreshold::peak; return true; }
  } else if constexpr (std::is_same_v<E, ControllerKind>) {
    if (s == "smc") { out = ControllerKind::smc; return true; }
    if (s == "polar") { out = ControllerKind::polar; return true; }
  } else if constexpr (std::is_same_v<E, scout::OdometryFeed>) {
    if (s == "motion_state") { out = scout::OdometryFeed::motion_state; return true; }
    if (s == "wheels") { out = scout::OdometryFeed::wheels; return true; }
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
  else if constexpr (std::is_same_v<E, AlongPathThreshold>) return "score, raw, relative, peak";
  else if constexpr (std::is_same_v<E, ControllerKind>) return "smc, polar";
  else return "fast, reference, concatenated, naive";
}

// Reads the fields of one YAML map into a struct, remembering which keys it knew, so that the
// unknown ones can be reported with their full path.
class Reader {
 public:
  Reader(const YAML::Node& node, std::string path, std::string file, std::string& error)
      : node_(node), path_(std::move(path)), file_(std::move(file)), error_(error) {}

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
      } else if constexpr (std::is_same_v<T, std::string>) {
        value = v.IsNull() ? std::string() : v.as<std::string>();  // `key:` with nothing after it is the empty string
      } else if constexpr (std::is_same_v<T, bool>) {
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
  std::string file_;  // a copy: with_setting passes a literal, whose temporary ends with the constructor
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
void visit(TeachSection& c, V& v) {
  v.field("delta_d_m", c.delta_d_m, "Delta_d: a node after moving this far, m");
  v.field("delta_alpha_deg", c.delta_alpha_deg, "Delta_alpha: or after turning this far, degrees");
}
template <class V>
void visit(RepeatSection& c, V& v) {
  v.field("search_half_width", c.search_half_width, "s: nodes matched on either side of the goal");
  v.field("g_theta", c.g_theta, "lateral gain per correction (paper); applied as g_theta * paper_rate_hz per second");
  v.field("g_rho", c.g_rho, "along-path gain per correction (paper); applied as g_rho * paper_rate_hz per second");
  v.field("paper_rate_hz", c.paper_rate_hz, "correction rate the paper's gains belong to");
  v.field("max_correction_dt_s", c.max_correction_dt_s, "longest time one correction integrates over, s");
  v.field("lookahead_fraction", c.lookahead_fraction, "a goal is reached within this times Delta_d");
  v.field("goal_heading_tolerance_deg", c.goal_heading_tolerance_deg, "and with the heading within this, degrees");
  v.field("turning_tolerance_m", c.turning_tolerance_m, "turning and final goals are reached within this, m");
  v.field("camera_x_m", c.camera_x_m, "camera position on the base, forwards, m");
  v.field("camera_y_m", c.camera_y_m, "camera position on the base, to the left, m");
  v.field("min_score", c.min_score, "no correction below this best normalised score");
  v.field("threshold_on", c.threshold_on, "score (normalised), raw (rho, as the paper), relative (score / best score in the window) or peak (best node; rho_bar = its margin over the window mean): what rho_bar applies to");
  v.field("rho_bar", c.rho_bar, "along-path noise threshold (Eq. 8)");
  v.field("global_min_score", c.global_min_score, "global localisation refuses to start below this best score");
  v.field("relocalise_half_width", c.relocalise_half_width, "nodes searched either side when resuming from lost");
  v.field("lost_score", c.lost_score, "below this best score the robot may be lost ...");
  v.field("lost_distance_m", c.lost_distance_m, "... once it has travelled this far, m");
  v.field("min_correction_speed_mps", c.min_correction_speed_mps, "below this speed corrections integrate proportionally less time, m/s (our addition)");
  v.field("turn_correction", c.turn_correction, "at turning goals correct the goal heading from the goal node's offset (our addition)");
  v.field("driven_past", c.driven_past, "a goal the base drove past counts as reached, whatever the heading (our addition)");
}
template <class V>
void visit(BaselineSection& c, V& v) {
  v.field("search_half_width", c.search_half_width, "sr: nodes searched either side of the goal (their launch files: 3)");
  v.field("k_theta_per_image", c.k_theta_per_image, "K_theta: lateral gain per conventional image");
  v.field("k_rho_per_image", c.k_rho_per_image, "K_p: along-path gain per conventional image");
  v.field("min_score", c.min_score, "no correction below this NCC");
  v.field("rho_bar", c.rho_bar, "along-path NCC threshold");
  v.field("global_min_score", c.global_min_score, "global localisation refuses below this NCC");
  v.field("lost_score", c.lost_score, "below this best NCC the robot may be lost (our addition)");
  v.field("lookahead_m", c.lookahead_m, "the controller drives to the virtual waypoint this far ahead of a goal, reached within this of it, m");
  v.field("goal_heading_tolerance_deg", c.goal_heading_tolerance_deg, "and with the heading within this, degrees");
}
template <class V>
void visit(LocaliseSection& c, V& v) {
  v.field("start_radius_m", c.start_radius_m, "at-start and near starts: hypotheses within this of the node, m, along the route (and in space on closed routes)");
  v.field("speed_mps", c.speed_mps, "creep speed while localising (event methods), m/s");
  v.field("min_creep_m", c.min_creep_m, "creep at least this far before deciding (event methods), m");
  v.field("max_creep_m", c.max_creep_m, "creep at most this far while the hypotheses do not separate, then refuse (event methods), m");
  v.field("step_m", c.step_m, "score one frame per this much creeping, m");
  v.field("turn_test", c.turn_test, "where the creep must stop at an in-place turn of a hypothesis still in the running, turn in place as it does and let the frames confirm or refute it (event methods)");
  v.field("turn_radps", c.turn_radps, "turn rate of that test, rad/s");
  v.field("margin", c.margin, "the best hypothesis must beat every rival by this mean score (at-start, near, relocalising)");
  v.field("anywhere_margin", c.anywhere_margin, "... by this when it starts anywhere, until it has crept anywhere_margin_m (the whole route: more rivals, a high one by chance over few frames)");
  v.field("anywhere_margin_m", c.anywhere_margin_m, "see anywhere_margin, m");
  v.field("anywhere_late_margin", c.anywhere_late_margin, "... and by this after that (the rivals left are the route's look-alikes: docs/results.md)");
  v.field("exclusion_nodes", c.exclusion_nodes, "hypotheses this close to the best along the route are not its rivals, nodes");
  v.field("rival_distance_m", c.rival_distance_m, "nor are those that put the robot this close to the best's place, m ...");
  v.field("rival_heading_deg", c.rival_heading_deg, "... heading within this of it, degrees");
  v.field("gray_timeout_s", c.gray_timeout_s, "the NCC baselines (which do not creep) refuse after this long, s");
}
template <class V>
void visit(VelocityLimits& c, V& v) {
  v.field("v_max_mps", c.v_max_mps, "|v| limit, m/s");
  v.field("w_max_radps", c.w_max_radps, "|w| limit, rad/s");
  v.field("a_max_mps2", c.a_max_mps2, "|dv/dt| limit, m/s^2");
  v.field("alpha_max_radps2", c.alpha_max_radps2, "|dw/dt| limit, rad/s^2");
}
template <class V>
void visit(PolarConfig& c, V& v) {
  v.field("k_rho", c.k_rho, "v = k_rho * distance");
  v.field("k_alpha", c.k_alpha, "w gain on the bearing of the goal");
  v.field("k_beta", c.k_beta, "w gain on the goal heading seen along the bearing (negative)");
  v.field("turn_radius_m", c.turn_radius_m, "closer than this: turn on the spot, m");
  v.field("k_turn", c.k_turn, "w = k_turn * heading error when turning on the spot");
  v.field("min_w_radps", c.min_w_radps, "slowest turn on the spot, rad/s");
  v.field("max_w_radps", c.max_w_radps, "fastest turn (their max_w; the base's limits.w_max_radps applies too), rad/s");
  v.field("max_v_mps", c.max_v_mps, "their max_v: the repeat speed is capped to it (the base's limits.v_max_mps applies too), m/s");
}
template <class V>
void visit(SmcConfig& c, V& v) {
  v.field("c1", c.c1, "identified dynamics: dv/dt = (c3 w^2 - c4 v + v_r) / c1");
  v.field("c2", c.c2, "dw/dt = (-c5 v w - c6 w + w_r) / c2");
  v.field("c3", c.c3, "see c1");
  v.field("c4", c.c4, "see c1");
  v.field("c5", c.c5, "see c2");
  v.field("c6", c.c6, "see c2");
  v.field("uncertainty", c.uncertainty, "relative bound on c1..c6 for the robust terms");
  v.field("x0_m", c.x0_m, "instantaneous centre of rotation, x in the base frame, m");
  v.field("x0_min_m", c.x0_min_m, "lower bound of x0 (negative), m");
  v.field("x0_max_m", c.x0_max_m, "upper bound of x0, m");
  v.field("lambda1", c.lambda1, "surface s1 constant");
  v.field("lambda2", c.lambda2, "surface s2 constant");
  v.field("k1", c.k1, "robustness gain of v");
  v.field("k2", c.k2, "robustness gain of w");
  v.field("phi1", c.phi1, "boundary layer of sat(s1 / phi1)");
  v.field("phi2", c.phi2, "boundary layer of sat(s2 / phi2)");
  v.field("turn_radius_m", c.turn_radius_m, "within this of a stop goal turn on the spot (our addition), m");
  v.field("k_turn", c.k_turn, "w = k_turn * heading error when turning on the spot");
  v.field("max_v_mps", c.max_v_mps, "output saturation of |v|, 0 none (their threshold_vx 0.4; limits.v_max_mps applies too), m/s");
  v.field("max_w_radps", c.max_w_radps, "output saturation of |w|, 0 none (their threshold_omega 0.9425; limits.w_max_radps applies too), rad/s");
}
template <class V>
void visit(ControlSection& c, V& v) {
  v.field("controller", c.controller, "smc (Nourizadeh, the paper's) or polar (Dall'Osto)");
  v.field("speed_mps", c.speed_mps, "repeat speed, m/s (the paper: 0.3-1.7)");
  v.section("limits", c.limits, "what the controllers may command");
  v.field("brake_for_stops", c.brake_for_stops, "cap the speed to what stops the base at the next turning goal or the end (our addition)");
  v.section("polar", c.polar, "polar drive-to-pose controller (Dall'Osto et al.)");
  v.section("smc", c.smc, "sliding mode controller (Nourizadeh et al.; Jackal values)");
}
template <class V>
void visit(scout::ScoutOptions& c, V& v) {
  v.field("link_timeout_s", c.link_timeout_s, "no 0x221 feedback for this long: the base link is lost (fault), s");
  v.field("command_timeout_s", c.command_timeout_s, "the TX loop sends zero this long after the last new command, s");
  v.field("tx_period_s", c.tx_period_s, "the TX loop resends the newest command this often, s");
  v.field("detect_timeout_s", c.detect_timeout_s, "how long to listen for the robot's protocol when opening, s");
  v.field("odometry", c.odometry, "motion_state (integrate 0x221) or wheels (0x311 wheel distances over b_eff_m)");
  v.field("b_eff_m", c.b_eff_m, "effective track of wheel-distance odometry, m (calibrate by spinning in place)");
  v.field("max_linear_mps", c.limits.linear_mps, "every 0x111 is clamped to this |v|, m/s (V2 firmware clamps nothing)");
  v.field("max_angular_radps", c.limits.angular_radps, "every 0x111 is clamped to this |w|, rad/s");
}
template <class V>
void visit(evk4::CameraSettings& c, V& v) {
  v.field("bias_diff_on", c.biases.diff_on, "ON contrast threshold, offset from the factory default (IMX636 -150..200; the paper: 40)");
  v.field("bias_diff_off", c.biases.diff_off, "OFF contrast threshold (-150..200; the paper: 40)");
  v.field("bias_fo", c.biases.fo, "pixel low-pass filter (-150..200; the paper: -35)");
  v.field("bias_hpf", c.biases.hpf, "high-pass filter (0..255; the paper: 0)");
  v.field("bias_refr", c.biases.refr, "refractory period (-50..255; the paper: 0)");
  v.field("bias_file", c.bias_file, "a Metavision .bias file whose values replace the biases above (empty: none)");
  v.field("roi_x", c.roi_x, "region of interest: left column, sensor pixels");
  v.field("roi_y", c.roi_y, "region of interest: top row");
  v.field("roi_width", c.roi_width, "region of interest: width (0 with roi_height 0: the whole sensor)");
  v.field("roi_height", c.roi_height, "region of interest: height");
  v.field("erc_mev_s", c.erc_mev_s, "event rate control: the camera sheds events above this rate, Mev/s (0: off)");
}
template <class V>
void visit(Config& c, V& v) {
  v.field("log_level", c.log_level, "trace, debug, info, warn, error or off");
  v.section("events", c.events, "reading recordings");
  v.section("frames", c.frames, "event frames (paper III-A)");
  v.section("match", c.match, "frame matching (paper III-C, III-E)");
  v.section("teach", c.teach, "teach node spacing (paper III-B)");
  v.section("repeat", c.repeat, "repeat localiser (paper III-C, docs/repeat.md)");
  v.section("baseline", c.baseline, "localiser of the NCC baselines (Dall'Osto et al.)");
  v.section("localise", c.localise, "global localisation at the start and after lost, every method (docs/repeat.md, Starting)");
  v.section("control", c.control, "controllers");
  v.section("scout", c.scout, "the Scout Mini base over CAN (--base scout:IFACE, scout-fake; docs/hardware.md)");
  v.section("camera", c.camera, "the EVK4 through OpenEB (--source evk4[:SERIAL]; docs/hardware.md)");
}

GlobalLocaliserConfig Config::global_config(double node_spacing_m, double min_score, bool creeps, bool circular) const noexcept {
  GlobalLocaliserConfig g;
  g.node_spacing_m = node_spacing_m;
  g.step_m = localise.step_m;
  g.min_creep_m = creeps ? localise.min_creep_m : 0.0;
  g.min_score = min_score;
  g.margin = localise.margin;
  g.exclusion_nodes = localise.exclusion_nodes;
  g.rival_distance_m = localise.rival_distance_m;
  g.rival_heading_deg = localise.rival_heading_deg;
  g.circular = circular;
  return g;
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

TeachConfig Config::teach_config() const noexcept {
  return {teach.delta_d_m, teach.delta_alpha_deg * std::numbers::pi / 180.0};
}

MapParameters Config::map_parameters(Geometry sensor, Geometry frame) const noexcept {
  MapParameters p;
  p.sensor = sensor;
  p.binning = frames.binning;
  p.frame = frame;
  p.window = frames.window == WindowKind::count ? FrameWindow::count : FrameWindow::time;
  p.n_events = frames.n_events;
  p.stride_events = frames.stride_events;
  p.time_window_us = frames.time_window_us;
  p.time_stride_us = frames.time_stride_us;
  p.values = frames.values;
  p.compress = std::min(match.compress, frame.width);
  p.fov_rad = match.fov_deg * std::numbers::pi / 180.0;
  const TeachConfig t = teach_config();
  p.delta_d_m = t.delta_d_m;
  p.delta_alpha_rad = t.delta_alpha_rad;
  return p;
}

LocaliserConfig Config::localiser_config(double goal_spacing_m, bool circular) const noexcept {
  LocaliserConfig l;
  l.search_half_width = repeat.search_half_width;
  l.g_theta = repeat.g_theta;
  l.g_rho = repeat.g_rho;
  l.paper_rate_hz = repeat.paper_rate_hz;
  l.max_correction_dt_s = repeat.max_correction_dt_s;
  l.goal_spacing_m = goal_spacing_m;
  l.lookahead_fraction = repeat.lookahead_fraction;
  l.goal_heading_tolerance_rad = repeat.goal_heading_tolerance_deg * std::numbers::pi / 180.0;
  l.turning_tolerance_m = repeat.turning_tolerance_m;
  l.T_base_camera = {repeat.camera_x_m, repeat.camera_y_m, 0.0};
  l.min_score = repeat.min_score;
  l.threshold_on = repeat.threshold_on;
  l.rho_bar = repeat.rho_bar;
  l.global_min_score = repeat.global_min_score;
  l.relocalise_half_width = repeat.relocalise_half_width;
  l.lost_score = repeat.lost_score;
  l.lost_distance_m = repeat.lost_distance_m;
  l.circular = circular;
  l.turn_correction = repeat.turn_correction;
  l.min_correction_speed_mps = repeat.min_correction_speed_mps;
  l.driven_past = repeat.driven_past;
  return l;
}

PolarConfig Config::polar_config() const noexcept {
  PolarConfig p = control.polar;
  p.speed_mps = control.speed_mps;
  return p;
}

SmcConfig Config::smc_config() const noexcept {
  SmcConfig p = control.smc;
  p.speed_mps = control.speed_mps;
  return p;
}

OpenOptions Config::open_options() const noexcept {
  OpenOptions o;
  o.chunk_bytes = events.chunk_bytes;
  o.csv_geometry = {events.csv_width, events.csv_height};
  return o;
}

scout::ScoutOptions Config::scout_options() const noexcept {
  scout::ScoutOptions o = scout;
  o.base_limits.v_max_mps = scout.limits.linear_mps;
  o.base_limits.w_max_radps = scout.limits.angular_radps;
  return o;
}

Result<void> validate(const Config& c, const std::string& name) {
  auto bad = [&](const char* key, const std::string& why) {
    return fail(ErrorCode::invalid_argument, fmt::format("{}: {}: {}", name, key, why));
  };
  static const std::set<std::string> levels{"trace", "debug", "info", "warn", "error", "critical", "off"};
  if (!levels.contains(c.log_level)) return bad("log_level", "'" + c.log_level + "' is not a log level");
  if (auto ok = scout::check(c.scout); !ok) return fail(ErrorCode::invalid_argument, name + ": " + ok.error().message);
  if (auto ok = evk4::check(c.camera); !ok) return fail(ErrorCode::invalid_argument, name + ": " + ok.error().message);
  for (auto [key, v] : {std::pair{"scout.max_linear_mps", c.scout.limits.linear_mps},
                        std::pair{"scout.max_angular_radps", c.scout.limits.angular_radps}})
    if (!(v > 0.0 && v <= 2.5)) return bad(key, "must be in (0, 2.5] (the Scout Mini's limits)");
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
  if (c.baseline.search_half_width < 1 || c.baseline.search_half_width > 100)
    return bad("baseline.search_half_width", "must be 1..100");
  for (auto [key, v] : {std::pair{"baseline.k_theta_per_image", c.baseline.k_theta_per_image},
                        std::pair{"baseline.k_rho_per_image", c.baseline.k_rho_per_image}})
    if (!(v >= 0.0 && v <= 1.0)) return bad(key, "must be in [0, 1]");
  for (auto [key, v] : {std::pair{"baseline.min_score", c.baseline.min_score}, std::pair{"baseline.rho_bar", c.baseline.rho_bar},
                        std::pair{"baseline.global_min_score", c.baseline.global_min_score},
                        std::pair{"baseline.lost_score", c.baseline.lost_score}})
    if (!(v >= -1.0 && v <= 1.0)) return bad(key, "must be in [-1, 1]");
  if (!(c.baseline.lookahead_m > 0.0 && c.baseline.lookahead_m <= 1.0)) return bad("baseline.lookahead_m", "must be in (0, 1]");
  if (!(c.baseline.goal_heading_tolerance_deg > 0.0 && c.baseline.goal_heading_tolerance_deg <= 180.0))
    return bad("baseline.goal_heading_tolerance_deg", "must be in (0, 180]");
  if (!(c.teach.delta_d_m > 0.0 && c.teach.delta_d_m <= 100.0)) return bad("teach.delta_d_m", "must be in (0, 100]");
  if (!(c.teach.delta_alpha_deg > 0.0 && c.teach.delta_alpha_deg <= 180.0))
    return bad("teach.delta_alpha_deg", "must be in (0, 180]");
  if (!(c.repeat.goal_heading_tolerance_deg > 0.0 && c.repeat.goal_heading_tolerance_deg <= 180.0))
    return bad("repeat.goal_heading_tolerance_deg", "must be in (0, 180]");
  if (auto ok = evtr::validate(c.localiser_config(0.2, false)); !ok)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: repeat.{}", name, ok.error().message));
  if (auto ok = evtr::validate(c.global_config(0.2, c.repeat.global_min_score, true, false)); !ok)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: localise.{}", name, ok.error().message));
  if (!(c.localise.anywhere_margin >= 0.0 && c.localise.anywhere_margin <= 1.0))
    return bad("localise.anywhere_margin", "must be in [0, 1]");
  if (!(c.localise.anywhere_late_margin >= 0.0 && c.localise.anywhere_late_margin <= 1.0))
    return bad("localise.anywhere_late_margin", "must be in [0, 1]");
  if (!(c.localise.anywhere_margin_m >= 0.0 && c.localise.anywhere_margin_m <= 100.0))
    return bad("localise.anywhere_margin_m", "must be in [0, 100]");
  if (!(c.localise.start_radius_m >= 0.0 && c.localise.start_radius_m <= 1000.0))
    return bad("localise.start_radius_m", "must be in [0, 1000]");
  if (!(c.localise.speed_mps >= 0.0 && c.localise.speed_mps <= c.control.limits.v_max_mps))
    return bad("localise.speed_mps", "must be in [0, control.limits.v_max_mps]");
  if (!(c.localise.max_creep_m >= c.localise.min_creep_m && c.localise.max_creep_m <= 100.0))
    return bad("localise.max_creep_m", "must be in [localise.min_creep_m, 100]");
  if (!(c.localise.turn_radps > 0.0 && c.localise.turn_radps <= c.control.limits.w_max_radps))
    return bad("localise.turn_radps", "must be in (0, control.limits.w_max_radps]");
  if (!(c.localise.gray_timeout_s > 0.0 && c.localise.gray_timeout_s <= 3600.0))
    return bad("localise.gray_timeout_s", "must be in (0, 3600]");
  const auto& k = c.control;
  const std::initializer_list<std::pair<const char*, double>> limits{
      {"control.limits.v_max_mps", k.limits.v_max_mps},
      {"control.limits.w_max_radps", k.limits.w_max_radps},
      {"control.limits.a_max_mps2", k.limits.a_max_mps2},
      {"control.limits.alpha_max_radps2", k.limits.alpha_max_radps2}};
  for (const auto& [key, value] : limits)
    if (!(value > 0.0 && value < 100.0)) return bad(key, "must be in (0, 100)");
  if (!(k.speed_mps > 0.0 && k.speed_mps <= k.limits.v_max_mps))
    return bad("control.speed_mps", "must be in (0, control.limits.v_max_mps]");
  if (!(k.polar.k_rho > 0.0)) return bad("control.polar.k_rho", "must be > 0");
  if (!(k.polar.k_alpha > k.polar.k_rho)) return bad("control.polar.k_alpha", "must be > k_rho (stability)");
  if (!(k.polar.k_beta < 0.0)) return bad("control.polar.k_beta", "must be < 0 (stability)");
  if (!(k.polar.turn_radius_m >= 0.0)) return bad("control.polar.turn_radius_m", "must be >= 0");
  if (!(k.polar.k_turn > 0.0)) return bad("control.polar.k_turn", "must be > 0");
  if (!(k.polar.min_w_radps >= 0.0)) return bad("control.polar.min_w_radps", "must be >= 0");
  if (!(k.polar.max_w_radps > 0.0 && k.polar.max_w_radps >= k.polar.min_w_radps))
    return bad("control.polar.max_w_radps", "must be > 0 and >= control.polar.min_w_radps");
  if (!(k.polar.max_v_mps > 0.0 && k.polar.max_v_mps <= 2.5)) return bad("control.polar.max_v_mps", "must be in (0, 2.5]");
  if (!(k.smc.max_v_mps >= 0.0 && k.smc.max_v_mps <= 2.5)) return bad("control.smc.max_v_mps", "must be in [0, 2.5] (0: none)");
  if (!(k.smc.max_w_radps >= 0.0 && k.smc.max_w_radps <= 2.5)) return bad("control.smc.max_w_radps", "must be in [0, 2.5] (0: none)");
  if (!(k.smc.c1 > 0.0)) return bad("control.smc.c1", "must be > 0");
  if (!(k.smc.c2 > 0.0)) return bad("control.smc.c2", "must be > 0");
  if (!(k.smc.uncertainty >= 0.0 && k.smc.uncertainty < 1.0)) return bad("control.smc.uncertainty", "must be in [0, 1)");
  if (!(k.smc.x0_min_m < 0.0)) return bad("control.smc.x0_min_m", "must be < 0");
  if (!(k.smc.x0_min_m <= k.smc.x0_m && k.smc.x0_m <= k.smc.x0_max_m))
    return bad("control.smc.x0_m", "must be in [x0_min_m, x0_max_m]");
  if (!(k.smc.phi1 > 0.0)) return bad("control.smc.phi1", "must be > 0");
  if (!(k.smc.phi2 > 0.0)) return bad("control.smc.phi2", "must be > 0");
  if (!(k.smc.turn_radius_m >= 0.0)) return bad("control.smc.turn_radius_m", "must be >= 0");
  if (!(k.smc.k_turn > 0.0)) return bad("control.smc.k_turn", "must be > 0");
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

Result<Config> with_setting(const Config& config, const std::string& key, const std::string& value) {
  if (key.empty() || key.front() == '.' || key.back() == '.' || key.find("..") != std::string::npos)
    return fail(ErrorCode::invalid_argument, fmt::format("set_param: '{}' is not a setting (expected section.key)", key));
  YAML::Node leaf;
  try {
    leaf = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    return fail(ErrorCode::invalid_argument, fmt::format("set_param: {}: cannot read '{}': {}", key, value, e.msg));
  }
  if (!leaf.IsScalar()) return fail(ErrorCode::invalid_argument, fmt::format("set_param: {}: '{}' is not a single value", key, value));
  // {a: {b: value}} for "a.b", read over a copy of `config` (the reader sets only what it finds).
  YAML::Node root = leaf;
  for (std::size_t end = key.size(); end != std::string::npos;) {
    const std::size_t dot = key.rfind('.', end - 1);
    const std::string part = key.substr(dot == std::string::npos ? 0 : dot + 1, end - (dot == std::string::npos ? 0 : dot + 1));
    YAML::Node parent(YAML::NodeType::Map);
    parent[part] = root;
    root = parent;
    end = dot;
  }
  Config out = config;
  std::string error;
  Reader reader(root, "", "set_param", error);
  visit(out, reader);
  reader.finish();
  if (!error.empty()) return fail(ErrorCode::invalid_argument, error);
  if (auto ok = validate(out, "set_param"); !ok) return std::unexpected(ok.error());
  return out;
}

bool live_setting(const std::string& key) noexcept { return key.rfind("repeat.", 0) == 0 || key.rfind("control.", 0) == 0; }

std::string dump_config(const Config& config) {
  Writer w(0);
  visit(const_cast<Config&>(config), w);
  return "# evtr configuration (defaults: the paper's Table III)\n" + w.str();
}

}  // namespace evtr::app
