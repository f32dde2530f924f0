#pragma once
// Shared by the libFuzzer targets: decode one input completely, twice (one chunk for the whole
// input, then a tiny chunk with a tiny output span), and check the invariants every source must keep.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "evtr/events/file_reader.hpp"

namespace evtr::fuzz {

/// Stops the fuzzer with a message: an invariant does not hold.
[[noreturn]] inline void violated(const char* what, const std::string& detail = {}) {
  std::fprintf(stderr, "invariant violated: %s %s\n", what, detail.c_str());
  std::abort();
}

/// Everything one decode produced.
struct Run {
  std::optional<std::string> open_error;
  std::optional<std::string> read_error;
  std::vector<Event> events;
  std::vector<TriggerEvent> triggers;
  SourceStats stats;
};

/// Opens `input` as `kind` and reads it to the end, checking the per-call contract.
inline Run decode(const std::string& input, FileKind kind, std::size_t chunk, std::size_t span) {
  Run run;
  OpenOptions options;
  options.chunk_bytes = chunk;
  auto opened = open_event_stream(std::make_unique<std::istringstream>(input), "fuzz", kind, options);
  if (!opened) {
    if (opened.error().message.rfind("fuzz: ", 0) != 0) violated("open error without the name", opened.error().message);
    run.open_error = opened.error().message;
    return run;
  }
  EventSource& src = **opened;
  const Geometry g = src.geometry();
  if (g.width <= 0 || g.height <= 0) violated("non-positive geometry");
  std::vector<Event> buf(span);
  // Each read consumes at least one byte or ends the stream; this bounds the loop.
  for (std::size_t calls = 0;; ++calls) {
    if (calls > 4 * input.size() + 16) violated("read() never ends");
    auto r = src.read(buf);
    if (!r) {
      if (!src.at_end()) violated("error without at_end()");
      const std::string& m = r.error().message;
      if (m.rfind("fuzz: ", 0) != 0 || m.find(" at byte ") == std::string::npos) violated("error message without name or offset", m);
      run.read_error = m;
      break;
    }
    if (*r > buf.size()) violated("read() overfilled the span");
    if (*r == 0) {
      if (!src.at_end()) violated("0 events without at_end()");
      break;
    }
    for (std::size_t i = 0; i < *r; ++i) {
      const Event& e = buf[i];
      if (e.x >= g.width || e.y >= g.height) violated("event outside the geometry");
      if (e.polarity > 1) violated("polarity not 0/1");
      run.events.push_back(e);
    }
    src.take_triggers(run.triggers);
  }
  src.take_triggers(run.triggers);
  auto again = src.read(buf);
  if (!again || *again != 0) violated("read() after the end did not return 0");
  run.stats = src.stats();
  if (run.stats.events != run.events.size()) violated("stats.events disagrees with the events read");
  if (run.stats.bytes > input.size()) violated("more bytes consumed than given");
  if (run.stats.triggers != run.triggers.size() + run.stats.triggers_dropped) violated("trigger count");
  return run;
}

/// Decodes with one whole-input chunk and with a tiny chunk; both must agree exactly.
inline void check(const std::uint8_t* data, std::size_t size, FileKind kind) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  // One chunk larger than the input is what a 1 MiB chunk is for these inputs, without zeroing a
  // megabyte per execution.
  const Run big = decode(input, kind, size + 1, 1024);
  const std::size_t chunk = 1 + size % 7;
  const Run small = decode(input, kind, chunk, 1 + size % 13);
  if (big.open_error != small.open_error) violated("open differs with the chunk size");
  if (big.read_error != small.read_error)
    violated("error differs with the chunk size", big.read_error.value_or("none") + " | " + small.read_error.value_or("none"));
  if (big.events != small.events) violated("events differ with the chunk size");
  if (big.triggers != small.triggers) violated("triggers differ with the chunk size");
  if (big.stats.out_of_geometry != small.stats.out_of_geometry || big.stats.skipped_words != small.stats.skipped_words)
    violated("counters differ with the chunk size");
}

}  // namespace evtr::fuzz
