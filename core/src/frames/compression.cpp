#include "evtr/frames/compression.hpp"

#include <cstring>

#include <fmt/format.h>

namespace evtr {

namespace {

// Active pixels among 8 bytes: each byte becomes 0/1 by "nonzero" (its high bit is set iff
// (b & 0x7f) + 0x7f carries into it or b had it), then one multiply sums the bytes into the top one.
inline unsigned active8(const std::uint8_t* p) noexcept {
  std::uint64_t v;
  std::memcpy(&v, p, sizeof v);
  constexpr std::uint64_t k7f = 0x7f7f7f7f7f7f7f7fULL, k01 = 0x0101010101010101ULL;
  const std::uint64_t nz = ((((v & k7f) + k7f) | v) >> 7) & k01;
  return static_cast<unsigned>((nz * k01) >> 56);
}

inline unsigned active_n(const std::uint8_t* p, int n) noexcept {
  unsigned c = 0;
  for (int i = 0; i < n; ++i) c += p[i] != 0 ? 1u : 0u;
  return c;
}

// One row: out[c] = value of group c; 8-column groups (the default) go a word at a time.
template <bool kSigned>
void compress_row(const std::uint8_t* src, int groups, int ck, float* out) noexcept {
  const float offset = kSigned ? -static_cast<float>(ck) : 0.0f;
  const float scale = kSigned ? 2.0f : 1.0f;  // signed: actives count +1, the others -1
  if (ck == 8) {
    for (int c = 0; c < groups; ++c) out[c] = scale * static_cast<float>(active8(src + 8 * c)) + offset;
  } else if (ck == 1) {
    for (int c = 0; c < groups; ++c) out[c] = scale * (src[c] != 0 ? 1.0f : 0.0f) + offset;
  } else {
    for (int c = 0; c < groups; ++c) {
      const std::uint8_t* g = src + static_cast<std::ptrdiff_t>(c) * ck;
      unsigned n = 0;
      int i = 0;
      for (; i + 8 <= ck; i += 8) n += active8(g + i);
      n += active_n(g + i, ck - i);
      out[c] = scale * static_cast<float>(n) + offset;
    }
  }
}

}  // namespace

void compress_into(FrameView frame, int ck, FrameValues values, FloatImage& out) noexcept {
  const int groups = frame.width / ck;
  out.width = groups;
  out.height = frame.height;
  out.data.resize(static_cast<std::size_t>(groups) * static_cast<std::size_t>(frame.height));
  const auto w = static_cast<std::size_t>(frame.width);
  const auto ow = static_cast<std::size_t>(groups);
  for (int r = 0; r < frame.height; ++r) {
    const std::uint8_t* src = frame.data + static_cast<std::size_t>(r) * w;
    float* dst = out.data.data() + static_cast<std::size_t>(r) * ow;
    if (values == FrameValues::signed_pm1)
      compress_row<true>(src, groups, ck, dst);
    else
      compress_row<false>(src, groups, ck, dst);
  }
}

Result<FloatImage> compress(FrameView frame, int ck, FrameValues values) {
  if (ck < 1) return fail(ErrorCode::invalid_argument, fmt::format("compression C_k = {} must be at least 1", ck));
  if (ck > frame.width)
    return fail(ErrorCode::invalid_argument,
                fmt::format("compression C_k = {} is wider than the {}-column frame", ck, frame.width));
  FloatImage out;
  compress_into(frame, ck, values, out);
  return out;
}

}  // namespace evtr
