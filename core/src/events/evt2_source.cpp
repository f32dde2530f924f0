// Prophesee EVT 2.0 (32-bit words) and EVT 2.1 (64-bit words with a 32-pixel mask, normal or
// legacy half order). Every CD word carries its own x, y and low time bits, so the only state is
// the TIME_HIGH base and its 34-bit wrap count.

#include <bit>
#include <cstdint>
#include <memory>
#include <string>

#include "chunked_source.hpp"

namespace evtr::events_detail {

namespace {

constexpr std::uint32_t kCdOff = 0x0;
constexpr std::uint32_t kCdOn = 0x1;
constexpr std::uint32_t kTimeHigh = 0x8;
constexpr std::uint32_t kExtTrigger = 0xA;
constexpr std::uint32_t kImu = 0xD;
constexpr std::uint32_t kOthers = 0xE;
constexpr std::uint32_t kContinued = 0xF;

// A real stream has a TIME_HIGH at least every 64 us; a megabyte without one is not EVT2.
constexpr std::uint64_t kSyncLimitBytes = std::uint64_t{1} << 20;

// TIME_HIGH carries t[33:6]; OpenEB's wrap rule: a drop of nearly the whole range is a wrap.
constexpr std::uint64_t kMaxTimeHighUs = ((std::uint64_t{1} << 28) - 1) << 6;
constexpr std::uint64_t kLoopThresholdUs = 10000;
constexpr std::uint64_t kTimeLoopUs = std::uint64_t{1} << 34;

// The TIME_HIGH base shared by both variants.
class TimeBase {
 public:
  // Returns the new base for a TIME_HIGH payload (28 bits).
  std::uint64_t update(std::uint32_t time_high) noexcept {
    std::uint64_t next = (std::uint64_t{time_high} << 6) + loop_offset_;
    if (next < base_ && base_ - next >= kMaxTimeHighUs - kLoopThresholdUs) {
      loop_offset_ += kTimeLoopUs;
      next += kTimeLoopUs;
    }
    base_ = next;
    return base_;
  }
  void start(std::uint32_t time_high) noexcept { base_ = std::uint64_t{time_high} << 6; }
  std::uint64_t base() const noexcept { return base_; }

 private:
  std::uint64_t base_ = 0;
  std::uint64_t loop_offset_ = 0;
};

std::string at(const DecodeInput& in, const std::uint8_t* p) {
  return " at byte " + std::to_string(in.offset + static_cast<std::uint64_t>(p - in.begin));
}

class Evt2Decoder {
 public:
  static constexpr std::size_t kMaxEventsPerUnit = 1;
  static constexpr std::size_t kMaxCarry = 3;

  Evt2Decoder(Geometry g, std::uint64_t data_offset)
      : width_(static_cast<std::uint32_t>(g.width)),
        height_(static_cast<std::uint32_t>(g.height)),
        data_offset_(data_offset) {}

  const std::uint8_t* decode(const DecodeInput& in, Event*& out, Event* out_end,
                             DecodeContext& ctx) noexcept {
    const std::uint8_t* p = in.begin;
    const std::uint8_t* const end = p + ((in.end - in.begin) & ~std::ptrdiff_t{3});
    if (!synced_) {
      p = sync(in, p, end, ctx);
      if (!synced_ || ctx.failure) return p;
    }
    Event* o = out;
    std::uint64_t base = time_.base();
    std::uint64_t oog = 0;
    std::uint64_t skipped = 0;
    const std::uint32_t width = width_;
    const std::uint32_t height = height_;
    for (; p < end && o < out_end; p += 4) {
      const std::uint32_t w = load_le32(p);
      const std::uint32_t type = w >> 28;
      switch (type) {
        case kCdOff:
        case kCdOn: {
          const std::uint32_t x = (w >> 11) & 0x7FF;
          const std::uint32_t y = w & 0x7FF;
          *o = Event{static_cast<TimeUs>(base + ((w >> 22) & 0x3F)), static_cast<std::uint16_t>(x),
                     static_cast<std::uint16_t>(y), static_cast<std::uint8_t>(type)};
          const bool inside = x < width && y < height;
          o += inside;
          oog += !inside;
          break;
        }
        case kTimeHigh:
          base = time_.update(w & 0x0FFFFFFF);
          break;
        case kExtTrigger:
          ctx.push_trigger(TriggerEvent{static_cast<TimeUs>(base + ((w >> 22) & 0x3F)),
                                        static_cast<std::uint8_t>((w >> 8) & 0x1F),
                                        static_cast<std::uint8_t>(w & 1)});
          break;
        case kImu:
        case kOthers:
        case kContinued:
          ++skipped;
          break;
        default:
          return failed(in, p, w, ctx, out, o, oog, skipped);
      }
    }
    out = o;
    ctx.stats.out_of_geometry += oog;
    ctx.stats.skipped_words += skipped;
    return p;
  }

