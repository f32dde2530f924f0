#pragma once
/// The streaming event source interface shared by files, the simulator and live cameras.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/events/event.hpp"

namespace evtr {

/// Encodings evtr reads; the writers cover evt3, dat and csv.
enum class Encoding { evt2, evt21, evt21_legacy, evt3, dat, csv };

/// The name used in `evtr info` and headers: "EVT2.0", "EVT2.1", "EVT2.1-legacy", "EVT3.0", "DAT", "CSV".
std::string_view to_string(Encoding e) noexcept;

/// Counters a source keeps while decoding.
struct SourceStats {
  std::uint64_t events = 0;            ///< CD events delivered so far
  std::uint64_t out_of_geometry = 0;   ///< CD events dropped because x >= width or y >= height
  std::uint64_t triggers = 0;          ///< external trigger events decoded so far
  std::uint64_t triggers_dropped = 0;  ///< triggers discarded because take_triggers() fell 2^20 behind
  std::uint64_t skipped_words = 0;     ///< words ignored by design (padding, OTHERS, IMU, before the first TIME_HIGH)
  std::uint64_t bytes = 0;             ///< bytes of event data consumed so far (after the header)
};

/// Why EventSource::read_for() returned.
enum class ReadStatus : std::uint8_t {
  data,     ///< events were delivered
  no_data,  ///< none yet: the timeout passed or the read was cancelled; the stream goes on
  end,      ///< the end of the stream: nothing more will come
};

/// What EventSource::read_for() delivered.
struct TimedRead {
  std::size_t events = 0;               ///< events written to the front of `out` (0 unless data)
  ReadStatus status = ReadStatus::end;  ///< why it returned
};

/// A stream of CD events read in chunks into a caller's buffer, in bounded memory.
/// Single-threaded: the thread that reads owns the source (a source fed by a device's own
/// thread says which of its members that thread calls).
class EventSource {
 public:
  virtual ~EventSource() = default;

  /// Sensor geometry of the stream.
  virtual Geometry geometry() const noexcept = 0;

  /// Encoding of the underlying data.
  virtual Encoding encoding() const noexcept = 0;

  /// Fills `out` from the front with up to out.size() events and returns how many; 0 only at end
  /// of stream (or for an empty `out`, which changes nothing). Events decoded before a problem
  /// are delivered first; the Error (naming the source, the problem and the byte offset) comes
  /// with the next call and ends the stream.
  virtual Result<std::size_t> read(std::span<Event> out) = 0;

  /// read() that waits at most `timeout` for data and gives up early once `*cancel` is true
  /// (`cancel` may be null; the source looks at it, it wakes nobody). A source with its data at
  /// hand (a file, the stepped simulator) returns at once, with data or the end, whatever the
  /// timeout; this default does that through read(). A source that waits for a device (a live
  /// camera) returns ReadStatus::no_data, with no events, when the timeout passes or the read is
  /// cancelled first: that is not the end of the stream. An empty `out` returns no_data (or end,
  /// after the end) and changes nothing. Errors as read().
  virtual Result<TimedRead> read_for(std::span<Event> out, std::chrono::microseconds timeout, const std::atomic<bool>* cancel);

  /// True once read() has returned 0 or an error.
  virtual bool at_end() const noexcept = 0;

  /// Decoding counters so far.
  virtual SourceStats stats() const noexcept = 0;

  /// Moves the trigger events decoded since the last call to the end of `out`.
  virtual void take_triggers(std::vector<TriggerEvent>& out) = 0;

  /// A name for messages: the file path, "simulator", a camera serial.
  virtual const std::string& name() const noexcept = 0;
};

}  // namespace evtr
