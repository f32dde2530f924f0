// The `% key value` header of RAW and DAT files, and what a RAW header says about its data.

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <istream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chunked_source.hpp"
#include "evtr/events/file_reader.hpp"

namespace evtr {
namespace events_detail {

namespace {

// Real headers are a few hundred bytes; the cap bounds memory on garbage that happens to look
// like endless `% ` lines.
constexpr std::uint64_t kMaxHeaderBytes = std::uint64_t{1} << 20;

}  // namespace

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string hex(std::uint64_t v) {
  char buf[24] = "0x";
  auto [end, ec] = std::to_chars(buf + 2, buf + sizeof buf, v, 16);
  (void)ec;
  std::string s(buf, end);
  std::transform(s.begin() + 2, s.end(), s.begin() + 2,
                 [](char c) { return static_cast<char>(std::toupper(static_cast<unsigned char>(c))); });
  return s;
}

Result<std::vector<HeaderLine>> read_header_lines(std::istream& in, const std::string& name,
                                                  std::uint64_t& data_offset) {
  using traits = std::istream::traits_type;
  std::vector<HeaderLine> lines;
  std::streambuf* sb = in.rdbuf();
  std::uint64_t offset = 0;
  data_offset = 0;
  if (sb == nullptr) return lines;
  std::string line;
  while (true) {
    if (traits::eq_int_type(sb->sgetc(), traits::eof()) || sb->sgetc() != '%') break;
    sb->sbumpc();
    if (sb->sgetc() != ' ') {
      // `%` not followed by a space is data, not header: put the `%` back.
      if (traits::eq_int_type(sb->sungetc(), traits::eof()))
        return fail(ErrorCode::io, name + ": cannot rewind the stream at byte " + std::to_string(offset));
      break;
    }
    sb->sbumpc();
    const std::uint64_t line_offset = offset;
    offset += 2;
    line.clear();
    bool newline = false;
    for (auto c = sb->sbumpc(); !traits::eq_int_type(c, traits::eof()); c = sb->sbumpc()) {
      ++offset;
      if (c == '\n') {
        newline = true;
        break;
      }
      line.push_back(traits::to_char_type(c));
      if (offset > kMaxHeaderBytes)
        return fail(ErrorCode::format, name + ": header longer than " +
                                           std::to_string(kMaxHeaderBytes) + " bytes at byte " +
                                           std::to_string(line_offset));
    }
    if (offset > kMaxHeaderBytes)
      return fail(ErrorCode::format, name + ": header longer than " +
                                         std::to_string(kMaxHeaderBytes) + " bytes at byte " +
                                         std::to_string(line_offset));
    const std::string_view text = trim(line);
    const auto space = text.find_first_of(" \t");
    HeaderLine h;
    h.key = std::string(text.substr(0, space));
    h.value = space == std::string_view::npos ? std::string() : std::string(trim(text.substr(space)));
    h.offset = line_offset;
    if (h.key == "end" && h.value.empty()) break;
    if (!h.key.empty()) lines.push_back(std::move(h));
    if (!newline) break;
  }
  data_offset = offset;
  return lines;
}

}  // namespace events_detail

namespace {

using events_detail::HeaderLine;
using events_detail::trim;

std::string at_byte(std::uint64_t offset) { return " at byte " + std::to_string(offset); }

// A whole-string non-negative decimal (surrounding spaces allowed); nullopt otherwise.
std::optional<long long> parse_int(std::string_view s) noexcept {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  if (s.empty()) return std::nullopt;
  long long v = 0;
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    s.remove_prefix(2);
    base = 16;
  }
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::string lower(std::string_view s) {
  std::string r(s);
  std::transform(r.begin(), r.end(), r.begin(),
                 [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); });
  return r;
}

// EVT words carry x and y in 11 bits.
constexpr long long kMaxEvtDimension = 2048;

Result<Geometry> checked_geometry(long long w, long long h, const std::string& name,
                                  const std::string& where, std::uint64_t offset) {
  if (w <= 0 || h <= 0 || w > kMaxEvtDimension || h > kMaxEvtDimension)
    return fail(ErrorCode::format, name + ": impossible geometry " + std::to_string(w) + "x" +
                                       std::to_string(h) + " in " + where +
                                       " (EVT needs 1 .. 2048)" + at_byte(offset));
  return Geometry{static_cast<int>(w), static_cast<int>(h)};
}

struct Inferred {
  std::optional<Encoding> encoding;
  std::optional<Geometry> geometry;
};

Result<Inferred> from_format(const HeaderLine& line, const std::string& name) {
  Inferred r;
  std::string_view v = line.value;
  std::vector<std::string_view> parts;
  while (true) {
    const auto semi = v.find(';');
    parts.push_back(v.substr(0, semi));
    if (semi == std::string_view::npos) break;
    v.remove_prefix(semi + 1);
  }
  const std::string enc = lower(trim(parts[0]));
  std::string endianness = "little";
  std::optional<std::string_view> width_text, height_text;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const auto eq = parts[i].find('=');
    if (eq == std::string_view::npos) continue;
    const std::string key = lower(parts[i].substr(0, eq));
    const std::string_view val = parts[i].substr(eq + 1);
    if (key == "width") width_text = val;
    if (key == "height") height_text = val;
    if (key == "endianness") endianness = lower(val);
  }
  std::string e;
  for (char c : enc)
    if (c != ' ' && c != '.') e.push_back(c);
  if (e == "evt2" || e == "evt20") {
    r.encoding = Encoding::evt2;
  } else if (e == "evt21") {
    if (endianness == "legacy")
      r.encoding = Encoding::evt21_legacy;
    else if (endianness == "little")
      r.encoding = Encoding::evt21;
    else
      return fail(ErrorCode::unsupported, name + ": unknown EVT2.1 endianness '" + endianness +
                                              "' in `% format " + line.value + "`" +
                                              at_byte(line.offset));
  } else if (e == "evt3" || e == "evt30") {
    r.encoding = Encoding::evt3;
  } else {
    return fail(ErrorCode::unsupported, name + ": unknown encoding in `% format " + line.value +
                                            "`" + at_byte(line.offset));
  }
  if (width_text || height_text) {
    const auto w = width_text ? parse_int(*width_text) : std::nullopt;
    const auto h = height_text ? parse_int(*height_text) : std::nullopt;
    if (!w || !h)
      return fail(ErrorCode::format, name + ": bad width/height in `% format " + line.value + "`" +
                                         at_byte(line.offset));
    auto g = checked_geometry(*w, *h, name, "`% format`", line.offset);
    if (!g) return std::unexpected(g.error());
    r.geometry = *g;
  }
  return r;
}

