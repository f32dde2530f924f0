#include "evtr/hw/scout/candump.hpp"

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <vector>

#include <fmt/format.h>

namespace evtr::scout {

namespace {

// SocketCAN's error-frame flag, as candump prints it in the 8-digit identifier.
constexpr std::uint32_t kErrorFrameFlag = 0x20000000;
// More integer digits than any timestamp in microseconds fits in int64 (up to year 33658).
constexpr std::size_t kMaxSecondDigits = 12;
constexpr std::size_t kMicroDigits = 6;

bool all_of(std::string_view s, int (*pred)(int)) {
  for (char c : s)
    if (pred(static_cast<unsigned char>(c)) == 0) return false;
  return true;
}

// Parses a non-empty run of digits of the given base into `out`; false if anything else is there.
template <class T>
bool parse_number(std::string_view s, int base, T& out) {
  if (s.empty() || !all_of(s, base == 16 ? ::isxdigit : ::isdigit)) return false;
  return std::from_chars(s.data(), s.data() + s.size(), out, base).ec == std::errc{};
}

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::vector<std::string_view> split_blanks(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_blank(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_blank(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

Result<TimeUs> parse_timestamp(std::string_view tok) {
  const auto bad = [&] {
    return fail(ErrorCode::format, fmt::format("expected a timestamp '(seconds.microseconds)', got '{}'", tok));
  };
  if (tok.size() < 4 || tok.front() != '(' || tok.back() != ')') return bad();
  const std::string_view inner = tok.substr(1, tok.size() - 2);
  const auto dot = inner.find('.');
  if (dot == std::string_view::npos) return bad();
  const std::string_view secs = inner.substr(0, dot), frac = inner.substr(dot + 1);
  std::int64_t s = 0, f = 0;
  if (secs.size() > kMaxSecondDigits || frac.size() > kMicroDigits || !parse_number(secs, 10, s) ||
      !parse_number(frac, 10, f))
    return bad();
  for (std::size_t i = frac.size(); i < kMicroDigits; ++i) f *= 10;
  return s * kUsPerSecond + f;
}

Result<CanEvent> parse_frame(std::string_view tok) {
  const auto hash = tok.find('#');
  if (hash == std::string_view::npos)
    return fail(ErrorCode::format, fmt::format("expected a frame 'ID#DATA', got '{}'", tok));
  const std::string_view id_hex = tok.substr(0, hash), data_hex = tok.substr(hash + 1);
  std::uint32_t id = 0;
  if ((id_hex.size() != 3 && id_hex.size() != 8) || !parse_number(id_hex, 16, id))
    return fail(ErrorCode::format, fmt::format("identifier '{}' is not 3 or 8 hex digits", id_hex));
  if (data_hex.starts_with('#')) return fail(ErrorCode::unsupported, "CAN FD frames are not supported");
  if (data_hex.starts_with('R') || data_hex.starts_with('r'))
    return fail(ErrorCode::unsupported, "remote-request frames are not supported");
  if (data_hex.size() % 2 != 0 || data_hex.size() > 2 * kCanMaxDlc || (!data_hex.empty() && !all_of(data_hex, ::isxdigit)))
    return fail(ErrorCode::format, fmt::format("data '{}' is not 0-8 bytes of hex", data_hex));

  std::array<std::uint8_t, kCanMaxDlc> data{};
  const std::size_t n = data_hex.size() / 2;
  for (std::size_t i = 0; i < n; ++i) parse_number(data_hex.substr(2 * i, 2), 16, data[i]);

  const bool extended = id_hex.size() == 8;
  if (extended && (id & kErrorFrameFlag) != 0) return BusError{id & kCanMaxExtendedId, data};
  if (id > (extended ? kCanMaxExtendedId : kCanMaxStandardId))
    return fail(ErrorCode::format, fmt::format("identifier 0x{} is out of range", id_hex));
  return CanFrame{id, static_cast<std::uint8_t>(n), data, extended};
}

}  // namespace

Result<CandumpRecord> parse_candump_line(std::string_view line) {
  const auto tokens = split_blanks(line);
  if (tokens.size() < 3 || tokens.size() > 4)
    return fail(ErrorCode::format, "expected '(seconds.microseconds) INTERFACE ID#DATA'");
  if (tokens.size() == 4 && tokens[3] != "T" && tokens[3] != "R")
    return fail(ErrorCode::format, fmt::format("unexpected '{}' after the frame", tokens[3]));
  auto t_us = parse_timestamp(tokens[0]);
  if (!t_us) return std::unexpected(t_us.error());
  auto event = parse_frame(tokens[2]);
  if (!event) return std::unexpected(event.error());
  return CandumpRecord{*t_us, std::string(tokens[1]), *event};
}

Result<CandumpReader> CandumpReader::open(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) {
    const int err = errno;
    return fail(err == ENOENT ? ErrorCode::not_found : ErrorCode::io,
                fmt::format("{}: cannot open: {}", path.string(), std::strerror(err)));
  }
  return CandumpReader(std::move(in), path.string());
}

std::optional<CandumpLine> CandumpReader::next() {
  std::string line;
  while (!done_) {
    if (!std::getline(in_, line)) {
      done_ = true;
      if (in_.bad())
        return CandumpLine{line_no_ + 1, fail(ErrorCode::io, fmt::format("{}:{}: read failed", path_, line_no_ + 1))};
      break;
    }
    ++line_no_;
    if (split_blanks(line).empty()) continue;
    auto record = parse_candump_line(line);
    if (!record) record = fail(record.error().code, fmt::format("{}:{}: {}", path_, line_no_, record.error().message));
    return CandumpLine{line_no_, std::move(record)};
  }
  return std::nullopt;
}

}  // namespace evtr::scout