  void finish(std::uint64_t end_offset, std::size_t leftover, DecodeContext& ctx) {
    if (leftover != 0) {
      ctx.failure = DecodeFailure{ErrorCode::truncated, "truncated EVT2.0 word (" +
                                                            std::to_string(leftover) +
                                                            " of 4 bytes) at byte " +
                                                            std::to_string(end_offset)};
    } else if (!synced_ && unsynced_bytes_ != 0) {
      ctx.failure = DecodeFailure{ErrorCode::format,
                                  "no EVT2.0 TIME_HIGH word in the " +
                                      std::to_string(unsynced_bytes_) + " bytes of data at byte " +
                                      std::to_string(data_offset_)};
    }
  }

 private:
  static constexpr bool known(std::uint32_t type) noexcept {
    return type == kCdOff || type == kCdOn || type == kTimeHigh || type == kExtTrigger ||
           type == kImu || type == kOthers || type == kContinued;
  }

  // Words before the first TIME_HIGH have no time: dropped, as in every reference decoder.
  const std::uint8_t* sync(const DecodeInput& in, const std::uint8_t* p, const std::uint8_t* end,
                           DecodeContext& ctx) noexcept {
    for (; p < end; p += 4) {
      const std::uint32_t w = load_le32(p);
      const std::uint32_t type = w >> 28;
      if (!known(type)) {
        ctx.failure = DecodeFailure{ErrorCode::format, "undefined EVT2.0 word type " +
                                                           hex(type) + " (word " + hex(w) + ")" +
                                                           at(in, p)};
        return p;
      }
      if (type == kTimeHigh) {
        synced_ = true;
        time_.start(w & 0x0FFFFFFF);
        return p + 4;
      }
      ++ctx.stats.skipped_words;
      unsynced_bytes_ += 4;
      if (unsynced_bytes_ >= kSyncLimitBytes) {
        ctx.failure = DecodeFailure{ErrorCode::format,
                                    "no EVT2.0 TIME_HIGH word in the first " +
                                        std::to_string(kSyncLimitBytes) +
                                        " bytes of data (not EVT2.0?) at byte " +
                                        std::to_string(data_offset_)};
        return p + 4;
      }
    }
    return p;
  }

  static const std::uint8_t* failed(const DecodeInput& in, const std::uint8_t* p, std::uint32_t w,
                                    DecodeContext& ctx, Event*& out, Event* o, std::uint64_t oog,
                                    std::uint64_t skipped) {
    ctx.failure = DecodeFailure{ErrorCode::format, "undefined EVT2.0 word type " + hex(w >> 28) +
                                                       " (word " + hex(w) + ")" + at(in, p)};
    out = o;
    ctx.stats.out_of_geometry += oog;
    ctx.stats.skipped_words += skipped;
    return p;
  }

  std::uint32_t width_;
  std::uint32_t height_;
  std::uint64_t data_offset_;
  bool synced_ = false;
  std::uint64_t unsynced_bytes_ = 0;
  TimeBase time_;
};

template <bool Legacy>
class Evt21Decoder {
 public:
  static constexpr std::size_t kMaxEventsPerUnit = 32;
  static constexpr std::size_t kMaxCarry = 7;
  static constexpr const char* kName = Legacy ? "EVT2.1-legacy" : "EVT2.1";

