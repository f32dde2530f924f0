#pragma once
/// The logging facade: named spdlog loggers (events, match, repeat, control, hw.can, hw.camera, web).

#include <memory>
#include <string>

#include <spdlog/logger.h>

namespace evtr {

/// Returns the logger with this name, creating it (stderr sink, shared level) on first use.
std::shared_ptr<spdlog::logger> logger(const std::string& name);

/// Sets the level of every evtr logger, existing and future ("trace" .. "off").
void set_log_level(const std::string& level);

}  // namespace evtr
