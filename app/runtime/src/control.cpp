#include "evtr/app/control.hpp"

#include <fmt/format.h>

namespace evtr::app {

namespace {
double seconds(TimeUs us) { return static_cast<double>(us) * 1e-6; }

std::string clip(std::string_view s) { return std::string(s.substr(0, 64)) + (s.size() > 64 ? "..." : ""); }
}  // namespace

Result<void> check_client_id(std::string_view id) {
  const auto refuse = [&](std::string_view why) {
    return fail(ErrorCode::invalid_argument, fmt::format("client id '{}': {}", clip(id), why));
  };
  if (id.empty()) return refuse("empty");
  if (id.size() > 64) return refuse("longer than 64 characters");
  for (const char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
    if (!ok) return refuse("only letters, digits, '_' and '-'");
  }
  return {};
}

ControlArbiter::ControlArbiter(const Clock& clock, ControlOptions options) : clock_(clock), options_(options) {}

bool ControlArbiter::silent_locked(TimeUs now) const { return holder_ && now - holder_->heard_us >= options_.silence_us; }

void ControlArbiter::notify_locked(std::string client, std::string message) {
  if (options_.max_notices == 0) return;
  if (notices_.size() >= options_.max_notices) notices_.erase(notices_.begin());
  notices_.emplace_back(std::move(client), std::move(message));
}

Result<ControlGrant> ControlArbiter::take(std::string_view client, bool force) {
  if (auto ok = check_client_id(client); !ok) return std::unexpected(ok.error());
  const TimeUs now = clock_.now_us();
  std::lock_guard lock(mutex_);
  ControlGrant grant;
  if (holder_ && holder_->client == client) {
    holder_->heard_us = now;
    return grant;
  }
  if (holder_) {
    const bool silent = silent_locked(now);
    const double quiet_s = seconds(now - holder_->heard_us);
    if (!silent && !force)
      return fail(ErrorCode::state, fmt::format("take_control: control is held by '{}' (heard from {:.1f} s ago); "
                                                "send {{\"force\": true}} to take it anyway",
                                                holder_->client, quiet_s));
    grant.previous = holder_->client;
    grant.forced = !silent;
    notify_locked(holder_->client, silent ? fmt::format("control passed to '{}': you were silent for {:.1f} s", client, quiet_s)
                                          : fmt::format("control taken by '{}' (forced)", client));
  }
  holder_ = ControlHolder{std::string(client), now, now, false};
  return grant;
}

Result<void> ControlArbiter::release(std::string_view client) {
  std::lock_guard lock(mutex_);
  if (!holder_ || holder_->client != client)
    return fail(ErrorCode::state, holder_ ? fmt::format("release_control: control is held by '{}', not by this client", holder_->client)
                                          : std::string("release_control: nobody holds control"));
  holder_.reset();
  return {};
}

void ControlArbiter::heard(std::string_view client) {
  const TimeUs now = clock_.now_us();
  std::lock_guard lock(mutex_);
  if (holder_ && holder_->client == client) holder_->heard_us = now;
}

Result<void> ControlArbiter::authorise(std::string_view client, const RuntimeCommand& command) {
  const TimeUs now = clock_.now_us();
  std::lock_guard lock(mutex_);
  const bool holds = holder_ && holder_->client == client;
  if (holds) holder_->heard_us = now;
  if (!needs_control(command) || holds) return {};
  const std::string_view name = command_name(command);
  if (!holder_) return fail(ErrorCode::state, fmt::format("{} needs control: nobody holds it, send take_control first", name));
  return fail(ErrorCode::state, fmt::format("{} needs control: '{}' holds it (take_control, with {{\"force\": true}} "
                                            "unless it is silent for {:.1f} s)",
                                            name, holder_->client, seconds(options_.silence_us)));
}

std::optional<ControlHolder> ControlArbiter::holder() const {
  const TimeUs now = clock_.now_us();
  std::lock_guard lock(mutex_);
  if (!holder_) return std::nullopt;
  ControlHolder h = *holder_;
  h.silent = silent_locked(now);
  return h;
}

bool ControlArbiter::holds(std::string_view client) const {
  std::lock_guard lock(mutex_);
  return holder_ && holder_->client == client;
}

std::optional<std::string> ControlArbiter::take_notice(std::string_view client) {
  std::lock_guard lock(mutex_);
  for (auto it = notices_.begin(); it != notices_.end(); ++it)
    if (it->first == client) {
      std::string message = std::move(it->second);
      notices_.erase(it);
      return message;
    }
  return std::nullopt;
}

}  // namespace evtr::app
