#include "evtr/hw/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace evtr::sim {

namespace {
constexpr double kDegToRad = std::numbers::pi / 180.0;
}

double PinholeConfig::focal_px() const noexcept { return 0.5 * width / std::tan(0.5 * hfov_deg * kDegToRad); }

Pose2 PinholeConfig::T_base_camera() const noexcept { return Pose2{forward_m, lateral_m, yaw_deg * kDegToRad}; }

Result<Renderer> Renderer::make(const Scene& scene, const PinholeConfig& config) {
  if (config.width < 2 || config.height < 2) return fail(ErrorCode::invalid_argument, "camera: width and height must be >= 2");
  if (!(config.hfov_deg > 1.0 && config.hfov_deg < 170.0))
    return fail(ErrorCode::invalid_argument, "camera: hfov_deg must be in (1, 170)");
  if (config.height_m < 0.05) return fail(ErrorCode::invalid_argument, "camera: height_m must be >= 0.05");
  if (scene.world().ceiling_m > 0 && config.height_m >= scene.world().ceiling_m)
    return fail(ErrorCode::invalid_argument, "camera: height_m must be below the ceiling");
  if (scene.world().surfaces.size() > kMaxSurfaces)
    return fail(ErrorCode::invalid_argument, "renderer: at most " + std::to_string(kMaxSurfaces) + " floor surfaces");
  Renderer r;
  r.scene_ = &scene;
  r.config_ = config;
  r.f_ = config.focal_px();
  r.cx_ = 0.5 * config.width;
  r.cy_ = 0.5 * config.height;
  const auto W = static_cast<std::size_t>(config.width), H = static_cast<std::size_t>(config.height);
  r.xn_.resize(W);
  for (std::size_t c = 0; c < W; ++c) r.xn_[c] = (static_cast<double>(c) + 0.5 - r.cx_) / r.f_;
  r.row_depth_.assign(H, 0.0f);
  const double ceil_m = scene.world().ceiling_m;
  for (std::size_t y = 0; y < H; ++y) {
    const double dy = static_cast<double>(y) + 0.5 - r.cy_;
    if (dy > 0) r.row_depth_[y] = static_cast<float>(r.f_ * config.height_m / dy);
    else if (dy < 0 && ceil_m > 0) r.row_depth_[y] = static_cast<float>(r.f_ * (ceil_m - config.height_m) / -dy);
  }
  // Mip level per floor row: the pixel footprint grows with depth and, at grazing angles, with
  // depth / height; using the larger keeps distant floor from aliasing into spurious events.
  const auto& world = scene.world();
  r.floor_level_.resize(world.textures.size());
  for (std::size_t t = 0; t < world.textures.size(); ++t) {
    const BakedTexture& tex = scene.floor_texture(static_cast<int>(t));
    if (tex.levels.empty()) continue;
    r.floor_level_[t].resize(H);
    for (std::size_t y = 0; y < H; ++y) {
      const double z = r.row_depth_[y];
      const double plane_h = static_cast<double>(y) + 0.5 > r.cy_ ? config.height_m : std::max(0.05, ceil_m - config.height_m);
      const double footprint = z / r.f_ * std::max(1.0, z / plane_h);
      r.floor_level_[t][y] = static_cast<std::uint8_t>(tex.level_for(footprint));
    }
  }
  r.hits_.resize(W * kMaxHits);
  r.hit_count_.assign(W, 0);
  r.cover_top_.assign(W, 0);
  r.cover_bot_.assign(W, -1);
  r.min_depth_.assign(W, 1e3f);
  for (auto& st : r.stamp_) st.assign(scene.primitives().size(), 0);
  return r;
}

void Renderer::render(const Pose2& T_world_camera, std::span<float> out) noexcept {
  render_columns(T_world_camera, out, 0, config_.width, 0);
}

