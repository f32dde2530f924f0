#pragma once
// Internal to the events module: the chunked reading machinery every file decoder shares.
//
// A decoder only ever sees whole words (or lines) inside one buffer; this class owns the buffer,
// refills it chunk_bytes at a time, carries the incomplete tail of one chunk over to the next,
// and stages the events of a word that does not fit the caller's span. That is what keeps the
// per-word loops free of bounds bookkeeping and lets decoding run in bounded memory.

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <istream>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "evtr/events/event_source.hpp"

namespace evtr::events_detail {

/// Little-endian loads: the formats are little-endian whatever the host is.
inline std::uint16_t load_le16(const std::uint8_t* p) noexcept {
  std::uint16_t v;
  std::memcpy(&v, p, sizeof v);
  if constexpr (std::endian::native == std::endian::big) v = std::byteswap(v);
  return v;
}
/// See load_le16.
inline std::uint32_t load_le32(const std::uint8_t* p) noexcept {
  std::uint32_t v;
  std::memcpy(&v, p, sizeof v);
  if constexpr (std::endian::native == std::endian::big) v = std::byteswap(v);
  return v;
}
/// See load_le16.
inline std::uint64_t load_le64(const std::uint8_t* p) noexcept {
  std::uint64_t v;
  std::memcpy(&v, p, sizeof v);
  if constexpr (std::endian::native == std::endian::big) v = std::byteswap(v);
  return v;
}

/// Strips leading and trailing whitespace (including the CR of CRLF lines).
std::string_view trim(std::string_view s) noexcept;

/// Formats a value as 0xN (upper-case hex), for word types in messages.
std::string hex(std::uint64_t v);

/// Why decoding stopped; the source adds the stream name in front.
struct DecodeFailure {
  ErrorCode code = ErrorCode::format;  ///< category
  std::string what;                    ///< the problem, ending with "at byte N"
};

/// Pending trigger events are capped so a caller that never takes them keeps bounded memory.
inline constexpr std::size_t kMaxPendingTriggers = std::size_t{1} << 20;

/// What decoders update besides the events they write.
struct DecodeContext {
  SourceStats stats;                       ///< counters (the source fills `events` and `bytes`)
  std::vector<TriggerEvent> triggers;      ///< decoded, not yet taken
  std::optional<DecodeFailure> failure;    ///< set by a decoder to stop the stream

  /// Queues a trigger, dropping (and counting) it when the queue is full or memory runs out.
  void push_trigger(const TriggerEvent& trigger) noexcept {
    ++stats.triggers;
    if (triggers.size() >= kMaxPendingTriggers) {
      ++stats.triggers_dropped;
      return;
    }
    try {
      triggers.push_back(trigger);
    } catch (...) {
      ++stats.triggers_dropped;
    }
  }
};

/// One buffer's worth of input for a decoder.
struct DecodeInput {
  const std::uint8_t* begin = nullptr;  ///< first unconsumed byte
  const std::uint8_t* end = nullptr;    ///< one past the last buffered byte
  std::uint64_t offset = 0;             ///< absolute stream offset of `begin`
  bool eof = false;                     ///< nothing follows `end`
};

/// An EventSource over an istream, parameterised by the word decoder so the per-word loop
/// inlines. Decoder requirements:
///   static constexpr std::size_t kMaxEventsPerUnit;  // most events one word/line can yield
///   static constexpr std::size_t kMaxCarry;          // most bytes an incomplete unit can hold
///   const std::uint8_t* decode(const DecodeInput&, Event*& out, Event* out_end, DecodeContext&) noexcept;
///       // consumes whole units while out_end - out >= kMaxEventsPerUnit; returns the new begin
///   void finish(std::uint64_t end_offset, std::size_t leftover, DecodeContext&);
///       // once, at end of data, with the count of bytes of an incomplete last unit
template <class Decoder>
class ChunkedSource final : public EventSource {
 public:
  /// Takes over a stream positioned at the first data byte (absolute offset `data_offset`).
  ChunkedSource(std::unique_ptr<std::istream> in, std::string name, Geometry geometry,
                Encoding encoding, std::uint64_t data_offset, std::size_t chunk_bytes,
                Decoder decoder)
      : in_(std::move(in)),
        name_(std::move(name)),
        geometry_(geometry),
        encoding_(encoding),
        decoder_(std::move(decoder)),
        chunk_bytes_(chunk_bytes),
        buffer_(chunk_bytes + Decoder::kMaxCarry),
        buffer_offset_(data_offset) {}

  Geometry geometry() const noexcept override { return geometry_; }
  Encoding encoding() const noexcept override { return encoding_; }
  bool at_end() const noexcept override { return done_; }
  const std::string& name() const noexcept override { return name_; }

  SourceStats stats() const noexcept override {
    SourceStats s = ctx_.stats;
    s.bytes = bytes_consumed_;
    return s;
  }

  void take_triggers(std::vector<TriggerEvent>& out) override {
    out.insert(out.end(), ctx_.triggers.begin(), ctx_.triggers.end());
    ctx_.triggers.clear();
  }

