#include "evtr/hw/sim/world.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include <yaml-cpp/yaml.h>

namespace evtr::sim {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Validation errors unwind the recursive reader to parse_world(), which turns them into a
// Result: the exception never leaves this file.
struct LoadError {
  std::string path;
  std::string message;
};

[[noreturn]] void error_at(const std::string& path, std::string message) {
  throw LoadError{path, std::move(message)};
}

std::string scalar_text(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "nothing";
}

std::string child(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

// A map node together with its key path; rejects keys nobody asked for.
class MapReader {
 public:
  MapReader(const YAML::Node& node, std::string path, std::initializer_list<std::string_view> allowed)
      : node_(node), path_(std::move(path)) {
    if (!node_.IsMap()) error_at(path_.empty() ? "(top level)" : path_, "expected a map, got " + scalar_text(node_));
    for (const auto& kv : node_) {
      const std::string key = kv.first.Scalar();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::string list;
        for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        error_at(child(path_, key), "unknown key (allowed: " + list + ")");
      }
    }
  }
  bool has(const std::string& key) const { return static_cast<bool>(node_[key]); }
  YAML::Node get(const std::string& key) const { return node_[key]; }
  std::string path(const std::string& key) const { return child(path_, key); }
  const std::string& path() const { return path_; }

  YAML::Node require(const std::string& key) const {
    if (!has(key)) error_at(path(key), "required key is missing");
    return node_[key];
  }
  double number(const std::string& key, std::optional<double> def, double lo = -1e12, double hi = 1e12,
                bool lo_open = false) const {
    if (!has(key)) {
      if (!def) error_at(path(key), "required key is missing");
      return *def;
    }
    return as_number(node_[key], path(key), lo, hi, lo_open);
  }
  std::string text(const std::string& key, std::optional<std::string> def) const {
    if (!has(key)) {
      if (!def) error_at(path(key), "required key is missing");
      return *def;
    }
    const auto n = node_[key];
    if (!n.IsScalar()) error_at(path(key), "expected a string, got " + scalar_text(n));
    return n.Scalar();
  }
  bool boolean(const std::string& key, bool def) const {
    if (!has(key)) return def;
    const auto n = node_[key];
    const std::string s = n.IsScalar() ? n.Scalar() : "";
    if (s == "true" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "no" || s == "off") return false;
    error_at(path(key), "expected true or false, got " + scalar_text(n));
  }

  static double as_number(const YAML::Node& n, const std::string& path, double lo, double hi, bool lo_open) {
    if (!n.IsScalar()) error_at(path, "expected a number, got " + scalar_text(n));
    const std::string& s = n.Scalar();
    double v = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v))
      error_at(path, "expected a number, got '" + s + "'");
    if (v < lo || v > hi || (lo_open && v == lo)) {
      std::ostringstream os;
      os << "value " << s << " is out of range " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
      error_at(path, os.str());
    }
    return v;
  }

 private:
  YAML::Node node_;
  std::string path_;
};

Eigen::Vector2d as_point(const YAML::Node& n, const std::string& path) {
  if (!n.IsSequence() || n.size() != 2) error_at(path, "expected a point [x, y], got " + scalar_text(n));
  return {MapReader::as_number(n[0], path + "[0]", -1e6, 1e6, false),
          MapReader::as_number(n[1], path + "[1]", -1e6, 1e6, false)};
}

std::vector<Eigen::Vector2d> as_points(const YAML::Node& n, const std::string& path, std::size_t min_count) {
  if (!n.IsSequence()) error_at(path, "expected a list of points [[x, y], ...], got " + scalar_text(n));
  if (n.size() < min_count)
    error_at(path, "expected at least " + std::to_string(min_count) + " points, got " + std::to_string(n.size()));
  std::vector<Eigen::Vector2d> pts;
  for (std::size_t i = 0; i < n.size(); ++i) pts.push_back(as_point(n[i], index(path, i)));
  return pts;
}

std::uint64_t as_seed(const MapReader& r, const std::string& key, std::uint64_t def) {
  if (!r.has(key)) return def;
  const auto n = r.get(key);
  const std::string s = n.IsScalar() ? n.Scalar() : "";
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size())
    error_at(r.path(key), "expected a non-negative integer, got " + scalar_text(n));
  return v;
}

