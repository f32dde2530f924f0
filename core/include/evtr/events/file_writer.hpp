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

  /// Flushes, closes and (atomic mode) renames into place. Further writes are errors; a second
  /// close() does nothing. Destroying a writer without close() discards the `.partial` file
  /// (atomic) or flushes what was written (non-atomic).
  virtual Result<void> close() = 0;

  /// Events written so far.
  virtual std::uint64_t events_written() const noexcept = 0;
};

/// The output encoding implied by an extension: .raw -> evt3, .dat -> dat, .csv/.txt -> csv.
Result<Encoding> encoding_from_extension(const std::filesystem::path& path);

/// Creates a writer for evt3, dat or csv; other encodings are an error.
///
/// Every writer rejects (with an Error naming the event's index, and without writing any of that
/// span) events outside `geometry`, polarity other than 0/1, and time going backwards. Per format:
/// - EVT 3.0 (geometry up to 2048x2048, 0 <= t <= 2^40 us): runs of one t, y and polarity with
///   rising x become VECT_BASE_X + VECT_12/VECT_12/VECT_8 triples (the 32-pixel pattern OpenEB
///   expects, only where base + 32 <= width), everything else EVT_ADDR_X. Gaps are bridged by
///   TIME_HIGH words at most 255 steps (about 1 s) apart, so the decoder's loop rule (and OpenEB's
///   validator) follows any gap, including > 16.7 s and > 2^32 us; lossless.
/// - DAT (geometry up to 16384x16384): records store t modulo 2^32 and the reader unwraps a drop
///   of more than 2^31 us as a wrap. So t must be >= 0, the first event's t below 2^32 us (71.6 min)
///   and consecutive events less than 2^31 us (35.8 min) apart; within that a round trip is
///   lossless, anything else is rejected.
/// - CSV: `t,x,y,p` lines, t as stored (negative allowed), p 0/1; lossless.
Result<std::unique_ptr<EventWriter>> create_event_writer(const std::filesystem::path& path,
                                                         Encoding encoding, Geometry geometry,
                                                         const WriterOptions& options = {});

}  // namespace evtr
