#pragma once
/// POST /api/commands/<name> (docs/http-api.md, "Commands"): the command name and the JSON body
/// of a request, parsed into a typed command or into the error the server answers with. Pure: no
/// I/O, no state, and never throws on any input (fuzzed: fuzz/fuzz_request.cpp).

#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include "evtr/app/runtime_commands.hpp"
#include "evtr/common/result.hpp"

namespace evtr::web {

/// take_control: drive the robot from this client (ControlArbiter).
struct TakeControlRequest {
  bool force = false;  ///< take it even from a client that holds it and is not silent
};
/// release_control: this client stops driving.
struct ReleaseControlRequest {};

/// A command a client can post: one of the runtime's, or one of control arbitration's.
using ApiCommand = std::variant<app::RuntimeCommand, TakeControlRequest, ReleaseControlRequest>;

/// Why a request is refused: the HTTP status, the field at fault ("" when none) and one line.
struct RequestError {
  int status = 400;     ///< 400 bad request, 401, 403, 404 unknown, 409 not now, 413 too large, 503
  std::string field;    ///< the body field (or header) at fault, "body" for the body as a whole
  std::string message;  ///< one line naming the problem
};

/// Bodies above this size are refused with 413 (the server's payload limit is the same).
inline constexpr std::size_t kMaxCommandBodyBytes = 64 * 1024;
/// Sanity bounds of teleop (the runtime clamps to control.limits besides).
inline constexpr double kMaxTeleopSpeedMps = 5.0;
/// See kMaxTeleopSpeedMps.
inline constexpr double kMaxTeleopYawRateRadps = 10.0;
/// Sanity bound of repeat_start's speed_mps (0 means the teach's speed).
inline constexpr double kMaxRepeatSpeedMps = 5.0;
/// Bounds of repeat_start's laps.
inline constexpr std::uint32_t kMaxLaps = 1'000'000;

/// Every command name the API knows, in the order of docs/http-api.md.
std::span<const std::string_view> api_command_names() noexcept;

/// Parses POST /api/commands/<name> with `body` (JSON object; empty or blank means {}):
/// unknown name -> 404; body over kMaxCommandBodyBytes -> 413; malformed JSON, a body that is
/// not an object, an unknown or missing field, a wrong type, a non-finite or out-of-range value,
/// a bad map name -> 400 naming the field.
std::expected<ApiCommand, RequestError> parse_command(std::string_view name, std::string_view body);

/// The command's name ("teleop", "take_control").
std::string_view api_command_name(const ApiCommand& command) noexcept;

/// The command as the body that parses back to it: parse_command(name, command_json(c)) gives c.
std::string command_json(const ApiCommand& command);

/// True when a client must hold control to send it: everything that can start or change motion.
/// estop, pause, abort and teach_stop only stop the robot and are accepted from any client with
/// the token; take_control and release_control are the arbitration itself.
bool needs_control(const ApiCommand& command) noexcept;

/// The JSON body of an error response: {"error": message, "status": status[, "field": field]}.
std::string error_json(const RequestError& error);

/// An Error from a runtime call as the response: state -> 409, not_found -> 404,
/// invalid_argument and others -> 400 (io -> 500).
RequestError request_error(const Error& error, std::string field = {});

}  // namespace evtr::web
