// CSV/text events: `t,x,y,p` per line, t in microseconds, p 0/1 (-1 is accepted as 0, the
// convention of some tools). An optional first line `t,x,y,p`, blank lines, `#` comments and
// whitespace instead of (or around) commas are tolerated.

#include <charconv>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "chunked_source.hpp"

namespace evtr::events_detail {

namespace {

constexpr bool blank(char c) noexcept { return c == ' ' || c == '\t' || c == '\r'; }

class CsvDecoder {
 public:
  static constexpr std::size_t kMaxEventsPerUnit = 1;
  // Longest line (comments included) carried across a chunk boundary.
  static constexpr std::size_t kMaxCarry = std::size_t{1} << 16;

  explicit CsvDecoder(Geometry g)
      : width_(static_cast<std::int64_t>(g.width)), height_(static_cast<std::int64_t>(g.height)) {}

  const std::uint8_t* decode(const DecodeInput& in, Event*& out, Event* out_end,
                             DecodeContext& ctx) noexcept {
    const std::uint8_t* p = in.begin;
    while (p < in.end && out < out_end) {
      const auto* nl = static_cast<const std::uint8_t*>(
          std::memchr(p, '\n', static_cast<std::size_t>(in.end - p)));
      if (nl == nullptr && !in.eof) {
        if (static_cast<std::size_t>(in.end - p) >= kMaxCarry) {
          ++line_;
          fail_at(in, p, "line longer than " + std::to_string(kMaxCarry) + " bytes", ctx);
        }
        break;
      }
      const std::uint8_t* line_end = nl != nullptr ? nl : in.end;
      if (static_cast<std::size_t>(line_end - p) >= kMaxCarry) {
        // Same limit whether or not the whole line fits one buffer, so chunking never matters.
        ++line_;
        fail_at(in, p, "line longer than " + std::to_string(kMaxCarry) + " bytes", ctx);
        break;
      }
      ++line_;
      const std::string_view line(reinterpret_cast<const char*>(p),
                                  static_cast<std::size_t>(line_end - p));
      if (!parse_line(line, out, ctx)) {
        fail_at(in, p, "expected `t,x,y,p` (integers, p 0 or 1), got '" + excerpt(line) + "'", ctx);
        break;
      }
      if (ctx.failure) {
        // parse_line reported something more specific; add where.
        ctx.failure->what += " at byte " + offset_of(in, p);
        break;
      }
      p = nl != nullptr ? nl + 1 : in.end;
    }
    return p;
  }

  void finish(std::uint64_t, std::size_t, DecodeContext&) {}

 private:
  static std::string offset_of(const DecodeInput& in, const std::uint8_t* p) {
    return std::to_string(in.offset + static_cast<std::uint64_t>(p - in.begin));
  }

  void fail_at(const DecodeInput& in, const std::uint8_t* p, const std::string& what,
               DecodeContext& ctx) const noexcept {
    ctx.failure = DecodeFailure{ErrorCode::format, "line " + std::to_string(line_) + ": " + what +
                                                       " at byte " + offset_of(in, p)};
  }

  static std::string excerpt(std::string_view line) {
    std::string s;
    for (char c : line.substr(0, 40)) s.push_back(c >= 0x20 && c < 0x7F ? c : '?');
    if (line.size() > 40) s += "...";
    return s;
  }

  // `t,x,y,p` with any of the separators data lines may use.
  static bool is_header(std::string_view s) noexcept {
    constexpr std::string_view names = "txyp";
    std::size_t k = 0;
    while (!s.empty()) {
      while (!s.empty() && (blank(s.front()) || s.front() == ',')) s.remove_prefix(1);
      if (s.empty()) break;
      if (k == names.size() || s.front() != names[k]) return false;
      s.remove_prefix(1);
      ++k;
      if (!s.empty() && !blank(s.front()) && s.front() != ',') return false;
    }
    return k == names.size();
  }

  // Parses an integer, then eats the separator after it (blanks, at most one comma).
  static std::optional<std::int64_t> field(std::string_view& s, bool last) noexcept {
    std::int64_t v = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr == s.data()) return std::nullopt;
    s.remove_prefix(static_cast<std::size_t>(ptr - s.data()));
    bool separated = false;
    while (!s.empty() && blank(s.front())) {
      s.remove_prefix(1);
      separated = true;
    }
    if (!last && !s.empty() && s.front() == ',') {
      s.remove_prefix(1);
      separated = true;
      while (!s.empty() && blank(s.front())) s.remove_prefix(1);
    }
    if (!last && !separated) return std::nullopt;
    return v;
  }

  // False for a malformed line; sets ctx.failure (without the offset) for a well-formed but
  // impossible one.
  bool parse_line(std::string_view line, Event*& out, DecodeContext& ctx) noexcept {
    while (!line.empty() && blank(line.front())) line.remove_prefix(1);
    while (!line.empty() && blank(line.back())) line.remove_suffix(1);
    if (line.empty() || line.front() == '#') return true;
    if (!seen_data_) {
      seen_data_ = true;
      if (is_header(line)) return true;
    }
    std::string_view s = line;
    const auto t = field(s, false);
    const auto x = t ? field(s, false) : std::nullopt;
    const auto y = x ? field(s, false) : std::nullopt;
    const auto p = y ? field(s, true) : std::nullopt;
    if (!p || !s.empty()) return false;
    if (*p != 0 && *p != 1 && *p != -1) return false;
    if (*x < 0 || *y < 0) {
      ctx.failure = DecodeFailure{ErrorCode::format, "line " + std::to_string(line_) +
                                                         ": negative pixel coordinate"};
      return true;
    }
    if (*x >= width_ || *y >= height_) {
      ++ctx.stats.out_of_geometry;
      return true;
    }
    *out++ = Event{*t, static_cast<std::uint16_t>(*x), static_cast<std::uint16_t>(*y),
                   static_cast<std::uint8_t>(*p == 1 ? 1 : 0)};
    return true;
  }

  std::int64_t width_;
  std::int64_t height_;
  std::uint64_t line_ = 0;   // 1-based number of the current line
  bool seen_data_ = false;   // the optional header may only be the first non-comment line
};

}  // namespace

std::unique_ptr<EventSource> make_csv_source(std::unique_ptr<std::istream> in, std::string name,
                                             Geometry geometry, std::size_t chunk_bytes) {
  return std::make_unique<ChunkedSource<CsvDecoder>>(std::move(in), std::move(name), geometry,
                                                     Encoding::csv, 0, chunk_bytes,
                                                     CsvDecoder(geometry));
}

}  // namespace evtr::events_detail
