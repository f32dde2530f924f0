#pragma once
/// Procedural textures baked into wrapping tiles with mipmaps, sampled by the ray caster.

#include <cmath>
#include <cstdint>
#include <vector>

#include "evtr/hw/sim/world.hpp"

namespace evtr::sim {

/// One mip level: a wrapping tile of albedo values, row-major (row = v, column = u).
struct TextureLevel {
  int width = 0;                ///< texels along u
  int height = 0;               ///< texels along v (a power of two: wraps with a mask)
  float texels_per_m_u = 1.0f;  ///< texel density along u
  float texels_per_m_v = 1.0f;  ///< texel density along v
  std::vector<float> data;      ///< albedo 0..1
};

/// A baked texture: level 0 at full density, each next level half the density.
struct BakedTexture {
  std::vector<TextureLevel> levels;  ///< mip chain, coarsest last
  float mean = 0.5f;                 ///< mean albedo (what very distant surfaces show)

  /// The level whose texels are about one pixel for this footprint (metres per pixel).
  int level_for(double footprint_m) const noexcept {
    const double texels = footprint_m * static_cast<double>(levels[0].texels_per_m_u);
    if (texels <= 1.0) return 0;
    const int l = static_cast<int>(std::log2(texels));
    return l < static_cast<int>(levels.size()) ? l : static_cast<int>(levels.size()) - 1;
  }
};

/// Which way a texture is used: on vertical surfaces (u along, v up) or on the floor / ceiling.
enum class TextureUse { wall, floor };

/// Generates and bakes a texture. `world_seed` is mixed with the texture's own seed.
BakedTexture bake_texture(const TextureSpec& spec, std::uint64_t world_seed, TextureUse use);

/// Bilinear sample at texel coordinates (u, v) of one level, wrapping in both directions.
inline float sample_bilinear(const TextureLevel& t, float u, float v) noexcept {
  const float fu = std::floor(u), fv = std::floor(v);
  const float au = u - fu, av = v - fv;
  int iu = static_cast<int>(fu) % t.width;
  if (iu < 0) iu += t.width;
  const int iu1 = iu + 1 == t.width ? 0 : iu + 1;
  const int mask = t.height - 1;
  const int iv = static_cast<int>(fv) & mask;
  const int iv1 = (iv + 1) & mask;
  const float* r0 = t.data.data() + static_cast<std::size_t>(iv) * static_cast<std::size_t>(t.width);
  const float* r1 = t.data.data() + static_cast<std::size_t>(iv1) * static_cast<std::size_t>(t.width);
  const float top = r0[iu] + au * (r0[iu1] - r0[iu]);
  const float bot = r1[iu] + au * (r1[iu1] - r1[iu]);
  return top + av * (bot - top);
}

}  // namespace evtr::sim

namespace evtr::sim {

/// As sample_bilinear() for a level whose width is also a power of two (floor textures).
inline float sample_bilinear_pow2(const TextureLevel& t, float u, float v) noexcept {
  const float fu = std::floor(u), fv = std::floor(v);
  const float au = u - fu, av = v - fv;
  const int mu = t.width - 1, mv = t.height - 1;
  const int iu = static_cast<int>(fu) & mu, iu1 = (iu + 1) & mu;
  const int iv = static_cast<int>(fv) & mv, iv1 = (iv + 1) & mv;
  const float* r0 = t.data.data() + static_cast<std::size_t>(iv) * static_cast<std::size_t>(t.width);
  const float* r1 = t.data.data() + static_cast<std::size_t>(iv1) * static_cast<std::size_t>(t.width);
  const float top = r0[iu] + au * (r0[iu1] - r0[iu]);
  const float bot = r1[iu] + au * (r1[iu1] - r1[iu]);
  return top + av * (bot - top);
}

}  // namespace evtr::sim
