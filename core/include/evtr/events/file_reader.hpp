#pragma once
/// Opening recordings: Prophesee RAW (EVT 2.0, 2.1, 3.0), DAT, and CSV/text, decoded in chunks.

#include <cstddef>
#include <filesystem>
#include <istream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/events/event_source.hpp"

namespace evtr {

/// The container a stream is in; the RAW header then says which EVT encoding.
enum class FileKind { raw, dat, csv };

/// Options for opening a recording.
struct OpenOptions {
  std::size_t chunk_bytes = std::size_t{1} << 20;  ///< bytes read from the stream at a time (1 .. 256 MiB)
  Geometry csv_geometry = kImx636Geometry;  ///< assumed for CSV, and for DAT without `% Width`/`% Height`
};

/// The parsed `% key value` header of a RAW or DAT file.
struct RawHeader {
  std::vector<std::pair<std::string, std::string>> fields;  ///< keys and values in file order
  std::size_t data_offset = 0;  ///< byte offset of the first data byte
  Encoding encoding = Encoding::evt3;  ///< from `format`, `evt` or `system_ID`
  Geometry geometry{};                 ///< from `format`, `geometry` or `system_ID`

  /// The value of the first field named `key`, or nullptr.
  const std::string* find(const std::string& key) const noexcept;
};

/// The kind of file from its extension: .dat -> dat, .csv/.txt -> csv, anything else -> raw.
FileKind file_kind_from_path(const std::filesystem::path& path) noexcept;

/// Parses a RAW header (with or without `% end`) and infers encoding and geometry; `name` is used
/// in error messages. Leaves the stream positioned at the first data byte.
Result<RawHeader> parse_raw_header(std::istream& in, const std::string& name);

/// Opens a recording for streaming; the kind comes from the extension.
Result<std::unique_ptr<EventSource>> open_event_file(const std::filesystem::path& path,
                                                     const OpenOptions& options = {});

/// Opens an already-open stream of the given kind; `name` is used in error messages.
Result<std::unique_ptr<EventSource>> open_event_stream(std::unique_ptr<std::istream> in,
                                                       std::string name, FileKind kind,
                                                       const OpenOptions& options = {});

}  // namespace evtr