  Evt21Decoder(Geometry g, std::uint64_t data_offset)
      : width_(static_cast<std::uint32_t>(g.width)),
        height_(static_cast<std::uint32_t>(g.height)),
        data_offset_(data_offset) {}

  const std::uint8_t* decode(const DecodeInput& in, Event*& out, Event* out_end,
                             DecodeContext& ctx) noexcept {
    const std::uint8_t* p = in.begin;
    const std::uint8_t* const end = p + ((in.end - in.begin) & ~std::ptrdiff_t{7});
    if (!synced_) {
      p = sync(in, p, end, ctx);
      if (!synced_ || ctx.failure) return p;
    }
    if (out_end - out < static_cast<std::ptrdiff_t>(kMaxEventsPerUnit)) return p;
    Event* const limit = out_end - kMaxEventsPerUnit;
    Event* o = out;
    std::uint64_t base = time_.base();
    std::uint64_t oog = 0;
    std::uint64_t skipped = 0;
    const std::uint32_t width = width_;
    const std::uint32_t height = height_;
    for (; p < end && o <= limit; p += 8) {
      // Normalise to the normal layout: type/ts/x/y in the high half, the mask in the low half.
      std::uint64_t w = load_le64(p);
      if constexpr (Legacy) w = std::rotl(w, 32);
      const auto type = static_cast<std::uint32_t>(w >> 60);
      switch (type) {
        case kCdOff:
        case kCdOn: {
          const auto t = static_cast<TimeUs>(base + ((w >> 54) & 0x3F));
          const auto x0 = static_cast<std::uint32_t>(w >> 43) & 0x7FF;
          const auto y = static_cast<std::uint32_t>(w >> 32) & 0x7FF;
          auto mask = static_cast<std::uint32_t>(w);
          const auto pol = static_cast<std::uint8_t>(type);
          if (y >= height) {
            oog += static_cast<std::uint64_t>(std::popcount(mask));
            break;
          }
          const auto yy = static_cast<std::uint16_t>(y);
          if (x0 + 32 <= width) {
            while (mask != 0) {
              const auto i = static_cast<std::uint32_t>(std::countr_zero(mask));
              mask &= mask - 1;
              *o++ = Event{t, static_cast<std::uint16_t>(x0 + i), yy, pol};
            }
          } else {
            while (mask != 0) {
              const auto i = static_cast<std::uint32_t>(std::countr_zero(mask));
              mask &= mask - 1;
              const std::uint32_t x = x0 + i;
              *o = Event{t, static_cast<std::uint16_t>(x), yy, pol};
              const bool inside = x < width;
              o += inside;
              oog += !inside;
            }
          }
          break;
        }
        case kTimeHigh:
          base = time_.update(static_cast<std::uint32_t>(w >> 32) & 0x0FFFFFFF);
          break;
        case kExtTrigger:
          ctx.push_trigger(TriggerEvent{static_cast<TimeUs>(base + ((w >> 54) & 0x3F)),
                                        static_cast<std::uint8_t>((w >> 40) & 0x1F),
                                        static_cast<std::uint8_t>((w >> 32) & 1)});
          break;
        case kOthers:
        case kContinued:
          ++skipped;
          break;
        default:
          return failed(in, p, w, ctx, out, o, oog, skipped);
      }
    }
    out = o;
    ctx.stats.out_of_geometry += oog;
    ctx.stats.skipped_words += skipped;
    return p;
  }

