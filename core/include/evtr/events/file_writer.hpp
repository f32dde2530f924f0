#pragma once
/// Writing recordings: EVT 3.0 RAW (with a full header and `% end`), DAT, and CSV (`t,x,y,p`).

#include <filesystem>
#include <memory>
#include <span>

#include "evtr/common/result.hpp"
#include "evtr/events/event_source.hpp"

namespace evtr {

/// Options for writing a recording.
struct WriterOptions {
  /// Write to `<path>.partial` and rename over `path` on close(), so a failed or interrupted
  /// write never leaves a half file under the final name. Off for live recordings that must
  /// keep whatever was written before a crash.
  bool atomic = true;
  bool csv_header = true;  ///< CSV: start with the line `t,x,y,p`
};

/// A sink for CD events in time order. Single-threaded: owned by the thread that writes.
class EventWriter {
 public:
  virtual ~EventWriter() = default;

  /// Appends events; they must not go back in time (an Error names the offending event).
  virtual Result<void> write(std::span<const Event> events) = 0;

  /// Flushes, closes and (atomic mode) renames into place. Further writes are errors.
  virtual Result<void> close() = 0;

  /// Events written so far.
  virtual std::uint64_t events_written() const noexcept = 0;
};

/// The output encoding implied by an extension: .raw -> evt3, .dat -> dat, .csv/.txt -> csv.
Result<Encoding> encoding_from_extension(const std::filesystem::path& path);

/// Creates a writer for evt3, dat or csv; other encodings are an error.
Result<std::unique_ptr<EventWriter>> create_event_writer(const std::filesystem::path& path,
                                                         Encoding encoding, Geometry geometry,
                                                         const WriterOptions& options = {});

}  // namespace evtr
