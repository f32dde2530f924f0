#include "evtr/hw/sim/texture.hpp"

#include <algorithm>
#include <cmath>

#include "evtr/hw/sim/rng.hpp"

namespace evtr::sim {

namespace {

// Level-0 density of wall textures: 1.6 cm texels, finer than a render pixel beyond ~1.5 m.
constexpr double kWallDensity = 64.0;
constexpr int kWallHeightTexels = 256;  // 4 m tiles; taller walls wrap
constexpr double kNoiseTileM = 16.0;    // non-repetitive kinds: 16 m wide tiles
constexpr int kFloorTexels = 512;

double lattice(std::uint64_t seed, long ix, long iy) noexcept {
  const std::uint64_t h = hash_mix(hash_mix(seed, static_cast<std::uint64_t>(ix)), static_cast<std::uint64_t>(iy));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

long wrap(long i, long period) noexcept {
  if (period <= 0) return i;
  i %= period;
  return i < 0 ? i + period : i;
}

double smooth(double t) noexcept { return t * t * (3.0 - 2.0 * t); }

// Value noise in [0, 1) with lattice spacing 1, periodic with (pu, pv) lattice cells (0 = none).
double value_noise(std::uint64_t seed, double u, double v, long pu, long pv) noexcept {
  const double fu = std::floor(u), fv = std::floor(v);
  const long iu = static_cast<long>(fu), iv = static_cast<long>(fv);
  const double a = smooth(u - fu), b = smooth(v - fv);
  const double n00 = lattice(seed, wrap(iu, pu), wrap(iv, pv));
  const double n10 = lattice(seed, wrap(iu + 1, pu), wrap(iv, pv));
  const double n01 = lattice(seed, wrap(iu, pu), wrap(iv + 1, pv));
  const double n11 = lattice(seed, wrap(iu + 1, pu), wrap(iv + 1, pv));
  return (n00 + a * (n10 - n00)) + b * ((n01 + a * (n11 - n01)) - (n00 + a * (n10 - n00)));
}

// Fractal noise in about [-1, 1], periodic over (period_u, period_v) metres (0 = none).
double fbm(std::uint64_t seed, double u, double v, double scale, double period_u, double period_v, int octaves = 4) {
  double sum = 0.0, amp = 1.0, norm = 0.0, s = scale;
  for (int o = 0; o < octaves; ++o) {
    const long pu = period_u > 0 ? std::max(1L, std::lround(period_u / s)) : 0;
    const long pv = period_v > 0 ? std::max(1L, std::lround(period_v / s)) : 0;
    const double su = pu > 0 ? period_u / static_cast<double>(pu) : s;
    const double sv = pv > 0 ? period_v / static_cast<double>(pv) : s;
    sum += amp * (2.0 * value_noise(seed + static_cast<std::uint64_t>(o) * 7919u, u / su, v / sv, pu, pv) - 1.0);
    norm += amp;
    amp *= 0.5;
    s *= 0.5;
  }
  return sum / norm;
}

double box(double u, double v, double u0, double u1, double v0, double v1) noexcept {
  return (u >= u0 && u < u1 && v >= v0 && v < v1) ? 1.0 : 0.0;
}

// The pattern of each kind at (u, v) metres, as albedo. Periodic kinds repeat exactly every
// period along u (cubicles look the same: the perceptual aliasing the paper mentions).
double pattern(const TextureSpec& s, std::uint64_t seed, double u, double v, double tile_u, double tile_v) {
  const double m = s.mean, c = s.contrast;
  const double P = s.period_m;
  switch (s.kind) {
    case TextureKind::plain:
      return m * (1.0 + c * fbm(seed, u, v, s.scale_m, tile_u, tile_v, 3));
    case TextureKind::noise:
      return m * (1.0 + c * fbm(seed, u, v, s.scale_m, tile_u, tile_v, 4));
    case TextureKind::stripes:
      return m * (1.0 + c * (std::fmod(u, P) < 0.5 * P ? 1.0 : -1.0));
    case TextureKind::bark:
      return m * (1.0 + c * fbm(seed, u * 6.0, v * 0.3, s.scale_m * 6.0, tile_u * 6.0, tile_v * 0.3, 3));
    case TextureKind::foliage: {
      const double n = fbm(seed, u, v, s.scale_m * 3.0, tile_u, tile_v, 4);
      return m * (1.0 + c * std::tanh(3.0 * n));
    }
    case TextureKind::carpet:
      return m * (1.0 + c * (0.6 * fbm(seed, u, v, s.scale_m, tile_u, tile_v, 2) +
                             0.4 * fbm(seed + 1, u, v, 0.6, tile_u, tile_v, 2)));
    case TextureKind::grass:
      return m * (1.0 + c * (0.55 * fbm(seed, u, v, s.scale_m, tile_u, tile_v, 2) +
                             0.45 * fbm(seed + 1, u, v, 1.2, tile_u, tile_v, 3)));
    case TextureKind::tile: {
      const double fu = std::fmod(u, P), fv = std::fmod(v, P);
      const double grout = 0.012;
      if (fu < grout || fv < grout) return m * (1.0 - c);
      const double cell = lattice(seed, static_cast<long>(std::floor(u / P)) % std::max(1L, std::lround(tile_u / P)),
                                  static_cast<long>(std::floor(v / P)) % std::max(1L, std::lround(tile_v / P)));
      return m * (1.0 + 0.5 * c * (cell - 0.5) + 0.3 * c * fbm(seed, u, v, 0.05, tile_u, tile_v, 2));
    }
    case TextureKind::paving: {
      const double rowh = 0.5 * P;
      const long row = static_cast<long>(std::floor(v / rowh));
      const double su = u + ((row & 1) ? 0.5 * P : 0.0);
      const double fu = std::fmod(su, P), fv = std::fmod(v, rowh);
      const double joint = 0.01;
      if (fu < joint || fv < joint) return m * (1.0 - c);
      const long nrow = std::max(1L, std::lround(tile_v / rowh));
      const long ncol = std::max(1L, std::lround(tile_u / P));
      const double cell = lattice(seed, wrap(static_cast<long>(std::floor(su / P)), ncol), wrap(row, nrow));
      return m * (1.0 + 0.6 * c * (cell - 0.5) + 0.35 * c * fbm(seed, u, v, 0.04, tile_u, tile_v, 2));
    }
    case TextureKind::ceiling: {
      const double fu = std::fmod(u, P), fv = std::fmod(v, P);
      if (fu < 0.02 || fv < 0.02) return m * (1.0 - 0.5 * c);
      const long iu = static_cast<long>(std::floor(u / P)), iv = static_cast<long>(std::floor(v / P));
      if ((iu % 3 == 0) && (iv % 2 == 0)) return std::min(1.0, m * (1.0 + c));  // light panel
      return m * (1.0 + 0.1 * c * fbm(seed, u, v, 0.1, tile_u, tile_v, 2));
    }
    case TextureKind::cubicle: {
      const double fu = std::fmod(u, P);
      const double fine = 0.08 * fbm(seed, u, v, 0.05, tile_u, tile_v, 2);
      if (v < 0.10) return m * (0.35 + fine);                                    // skirting
      if (v < 1.25) {                                                            // partition
        if (fu < 0.05) return m * (0.45 + fine);                                 // post
        if (std::fabs(v - 0.74) < 0.015) return m * (0.7 + fine);                // desk seam
        return m * (1.0 + c * (0.25 + 0.3 * fbm(seed + 3, u, v, 0.02, tile_u, tile_v, 2)));  // fabric
      }
      if (v < 1.32) return std::min(1.0, m * (1.0 + 1.2 * c));                  // partition cap
      if (box(fu, v, 0.25 * P, 0.55 * P, 1.32, 1.72) > 0) return m * (1.0 - 0.9 * c);  // monitor backs
      if (box(fu, v, 0.68 * P, 0.95 * P, 1.32, 1.95) > 0) return m * (1.0 - 0.35 * c + fine);  // shelf
      if (box(fu, v, 0.72 * P, 0.92 * P, 1.45, 1.85) > 0 && std::fmod(v, 0.12) < 0.06)
        return m * (1.0 + 0.6 * c);  // binders
      return m * (1.0 + 0.55 * c + fine);  // back wall
    }
    case TextureKind::facade: {
      const double fu = std::fmod(u, P), fv = std::fmod(v, 4.0);
      const double fine = 0.25 * c * fbm(seed, u, v, s.scale_m, tile_u, tile_v, 3);
      if (box(fu, fv, 0.2 * P, 0.8 * P, 1.0, 2.8) > 0) {
        if (box(fu, fv, 0.22 * P, 0.78 * P, 1.05, 2.75) > 0) return m * (1.0 - c + 0.3 * fine);  // glass
        return m * (1.0 + 0.5 * c);                                                          // frame
      }
      if (fv < 0.08) return m * (1.0 - 0.3 * c);  // floor line
      return m * (1.0 + fine);
    }
  }
  return m;
}

void build_mips(BakedTexture& t) {
  while (t.levels.back().width > 1 || t.levels.back().height > 1) {
    const TextureLevel& a = t.levels.back();
    TextureLevel b;
    b.width = std::max(1, a.width / 2);
    b.height = std::max(1, a.height / 2);
    b.texels_per_m_u = a.texels_per_m_u * static_cast<float>(b.width) / static_cast<float>(a.width);
    b.texels_per_m_v = a.texels_per_m_v * static_cast<float>(b.height) / static_cast<float>(a.height);
    b.data.resize(static_cast<std::size_t>(b.width) * static_cast<std::size_t>(b.height));
    for (int y = 0; y < b.height; ++y)
      for (int x = 0; x < b.width; ++x) {
        double sum = 0.0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int sx = (2 * x + dx) % a.width, sy = (2 * y + dy) % a.height;
            sum += static_cast<double>(a.data[static_cast<std::size_t>(sy) * static_cast<std::size_t>(a.width) +
                                              static_cast<std::size_t>(sx)]);
          }
        b.data[static_cast<std::size_t>(y) * static_cast<std::size_t>(b.width) + static_cast<std::size_t>(x)] =
            static_cast<float>(0.25 * sum);
      }
    t.levels.push_back(std::move(b));
  }
  t.mean = t.levels.back().data[0];
}

bool is_repetitive(TextureKind k) noexcept {
  return k == TextureKind::cubicle || k == TextureKind::facade || k == TextureKind::stripes ||
         k == TextureKind::tile || k == TextureKind::paving || k == TextureKind::ceiling;
}

}  // namespace

BakedTexture bake_texture(const TextureSpec& spec, std::uint64_t world_seed, TextureUse use) {
  const std::uint64_t seed = hash_mix(world_seed, spec.seed);
  TextureLevel l0;
  double tile_u = 0.0, tile_v = 0.0;
  if (use == TextureUse::floor) {
    // A power-of-two square tile whose side is a whole number of periods (no seams).
    const double period = is_repetitive(spec.kind) ? spec.period_m : 1.0;
    const double side = period * std::max(1.0, std::round(8.0 / period));
    tile_u = tile_v = side;
    l0.width = l0.height = kFloorTexels;
    l0.texels_per_m_u = l0.texels_per_m_v = static_cast<float>(kFloorTexels / side);
  } else {
    tile_u = is_repetitive(spec.kind) ? spec.period_m * std::max(1.0, std::round(4.0 / spec.period_m)) : kNoiseTileM;
    tile_v = static_cast<double>(kWallHeightTexels) / kWallDensity;
    l0.width = std::max(2, static_cast<int>(std::lround(tile_u * kWallDensity)));
    l0.height = kWallHeightTexels;
    l0.texels_per_m_u = static_cast<float>(l0.width / tile_u);
    l0.texels_per_m_v = static_cast<float>(kWallDensity);
  }
  l0.data.resize(static_cast<std::size_t>(l0.width) * static_cast<std::size_t>(l0.height));
  for (int y = 0; y < l0.height; ++y) {
    const double v = (y + 0.5) / static_cast<double>(l0.texels_per_m_v);
    for (int x = 0; x < l0.width; ++x) {
      const double u = (x + 0.5) / static_cast<double>(l0.texels_per_m_u);
      const double a = std::clamp(pattern(spec, seed, u, v, tile_u, tile_v), 0.01, 1.0);
      l0.data[static_cast<std::size_t>(y) * static_cast<std::size_t>(l0.width) + static_cast<std::size_t>(x)] =
          static_cast<float>(a);
    }
  }
  BakedTexture t;
  t.levels.push_back(std::move(l0));
  build_mips(t);
  return t;
}

}  // namespace evtr::sim