  void finish(std::uint64_t end_offset, std::size_t leftover, DecodeContext& ctx) {
    if (leftover != 0) {
      ctx.failure = DecodeFailure{ErrorCode::truncated, std::string("truncated ") + kName +
                                                            " word (" + std::to_string(leftover) +
                                                            " of 8 bytes) at byte " +
                                                            std::to_string(end_offset)};
    } else if (!synced_ && unsynced_bytes_ != 0) {
      ctx.failure = DecodeFailure{ErrorCode::format,
                                  std::string("no ") + kName + " TIME_HIGH word in the " +
                                      std::to_string(unsynced_bytes_) + " bytes of data at byte " +
                                      std::to_string(data_offset_)};
    }
  }

 private:
  // EVT 2.1 has no IMU word.
  static constexpr bool known(std::uint32_t type) noexcept {
    return type == kCdOff || type == kCdOn || type == kTimeHigh || type == kExtTrigger ||
           type == kOthers || type == kContinued;
  }

  // See Evt2Decoder::sync.
  const std::uint8_t* sync(const DecodeInput& in, const std::uint8_t* p, const std::uint8_t* end,
                           DecodeContext& ctx) noexcept {
    for (; p < end; p += 8) {
      std::uint64_t w = load_le64(p);
      if constexpr (Legacy) w = std::rotl(w, 32);
      const auto type = static_cast<std::uint32_t>(w >> 60);
      if (!known(type)) {
        ctx.failure = DecodeFailure{ErrorCode::format, std::string("undefined ") + kName +
                                                           " word type " + hex(type) + at(in, p)};
        return p;
      }
      if (type == kTimeHigh) {
        synced_ = true;
        time_.start(static_cast<std::uint32_t>(w >> 32) & 0x0FFFFFFF);
        return p + 8;
      }
      ++ctx.stats.skipped_words;
      unsynced_bytes_ += 8;
      if (unsynced_bytes_ >= kSyncLimitBytes) {
        ctx.failure = DecodeFailure{ErrorCode::format,
                                    std::string("no ") + kName + " TIME_HIGH word in the first " +
                                        std::to_string(kSyncLimitBytes) + " bytes of data (not " +
                                        kName + "?) at byte " + std::to_string(data_offset_)};
        return p + 8;
      }
    }
    return p;
  }

  static const std::uint8_t* failed(const DecodeInput& in, const std::uint8_t* p, std::uint64_t w,
                                    DecodeContext& ctx, Event*& out, Event* o, std::uint64_t oog,
                                    std::uint64_t skipped) {
    ctx.failure = DecodeFailure{ErrorCode::format, std::string("undefined ") + kName +
                                                       " word type " + hex(w >> 60) + at(in, p)};
    out = o;
    ctx.stats.out_of_geometry += oog;
    ctx.stats.skipped_words += skipped;
    return p;
  }

  std::uint32_t width_;
  std::uint32_t height_;
  std::uint64_t data_offset_;
  bool synced_ = false;
  std::uint64_t unsynced_bytes_ = 0;
  TimeBase time_;
};

}  // namespace

std::unique_ptr<EventSource> make_evt2_source(std::unique_ptr<std::istream> in, std::string name,
                                              Geometry geometry, std::uint64_t data_offset,
                                              std::size_t chunk_bytes) {
  return std::make_unique<ChunkedSource<Evt2Decoder>>(std::move(in), std::move(name), geometry,
                                                      Encoding::evt2, data_offset, chunk_bytes,
                                                      Evt2Decoder(geometry, data_offset));
}

std::unique_ptr<EventSource> make_evt21_source(std::unique_ptr<std::istream> in, std::string name,
                                               Geometry geometry, bool legacy,
                                               std::uint64_t data_offset, std::size_t chunk_bytes) {
  if (legacy)
    return std::make_unique<ChunkedSource<Evt21Decoder<true>>>(
        std::move(in), std::move(name), geometry, Encoding::evt21_legacy, data_offset, chunk_bytes,
        Evt21Decoder<true>(geometry, data_offset));
  return std::make_unique<ChunkedSource<Evt21Decoder<false>>>(
      std::move(in), std::move(name), geometry, Encoding::evt21, data_offset, chunk_bytes,
      Evt21Decoder<false>(geometry, data_offset));
}

}  // namespace evtr::events_detail