  Result<std::size_t> read(std::span<Event> out) override {
    if (done_ || out.empty()) return 0;
    std::size_t n = 0;
    try {
      n = drain_stage(out);
      while (n < out.size() && !finished_ && !ctx_.failure) {
        const std::size_t room = out.size() - n;
        // A word whose events might not fit goes through the stage, so decoders never check room
        // per event.
        const bool staged = room < Decoder::kMaxEventsPerUnit;
        Event* const first = staged ? stage_.data() : out.data() + n;
        Event* const last = staged ? stage_.data() + stage_.size() : out.data() + out.size();
        Event* cursor = first;
        const DecodeInput input{buffer_.data() + pos_, buffer_.data() + len_,
                                buffer_offset_ + pos_, eof_};
        const std::uint8_t* next = decoder_.decode(input, cursor, last, ctx_);
        const auto consumed = static_cast<std::size_t>(next - input.begin);
        const auto produced = static_cast<std::size_t>(cursor - first);
        pos_ += consumed;
        bytes_consumed_ += consumed;
        if (staged) {
          stage_pos_ = 0;
          stage_len_ = produced;
          n += drain_stage(out.subspan(n));
        } else {
          n += produced;
        }
        if (ctx_.failure) break;
        if (consumed == 0 && produced == 0) {
          if (eof_) {
            finished_ = true;
            decoder_.finish(buffer_offset_ + pos_, len_ - pos_, ctx_);
          } else {
            refill();
          }
        }
      }
    } catch (const std::exception& e) {
      // Allocation, or a stream with exceptions() enabled: report it instead of letting it escape.
      ctx_.failure = DecodeFailure{ErrorCode::io, std::string("cannot decode: ") + e.what() +
                                                      " at byte " +
                                                      std::to_string(buffer_offset_ + pos_)};
    }
    // Deliver what was decoded before a failure; the failure comes with the next call.
    ctx_.stats.events += n;
    if (n > 0) return n;
    done_ = true;
    if (ctx_.failure) return fail(ctx_.failure->code, name_ + ": " + ctx_.failure->what);
    return 0;
  }

 private:
  std::size_t drain_stage(std::span<Event> out) noexcept {
    const std::size_t k = std::min(out.size(), stage_len_ - stage_pos_);
    std::copy_n(stage_.data() + stage_pos_, k, out.data());
    stage_pos_ += k;
    return k;
  }

  // Keeps the incomplete tail, then appends up to chunk_bytes from the stream.
  void refill() {
    const std::size_t tail = len_ - pos_;
    if (tail > Decoder::kMaxCarry) {
      // The decoder refused a unit longer than it can carry (only CSV lines can be).
      ctx_.failure = DecodeFailure{ErrorCode::format, "unit longer than " +
                                                          std::to_string(Decoder::kMaxCarry) +
                                                          " bytes at byte " +
                                                          std::to_string(buffer_offset_ + pos_)};
      return;
    }
    std::memmove(buffer_.data(), buffer_.data() + pos_, tail);
    buffer_offset_ += pos_;
    pos_ = 0;
    len_ = tail;
    in_->read(reinterpret_cast<char*>(buffer_.data() + len_),
              static_cast<std::streamsize>(chunk_bytes_));
    const auto got = in_->gcount();
    if (in_->bad()) {
      ctx_.failure = DecodeFailure{ErrorCode::io, "read failed at byte " +
                                                      std::to_string(buffer_offset_ + len_)};
      return;
    }
    len_ += static_cast<std::size_t>(got);
    if (static_cast<std::size_t>(got) < chunk_bytes_) eof_ = true;
  }

  std::unique_ptr<std::istream> in_;
  std::string name_;
  Geometry geometry_;
  Encoding encoding_;
  Decoder decoder_;
  DecodeContext ctx_;
  std::size_t chunk_bytes_;
  std::vector<std::uint8_t> buffer_;
  std::size_t pos_ = 0;               // next byte to decode in buffer_
  std::size_t len_ = 0;               // valid bytes in buffer_
  std::uint64_t buffer_offset_ = 0;   // absolute offset of buffer_[0]
  std::uint64_t bytes_consumed_ = 0;  // data bytes decoded so far
  std::array<Event, 64> stage_{};     // events of a word that did not fit the caller's span
  std::size_t stage_pos_ = 0;
  std::size_t stage_len_ = 0;
  bool eof_ = false;        // the stream has no more bytes
  bool finished_ = false;   // decoder_.finish() has run
  bool done_ = false;       // read() has returned 0 or an error
};

/// Stream factories, one per decoder; each validates nothing the caller already did.
std::unique_ptr<EventSource> make_evt3_source(std::unique_ptr<std::istream> in, std::string name,
                                              Geometry geometry, std::uint64_t data_offset,
                                              std::size_t chunk_bytes);
/// EVT 2.0.
std::unique_ptr<EventSource> make_evt2_source(std::unique_ptr<std::istream> in, std::string name,
                                              Geometry geometry, std::uint64_t data_offset,
                                              std::size_t chunk_bytes);
/// EVT 2.1, normal or legacy (swapped 32-bit halves) layout.
std::unique_ptr<EventSource> make_evt21_source(std::unique_ptr<std::istream> in, std::string name,
                                               Geometry geometry, bool legacy,
                                               std::uint64_t data_offset, std::size_t chunk_bytes);
/// DAT records of `event_type` (0 or 12: CD, 14: triggers), 8 bytes each.
std::unique_ptr<EventSource> make_dat_source(std::unique_ptr<std::istream> in, std::string name,
                                             Geometry geometry, int event_type,
                                             std::uint64_t data_offset, std::size_t chunk_bytes);
/// CSV/text `t,x,y,p` lines.
std::unique_ptr<EventSource> make_csv_source(std::unique_ptr<std::istream> in, std::string name,
                                             Geometry geometry, std::size_t chunk_bytes);

/// One `% key value` line of a header.
struct HeaderLine {
  std::string key;             ///< text between "% " and the first space
  std::string value;           ///< the rest, trimmed
  std::uint64_t offset = 0;    ///< byte offset of the line's '%'
};

/// Reads `% ` lines up to `% end` or the first line that does not start with "% "; leaves the
/// stream at the first byte after the header. Fails on an over-long header.
Result<std::vector<HeaderLine>> read_header_lines(std::istream& in, const std::string& name,
                                                  std::uint64_t& data_offset);

}  // namespace evtr::events_detail