constexpr std::array<std::pair<TextureKind, std::string_view>, 12> kKindNames{{
    {TextureKind::plain, "plain"},     {TextureKind::noise, "noise"},   {TextureKind::cubicle, "cubicle"},
    {TextureKind::facade, "facade"},   {TextureKind::bark, "bark"},     {TextureKind::foliage, "foliage"},
    {TextureKind::carpet, "carpet"},   {TextureKind::tile, "tile"},     {TextureKind::paving, "paving"},
    {TextureKind::grass, "grass"},     {TextureKind::ceiling, "ceiling"}, {TextureKind::stripes, "stripes"},
}};

// Built-in textures, one per kind under the kind's name, so small worlds need no `textures`.
std::vector<TextureSpec> builtin_textures() {
  auto t = [](std::string name, TextureKind k, double mean, double contrast, double period, double scale,
              std::uint64_t seed) { return TextureSpec{std::move(name), k, seed, mean, contrast, period, scale}; };
  return {
      t("plain", TextureKind::plain, 0.70, 0.06, 4.0, 0.6, 11),
      t("noise", TextureKind::noise, 0.50, 0.45, 2.0, 0.15, 12),
      t("cubicle", TextureKind::cubicle, 0.50, 0.70, 1.6, 0.08, 13),
      t("facade", TextureKind::facade, 0.62, 0.20, 3.0, 0.5, 14),
      t("bark", TextureKind::bark, 0.30, 0.60, 1.0, 0.03, 15),
      t("foliage", TextureKind::foliage, 0.28, 0.80, 1.0, 0.12, 16),
      t("carpet", TextureKind::carpet, 0.30, 0.45, 1.0, 0.03, 17),
      t("tile", TextureKind::tile, 0.65, 0.30, 0.6, 0.05, 18),
      t("paving", TextureKind::paving, 0.50, 0.35, 0.4, 0.05, 19),
      t("grass", TextureKind::grass, 0.25, 0.55, 1.0, 0.05, 20),
      t("ceiling", TextureKind::ceiling, 0.75, 0.40, 1.2, 0.1, 21),
      t("stripes", TextureKind::stripes, 0.50, 0.80, 0.2, 0.1, 22),
      t("clothes", TextureKind::noise, 0.35, 0.70, 1.0, 0.2, 23),
  };
}

// Built-in surfaces. The scale, slip and sigma values are the calibrated default error model
// (docs/worlds.md, "Odometry error model"): an odometry-only repeat leaves a 1.35 m hallway after
// roughly 5-20 % of a route, as in the paper's Table II.
std::vector<Surface> builtin_surfaces(const std::vector<TextureSpec>& tex) {
  auto tid = [&](std::string_view n) {
    for (std::size_t i = 0; i < tex.size(); ++i)
      if (tex[i].name == n) return static_cast<int>(i);
    return 0;
  };
  //        name     texture           long   yaw    yawsig  left    right   sigma   noise
  return {
      Surface{"carpet", tid("carpet"), 0.010, 0.060, 0.020, 0.004, -0.004, 0.006, 0.010},
      Surface{"tile", tid("tile"), 0.004, 0.030, 0.012, -0.002, 0.002, 0.0045, 0.006},
      Surface{"paving", tid("paving"), 0.006, 0.040, 0.015, 0.003, -0.002, 0.003, 0.008},
      Surface{"grass", tid("grass"), 0.030, 0.120, 0.040, 0.008, -0.006, 0.006, 0.020},
  };
}

int texture_ref(const World& w, const MapReader& r, const std::string& key, std::string_view def) {
  const std::string name = r.text(key, std::string(def));
  const int id = w.find_texture(name);
  if (id < 0) error_at(r.path(key), "unknown texture '" + name + "'");
  return id;
}

int surface_ref(const World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsScalar()) error_at(path, "expected a surface name, got " + scalar_text(n));
  for (std::size_t i = 0; i < w.surfaces.size(); ++i)
    if (w.surfaces[i].name == n.Scalar()) return static_cast<int>(i);
  error_at(path, "unknown surface '" + n.Scalar() + "'");
}

