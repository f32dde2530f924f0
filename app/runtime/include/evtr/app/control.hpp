#pragma once
/// Control arbitration (docs/runtime.md, "Who drives"): one client drives at a time, whether it
/// is a browser tab, a script or the desktop GUI. A client takes control when nobody holds it,
/// when the holder released it, or when the holder has been silent for 2 s; with force it takes
/// it anyway, and the former holder is told. Commands that can move the robot (needs_control,
/// runtime_commands.hpp)
/// from any other client are refused; estop, pause, abort and teach_stop are accepted from every
/// client. The runtime owns one arbiter (Runtime::control()) and checks it in Runtime::post_as().

#include <cstddef>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "evtr/hw/clock.hpp"
#include "evtr/app/runtime_commands.hpp"
#include "evtr/common/result.hpp"

namespace evtr::app {

/// The arbiter's settings.
struct ControlOptions {
  TimeUs silence_us = 2'000'000;  ///< a holder not heard from for this long may be replaced without force
  std::size_t max_notices = 64;   ///< notices kept for clients that have not fetched them (oldest dropped)
};

/// Who holds control.
struct ControlHolder {
  std::string client;  ///< its client id
  TimeUs since_us = 0; ///< when it took control
  TimeUs heard_us = 0; ///< when it was last heard from
  bool silent = false; ///< not heard from for ControlOptions::silence_us: another client may take control
};

/// What take() did.
struct ControlGrant {
  std::string previous;  ///< the client that held control before ("" when nobody, or the caller itself)
  bool forced = false;   ///< it was taken from a holder that was not silent
};

/// A client id: 1 to 64 letters, digits, '_' and '-' (the page sends one per tab in its
/// X-Evtr-Client header; the desktop GUI is "desktop").
Result<void> check_client_id(std::string_view id);

/// The arbiter. Pure (no I/O, time from the injected clock). Thread-safe: the server's request
/// threads and the GUI's thread call it concurrently; the mutex guards the holder and the notices.
class ControlArbiter {
 public:
  /// An arbiter on `clock` (which must outlive it); nobody holds control.
  explicit ControlArbiter(const Clock& clock, ControlOptions options = {});

  /// take_control from `client`. Granted when nobody holds it, when `client` holds it already
  /// (renewal), when the holder is silent, or with `force`; the replaced holder gets a notice.
  /// Else ErrorCode::state naming the holder (409). ErrorCode::invalid_argument for a bad id.
  Result<ControlGrant> take(std::string_view client, bool force);

  /// release_control from `client`: nobody holds control afterwards. ErrorCode::state when
  /// `client` does not hold it.
  Result<void> release(std::string_view client);

  /// Every request from `client` (with any method) counts as hearing from it: the holder is not
  /// silent while its requests keep coming.
  void heard(std::string_view client);

  /// May `client` send `command` now? Commands that do not need control always may; the others
  /// only from the holder (ErrorCode::state, 409, naming who holds control). Counts as heard().
  Result<void> authorise(std::string_view client, const RuntimeCommand& command);

  /// The holder now, or nullopt when nobody holds control.
  std::optional<ControlHolder> holder() const;

  /// True when `client` holds control now.
  bool holds(std::string_view client) const;

  /// The oldest notice for `client` ("control taken by B (forced)"), removed; nullopt when none.
  std::optional<std::string> take_notice(std::string_view client);

 private:
  bool silent_locked(TimeUs now) const;
  void notify_locked(std::string client, std::string message);

  const Clock& clock_;
  ControlOptions options_;
  mutable std::mutex mutex_;
  std::optional<ControlHolder> holder_;                       // guarded by mutex_
  std::vector<std::pair<std::string, std::string>> notices_;  // guarded by mutex_: (client, message), oldest first
};

}  // namespace evtr::app
