// libFuzzer target: DAT header + records through open_event_stream.

#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  evtr::fuzz::check(data, size, evtr::FileKind::dat);
  return 0;
}
