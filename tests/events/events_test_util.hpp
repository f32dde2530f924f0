#pragma once
// Test-side helpers for the events tests: independent word encoders for EVT 2.0 / 2.1 / 3.0 (written
// from the format reference, not from the decoder), and decode-everything helpers.

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "evtr/events/file_reader.hpp"

namespace evtr::test {

/// EVT 3.0 words.
namespace evt3 {
inline std::uint16_t addr_y(unsigned y) { return static_cast<std::uint16_t>(0x0000 | (y & 0x7FF)); }
inline std::uint16_t addr_x(unsigned x, unsigned p) {
  return static_cast<std::uint16_t>(0x2000 | ((p & 1) << 11) | (x & 0x7FF));
}
inline std::uint16_t vect_base_x(unsigned x, unsigned p) {
  return static_cast<std::uint16_t>(0x3000 | ((p & 1) << 11) | (x & 0x7FF));
}
inline std::uint16_t vect_12(unsigned mask) { return static_cast<std::uint16_t>(0x4000 | (mask & 0xFFF)); }
inline std::uint16_t vect_8(unsigned mask) { return static_cast<std::uint16_t>(0x5000 | (mask & 0xFF)); }
inline std::uint16_t time_low(unsigned t) { return static_cast<std::uint16_t>(0x6000 | (t & 0xFFF)); }
inline std::uint16_t continued_4(unsigned v) { return static_cast<std::uint16_t>(0x7000 | (v & 0xF)); }
inline std::uint16_t time_high(unsigned t) { return static_cast<std::uint16_t>(0x8000 | (t & 0xFFF)); }
inline std::uint16_t ext_trigger(unsigned id, unsigned v) {
  return static_cast<std::uint16_t>(0xA000 | ((id & 0xF) << 8) | (v & 1));
}
inline std::uint16_t imu() { return 0xD000; }
inline std::uint16_t others(unsigned subtype) { return static_cast<std::uint16_t>(0xE000 | (subtype & 0xFFF)); }
inline std::uint16_t continued_12(unsigned v) { return static_cast<std::uint16_t>(0xF000 | (v & 0xFFF)); }
inline constexpr std::uint16_t kPadding = 0x9999;
}  // namespace evt3

/// EVT 2.0 words.
namespace evt2 {
inline std::uint32_t cd(unsigned p, unsigned ts_low, unsigned x, unsigned y) {
  return ((p & 1u) << 28) | ((ts_low & 0x3Fu) << 22) | ((x & 0x7FFu) << 11) | (y & 0x7FFu);
}
inline std::uint32_t time_high(std::uint64_t t_us) {
  return (0x8u << 28) | static_cast<std::uint32_t>((t_us >> 6) & 0x0FFFFFFF);
}
inline std::uint32_t ext_trigger(unsigned ts_low, unsigned id, unsigned v) {
  return (0xAu << 28) | ((ts_low & 0x3Fu) << 22) | ((id & 0x1Fu) << 8) | (v & 1u);
}
inline std::uint32_t others() { return 0xEu << 28; }
inline std::uint32_t continued() { return 0xFu << 28; }
}  // namespace evt2

/// EVT 2.1 words as one logical uint64 (normal layout); `bytes21` serialises either layout.
namespace evt21 {
inline std::uint64_t cd(unsigned p, unsigned ts_low, unsigned x, unsigned y, std::uint32_t mask) {
  return (std::uint64_t{p & 1u} << 60) | (std::uint64_t{ts_low & 0x3Fu} << 54) |
         (std::uint64_t{x & 0x7FFu} << 43) | (std::uint64_t{y & 0x7FFu} << 32) | mask;
}
inline std::uint64_t time_high(std::uint64_t t_us) {
  return (std::uint64_t{0x8} << 60) | (((t_us >> 6) & 0x0FFFFFFF) << 32);
}
inline std::uint64_t ext_trigger(unsigned ts_low, unsigned id, unsigned v) {
  return (std::uint64_t{0xA} << 60) | (std::uint64_t{ts_low & 0x3Fu} << 54) |
         (std::uint64_t{id & 0x1Fu} << 40) | (std::uint64_t{v & 1u} << 32);
}
inline std::uint64_t others() { return std::uint64_t{0xE} << 60; }
}  // namespace evt21

/// Little-endian serialisation.
inline void put_le(std::string& s, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
/// EVT3 words to bytes.
inline std::string bytes16(const std::vector<std::uint16_t>& words) {
  std::string s;
  for (auto w : words) put_le(s, w, 2);
  return s;
}
/// EVT2 words to bytes.
inline std::string bytes32(const std::vector<std::uint32_t>& words) {
  std::string s;
  for (auto w : words) put_le(s, w, 4);
  return s;
}
/// EVT2.1 words to bytes; legacy puts the type/ts/x/y half first.
inline std::string bytes21(const std::vector<std::uint64_t>& words, bool legacy) {
  std::string s;
  for (auto w : words) {
    if (legacy) {
      put_le(s, w >> 32, 4);
      put_le(s, w & 0xFFFFFFFFu, 4);
    } else {
      put_le(s, w, 8);
    }
  }
  return s;
}

/// Everything a source yields until it ends.
struct Decoded {
  std::vector<Event> events;
  std::vector<TriggerEvent> triggers;
  SourceStats stats;
  std::optional<Error> error;
  Geometry geometry;
  Encoding encoding = Encoding::evt3;
};

/// Reads a source to its end in spans of `out_size`, checking the read() contract on the way.
inline Decoded drain(EventSource& src, std::size_t out_size = 4096) {
  Decoded d;
  d.geometry = src.geometry();
  d.encoding = src.encoding();
  std::vector<Event> buf(out_size);
  for (int guard = 0;; ++guard) {
    if (guard > 100'000'000) {
      ADD_FAILURE() << "source never ends";
      break;
    }
    auto r = src.read(buf);
    if (!r) {
      d.error = r.error();
      break;
    }
    EXPECT_LE(*r, buf.size());
    if (*r == 0) break;
    d.events.insert(d.events.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*r));
    src.take_triggers(d.triggers);
  }
  src.take_triggers(d.triggers);
  EXPECT_TRUE(src.at_end());
  auto again = src.read(buf);
  EXPECT_TRUE(again.has_value() && *again == 0) << "read() after the end must return 0";
  d.stats = src.stats();
  return d;
}

/// Opens bytes as a stream of `kind` and drains it; an open error comes back in `error`.
inline Decoded decode_bytes(const std::string& bytes, FileKind kind, std::size_t chunk_bytes = 1 << 20,
                            std::size_t out_size = 4096, const std::string& name = "test.raw",
                            Geometry csv_geometry = kImx636Geometry) {
  OpenOptions options;
  options.chunk_bytes = chunk_bytes;
  options.csv_geometry = csv_geometry;
  auto src = open_event_stream(std::make_unique<std::istringstream>(bytes), name, kind, options);
  if (!src) {
    Decoded d;
    d.error = src.error();
    return d;
  }
  return drain(**src, out_size);
}

/// A fresh, empty directory for one test's files.
inline std::filesystem::path temp_dir(const std::string& test) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("evtr_events_" + test + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace evtr::test
