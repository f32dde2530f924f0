// libFuzzer target: RAW header + EVT 2.0 / 2.1 / 3.0 data through open_event_stream.

#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  evtr::fuzz::check(data, size, evtr::FileKind::raw);
  return 0;
}
