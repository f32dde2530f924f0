// Opening recordings: picks the decoder from the extension and the header.

#include "evtr/events/file_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <exception>
#include <fstream>
#include <string>
#include <system_error>

#include "chunked_source.hpp"

namespace evtr {

namespace {

namespace fs = std::filesystem;
using events_detail::HeaderLine;

// 256 MiB: far more than any useful chunk, small enough that a typo is not a 1 TB allocation.
constexpr std::size_t kMaxChunkBytes = std::size_t{256} << 20;

// DAT stores x and y in 14 bits.
constexpr int kMaxDatDimension = 1 << 14;

std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); });
  return ext;
}

std::optional<long long> parse_dimension(std::string_view s) noexcept {
  s = events_detail::trim(s);
  long long v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

Result<std::unique_ptr<EventSource>> open_dat(std::unique_ptr<std::istream> in, std::string name,
                                              const OpenOptions& options) {
  std::uint64_t data_offset = 0;
  auto lines = events_detail::read_header_lines(*in, name, data_offset);
  if (!lines) return std::unexpected(lines.error());
  const HeaderLine* width_line = nullptr;
  const HeaderLine* height_line = nullptr;
  for (const auto& l : *lines) {
    if (!width_line && (l.key == "Width" || l.key == "width")) width_line = &l;
    if (!height_line && (l.key == "Height" || l.key == "height")) height_line = &l;
  }
  Geometry geometry = options.csv_geometry;
  if (width_line || height_line) {
    if (!width_line || !height_line) {
      const HeaderLine* present = width_line ? width_line : height_line;
      return fail(ErrorCode::format, name + ": DAT header has `% " + present->key +
                                         "` but not the other dimension at byte " +
                                         std::to_string(present->offset));
    }
    const auto w = parse_dimension(width_line->value);
    const auto h = parse_dimension(height_line->value);
    const HeaderLine* bad = !w ? width_line : !h ? height_line : nullptr;
    if (bad != nullptr)
      return fail(ErrorCode::format, name + ": non-numeric `% " + bad->key + " " + bad->value +
                                         "` in DAT header at byte " + std::to_string(bad->offset));
    if (*w <= 0 || *h <= 0 || *w > kMaxDatDimension || *h > kMaxDatDimension)
      return fail(ErrorCode::format, name + ": impossible DAT geometry " + std::to_string(*w) +
                                         "x" + std::to_string(*h) + " (DAT needs 1 .. 16384) at byte " +
                                         std::to_string(width_line->offset));
    geometry = Geometry{static_cast<int>(*w), static_cast<int>(*h)};
  }
  char type_size[2] = {0, 0};
  in->read(type_size, 2);
  if (in->gcount() != 2)
    return fail(ErrorCode::truncated, name + ": DAT header is not followed by the event type and size bytes at byte " +
                                          std::to_string(data_offset + static_cast<std::uint64_t>(in->gcount())));
  const int type = static_cast<unsigned char>(type_size[0]);
  const int size = static_cast<unsigned char>(type_size[1]);
  if (type != 0 && type != 12 && type != 14)
    return fail(ErrorCode::unsupported, name + ": unsupported DAT event type " + std::to_string(type) +
                                            " (0, 12 = CD, 14 = trigger) at byte " + std::to_string(data_offset));
  if (size != 8)
    return fail(ErrorCode::unsupported, name + ": unsupported DAT event size " + std::to_string(size) +
                                            " (expected 8) at byte " + std::to_string(data_offset + 1));
  return events_detail::make_dat_source(std::move(in), std::move(name), geometry, type,
                                        data_offset + 2, options.chunk_bytes);
}

Result<std::unique_ptr<EventSource>> open_stream(std::unique_ptr<std::istream> in, std::string name,
                                                 FileKind kind, const OpenOptions& options) {
  if (!in) return fail(ErrorCode::invalid_argument, name + ": no stream to read");
  if (options.chunk_bytes == 0 || options.chunk_bytes > kMaxChunkBytes)
    return fail(ErrorCode::invalid_argument, name + ": chunk_bytes " + std::to_string(options.chunk_bytes) +
                                                 " is outside 1 .. " + std::to_string(kMaxChunkBytes));
  switch (kind) {
    case FileKind::raw: {
      auto header = parse_raw_header(*in, name);
      if (!header) return std::unexpected(header.error());
      const Geometry g = header->geometry;
      const std::uint64_t offset = header->data_offset;
      switch (header->encoding) {
        case Encoding::evt3:
          return events_detail::make_evt3_source(std::move(in), std::move(name), g, offset,
                                                 options.chunk_bytes);
        case Encoding::evt2:
          return events_detail::make_evt2_source(std::move(in), std::move(name), g, offset,
                                                 options.chunk_bytes);
        case Encoding::evt21:
        case Encoding::evt21_legacy:
          return events_detail::make_evt21_source(std::move(in), std::move(name), g,
                                                  header->encoding == Encoding::evt21_legacy,
                                                  offset, options.chunk_bytes);
        case Encoding::dat:
        case Encoding::csv:
          break;
      }
      return fail(ErrorCode::unsupported, name + ": RAW header names a non-RAW encoding");
    }
    case FileKind::dat:
      return open_dat(std::move(in), std::move(name), options);
    case FileKind::csv: {
      const Geometry g = options.csv_geometry;
      if (g.width <= 0 || g.height <= 0 || g.width > 65536 || g.height > 65536)
        return fail(ErrorCode::invalid_argument,
                    name + ": impossible CSV geometry " + std::to_string(g.width) + "x" +
                        std::to_string(g.height));
      return events_detail::make_csv_source(std::move(in), std::move(name), g, options.chunk_bytes);
    }
  }
  return fail(ErrorCode::invalid_argument, name + ": unknown file kind");
}

}  // namespace

FileKind file_kind_from_path(const std::filesystem::path& path) noexcept {
  try {
    const std::string ext = lower_extension(path);
    if (ext == ".dat") return FileKind::dat;
    if (ext == ".csv" || ext == ".txt") return FileKind::csv;
  } catch (...) {
    // An unrepresentable path has no extension we know: treat it as RAW.
  }
  return FileKind::raw;
}

Result<std::unique_ptr<EventSource>> open_event_stream(std::unique_ptr<std::istream> in,
                                                       std::string name, FileKind kind,
                                                       const OpenOptions& options) {
  try {
    return open_stream(std::move(in), std::move(name), kind, options);
  } catch (const std::exception& e) {
    // Streams with exceptions() enabled, or allocation; never let it escape.
    return fail(ErrorCode::io, "cannot open stream: " + std::string(e.what()));
  }
}

Result<std::unique_ptr<EventSource>> open_event_file(const std::filesystem::path& path,
                                                     const OpenOptions& options) {
  const std::string name = path.string();
  try {
    std::error_code ec;
    const auto status = fs::status(path, ec);
    if (!fs::exists(status)) return fail(ErrorCode::not_found, name + ": no such file");
    if (fs::is_directory(status)) return fail(ErrorCode::io, name + ": is a directory, not a recording");
    auto file = std::make_unique<std::ifstream>(path, std::ios::binary);
    if (!file->is_open())
      return fail(ErrorCode::io, name + ": cannot open: " + std::strerror(errno));
    return open_event_stream(std::move(file), name, file_kind_from_path(path), options);
  } catch (const std::exception& e) {
    return fail(ErrorCode::io, name + ": cannot open: " + e.what());
  }
}

}  // namespace evtr
