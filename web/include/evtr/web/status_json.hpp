#pragma once
/// The runtime's snapshot as JSON (docs/http-api.md, "Status"): what GET /api/status answers and
/// every event of GET /api/stream carries. Keys are the C++ member names; the schema table in the
/// doc lists every field and a test holds the two together.

#include <memory>
#include <mutex>
#include <string>

#include "evtr/app/snapshot.hpp"

namespace evtr::web {

/// The snapshot as one JSON object (compact, UTF-8; invalid UTF-8 in a string becomes U+FFFD).
/// Optional members (truth, match) are null when absent; non-finite numbers are null.
std::string status_json(const app::RuntimeSnapshot& snapshot);

/// The snapshot's `match` member alone (null before the first match): GET /api/live/curves.
std::string match_status_json(const app::RuntimeSnapshot& snapshot);

/// {"log": [...]}, the snapshot's recent warnings and errors: GET /api/log.
std::string log_status_json(const app::RuntimeSnapshot& snapshot);

/// Serialises each published snapshot once, however many requests and streams ask for it.
/// Thread-safe: any thread may call json_for(); the mutex guards the cached pair and is held
/// while a new snapshot is serialised, so no snapshot is serialised twice.
class StatusJsonCache {
 public:
  /// The JSON of `snapshot` (not null): the cached string when it is the snapshot serialised
  /// last, else serialised now and cached.
  std::shared_ptr<const std::string> json_for(const std::shared_ptr<const app::RuntimeSnapshot>& snapshot);

 private:
  std::mutex mutex_;
  std::shared_ptr<const app::RuntimeSnapshot> snapshot_;  // the one serialised last (kept so its address is not reused)
  std::shared_ptr<const std::string> json_;               // its JSON
};

}  // namespace evtr::web
