#pragma once
/// Result<T> and Error: how everything in evtr that can fail at run time reports it.

#include <expected>
#include <string>
#include <string_view>
#include <utility>

namespace evtr {

/// What kind of failure an Error describes; the message carries the specifics.
enum class ErrorCode {
  io,                ///< the operating system refused (open, read, write)
  not_found,         ///< a file or resource does not exist
  format,            ///< the bytes are not what the format says they must be
  truncated,         ///< the data ends in the middle of a record
  unsupported,       ///< a valid but unsupported variant (encoding, version)
  invalid_argument,  ///< a parameter is out of range or inconsistent
  state,             ///< the call is not allowed in the object's current state
};

/// The short name of an error code, for messages and JSON.
std::string_view to_string(ErrorCode code) noexcept;

/// A failure: a code plus one human-readable line that names the file, problem and offset.
struct Error {
  ErrorCode code = ErrorCode::io;  ///< category of failure
  std::string message;             ///< one line, e.g. "x.raw: truncated EVT3 word at byte 618051"
};

/// The return type of everything that can fail at run time.
template <class T>
using Result = std::expected<T, Error>;

/// Builds the unexpected value for a Result: `return fail(ErrorCode::format, "...")`.
inline std::unexpected<Error> fail(ErrorCode code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}

}  // namespace evtr