void Renderer::render_columns(const Pose2& T_world_camera, std::span<float> out, int c0, int c1, int part) noexcept {
  const Scene& scene = *scene_;
  std::vector<std::uint32_t>& stamp = stamp_[static_cast<std::size_t>(part)];
  std::uint32_t& ray_id = ray_id_[static_cast<std::size_t>(part)];
  const World& world = scene.world();
  const int W = config_.width, H = config_.height;
  const double h = config_.height_m;
  const double cyaw = std::cos(T_world_camera.yaw_rad), syaw = std::sin(T_world_camera.yaw_rad);
  const Eigen::Vector2d cam = T_world_camera.t();
  const Eigen::Vector2d fwd(cyaw, syaw), right(syaw, -cyaw);
  const OccluderTest occ{world.ceiling_m > 0 ? world.ceiling_m : 1e9, h, cy_ / f_};
  const double max_depth = config_.max_depth_m;
  const float bottom_floor_depth = row_depth_[static_cast<std::size_t>(H - 1)];

  // Pass 1: one ray per column.
  for (int c = c0; c < c1; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    const Eigen::Vector2d dir = fwd + xn_[cu] * right;
    if (++ray_id == 0) {
      std::fill(stamp.begin(), stamp.end(), 0u);
      ray_id = 1;
    }
    std::span<Hit> hits(hits_.data() + cu * kMaxHits, kMaxHits);
    std::size_t n = scene.cast(cam, dir, max_depth, occ, hits, stamp, ray_id);
    const auto dyn = scene.distractors();
    for (std::size_t i = 0; i < dyn.size(); ++i) {
      const Primitive& p = dyn[i];
      const Eigen::Vector2d fo = cam - p.a;
      const double A = dir.squaredNorm(), B = 2.0 * fo.dot(dir), C = fo.squaredNorm() - p.radius_m * p.radius_m;
      const double disc = B * B - 4.0 * A * C;
      if (disc < 0.0 || C < 0.0) continue;
      const double t = (-B - std::sqrt(disc)) / (2.0 * A);
      if (t <= 0.02 || t > max_depth) continue;
      const Eigen::Vector2d hp = cam + t * dir - p.a;
      Hit hit{static_cast<float>(t), static_cast<float>(std::atan2(hp.y(), hp.x()) * p.radius_m), -1 - static_cast<int>(i)};
      if (n == kMaxHits) {
        if (hit.depth_m >= hits[n - 1].depth_m) continue;
        --n;
      }
      std::size_t k = n;
      while (k > 0 && hits[k - 1].depth_m > hit.depth_m) hits[k] = hits[k - 1], --k;
      hits[k] = hit;
      ++n;
    }
    hit_count_[cu] = static_cast<std::uint8_t>(n);
    cover_top_[cu] = 0;
    cover_bot_[cu] = -1;
    float nearest = bottom_floor_depth;
    for (std::size_t i = 0; i < n; ++i) {
      const Primitive& p = hits[i].primitive >= 0 ? scene.primitives()[static_cast<std::size_t>(hits[i].primitive)]
                                                  : dyn[static_cast<std::size_t>(-1 - hits[i].primitive)];
      nearest = std::min(nearest, hits[i].depth_m);
      if (p.base_m <= 1e-6) {
        const double t = hits[i].depth_m;
        cover_top_[cu] = std::max(0, static_cast<int>(std::ceil(cy_ + f_ * (h - p.top_m) / t - 0.5)));
        cover_bot_[cu] = std::min(H - 1, static_cast<int>(std::floor(cy_ + f_ * h / t - 0.5)));
        break;
      }
    }
    min_depth_[cu] = nearest;
  }

  // Pass 2: floor, ceiling and sky, row by row, where no grounded surface hides them.
  const auto& surfaces = world.surfaces;
  const std::uint8_t* fsurf = scene.floor_surfaces();
  const float* flight = scene.floor_lights();
  const Eigen::Vector2d origin = scene.floor_origin();
  const double inv_cell = 1.0 / scene.floor_cell_m();
  const int fw = scene.floor_width(), fh = scene.floor_height();
  const float ambient = scene.ambient();
  const float default_light = ambient;
  const float sky = static_cast<float>(world.lighting.sky);
  for (int y = 0; y < H; ++y) {
    float* row = out.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(W);
    const double z = row_depth_[static_cast<std::size_t>(y)];
    if (z <= 0.0) {  // sky: slightly brighter towards the zenith
      const float v = sky * static_cast<float>(0.92 + 0.08 * (cy_ - y) / cy_);
      for (int c = c0; c < c1; ++c)
        if (y < cover_top_[static_cast<std::size_t>(c)] || y > cover_bot_[static_cast<std::size_t>(c)]) row[c] = v;
      continue;
    }
    const bool is_floor = static_cast<double>(y) + 0.5 > cy_;
    const double zc = std::min(z, max_depth);
    const Eigen::Vector2d p0 = cam + zc * fwd + zc * xn_[0] * right;
    const Eigen::Vector2d dp = (zc / f_) * right;
    // Per row: every surface's mip level is fixed (the depth is), so resolve the levels once;
    // per pixel in float, relative to the raster origin.
    const std::size_t ns = std::min<std::size_t>(surfaces.size(), kMaxSurfaces);
    std::array<const TextureLevel*, kMaxSurfaces> lv_of{};
    std::array<float, kMaxSurfaces> mean_of{};
    for (std::size_t si = 0; si < ns; ++si) {
      const auto tid = static_cast<std::size_t>(is_floor ? surfaces[si].texture : world.ceiling_texture);
      const BakedTexture& tex = scene.floor_texture(static_cast<int>(tid));
      lv_of[si] = &tex.levels[floor_level_[tid][static_cast<std::size_t>(y)]];
      mean_of[si] = tex.mean;
    }
    const bool far = z > max_depth;
    const auto ox = static_cast<float>(origin.x()), oy = static_cast<float>(origin.y());
    const auto p0x = static_cast<float>(p0.x()), p0y = static_cast<float>(p0.y());
    const auto dpx = static_cast<float>(dp.x()), dpy = static_cast<float>(dp.y());
    const auto icell = static_cast<float>(inv_cell);
    const auto fwf = static_cast<float>(fw), fhf = static_cast<float>(fh);
    const auto def_s = static_cast<std::size_t>(world.default_surface);
    for (int c = c0; c < c1; ++c) {
      const auto cu = static_cast<std::size_t>(c);
      if (y >= cover_top_[cu] && y <= cover_bot_[cu]) continue;
      const auto cf = static_cast<float>(c);
      const float px = p0x + cf * dpx, py = p0y + cf * dpy;
      float value;
      if (is_floor) {
        const float gx = (px - ox) * icell, gy = (py - oy) * icell;
        const bool inside = gx >= 0.0f && gy >= 0.0f && gx < fwf && gy < fhf;
        const std::size_t cell = inside ? static_cast<std::size_t>(static_cast<int>(gy)) * static_cast<std::size_t>(fw) +
                                              static_cast<std::size_t>(static_cast<int>(gx))
                                        : 0;
        const std::size_t si = inside ? std::min<std::size_t>(fsurf[cell], ns - 1) : def_s;
        const TextureLevel& lv = *lv_of[si];
        const float a = far ? mean_of[si] : sample_bilinear_pow2(lv, px * lv.texels_per_m_u, py * lv.texels_per_m_v);
        value = a * (flight && inside ? flight[cell] : default_light);
      } else {
        const TextureLevel& lv = *lv_of[0];
        value = (far ? mean_of[0] : sample_bilinear_pow2(lv, px * lv.texels_per_m_u, py * lv.texels_per_m_v)) * ambient;
      }
      row[c] = value;
    }
  }

  // Pass 3: vertical surfaces, far to near, each over the rows it spans.
  for (int c = c0; c < c1; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    const Hit* hits = hits_.data() + cu * kMaxHits;
    const Eigen::Vector2d dir = fwd + xn_[cu] * right;
    for (std::size_t i = hit_count_[cu]; i-- > 0;) {
      const Hit& hit = hits[i];
      const Primitive& p = hit.primitive >= 0 ? scene.primitives()[static_cast<std::size_t>(hit.primitive)]
                                              : scene.distractors()[static_cast<std::size_t>(-1 - hit.primitive)];
      const double t = hit.depth_m;
      const int y0 = std::max(0, static_cast<int>(std::ceil(cy_ + f_ * (h - p.top_m) / t - 0.5)));
      const int y1 = std::min(H - 1, static_cast<int>(std::floor(cy_ + f_ * (h - p.base_m) / t - 0.5)));
      if (y1 < y0) continue;
      const BakedTexture& tex = scene.wall_texture(p.texture);
      const TextureLevel& lv = tex.levels[static_cast<std::size_t>(tex.level_for(t / f_))];
      const float light = flight ? scene.light_at(cam + t * dir) : ambient;
      // The texture column is fixed for the whole span: resolve it once, then walk v.
      const float u = hit.u_m * lv.texels_per_m_u;
      const float fu = std::floor(u);
      const float au = u - fu;
      int iu = static_cast<int>(fu) % lv.width;
      if (iu < 0) iu += lv.width;
      const int iu1 = iu + 1 == lv.width ? 0 : iu + 1;
      const int mask = lv.height - 1;
      const float* tex0 = lv.data.data() + iu;
      const float* tex1 = lv.data.data() + iu1;
      const auto tw = static_cast<std::size_t>(lv.width);
      // v (metres above the floor) falls linearly with the row.
      const float dv = static_cast<float>(-t / f_) * lv.texels_per_m_v;
      float v = static_cast<float>(h - (y0 + 0.5 - cy_) * t / f_) * lv.texels_per_m_v;
      float* dst = out.data() + static_cast<std::size_t>(y0) * static_cast<std::size_t>(W) + cu;
      for (int y = y0; y <= y1; ++y, v += dv, dst += W) {
        const float fv = std::floor(v);
        const float av = v - fv;
        const auto iv = static_cast<std::size_t>(static_cast<int>(fv) & mask);
        const auto iv1 = static_cast<std::size_t>((static_cast<int>(fv) + 1) & mask);
        const float a0 = tex0[iv * tw], a1 = tex1[iv * tw], b0 = tex0[iv1 * tw], b1 = tex1[iv1 * tw];
        const float top = a0 + au * (a1 - a0), bot = b0 + au * (b1 - b0);
        *dst = light * (top + av * (bot - top));
      }
    }
  }
}

