// Prophesee EVT 3.0: 16-bit words whose meaning depends on the decoder state (y, vector base,
// time), so the state lives in the decoder and survives chunk boundaries.

#include <algorithm>
#include <bit>
#include <cstdint>
#include <memory>
#include <string>

#include "chunked_source.hpp"

namespace evtr::events_detail {

namespace {

// The word types of the reference table; 0x1, 0xB and 0xC are undefined.
enum : std::uint32_t {
  kAddrY = 0x0,
  kAddrX = 0x2,
  kVectBaseX = 0x3,
  kVect12 = 0x4,
  kVect8 = 0x5,
  kTimeLow = 0x6,
  kContinued4 = 0x7,
  kTimeHigh = 0x8,
  kPadding = 0x9,
  kExtTrigger = 0xA,
  kImu = 0xD,
  kOthers = 0xE,
  kContinued12 = 0xF,
};

constexpr bool undefined_type(std::uint32_t type) noexcept {
  return type == 0x1 || type == 0xB || type == 0xC;
}

// Real streams carry a TIME_HIGH every few microseconds; a megabyte without one is not EVT3.
constexpr std::uint64_t kSyncLimitBytes = std::uint64_t{1} << 20;

// Far beyond any width: stops a long run of vector words from wrapping the base around.
constexpr std::uint32_t kBaseCap = 1u << 16;

class Evt3Decoder {
 public:
  static constexpr std::size_t kMaxEventsPerUnit = 12;
  static constexpr std::size_t kMaxCarry = 1;

  Evt3Decoder(Geometry g, std::uint64_t data_offset)
      : width_(static_cast<std::uint32_t>(g.width)),
        height_(static_cast<std::uint32_t>(g.height)),
        data_offset_(data_offset) {}

  const std::uint8_t* decode(const DecodeInput& in, Event*& out, Event* out_end,
                             DecodeContext& ctx) noexcept {
    const std::uint8_t* p = in.begin;
    const std::uint8_t* const end = p + ((in.end - in.begin) & ~std::ptrdiff_t{1});
    if (!synced_) {
      p = sync(p, end, in, ctx);
      if (!synced_) return p;
    }
    if (out_end - out < static_cast<std::ptrdiff_t>(kMaxEventsPerUnit)) return p;
    Event* const limit = out_end - kMaxEventsPerUnit;

    // State in locals so the loop keeps it in registers.
    Event* o = out;
    std::uint64_t hi = (loops_ << 24) | (std::uint64_t{th_} << 12);
    std::uint32_t tl = tl_;
    auto t = static_cast<TimeUs>(hi | tl);
    std::uint32_t th = th_;
    std::uint64_t loops = loops_;
    std::uint32_t y = y_;
    bool y_ok = y_seen_ && y < height_;
    std::uint32_t base = base_x_;
    std::uint8_t vpol = vect_pol_;
    std::uint64_t oog = 0;
    std::uint64_t skipped = 0;
    const std::uint32_t width = width_;

    // Emits the set bits of a vector mask at base + i; the unchecked path covers the common case
    // of a vector wholly inside the sensor.
    auto emit_mask = [&](std::uint32_t mask, std::uint32_t span) noexcept {
      if (!y_ok) {
        if (y_seen_)
          oog += static_cast<std::uint64_t>(std::popcount(mask));
        else if (mask != 0)
          ++skipped;
        return;
      }
      const auto yy = static_cast<std::uint16_t>(y);
      if (base + span <= width) {
        while (mask != 0) {
          const auto i = static_cast<std::uint32_t>(std::countr_zero(mask));
          mask &= mask - 1;
          *o++ = Event{t, static_cast<std::uint16_t>(base + i), yy, vpol};
        }
      } else {
        while (mask != 0) {
          const auto i = static_cast<std::uint32_t>(std::countr_zero(mask));
          mask &= mask - 1;
          const std::uint32_t x = base + i;
          *o = Event{t, static_cast<std::uint16_t>(x), yy, vpol};
          const bool inside = x < width;
          o += inside;
          oog += !inside;
        }
      }
    };

    for (; p < end && o <= limit; p += 2) {
      const std::uint32_t w = load_le16(p);
      switch (w >> 12) {
        case kAddrY:
          y = w & 0x7FF;
          y_seen_ = true;
          y_ok = y < height_;
          break;
        case kAddrX: {
          const std::uint32_t x = w & 0x7FF;
          if (y_ok) {
            *o = Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                       static_cast<std::uint8_t>((w >> 11) & 1)};
            const bool inside = x < width;
            o += inside;
            oog += !inside;
          } else if (y_seen_) {
            ++oog;
          } else {
            ++skipped;
          }
          break;
        }
        case kVectBaseX:
          base = w & 0x7FF;
          vpol = static_cast<std::uint8_t>((w >> 11) & 1);
          break;
        case kVect12:
          emit_mask(w & 0xFFF, 12);
          base = std::min(base + 12, kBaseCap);
          break;
        case kVect8:
          emit_mask(w & 0xFF, 8);
          base = std::min(base + 8, kBaseCap);
          break;
        case kTimeLow:
          tl = w & 0xFFF;
          t = static_cast<TimeUs>(hi | tl);
          break;
        case kTimeHigh: {
          const std::uint32_t nth = w & 0xFFF;
          // OpenEB's loop rule: only a big drop of TIME_HIGH is a wrap of the 24-bit time.
          if (th >= nth + 2048) ++loops;
          // A repeated TIME_HIGH keeps TIME_LOW; a new one starts its period at 0 until TIME_LOW.
          if (nth != th) tl = 0;
          th = nth;
          hi = (loops << 24) | (std::uint64_t{th} << 12);
          t = static_cast<TimeUs>(hi | tl);
          break;
        }
        case kExtTrigger:
          ctx.push_trigger(TriggerEvent{t, static_cast<std::uint8_t>((w >> 8) & 0xF),
                                        static_cast<std::uint8_t>(w & 1)});
          break;
        case kContinued4:
        case kPadding:
        case kImu:
        case kOthers:
        case kContinued12:
          ++skipped;
          break;
        default:
          ctx.failure = DecodeFailure{
              ErrorCode::format,
              "undefined EVT3 word type " + hex(w >> 12) + " (word " + hex(w) + ") at byte " +
                  std::to_string(in.offset + static_cast<std::uint64_t>(p - in.begin))};
          goto done;
      }
    }
  done:
    out = o;
    th_ = th;
    tl_ = tl;
    loops_ = loops;
    y_ = y;
    base_x_ = base;
    vect_pol_ = vpol;
    ctx.stats.out_of_geometry += oog;
    ctx.stats.skipped_words += skipped;
    return p;
  }

