#pragma once
/// Reading can-utils logs (`candump -l`): `(1700000000.123456) can0 221#01F4FF3800000000`.

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"
#include "evtr/hw/scout/can_frame.hpp"

namespace evtr::scout {

/// One frame (or error frame) of a candump log.
struct CandumpRecord {
  TimeUs t_us = 0;        ///< the log's timestamp (seconds.microseconds) in microseconds
  std::string interface;  ///< the interface it was seen on, e.g. "can0"
  CanEvent event;         ///< the data frame, or the bus error of an error frame
};

/// Parses one log line. Accepts 3-digit (standard) and 8-digit (extended or error-frame)
/// identifiers, 0-8 data bytes, and candump -x's trailing direction (T or R). Refuses, as
/// `unsupported`, remote-request and CAN FD frames; anything else malformed is `format`.
Result<CandumpRecord> parse_candump_line(std::string_view line);

/// A non-blank line of a log and what it parsed to.
struct CandumpLine {
  std::size_t line_no = 0;       ///< 1-based line number
  Result<CandumpRecord> record;  ///< the record, or an error whose message starts "PATH:N: "
};

/// Reads a candump log line by line; one bad line does not stop the rest.
class CandumpReader {
 public:
  /// Opens a log (not_found / io errors name the path).
  static Result<CandumpReader> open(const std::filesystem::path& path);

  /// The next non-blank line, or nullopt at the end of the file (or after a read error, which
  /// is returned once as a line).
  std::optional<CandumpLine> next();

 private:
  CandumpReader(std::ifstream in, std::string path) : in_(std::move(in)), path_(std::move(path)) {}

  std::ifstream in_;
  std::string path_;
  std::size_t line_no_ = 0;
  bool done_ = false;
};

}  // namespace evtr::scout
