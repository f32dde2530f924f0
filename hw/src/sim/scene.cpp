#include "evtr/hw/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "evtr/hw/sim/rng.hpp"

namespace evtr::sim {

namespace {

constexpr double kNear = 0.02;

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) noexcept { return a.x() * b.y() - a.y() * b.x(); }

bool point_in_polygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) noexcept {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

double segment_point_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) noexcept {
  const Eigen::Vector2d e = b - a;
  const double l2 = e.squaredNorm();
  const double s = l2 > 0 ? std::clamp((p - a).dot(e) / l2, 0.0, 1.0) : 0.0;
  return (a + s * e - p).norm();
}

// Liang-Barsky: does segment p0-p1 touch the box |x| <= hx, |y| <= hy?
bool segment_hits_box(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, double hx, double hy) noexcept {
  double t0 = 0.0, t1 = 1.0;
  const Eigen::Vector2d d = p1 - p0;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {p0.x() + hx, hx - p0.x(), p0.y() + hy, hy - p0.y()};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
    } else {
      const double r = q[i] / p[i];
      if (p[i] < 0.0) t0 = std::max(t0, r);
      else t1 = std::min(t1, r);
      if (t0 > t1) return false;
    }
  }
  return true;
}

bool intersect(const Primitive& p, const Eigen::Vector2d& o, const Eigen::Vector2d& d, double& t, double& u) noexcept {
  if (!p.circle) {
    const Eigen::Vector2d e = p.b - p.a;
    const double den = cross(d, e);
    if (std::fabs(den) < 1e-12) return false;
    const Eigen::Vector2d ao = p.a - o;
    t = cross(ao, e) / den;
    const double s = cross(ao, d) / den;
    if (s < 0.0 || s > 1.0 || t <= kNear) return false;
    u = s * e.norm() + p.u_offset_m;
    return true;
  }
  const Eigen::Vector2d f = o - p.a;
  const double A = d.squaredNorm(), B = 2.0 * f.dot(d), C = f.squaredNorm() - p.radius_m * p.radius_m;
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0) return false;
  const double sq = std::sqrt(disc);
  t = C < 0.0 ? (-B + sq) / (2.0 * A) : (-B - sq) / (2.0 * A);
  if (t <= kNear) return false;
  const Eigen::Vector2d hp = o + t * d - p.a;
  u = std::atan2(hp.y(), hp.x()) * p.radius_m + p.u_offset_m;
  return true;
}

void insert_hit(std::span<Hit> out, std::size_t& n, Hit h) noexcept {
  if (n == out.size()) {
    if (h.depth_m >= out[n - 1].depth_m) return;
    --n;
  }
  std::size_t i = n;
  while (i > 0 && out[i - 1].depth_m > h.depth_m) {
    out[i] = out[i - 1];
    --i;
  }
  out[i] = h;
  ++n;
}

bool is_repetitive(TextureKind k) noexcept {
  return k == TextureKind::cubicle || k == TextureKind::facade || k == TextureKind::stripes ||
         k == TextureKind::tile || k == TextureKind::paving || k == TextureKind::ceiling;
}

}  // namespace