  void finish(std::uint64_t end_offset, std::size_t leftover, DecodeContext& ctx) {
    if (leftover != 0) {
      ctx.failure = DecodeFailure{ErrorCode::truncated,
                                  "truncated EVT3 word (1 of 2 bytes) at byte " +
                                      std::to_string(end_offset)};
    } else if (!synced_ && unsynced_bytes_ != 0) {
      ctx.failure = DecodeFailure{ErrorCode::format,
                                  "no EVT3 TIME_HIGH word in the " +
                                      std::to_string(unsynced_bytes_) + " bytes of data at byte " +
                                      std::to_string(data_offset_)};
    }
  }

 private:
  // Words before the first TIME_HIGH have no time: drop them, as every reference decoder does.
  const std::uint8_t* sync(const std::uint8_t* p, const std::uint8_t* end, const DecodeInput& in,
                           DecodeContext& ctx) noexcept {
    for (; p < end; p += 2) {
      const std::uint32_t w = load_le16(p);
      const std::uint32_t type = w >> 12;
      const std::uint64_t offset = in.offset + static_cast<std::uint64_t>(p - in.begin);
      if (undefined_type(type)) {
        ctx.failure = DecodeFailure{ErrorCode::format, "undefined EVT3 word type " + hex(type) +
                                                           " (word " + hex(w) + ") at byte " +
                                                           std::to_string(offset)};
        return p;
      }
      if (type == kTimeHigh) {
        synced_ = true;
        th_ = w & 0xFFF;
        tl_ = 0;
        loops_ = 0;
        return p + 2;
      }
      ++ctx.stats.skipped_words;
      unsynced_bytes_ += 2;
      if (unsynced_bytes_ >= kSyncLimitBytes) {
        ctx.failure = DecodeFailure{ErrorCode::format,
                                    "no EVT3 TIME_HIGH word in the first " +
                                        std::to_string(kSyncLimitBytes) +
                                        " bytes of data (not EVT3?) at byte " +
                                        std::to_string(data_offset_)};
        return p + 2;
      }
    }
    return p;
  }

  std::uint32_t width_;
  std::uint32_t height_;
  std::uint64_t data_offset_;          // where the data starts, for messages
  bool synced_ = false;                // a TIME_HIGH has been seen
  std::uint64_t unsynced_bytes_ = 0;   // bytes dropped while looking for it
  std::uint64_t loops_ = 0;            // 24-bit time wraps so far
  std::uint32_t th_ = 0;               // last TIME_HIGH
  std::uint32_t tl_ = 0;               // last TIME_LOW (0 after a new TIME_HIGH)
  std::uint32_t y_ = 0;                // last EVT_ADDR_Y
  bool y_seen_ = false;                // events before any EVT_ADDR_Y have no row: dropped
  std::uint32_t base_x_ = 0;           // vector base, advanced by VECT_12 / VECT_8
  std::uint8_t vect_pol_ = 0;          // polarity of the vector base
};

}  // namespace

std::unique_ptr<EventSource> make_evt3_source(std::unique_ptr<std::istream> in, std::string name,
                                              Geometry geometry, std::uint64_t data_offset,
                                              std::size_t chunk_bytes) {
  return std::make_unique<ChunkedSource<Evt3Decoder>>(std::move(in), std::move(name), geometry,
                                                      Encoding::evt3, data_offset, chunk_bytes,
                                                      Evt3Decoder(geometry, data_offset));
}

}  // namespace evtr::events_detail
