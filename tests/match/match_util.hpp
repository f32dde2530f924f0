#pragma once
// Frames for the correlation tests: random ones, real ones from the shared recording, shifts.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "evtr/events/file_reader.hpp"
#include "evtr/frames/compression.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/match/correlation.hpp"
#include "test_data.hpp"

namespace evtr::test {

/// A seeded random binary frame.
inline BinaryFrame random_binary(int w, int h, double density, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution on(density);
  BinaryFrame f{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * static_cast<std::size_t>(h))};
  for (auto& p : f.data) p = on(rng) ? 1 : 0;
  return f;
}

/// Value mapping and compression, as the matcher does it.
inline FloatImage to_image(const BinaryFrame& f, int ck, FrameValues values) {
  FloatImage img;
  compress_into(f.view(), ck, values, img);
  return img;
}

/// The binary frame moved right by d columns: out(r, x + d) = in(r, x); vacated columns inactive.
inline BinaryFrame shift_binary(const BinaryFrame& in, int d) {
  BinaryFrame out{in.width, in.height, std::vector<std::uint8_t>(in.data.size(), 0)};
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x)
      if (x + d >= 0 && x + d < in.width)
        out.data[static_cast<std::size_t>(y * in.width + x + d)] = in.data[static_cast<std::size_t>(y * in.width + x)];
  return out;
}

/// The image moved right by d columns: out(r, x + d) = in(r, x); vacated columns zero.
inline FloatImage shift_image(const FloatImage& in, int d) {
  FloatImage out;
  out.reset(in.width, in.height);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x)
      if (x + d >= 0 && x + d < in.width) out.row(y)[static_cast<std::size_t>(x + d)] = in.at(x, y);
  return out;
}

/// max |a - b| / max |b| over curve j (b the reference).
inline double relative_error(const CorrelationCurves& a, const CorrelationCurves& b, int j) {
  const auto ca = a.curve(j), cb = b.curve(j);
  double err = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < cb.size(); ++i) {
    err = std::max(err, std::abs(static_cast<double>(ca[i]) - static_cast<double>(cb[i])));
    scale = std::max(scale, std::abs(static_cast<double>(cb[i])));
  }
  return scale > 0.0 ? err / scale : err;
}

/// Frames of evt3_sample.raw through the paper's count window (N = 100,000, M = 1,000, binning 4):
/// 120 frames of 320 x 180. Empty when the recording is absent.
inline const std::vector<BinaryFrame>& real_frames() {
  static const std::vector<BinaryFrame> frames = [] {
    std::vector<BinaryFrame> out;
    auto src = open_event_file(shared_file("evt3_sample.raw"));
    if (!src) return out;
    auto b = Binning::make((*src)->geometry(), 4);
    if (!b) return out;
    auto f = CountWindowFramer::make(*b, 100'000, 1'000);
    if (!f) return out;
    std::vector<Event> buf(16384);
    while (true) {
      auto n = (*src)->read(buf);
      if (!n || *n == 0) break;
      std::span<const Event> rest(buf.data(), *n);
      while (!rest.empty()) {
        rest = rest.subspan(f->push(rest));
        if (f->frame_ready()) out.push_back(BinaryFrame::from(f->frame()));
      }
    }
    return out;
  }();
  return frames;
}

/// Pointers to the elements of a vector, for the span interfaces.
template <class T>
std::vector<const T*> pointers(const std::vector<T>& v, std::size_t count) {
  std::vector<const T*> p;
  for (std::size_t i = 0; i < count && i < v.size(); ++i) p.push_back(&v[i]);
  return p;
}

}  // namespace evtr::test
