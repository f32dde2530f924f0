#pragma once
// Images for the NCC baseline tests: random bytes, flat blocks, smooth textures.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "evtr/frames/frame.hpp"
#include "evtr/frames/gray_source.hpp"

namespace evtr::test {

/// Uniformly random bytes.
inline std::vector<std::uint8_t> random_bytes(int w, int h, std::uint32_t seed, int lo = 0, int hi = 255) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(lo, hi);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (auto& p : img) p = static_cast<std::uint8_t>(u(rng));
  return img;
}

/// Random bytes with flat rectangles painted over them (flat windows inside, edges around).
inline std::vector<std::uint8_t> blocky_bytes(int w, int h, std::uint32_t seed) {
  auto img = random_bytes(w, h, seed);
  std::mt19937 rng(seed + 1);
  for (int b = 0; b < 6; ++b) {
    const int x0 = static_cast<int>(rng() % static_cast<unsigned>(w)), y0 = static_cast<int>(rng() % static_cast<unsigned>(h));
    const int bw = 5 + static_cast<int>(rng() % 30u), bh = 5 + static_cast<int>(rng() % 20u);
    const auto v = static_cast<std::uint8_t>(rng() % 256u);
    for (int y = y0; y < std::min(h, y0 + bh); ++y)
      for (int x = x0; x < std::min(w, x0 + bw); ++x) img[static_cast<std::size_t>(y * w + x)] = v;
  }
  return img;
}

/// A smooth grayscale texture (sum of random sinusoids plus blobs), w x h, values 0..255.
inline GrayFrame texture(int w, int h, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  struct Wave { double fx, fy, phase, amp; };
  std::vector<Wave> waves(24);
  for (auto& wv : waves) wv = {0.01 + 0.29 * u(rng), 0.01 + 0.29 * u(rng), 6.283 * u(rng), 0.5 + u(rng)};
  GrayFrame f;
  f.width = w;
  f.height = h;
  f.data.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = 0.0;
      for (const auto& wv : waves) v += wv.amp * std::sin(wv.fx * x + wv.fy * y * 1.7 + wv.phase) * std::cos(wv.fy * x - wv.phase);
      f.data[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>(std::clamp(128.0 + 12.0 * v, 0.0, 255.0));
    }
  return f;
}

/// Columns [x0, x0 + w) of a frame.
inline GrayFrame crop(const GrayFrame& in, int x0, int w) {
  GrayFrame out;
  out.width = w;
  out.height = in.height;
  out.data.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(in.height));
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < w; ++x)
      out.data[static_cast<std::size_t>(y * w + x)] = in.data[static_cast<std::size_t>(y * in.width + x0 + x)];
  return out;
}

/// A float image of uniform values in [lo, hi].
inline FloatImage random_image(int w, int h, std::uint32_t seed, float lo = -1.0f, float hi = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  FloatImage img;
  img.reset(w, h);
  for (auto& v : img.data) v = u(rng);
  return img;
}

/// The image moved right by d columns: out(r, x + d) = in(r, x); vacated columns `fill`.
inline FloatImage shift_image(const FloatImage& in, int d, float fill = 0.0f) {
  FloatImage out;
  out.reset(in.width, in.height);
  std::fill(out.data.begin(), out.data.end(), fill);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x)
      if (x + d >= 0 && x + d < in.width) out.row(y)[static_cast<std::size_t>(x + d)] = in.at(x, y);
  return out;
}

}  // namespace evtr::test
