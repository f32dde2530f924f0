#pragma once
/// The server's security checks (docs/http-api.md, "Security"): the token and how it is given,
/// loopback binds, Origin and Host headers, client ids, and the names that become paths under the
/// maps folder. Pure functions except resolve_token (reads the token file) and the path checks
/// (resolve symlinks on disk).

#include <cstdint>
#include <expected>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/web/command_request.hpp"

namespace evtr::web {

/// True when a and b are equal. Takes time that depends on the lengths only, never on where they
/// differ, so the token cannot be guessed a character at a time.
bool tokens_equal(std::string_view a, std::string_view b) noexcept;

/// Where the token came from.
enum class TokenSource : std::uint8_t {
  file,         ///< --token-file FILE
  environment,  ///< EVTR_TOKEN
  argument,     ///< --token T
  generated,    ///< none given: made at start and printed with the URL
};

/// "--token-file", "EVTR_TOKEN", "--token", "generated".
std::string_view to_string(TokenSource source) noexcept;

/// The token options of `evtr serve`.
struct TokenOptions {
  std::optional<std::filesystem::path> file;  ///< --token-file FILE
  std::optional<std::string> token;           ///< --token T
};

/// The server's token and where it came from.
struct Token {
  std::string value;   ///< what clients send as "Authorization: Bearer <value>"
  TokenSource source = TokenSource::generated;  ///< where it came from
};

/// Picks the token: --token-file or --token (not both), else `environment` (EVTR_TOKEN's value,
/// null or empty when unset), else a generated one. A given token must be 16 to 256 visible
/// ASCII characters; a file's trailing newline and blanks are dropped. Errors name the source.
Result<Token> resolve_token(const TokenOptions& options, const char* environment);

/// A new token: 128 bits from std::random_device, as 32 lowercase hex digits.
std::string generate_token();

/// Checks a token's text (16 to 256 characters 0x21..0x7e); `source` names it in the error.
Result<void> check_token(std::string_view token, std::string_view source);

/// True for the loopback host names and addresses: localhost, 127.0.0.0/8, ::1 (also bracketed,
/// and IPv4-mapped ::ffff:127.x.y.z). Anything else, 0.0.0.0 and :: among them, is false.
bool is_loopback(std::string_view host) noexcept;

/// Refuses a non-loopback bind with a generated token: "--bind 0.0.0.0 is not loopback: give a
/// token (--token-file, EVTR_TOKEN or --token)".
Result<void> check_bind(std::string_view bind_address, TokenSource source);

/// What an Authorization header says about a request.
enum class Authorisation : std::uint8_t {
  ok,       ///< "Bearer <the token>"
  missing,  ///< no header, or not "Bearer ...": 401
  wrong,    ///< "Bearer <another token>": 403
};

/// Checks "Authorization: Bearer <token>" (nullopt: no header) in constant time.
Authorisation check_authorization(std::optional<std::string_view> header, std::string_view token) noexcept;

/// Which Host and Origin headers the server accepts: a browser page of another site must not post
/// commands (Origin), and on a loopback bind, where GETs need no token, a page of another site
/// must not read the camera through a DNS name rebound to 127.0.0.1 (Host).
class OriginPolicy {
 public:
  /// The policy of a server bound to `bind_address`:`port`.
  OriginPolicy(std::string_view bind_address, int port);

  /// On a loopback bind: the Host header names a loopback host (localhost, 127.x, [::1]) with the
  /// server's port. On any other bind every Host is accepted (every request needs the token).
  bool host_allowed(std::string_view host) const;

  /// No Origin header: allowed (scripts send none). Else it must be "http://" plus the request's
  /// own Host (same origin) and that Host must be allowed; "null", other schemes, paths and other
  /// hosts are refused.
  bool origin_allowed(std::optional<std::string_view> origin, std::string_view host) const;

 private:
  bool loopback_;
  int port_;
};

/// The folder of map `name` in `maps_dir`: check_map_name, then the folder resolved (symlinks
/// followed) must lie inside the resolved maps folder (else 403) and exist (else 404).
std::expected<std::filesystem::path, RequestError> map_folder(const std::filesystem::path& maps_dir, std::string_view name);

/// A node id from a URL ("42" or "000042"): 1 to 9 decimal digits, else 400.
std::expected<std::uint32_t, RequestError> parse_node_id(std::string_view text);

/// The stored frame of node `node` of map `map` (frames/NNNNNN.png): the map folder as
/// map_folder(), the node id as parse_node_id(), the file resolved inside the maps folder (403)
/// and present (404).
std::expected<std::filesystem::path, RequestError> node_frame_file(const std::filesystem::path& maps_dir, std::string_view map,
                                                                   std::string_view node);

/// `candidate` resolved (weakly_canonical: symlinks of its existing part followed) when that lies
/// strictly inside `folder` resolved; else 403 naming `what`.
std::expected<std::filesystem::path, RequestError> inside_folder(const std::filesystem::path& folder,
                                                                 const std::filesystem::path& candidate, std::string_view what);

}  // namespace evtr::web