double Renderer::max_flow_px_per_s(double v_fwd_mps, double v_left_mps, double w_radps) const noexcept {
  const double aw = std::fabs(w_radps), av = std::fabs(v_fwd_mps), al = std::fabs(v_left_mps);
  double best = 0.0;
  for (std::size_t c = 0; c < xn_.size(); ++c) {
    const double x = xn_[c] * f_;
    // Translation moves a point at image offset (x, y) by |(x, y)| v / Z (the worst row is the
    // top or bottom one, |y| = cy); a turn moves it by w (f + x^2 / f) horizontally.
    const double flow = aw * (f_ + x * x / f_) + (av * std::hypot(x, cy_) + al * f_) / std::max(0.05f, min_depth_[c]);
    best = std::max(best, flow);
  }
  return best;
}

double Renderer::distractor_flow_px_per_s(const Pose2& T_world_camera) const noexcept {
  const auto dyn = scene_->distractors();
  const auto& spec = scene_->world().distractors;
  const Eigen::Vector2d cam = T_world_camera.t();
  const Eigen::Vector2d fwd(std::cos(T_world_camera.yaw_rad), std::sin(T_world_camera.yaw_rad));
  // A point at depth Z moving at s m/s moves at most s (f + |x|) / Z pixels per second (x the
  // image column offset); the body's nearest depth is at least (range - radius) cos(hfov / 2).
  const double cos_half = std::cos(0.5 * config_.hfov_deg * kDegToRad);
  double best = 0.0;
  for (std::size_t i = 0; i < dyn.size() && i < spec.size(); ++i) {
    const Eigen::Vector2d rel = dyn[i].a - cam;
    if (rel.dot(fwd) < -dyn[i].radius_m) continue;  // wholly behind the camera
    const double z = std::max(0.05, (rel.norm() - dyn[i].radius_m) * cos_half);
    best = std::max(best, spec[i].speed_mps * (f_ + cx_) / z);
  }
  return best;
}

}  // namespace evtr::sim
