#include <algorithm>
#include <cassert>

#include "evtr/match/correlation.hpp"

namespace evtr {

void naive_correlate(const FloatImage& repeat, std::span<const FloatImage* const> teach, CorrelationCurves& out) {
  const int w = repeat.width, h = repeat.height;
  out.resize(w, static_cast<int>(teach.size()));
  const int half = out.half;
  for (std::size_t j = 0; j < teach.size(); ++j) {
    const FloatImage& t = *teach[j];
    assert(t.width == w && t.height == h);
    if (t.width != w || t.height != h) continue;  // leaves a zero curve
    auto curve = out.curve(static_cast<int>(j));
    for (int d = -half; d <= half; ++d) {
      // x and x + d both inside [0, w): everything else multiplies a zero.
      const int x0 = std::max(0, -d), x1 = std::min(w, w - d);
      double sum = 0.0;  // the ground truth: double, so rounding does not depend on the order
      for (int r = 0; r < h; ++r) {
        const float* rr = repeat.row(r).data();
        const float* tr = t.row(r).data();
        for (int x = x0; x < x1; ++x) sum += static_cast<double>(rr[x + d]) * static_cast<double>(tr[x]);
      }
      curve[static_cast<std::size_t>(d + half)] = static_cast<float>(sum);
    }
  }
}

}  // namespace evtr
