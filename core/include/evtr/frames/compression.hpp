#pragma once
/// Frame values and row compression (paper III-E1): sum each row over groups of C_k columns.

#include "evtr/common/result.hpp"
#include "evtr/frames/frame.hpp"

namespace evtr {

/// Maps a binary frame to values and sums non-overlapping groups of `ck` columns per row into
/// `out` (width floor(w / ck); a partial last group is dropped). ck = 1 maps values only.
/// Allocation-free once `out` has the capacity. Precondition: ck >= 1 (checked by callers' config).
void compress_into(FrameView frame, int ck, FrameValues values, FloatImage& out) noexcept;

/// As compress_into(), returning a new image; errors for ck < 1 or ck > width.
Result<FloatImage> compress(FrameView frame, int ck, FrameValues values);

}  // namespace evtr