Result<Geometry> from_geometry(const HeaderLine& line, const std::string& name) {
  const std::string_view v = line.value;
  const auto x = v.find_first_of("xX");
  const auto w = x == std::string_view::npos ? std::nullopt : parse_int(v.substr(0, x));
  const auto h = x == std::string_view::npos ? std::nullopt : parse_int(v.substr(x + 1));
  if (!w || !h)
    return fail(ErrorCode::format, name + ": bad `% geometry " + line.value +
                                       "` (expected WIDTHxHEIGHT)" + at_byte(line.offset));
  return checked_geometry(*w, *h, name, "`% geometry`", line.offset);
}

Result<Encoding> from_evt(const HeaderLine& line, const std::string& name) {
  const std::string v = lower(line.value);
  if (v == "2.0" || v == "2") return Encoding::evt2;
  if (v == "2.1") return Encoding::evt21;
  if (v == "3.0" || v == "3") return Encoding::evt3;
  return fail(ErrorCode::unsupported,
              name + ": unknown encoding `% evt " + line.value + "`" + at_byte(line.offset));
}

// OpenEB's table of the cameras whose headers carry no format: Gen3 and the IMX636 family.
std::optional<Inferred> from_system_id(long long id) {
  if (id == 21) return Inferred{Encoding::evt2, Geometry{640, 480}};
  if (id == 0x30 || id == 0x31 || id == 0x32) return Inferred{Encoding::evt3, kImx636Geometry};
  return std::nullopt;
}

const HeaderLine* find_line(const std::vector<HeaderLine>& lines, std::string_view key) {
  for (const auto& l : lines)
    if (l.key == key) return &l;
  return nullptr;
}

}  // namespace

const std::string* RawHeader::find(const std::string& key) const noexcept {
  for (const auto& [k, v] : fields)
    if (k == key) return &v;
  return nullptr;
}

Result<RawHeader> parse_raw_header(std::istream& in, const std::string& name) {
  std::uint64_t data_offset = 0;
  auto lines = events_detail::read_header_lines(in, name, data_offset);
  if (!lines) return std::unexpected(lines.error());
  RawHeader header;
  header.data_offset = static_cast<std::size_t>(data_offset);
  for (const auto& l : *lines) header.fields.emplace_back(l.key, l.value);

  std::optional<Encoding> encoding;
  std::optional<Geometry> geometry;
  // Priority follows OpenEB: `format` first, then the legacy `evt` / `geometry`, then system_ID.
  if (const auto* f = find_line(*lines, "format")) {
    auto r = from_format(*f, name);
    if (!r) return std::unexpected(r.error());
    encoding = r->encoding;
    geometry = r->geometry;
  }
  if (!encoding) {
    if (const auto* e = find_line(*lines, "evt")) {
      auto r = from_evt(*e, name);
      if (!r) return std::unexpected(r.error());
      encoding = *r;
    }
  }
  if (!geometry) {
    if (const auto* g = find_line(*lines, "geometry")) {
      auto r = from_geometry(*g, name);
      if (!r) return std::unexpected(r.error());
      geometry = *r;
    }
  }
  if (!encoding || !geometry) {
    if (const auto* s = find_line(*lines, "system_ID")) {
      const auto id = parse_int(s->value);
      if (!id)
        return fail(ErrorCode::format,
                    name + ": bad `% system_ID " + s->value + "`" + at_byte(s->offset));
      const auto known = from_system_id(*id);
      if (!known)
        return fail(ErrorCode::unsupported,
                    name + ": unknown system_ID " + s->value +
                        " and no `format`/`evt`/`geometry` to say what the data is" +
                        at_byte(s->offset));
      if (!encoding) encoding = known->encoding;
      if (!geometry) geometry = known->geometry;
    }
  }
  if (lines->empty())
    return fail(ErrorCode::format, name + ": no RAW header (`% key value` lines)" + at_byte(0));
  if (!encoding)
    return fail(ErrorCode::unsupported,
                name + ": header names no encoding (no `format`, `evt` or known `system_ID`)" +
                    at_byte(data_offset));
  if (!geometry)
    return fail(ErrorCode::format,
                name + ": header names no geometry (no `format` size, `geometry` or known `system_ID`)" +
                    at_byte(data_offset));
  header.encoding = *encoding;
  header.geometry = *geometry;
  return header;
}

}  // namespace evtr
