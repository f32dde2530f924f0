// Prophesee DAT: fixed 8-byte records after a `% ` header and a type/size byte pair.

#include <cstdint>
#include <memory>
#include <string>

#include "chunked_source.hpp"

namespace evtr::events_detail {

namespace {

// Record time is 32 bits; a drop of more than half the range is a wrap (the writer keeps
// consecutive events closer than 2^31 us so that this is unambiguous).
constexpr std::uint64_t kTimeLoopUs = std::uint64_t{1} << 32;
constexpr std::uint32_t kHalfRange = std::uint32_t{1} << 31;

class DatDecoder {
 public:
  static constexpr std::size_t kMaxEventsPerUnit = 1;
  static constexpr std::size_t kMaxCarry = 7;

  DatDecoder(Geometry g, bool triggers)
      : width_(static_cast<std::uint32_t>(g.width)),
        height_(static_cast<std::uint32_t>(g.height)),
        triggers_(triggers) {}

  const std::uint8_t* decode(const DecodeInput& in, Event*& out, Event* out_end,
                             DecodeContext& ctx) noexcept {
    const std::uint8_t* p = in.begin;
    const std::uint8_t* const end = p + ((in.end - in.begin) & ~std::ptrdiff_t{7});
    Event* o = out;
    std::uint64_t oog = 0;
    for (; p < end && o < out_end; p += 8) {
      const std::uint32_t raw_t = load_le32(p);
      const std::uint32_t w = load_le32(p + 4);
      if (raw_t < last_raw_t_ && last_raw_t_ - raw_t > kHalfRange) loop_offset_ += kTimeLoopUs;
      last_raw_t_ = raw_t;
      const auto t = static_cast<TimeUs>(loop_offset_ + raw_t);
      if (triggers_) {
        ctx.push_trigger(TriggerEvent{t, static_cast<std::uint8_t>(w >> 26),
                                      static_cast<std::uint8_t>((w & 0xF) != 0)});
        continue;
      }
      const std::uint32_t x = w & 0x3FFF;
      const std::uint32_t y = (w >> 14) & 0x3FFF;
      *o = Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                 static_cast<std::uint8_t>((w >> 28) & 1)};
      const bool inside = x < width_ && y < height_;
      o += inside;
      oog += !inside;
    }
    out = o;
    ctx.stats.out_of_geometry += oog;
    return p;
  }

  void finish(std::uint64_t end_offset, std::size_t leftover, DecodeContext& ctx) {
    if (leftover != 0)
      ctx.failure = DecodeFailure{ErrorCode::truncated, "truncated DAT record (" +
                                                            std::to_string(leftover) +
                                                            " of 8 bytes) at byte " +
                                                            std::to_string(end_offset)};
  }

 private:
  std::uint32_t width_;
  std::uint32_t height_;
  bool triggers_;                  // a type-14 file holds trigger records only
  std::uint32_t last_raw_t_ = 0;
  std::uint64_t loop_offset_ = 0;  // 2^32 per wrap seen
};

}  // namespace

std::unique_ptr<EventSource> make_dat_source(std::unique_ptr<std::istream> in, std::string name,
                                             Geometry geometry, int event_type,
                                             std::uint64_t data_offset, std::size_t chunk_bytes) {
  return std::make_unique<ChunkedSource<DatDecoder>>(std::move(in), std::move(name), geometry,
                                                     Encoding::dat, data_offset, chunk_bytes,
                                                     DatDecoder(geometry, event_type == 14));
}

}  // namespace evtr::events_detail