void read_textures(World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsMap()) error_at(path, "expected a map of name: {kind: ...}, got " + scalar_text(n));
  for (const auto& kv : n) {
    const std::string name = kv.first.Scalar();
    MapReader r(kv.second, child(path, name), {"kind", "seed", "mean", "contrast", "period_m", "scale_m"});
    TextureSpec spec;
    spec.name = name;
    const std::string kind = r.text("kind", std::nullopt);
    bool found = false;
    for (const auto& [k, s] : kKindNames)
      if (s == kind) spec.kind = k, found = true;
    if (!found) {
      std::string list;
      for (const auto& kn : kKindNames) list += (list.empty() ? "" : ", ") + std::string(kn.second);
      error_at(r.path("kind"), "unknown texture kind '" + kind + "' (one of: " + list + ")");
    }
    spec.seed = as_seed(r, "seed", 1);
    spec.mean = r.number("mean", 0.5, 0.0, 1.0);
    spec.contrast = r.number("contrast", 0.3, 0.0, 1.0);
    spec.period_m = r.number("period_m", 1.6, 0.01, 100.0, true);
    spec.scale_m = r.number("scale_m", 0.15, 0.001, 100.0, true);
    const int existing = w.find_texture(name);
    if (existing >= 0) w.textures[static_cast<std::size_t>(existing)] = spec;
    else w.textures.push_back(spec);
  }
}

void read_surfaces(World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsMap()) error_at(path, "expected a map of name: {...}, got " + scalar_text(n));
  for (const auto& kv : n) {
    const std::string name = kv.first.Scalar();
    MapReader r(kv.second, child(path, name),
                {"texture", "long_slip", "yaw_slip", "yaw_slip_sigma", "scale_left", "scale_right", "scale_sigma",
                 "noise_mps"});
    Surface s;
    bool replaced = false;
    std::size_t at = w.surfaces.size();
    for (std::size_t i = 0; i < w.surfaces.size(); ++i)
      if (w.surfaces[i].name == name) s = w.surfaces[i], replaced = true, at = i;
    s.name = name;
    s.texture = texture_ref(w, r, "texture", replaced ? w.textures[static_cast<std::size_t>(s.texture)].name : "noise");
    s.long_slip = r.number("long_slip", s.long_slip, 0.0, 0.9);
    s.yaw_slip = r.number("yaw_slip", s.yaw_slip, 0.0, 0.9);
    s.yaw_slip_sigma = r.number("yaw_slip_sigma", s.yaw_slip_sigma, 0.0, 0.5);
    s.scale_left = r.number("scale_left", s.scale_left, -0.5, 0.5);
    s.scale_right = r.number("scale_right", s.scale_right, -0.5, 0.5);
    s.scale_sigma = r.number("scale_sigma", s.scale_sigma, 0.0, 0.5);
    s.noise_mps = r.number("noise_mps", s.noise_mps, 0.0, 1.0);
    if (replaced) w.surfaces[at] = s;
    else w.surfaces.push_back(s);
  }
}

std::vector<Eigen::Vector2d> read_polygon(const MapReader& r) {
  if (r.has("polygon") == r.has("rect")) error_at(r.path(), "give exactly one of polygon or rect");
  if (r.has("rect")) {
    const auto n = r.get("rect");
    if (!n.IsSequence() || n.size() != 4) error_at(r.path("rect"), "expected [x0, y0, x1, y1]");
    std::array<double, 4> v{};
    for (std::size_t i = 0; i < 4; ++i) v[i] = MapReader::as_number(n[i], index(r.path("rect"), i), -1e6, 1e6, false);
    if (v[2] <= v[0] || v[3] <= v[1]) error_at(r.path("rect"), "expected x1 > x0 and y1 > y0");
    return {{v[0], v[1]}, {v[2], v[1]}, {v[2], v[3]}, {v[0], v[3]}};
  }
  return as_points(r.get("polygon"), r.path("polygon"), 3);
}