Result<std::unique_ptr<Scene>> Scene::make(const World& world) {
  if (world.walls.empty() && world.props.empty()) return fail(ErrorCode::invalid_argument, world.name + ": empty world");
  std::unique_ptr<Scene> s(new Scene());
  s->world_ = world;
  Rng rng(hash_mix(world.seed, 0x5CE4E));

  // Only bake what is used: a 512x512 floor tile or a 16 m wall tile costs a few milliseconds.
  const std::size_t nt = world.textures.size();
  std::vector<char> wall_used(nt, 0), floor_used(nt, 0);
  for (const auto& w : world.walls) wall_used[static_cast<std::size_t>(w.texture)] = 1;
  for (const auto& p : world.props) wall_used[static_cast<std::size_t>(p.texture)] = 1;
  for (const auto& d : world.distractors) wall_used[static_cast<std::size_t>(d.texture)] = 1;
  for (const auto& sf : world.surfaces) floor_used[static_cast<std::size_t>(sf.texture)] = 1;
  if (world.ceiling_m > 0) floor_used[static_cast<std::size_t>(world.ceiling_texture)] = 1;
  s->wall_tex_.resize(nt);
  s->floor_tex_.resize(nt);
  for (std::size_t i = 0; i < nt; ++i) {
    if (wall_used[i]) s->wall_tex_[i] = bake_texture(world.textures[i], world.seed, TextureUse::wall);
    if (floor_used[i]) s->floor_tex_[i] = bake_texture(world.textures[i], world.seed, TextureUse::floor);
  }

  auto offset_for = [&](int tex) {
    return is_repetitive(world.textures[static_cast<std::size_t>(tex)].kind) ? 0.0 : 16.0 * rng.uniform();
  };
  for (const auto& w : world.walls) {
    Primitive p;
    p.a = w.a;
    p.b = w.b;
    p.base_m = w.base_m;
    p.top_m = w.height_m;
    p.texture = w.texture;
    p.u_offset_m = offset_for(w.texture);
    s->add_primitive(p);
  }
  for (const auto& pr : world.props) {
    if (pr.shape == PropShape::cylinder) {
      Primitive p;
      p.circle = true;
      p.a = pr.center;
      p.radius_m = pr.radius_m;
      p.base_m = pr.base_m;
      p.top_m = pr.height_m;
      p.texture = pr.texture;
      p.solid = pr.solid;
      p.u_offset_m = offset_for(pr.texture);
      if (pr.sways && world.sway_m > 0)
        s->sway_.push_back(Sway{s->prims_.size(), p.u_offset_m, 2.0 * std::numbers::pi * rng.uniform()});
      s->add_primitive(p);
    } else {
      const Pose2 T{pr.center.x(), pr.center.y(), pr.yaw_rad};
      const double hx = 0.5 * pr.size_m.x(), hy = 0.5 * pr.size_m.y();
      const Eigen::Vector2d c[4] = {T.apply({-hx, -hy}), T.apply({hx, -hy}), T.apply({hx, hy}), T.apply({-hx, hy})};
      double u = offset_for(pr.texture);
      for (int k = 0; k < 4; ++k) {
        Primitive p;
        p.a = c[k];
        p.b = c[(k + 1) % 4];
        p.base_m = pr.base_m;
        p.top_m = pr.height_m;
        p.texture = pr.texture;
        p.solid = pr.solid;
        p.u_offset_m = u;
        u += (p.b - p.a).norm();
        s->add_primitive(p);
      }
    }
  }
  for (const auto& d : world.distractors) {
    Primitive p;
    p.circle = true;
    p.a = d.path.front();
    p.radius_m = d.radius_m;
    p.top_m = d.height_m;
    p.texture = d.texture;
    p.solid = false;
    s->dyn_.push_back(p);
  }
  s->build_grid();
  s->rasterise_floor();
  s->update_distractors(0.0);
  return s;
}

void Scene::add_primitive(Primitive p) { prims_.push_back(p); }

void Scene::build_grid() {
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  auto grow = [&](const Eigen::Vector2d& p, double r) {
    lo = lo.cwiseMin(p - Eigen::Vector2d(r, r));
    hi = hi.cwiseMax(p + Eigen::Vector2d(r, r));
  };
  for (const auto& p : prims_) {
    grow(p.a, p.circle ? p.radius_m : 0.0);
    if (!p.circle) grow(p.b, 0.0);
  }
  for (const auto& r : world_.routes) {
    grow(r.start.t(), 0.0);
    for (const auto& st : r.steps)
      if (!st.is_turn) grow(st.point, 0.0);
  }
  for (const auto& d : world_.distractors)
    for (const auto& q : d.path) grow(q, d.radius_m);
  for (const auto& fr : world_.floor_regions)
    for (const auto& q : fr.polygon) grow(q, 0.0);
  lo -= Eigen::Vector2d(4, 4);
  hi += Eigen::Vector2d(4, 4);
  origin_ = lo;
  grid_w_ = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) * inv_cell_)));
  grid_h_ = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) * inv_cell_)));
  const std::size_t ncell = static_cast<std::size_t>(grid_w_) * static_cast<std::size_t>(grid_h_);
  std::vector<std::vector<std::uint32_t>> cells(ncell);
  const double half_diag = 0.5 * std::sqrt(2.0) * cell_;
  for (std::size_t i = 0; i < prims_.size(); ++i) {
    const auto& p = prims_[i];
    Eigen::Vector2d plo = p.circle ? Eigen::Vector2d(p.a.array() - p.radius_m) : p.a.cwiseMin(p.b);
    Eigen::Vector2d phi = p.circle ? Eigen::Vector2d(p.a.array() + p.radius_m) : p.a.cwiseMax(p.b);
    const int x0 = static_cast<int>((plo.x() - origin_.x()) * inv_cell_), x1 = static_cast<int>((phi.x() - origin_.x()) * inv_cell_);
    const int y0 = static_cast<int>((plo.y() - origin_.y()) * inv_cell_), y1 = static_cast<int>((phi.y() - origin_.y()) * inv_cell_);
    for (int y = std::max(0, y0); y <= std::min(grid_h_ - 1, y1); ++y)
      for (int x = std::max(0, x0); x <= std::min(grid_w_ - 1, x1); ++x) {
        const Eigen::Vector2d centre = origin_ + Eigen::Vector2d((x + 0.5) * cell_, (y + 0.5) * cell_);
        if (!p.circle && segment_point_distance(p.a, p.b, centre) > half_diag) continue;
        cells[static_cast<std::size_t>(y) * static_cast<std::size_t>(grid_w_) + static_cast<std::size_t>(x)].push_back(
            static_cast<std::uint32_t>(i));
      }
  }
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t c = 0; c < ncell; ++c) cell_start_[c + 1] = cell_start_[c] + static_cast<std::uint32_t>(cells[c].size());
  cell_items_.reserve(cell_start_.back());
  for (const auto& c : cells) cell_items_.insert(cell_items_.end(), c.begin(), c.end());
}

