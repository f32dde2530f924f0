// EventSource's default read_for(): a source with its data at hand reads at once.
#include "evtr/events/event_source.hpp"

namespace evtr {

Result<TimedRead> EventSource::read_for(std::span<Event> out, std::chrono::microseconds /*timeout*/,
                                        const std::atomic<bool>* /*cancel*/) {
  if (out.empty()) return TimedRead{0, at_end() ? ReadStatus::end : ReadStatus::no_data};
  auto n = read(out);
  if (!n) return std::unexpected(n.error());
  return TimedRead{*n, *n > 0 ? ReadStatus::data : ReadStatus::end};
}

}  // namespace evtr