void read_floor(World& w, const YAML::Node& n, const std::string& path) {
  MapReader r(n, path, {"default", "regions"});
  if (r.has("default")) w.default_surface = surface_ref(w, r.get("default"), r.path("default"));
  if (r.has("regions")) {
    const auto regs = r.get("regions");
    if (!regs.IsSequence()) error_at(r.path("regions"), "expected a list");
    for (std::size_t i = 0; i < regs.size(); ++i) {
      MapReader rr(regs[i], index(r.path("regions"), i), {"surface", "polygon", "rect"});
      FloorRegion fr;
      fr.surface = surface_ref(w, rr.require("surface"), rr.path("surface"));
      fr.polygon = read_polygon(rr);
      w.floor_regions.push_back(std::move(fr));
    }
  }
}

void add_polyline_walls(World& w, const std::vector<Eigen::Vector2d>& pts, bool closed, double base, double height,
                        int texture) {
  const std::size_t n = pts.size();
  const std::size_t segs = closed ? n : n - 1;
  for (std::size_t i = 0; i < segs; ++i) w.walls.push_back(Wall{pts[i], pts[(i + 1) % n], base, height, texture});
}

void read_walls(World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsSequence()) error_at(path, "expected a list");
  for (std::size_t i = 0; i < n.size(); ++i) {
    MapReader r(n[i], index(path, i), {"from", "to", "polyline", "closed", "height_m", "base_m", "texture"});
    const double height = r.number("height_m", 2.5, 0.0, 200.0, true);
    const double base = r.number("base_m", 0.0, 0.0, 200.0);
    if (base >= height) error_at(r.path("base_m"), "must be below height_m");
    const int tex = texture_ref(w, r, "texture", "plain");
    if (r.has("polyline")) {
      if (r.has("from") || r.has("to")) error_at(r.path(), "give either from/to or polyline, not both");
      add_polyline_walls(w, as_points(r.get("polyline"), r.path("polyline"), 2), r.boolean("closed", false), base,
                         height, tex);
    } else {
      const auto a = as_point(r.require("from"), r.path("from"));
      const auto b = as_point(r.require("to"), r.path("to"));
      if ((a - b).norm() < 1e-6) error_at(r.path("to"), "wall has zero length");
      w.walls.push_back(Wall{a, b, base, height, tex});
    }
  }
}

// Offsets a polyline sideways by `d` (left positive) with mitred joints.
std::vector<Eigen::Vector2d> offset_polyline(const std::vector<Eigen::Vector2d>& p, double d, bool closed) {
  const std::size_t n = p.size();
  auto normal = [&](std::size_t i) {  // left normal of segment i -> i+1
    const Eigen::Vector2d t = (p[(i + 1) % n] - p[i]).normalized();
    return Eigen::Vector2d(-t.y(), t.x());
  };
  std::vector<Eigen::Vector2d> out;
  for (std::size_t i = 0; i < n; ++i) {
    const bool has_prev = closed || i > 0;
    const bool has_next = closed || i + 1 < n;
    Eigen::Vector2d np = has_prev ? normal((i + n - 1) % n) : normal(i);
    Eigen::Vector2d nn = has_next ? normal(i) : np;
    Eigen::Vector2d m = (np + nn);
    const double len = m.norm();
    if (len < 1e-9) m = nn;
    else m /= len;
    const double c = std::max(0.2, m.dot(nn));
    out.push_back(p[i] + m * (d / c));
  }
  return out;
}

void read_corridors(World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsSequence()) error_at(path, "expected a list");
  for (std::size_t i = 0; i < n.size(); ++i) {
    MapReader r(n[i], index(path, i),
                {"path", "width_m", "closed", "height_m", "texture", "texture_left", "texture_right", "surface",
                 "left", "right"});
    const auto pts = as_points(r.require("path"), r.path("path"), 2);
    for (std::size_t k = 1; k < pts.size(); ++k)
      if ((pts[k] - pts[k - 1]).norm() < 1e-6) error_at(index(r.path("path"), k), "repeated point");
    const double width = r.number("width_m", 1.35, 0.3, 50.0);
    const bool closed = r.boolean("closed", false);
    const double height = r.number("height_m", 2.5, 0.0, 200.0, true);
    const int tex = texture_ref(w, r, "texture", "cubicle");
    const int tl = r.has("texture_left") ? texture_ref(w, r, "texture_left", "") : tex;
    const int tr = r.has("texture_right") ? texture_ref(w, r, "texture_right", "") : tex;
    if (r.boolean("left", true)) add_polyline_walls(w, offset_polyline(pts, 0.5 * width, closed), closed, 0.0, height, tl);
    if (r.boolean("right", true)) add_polyline_walls(w, offset_polyline(pts, -0.5 * width, closed), closed, 0.0, height, tr);
    if (r.has("surface")) {
      const int s = surface_ref(w, r.get("surface"), r.path("surface"));
      const auto left = offset_polyline(pts, 0.5 * width + 0.05, closed);
      const auto right = offset_polyline(pts, -0.5 * width - 0.05, closed);
      const std::size_t segs = closed ? pts.size() : pts.size() - 1;
      for (std::size_t k = 0; k < segs; ++k) {
        const std::size_t k1 = (k + 1) % pts.size();
        w.floor_regions.push_back(FloorRegion{s, {left[k], right[k], right[k1], left[k1]}});
      }
    }
  }
}