void Scene::rasterise_floor() {
  const double ext_x = grid_w_ * cell_, ext_y = grid_h_ * cell_;
  floor_w_ = static_cast<int>(std::ceil(ext_x * inv_floor_cell_));
  floor_h_ = static_cast<int>(std::ceil(ext_y * inv_floor_cell_));
  const std::size_t n = static_cast<std::size_t>(floor_w_) * static_cast<std::size_t>(floor_h_);
  floor_surface_.assign(n, static_cast<std::uint8_t>(world_.default_surface));
  for (const auto& fr : world_.floor_regions) {
    Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
    for (const auto& q : fr.polygon) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
    const int x0 = std::max(0, static_cast<int>((lo.x() - origin_.x()) * inv_floor_cell_));
    const int x1 = std::min(floor_w_ - 1, static_cast<int>((hi.x() - origin_.x()) * inv_floor_cell_));
    const int y0 = std::max(0, static_cast<int>((lo.y() - origin_.y()) * inv_floor_cell_));
    const int y1 = std::min(floor_h_ - 1, static_cast<int>((hi.y() - origin_.y()) * inv_floor_cell_));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2d c = origin_ + Eigen::Vector2d((x + 0.5) * floor_cell_, (y + 0.5) * floor_cell_);
        if (point_in_polygon(fr.polygon, c))
          floor_surface_[static_cast<std::size_t>(y) * static_cast<std::size_t>(floor_w_) + static_cast<std::size_t>(x)] =
              static_cast<std::uint8_t>(fr.surface);
      }
  }
  ambient_ = static_cast<float>(world_.lighting.ambient);
  uniform_light_ = world_.lighting.lamps.empty();
  if (uniform_light_) return;
  floor_light_.assign(n, ambient_);
  for (const auto& l : world_.lighting.lamps) {
    const double reach = 8.0 * l.radius_m;
    const int x0 = std::max(0, static_cast<int>((l.position.x() - reach - origin_.x()) * inv_floor_cell_));
    const int x1 = std::min(floor_w_ - 1, static_cast<int>((l.position.x() + reach - origin_.x()) * inv_floor_cell_));
    const int y0 = std::max(0, static_cast<int>((l.position.y() - reach - origin_.y()) * inv_floor_cell_));
    const int y1 = std::min(floor_h_ - 1, static_cast<int>((l.position.y() + reach - origin_.y()) * inv_floor_cell_));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2d c = origin_ + Eigen::Vector2d((x + 0.5) * floor_cell_, (y + 0.5) * floor_cell_);
        const double q = (c - l.position).norm() / l.radius_m;
        floor_light_[static_cast<std::size_t>(y) * static_cast<std::size_t>(floor_w_) + static_cast<std::size_t>(x)] +=
            static_cast<float>(l.intensity / (1.0 + q * q));
      }
  }
}

void Scene::update_distractors(double t_s) noexcept {
  // Wind: the foliage texture slides back and forth around each canopy (spurious events from
  // vegetation, as the paper observed outdoors).
  for (const Sway& sw : sway_)
    prims_[sw.primitive].u_offset_m =
        sw.base_u_m + world_.sway_m * std::sin(2.0 * std::numbers::pi * world_.sway_hz * t_s + sw.phase_rad);
  for (std::size_t i = 0; i < dyn_.size(); ++i) {
    const auto& d = world_.distractors[i];
    double total = 0.0;
    for (std::size_t k = 1; k < d.path.size(); ++k) total += (d.path[k] - d.path[k - 1]).norm();
    double s = std::max(0.0, t_s - d.start_s) * d.speed_mps;
    if (d.loop && total > 0) {
      s = std::fmod(s, 2.0 * total);
      if (s > total) s = 2.0 * total - s;
    }
    s = std::min(s, total);
    Eigen::Vector2d at = d.path.back();
    for (std::size_t k = 1; k < d.path.size(); ++k) {
      const double len = (d.path[k] - d.path[k - 1]).norm();
      if (s <= len) {
        at = d.path[k - 1] + (len > 0 ? s / len : 0.0) * (d.path[k] - d.path[k - 1]);
        break;
      }
      s -= len;
    }
    dyn_[i].a = at;
  }
}