void read_props(World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsSequence()) error_at(path, "expected a list");
  for (std::size_t i = 0; i < n.size(); ++i) {
    MapReader r(n[i], index(path, i),
                {"type", "center", "size", "yaw_deg", "radius_m", "height_m", "base_m", "texture", "solid",
                 "repeat", "canopy_radius_m", "canopy_base_m", "canopy_texture"});
    const std::string type = r.text("type", std::nullopt);
    const Eigen::Vector2d c = as_point(r.require("center"), r.path("center"));
    const double base = r.number("base_m", 0.0, 0.0, 200.0);
    std::vector<Prop> made;
    if (type == "box") {
      Prop p;
      p.shape = PropShape::box;
      const auto sz = as_point(r.require("size"), r.path("size"));
      if (sz.x() <= 0 || sz.y() <= 0) error_at(r.path("size"), "expected positive sizes");
      p.size_m = sz;
      p.yaw_rad = r.number("yaw_deg", 0.0, -3600, 3600) * kDegToRad;
      p.height_m = r.number("height_m", 1.0, 0.0, 200.0, true);
      p.texture = texture_ref(w, r, "texture", "noise");
      made.push_back(p);
    } else if (type == "cylinder") {
      Prop p;
      p.shape = PropShape::cylinder;
      p.radius_m = r.number("radius_m", 0.2, 0.0, 100.0, true);
      p.height_m = r.number("height_m", 2.5, 0.0, 200.0, true);
      p.texture = texture_ref(w, r, "texture", "plain");
      made.push_back(p);
    } else if (type == "tree") {
      Prop trunk;
      trunk.shape = PropShape::cylinder;
      trunk.radius_m = r.number("radius_m", 0.15, 0.0, 10.0, true);
      trunk.height_m = r.number("height_m", 5.0, 0.0, 100.0, true);
      trunk.texture = texture_ref(w, r, "texture", "bark");
      Prop canopy = trunk;
      canopy.radius_m = r.number("canopy_radius_m", 1.4, 0.0, 30.0, true);
      canopy.base_m = r.number("canopy_base_m", 2.2, 0.0, 100.0);
      if (canopy.base_m >= trunk.height_m) error_at(r.path("canopy_base_m"), "must be below height_m");
      canopy.texture = texture_ref(w, r, "canopy_texture", "foliage");
      canopy.solid = canopy.base_m < 0.8;  // only a canopy reaching down to the robot blocks it
      canopy.sways = true;
      made.push_back(trunk);
      made.push_back(canopy);
    } else {
      error_at(r.path("type"), "unknown prop type '" + type + "' (one of: box, cylinder, tree)");
    }
    for (auto& p : made) {
      if (type != "tree") {
        p.base_m = base;
        if (p.base_m >= p.height_m) error_at(r.path("base_m"), "must be below height_m");
        p.solid = r.boolean("solid", true);
      }
    }
    int count = 1;
    Eigen::Vector2d step{0, 0};
    if (r.has("repeat")) {
      MapReader rr(r.get("repeat"), r.path("repeat"), {"count", "step"});
      count = static_cast<int>(rr.number("count", std::nullopt, 1, 10000));
      step = as_point(rr.require("step"), rr.path("step"));
    }
    for (int k = 0; k < count; ++k)
      for (auto p : made) {
        p.center = c + step * k;
        w.props.push_back(p);
      }
  }
}

void read_lighting(World& w, const YAML::Node& n, const std::string& path) {
  MapReader r(n, path, {"preset", "ambient", "sky", "lamps"});
  const std::string preset = r.text("preset", "day");
  if (preset == "day") w.lighting = Lighting{false, 1.0, 0.9, {}};
  else if (preset == "night") w.lighting = Lighting{true, 0.04, 0.02, {}};
  else error_at(r.path("preset"), "expected day or night, got '" + preset + "'");
  w.lighting.ambient = r.number("ambient", w.lighting.ambient, 0.0, 1.0);
  w.lighting.sky = r.number("sky", w.lighting.sky, 0.0, 1.0);
  if (r.has("lamps")) {
    const auto lamps = r.get("lamps");
    if (!lamps.IsSequence()) error_at(r.path("lamps"), "expected a list");
    for (std::size_t i = 0; i < lamps.size(); ++i) {
      MapReader lr(lamps[i], index(r.path("lamps"), i), {"at", "intensity", "radius_m", "repeat"});
      Lamp l;
      l.position = as_point(lr.require("at"), lr.path("at"));
      l.intensity = lr.number("intensity", 0.6, 0.0, 10.0);
      l.radius_m = lr.number("radius_m", 4.0, 0.01, 100.0);
      int count = 1;
      Eigen::Vector2d step{0, 0};
      if (lr.has("repeat")) {
        MapReader rr(lr.get("repeat"), lr.path("repeat"), {"count", "step"});
        count = static_cast<int>(rr.number("count", std::nullopt, 1, 10000));
        step = as_point(rr.require("step"), rr.path("step"));
      }
      for (int k = 0; k < count; ++k) {
        Lamp lk = l;
        lk.position = l.position + step * k;
        w.lighting.lamps.push_back(lk);
      }
    }
  }
}

void read_distractors(World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsSequence()) error_at(path, "expected a list");
  for (std::size_t i = 0; i < n.size(); ++i) {
    MapReader r(n[i], index(path, i), {"path", "speed_mps", "radius_m", "height_m", "start_s", "loop", "texture"});
    Distractor d;
    d.path = as_points(r.require("path"), r.path("path"), 2);
    d.speed_mps = r.number("speed_mps", 1.2, 0.0, 10.0, true);
    d.radius_m = r.number("radius_m", 0.25, 0.05, 2.0);
    d.height_m = r.number("height_m", 1.7, 0.1, 5.0);
    d.start_s = r.number("start_s", 0.0, 0.0, 1e6);
    d.loop = r.boolean("loop", true);
    d.texture = texture_ref(w, r, "texture", "clothes");
    w.distractors.push_back(std::move(d));
  }
}

void read_routes(World& w, const YAML::Node& n, const std::string& path) {
  if (!n.IsMap()) error_at(path, "expected a map of name: {start, steps}");
  for (const auto& kv : n) {
    const std::string name = kv.first.Scalar();
    MapReader r(kv.second, child(path, name), {"start", "speed_mps", "turn_radps", "steps"});
    Route route;
    route.name = name;
    const auto s = r.require("start");
    if (!s.IsSequence() || s.size() != 3) error_at(r.path("start"), "expected [x, y, yaw_deg]");
    route.start = Pose2{MapReader::as_number(s[0], r.path("start") + "[0]", -1e6, 1e6, false),
                        MapReader::as_number(s[1], r.path("start") + "[1]", -1e6, 1e6, false),
                        wrap_angle(MapReader::as_number(s[2], r.path("start") + "[2]", -3600, 3600, false) * kDegToRad)};
    route.speed_mps = r.number("speed_mps", 0.5, 0.0, 2.5, true);
    route.turn_radps = r.number("turn_radps", 0.6, 0.0, 2.5, true);
    const auto steps = r.require("steps");
    if (!steps.IsSequence() || steps.size() == 0) error_at(r.path("steps"), "expected a non-empty list");
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const std::string sp = index(r.path("steps"), i);
      RouteStep st;
      if (steps[i].IsSequence()) {
        st.point = as_point(steps[i], sp);
      } else {
        MapReader sr(steps[i], sp, {"to", "speed_mps", "turn_deg"});
        if (sr.has("to") == sr.has("turn_deg")) error_at(sp, "give exactly one of to or turn_deg");
        if (sr.has("to")) {
          st.point = as_point(sr.get("to"), sr.path("to"));
          st.speed_mps = sr.number("speed_mps", 0.0, 0.0, 2.5);
        } else {
          st.is_turn = true;
          st.turn_rad = sr.number("turn_deg", std::nullopt, -7200, 7200) * kDegToRad;
          if (st.turn_rad == 0.0) error_at(sr.path("turn_deg"), "must not be 0");
        }
      }
      route.steps.push_back(st);
    }
    w.routes.push_back(std::move(route));
  }
}