std::size_t Scene::cast(const Eigen::Vector2d& o, const Eigen::Vector2d& d, double max_depth_m,
                        const OccluderTest& occ, std::span<Hit> out, std::vector<std::uint32_t>& stamp,
                        std::uint32_t ray_id) const noexcept {
  std::size_t n = 0;
  double gx = (o.x() - origin_.x()) * inv_cell_, gy = (o.y() - origin_.y()) * inv_cell_;
  int cx = static_cast<int>(std::floor(gx)), cy = static_cast<int>(std::floor(gy));
  const double dx = d.x() * inv_cell_, dy = d.y() * inv_cell_;  // grid units per unit depth
  const int sx = dx > 0 ? 1 : -1, sy = dy > 0 ? 1 : -1;
  const double inf = std::numeric_limits<double>::infinity();
  const double tdx = dx != 0.0 ? std::fabs(1.0 / dx) : inf;
  const double tdy = dy != 0.0 ? std::fabs(1.0 / dy) : inf;
  double tmx = dx > 0 ? (cx + 1 - gx) / dx : (dx < 0 ? (gx - cx) / -dx : inf);
  double tmy = dy > 0 ? (cy + 1 - gy) / dy : (dy < 0 ? (gy - cy) / -dy : inf);
  double t_entry = 0.0;
  double full_t = inf;
  while (t_entry < max_depth_m && t_entry < full_t) {
    if (cx < 0 || cy < 0 || cx >= grid_w_ || cy >= grid_h_) {
      // Outside the grid there is nothing, and once outside moving away it stays outside.
      if ((cx < 0 && sx < 0) || (cy < 0 && sy < 0) || (cx >= grid_w_ && sx > 0) || (cy >= grid_h_ && sy > 0)) break;
    } else {
      const std::size_t c = static_cast<std::size_t>(cy) * static_cast<std::size_t>(grid_w_) + static_cast<std::size_t>(cx);
      for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
        const std::uint32_t pi = cell_items_[k];
        if (stamp[pi] == ray_id) continue;
        stamp[pi] = ray_id;
        const Primitive& p = prims_[pi];
        double t = 0, u = 0;
        if (!intersect(p, o, d, t, u) || t > max_depth_m) continue;
        insert_hit(out, n, Hit{static_cast<float>(t), static_cast<float>(u), static_cast<int>(pi)});
        if (p.base_m <= 1e-6 && (p.top_m >= occ.ceiling_m || p.top_m >= occ.camera_z_m + occ.slope * t))
          full_t = std::min(full_t, t);
      }
    }
    if (n == out.size() && t_entry > out[n - 1].depth_m) break;
    if (tmx < tmy) {
      t_entry = tmx;
      tmx += tdx;
      cx += sx;
    } else {
      t_entry = tmy;
      tmy += tdy;
      cy += sy;
    }
  }
  return n;
}

bool Scene::collides(const Footprint& fp) const noexcept {
  const double hx = 0.5 * fp.length_m, hy = 0.5 * fp.width_m;
  const double r = std::hypot(hx, hy);
  const Pose2 inv = fp.T_world_base.inverse();
  const Eigen::Vector2d c = fp.T_world_base.t();
  const int x0 = std::max(0, static_cast<int>((c.x() - r - origin_.x()) * inv_cell_));
  const int x1 = std::min(grid_w_ - 1, static_cast<int>((c.x() + r - origin_.x()) * inv_cell_));
  const int y0 = std::max(0, static_cast<int>((c.y() - r - origin_.y()) * inv_cell_));
  const int y1 = std::min(grid_h_ - 1, static_cast<int>((c.y() + r - origin_.y()) * inv_cell_));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const std::size_t cell = static_cast<std::size_t>(y) * static_cast<std::size_t>(grid_w_) + static_cast<std::size_t>(x);
      for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
        const Primitive& p = prims_[cell_items_[k]];
        if (!p.solid || p.base_m > 0.5) continue;  // the robot is about 0.5 m tall
        if (p.circle) {
          const Eigen::Vector2d q = inv.apply(p.a);
          const double ex = std::max(0.0, std::fabs(q.x()) - hx), ey = std::max(0.0, std::fabs(q.y()) - hy);
          if (ex * ex + ey * ey < p.radius_m * p.radius_m) return true;
        } else if (segment_hits_box(inv.apply(p.a), inv.apply(p.b), hx, hy)) {
          return true;
        }
      }
    }
  return false;
}

}  // namespace evtr::sim