void read_world(World& w, const YAML::Node& root) {
  MapReader r(root, "", {"format", "name", "description", "seed", "lighting", "ceiling", "textures", "surfaces",
                         "floor", "walls", "corridors", "props", "distractors", "routes", "wind"});
  const std::string format = r.text("format", std::nullopt);
  if (format != "evtr-world/1") error_at("format", "expected 'evtr-world/1', got '" + format + "'");
  w.name = r.text("name", std::nullopt);
  w.description = r.text("description", "");
  w.seed = as_seed(r, "seed", 1);
  w.textures = builtin_textures();
  if (r.has("textures")) read_textures(w, r.get("textures"), "textures");
  w.surfaces = builtin_surfaces(w.textures);
  if (r.has("surfaces")) read_surfaces(w, r.get("surfaces"), "surfaces");
  if (r.has("floor")) read_floor(w, r.get("floor"), "floor");
  if (r.has("lighting")) read_lighting(w, r.get("lighting"), "lighting");
  if (r.has("ceiling")) {
    MapReader cr(r.get("ceiling"), "ceiling", {"height_m", "texture"});
    w.ceiling_m = cr.number("height_m", std::nullopt, 0.5, 50.0);
    w.ceiling_texture = texture_ref(w, cr, "texture", "ceiling");
  }
  if (r.has("wind")) {
    MapReader wr(r.get("wind"), "wind", {"sway_m", "frequency_hz"});
    w.sway_m = wr.number("sway_m", 0.02, 0.0, 1.0);
    w.sway_hz = wr.number("frequency_hz", 0.7, 0.0, 20.0);
  }
  if (r.has("walls")) read_walls(w, r.get("walls"), "walls");
  if (r.has("corridors")) read_corridors(w, r.get("corridors"), "corridors");
  if (r.has("props")) read_props(w, r.get("props"), "props");
  if (r.has("distractors")) read_distractors(w, r.get("distractors"), "distractors");
  read_routes(w, r.require("routes"), "routes");
  if (w.walls.empty() && w.props.empty()) error_at("walls", "a world needs at least one wall or prop");
}

}  // namespace

std::string_view to_string(TextureKind kind) noexcept {
  for (const auto& [k, s] : kKindNames)
    if (k == kind) return s;
  return "unknown";
}

double Route::length_m() const noexcept {
  double len = 0.0;
  Eigen::Vector2d at = start.t();
  for (const auto& s : steps) {
    if (s.is_turn) continue;
    len += (s.point - at).norm();
    at = s.point;
  }
  return len;
}

const Route* World::find_route(std::string_view route_name) const noexcept {
  for (const auto& r : routes)
    if (r.name == route_name) return &r;
  return nullptr;
}

int World::find_texture(std::string_view texture_name) const noexcept {
  for (std::size_t i = 0; i < textures.size(); ++i)
    if (textures[i].name == texture_name) return static_cast<int>(i);
  return -1;
}

Result<World> parse_world(std::string_view yaml_text, const std::string& name) {
  World w;
  try {
    const YAML::Node root = YAML::Load(std::string(yaml_text));
    read_world(w, root);
  } catch (const LoadError& e) {
    return fail(ErrorCode::format, name + ": " + e.path + ": " + e.message);
  } catch (const YAML::Exception& e) {
    return fail(ErrorCode::format, name + ": line " + std::to_string(e.mark.line + 1) + ", column " +
                                       std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  w.source = std::string(yaml_text);
  return w;
}

Result<World> load_world(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::not_found, path.string() + ": cannot open world file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_world(ss.str(), path.string());
}

}  // namespace evtr::sim
