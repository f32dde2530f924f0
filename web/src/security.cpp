#include "evtr/web/security.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <array>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "evtr/map/map_store.hpp"

namespace evtr::web {
namespace fs = std::filesystem;

namespace {

std::string clip(std::string_view s, std::size_t n = 64) {
  return s.size() <= n ? std::string(s) : std::string(s.substr(0, n)) + "...";
}

char lower(char c) noexcept { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

bool iequals(std::string_view a, std::string_view b) noexcept {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (lower(a[i]) != lower(b[i])) return false;
  return true;
}

// A Host header or an origin's authority: host (lowercase, brackets kept off) and port.
struct Authority {
  std::string host;
  int port = 80;
};

std::optional<Authority> parse_authority(std::string_view s) {
  Authority a;
  std::optional<std::string_view> port;
  if (!s.empty() && s.front() == '[') {
    const auto close = s.find(']');
    if (close == std::string_view::npos) return std::nullopt;
    a.host = std::string(s.substr(1, close - 1));
    const std::string_view rest = s.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return std::nullopt;
      port = rest.substr(1);
    }
  } else {
    const auto colon = s.rfind(':');
    if (colon != std::string_view::npos) {
      if (s.find(':') != colon) return std::nullopt;  // an IPv6 address must be bracketed
      port = s.substr(colon + 1);
      s = s.substr(0, colon);
    }
    a.host = std::string(s);
  }
  if (a.host.empty()) return std::nullopt;
  for (char& c : a.host) c = lower(c);
  for (const char c : a.host)
    if (static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7f || c == '/' || c == '@' || c == '?' ||
        c == '#' || c == '[' || c == ']')
      return std::nullopt;
  if (port) {
    if (port->empty() || port->size() > 5) return std::nullopt;
    int p = 0;
    for (const char c : *port) {
      if (c < '0' || c > '9') return std::nullopt;
      p = p * 10 + (c - '0');
    }
    if (p < 1 || p > 65535) return std::nullopt;
    a.port = p;
  }
  return a;
}

}  // namespace

bool tokens_equal(std::string_view a, std::string_view b) noexcept {
  // Every byte of the longer one is visited whatever the content; the difference of the lengths
  // is folded in, so unequal lengths never compare equal.
  const std::size_t n = std::max(a.size(), b.size());
  volatile unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff = static_cast<unsigned char>(diff | (x ^ y));
  }
  return diff == 0;
}

std::string_view to_string(TokenSource source) noexcept {
  switch (source) {
    case TokenSource::file: return "--token-file";
    case TokenSource::environment: return "EVTR_TOKEN";
    case TokenSource::argument: return "--token";
    case TokenSource::generated: return "generated";
  }
  return "generated";
}

Result<void> check_token(std::string_view token, std::string_view source) {
  if (token.empty()) return fail(ErrorCode::invalid_argument, fmt::format("{}: the token is empty", source));
  if (token.size() < 16)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: the token has {} characters, fewer than 16", source, token.size()));
  if (token.size() > 256)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: the token has {} characters, more than 256", source, token.size()));
  for (const char c : token)
    if (static_cast<unsigned char>(c) < 0x21 || static_cast<unsigned char>(c) > 0x7e)
      return fail(ErrorCode::invalid_argument,
                  fmt::format("{}: the token may hold only visible ASCII characters (no blanks, no control characters)", source));
  return {};
}

std::string generate_token() {
  std::random_device rd;
  std::string out;
  for (int i = 0; i < 4; ++i) out += fmt::format("{:08x}", static_cast<std::uint32_t>(rd()));
  return out;
}

Result<Token> resolve_token(const TokenOptions& options, const char* environment) {
  if (options.file && options.token)
    return fail(ErrorCode::invalid_argument, "--token-file and --token: give one of them, not both");
  if (options.file) {
    const std::string source = "--token-file " + options.file->string();
    std::error_code ec;
    if (!fs::is_regular_file(*options.file, ec)) return fail(ErrorCode::not_found, source + ": not a readable file");
    if (fs::file_size(*options.file, ec) > 4096) return fail(ErrorCode::invalid_argument, source + ": larger than 4 KiB, not a token");
    std::ifstream in(*options.file, std::ios::binary);
    if (!in) return fail(ErrorCode::io, source + ": cannot open: " + std::strerror(errno));
    std::stringstream ss;
    ss << in.rdbuf();
    std::string value = ss.str();
    while (!value.empty() && (value.back() == '\n' || value.back() == '\r' || value.back() == ' ' || value.back() == '\t'))
      value.pop_back();
    if (auto ok = check_token(value, source); !ok) return std::unexpected(ok.error());
    return Token{std::move(value), TokenSource::file};
  }
  if (options.token) {
    if (auto ok = check_token(*options.token, "--token"); !ok) return std::unexpected(ok.error());
    return Token{*options.token, TokenSource::argument};
  }
  if (environment != nullptr && *environment != '\0') {
    if (auto ok = check_token(environment, "EVTR_TOKEN"); !ok) return std::unexpected(ok.error());
    return Token{environment, TokenSource::environment};
  }
  return Token{generate_token(), TokenSource::generated};
}

bool is_loopback(std::string_view host) noexcept {
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty() || host.size() > 64) return false;
  if (iequals(host, "localhost")) return true;
  char text[65] = {};
  std::memcpy(text, host.data(), host.size());
  in_addr v4{};
  if (::inet_pton(AF_INET, text, &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (::inet_pton(AF_INET6, text, &v6) == 1) {
    if (IN6_IS_ADDR_LOOPBACK(&v6)) return true;
    return IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127;
  }
  return false;
}

Result<void> check_bind(std::string_view bind_address, TokenSource source) {
  if (is_loopback(bind_address) || source != TokenSource::generated) return {};
  return fail(ErrorCode::invalid_argument,
              fmt::format("--bind {} is not a loopback address: give a token (--token-file, EVTR_TOKEN or --token)",
                          clip(bind_address)));
}

Authorisation check_authorization(std::optional<std::string_view> header, std::string_view token) noexcept {
  constexpr std::string_view kBearer = "Bearer ";
  if (!header || header->size() <= kBearer.size() || !iequals(header->substr(0, kBearer.size()), kBearer))
    return Authorisation::missing;
  return tokens_equal(header->substr(kBearer.size()), token) ? Authorisation::ok : Authorisation::wrong;
}

OriginPolicy::OriginPolicy(std::string_view bind_address, int port) : loopback_(is_loopback(bind_address)), port_(port) {}

bool OriginPolicy::host_allowed(std::string_view host) const {
  if (!loopback_) return true;
  const auto a = parse_authority(host);
  return a && a->port == port_ && is_loopback(a->host);
}

bool OriginPolicy::origin_allowed(std::optional<std::string_view> origin, std::string_view host) const {
  if (!origin) return true;
  constexpr std::string_view kScheme = "http://";
  if (origin->size() <= kScheme.size() || !iequals(origin->substr(0, kScheme.size()), kScheme)) return false;
  const auto from = parse_authority(origin->substr(kScheme.size()));
  const auto to = parse_authority(host);
  return from && to && from->host == to->host && from->port == to->port && host_allowed(host);
}

std::expected<fs::path, RequestError> inside_folder(const fs::path& folder, const fs::path& candidate, std::string_view what) {
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(folder, ec);
  if (ec) return std::unexpected(RequestError{500, "", fmt::format("{}: cannot resolve {}: {}", what, folder.string(), ec.message())});
  const fs::path resolved = fs::weakly_canonical(candidate, ec);
  if (ec) return std::unexpected(RequestError{403, "", fmt::format("{}: cannot be resolved: {}", what, ec.message())});
  // Component by component: "/maps-old" is not inside "/maps".
  auto r = root.begin(), c = resolved.begin();
  for (; r != root.end(); ++r, ++c)
    if (c == resolved.end() || *r != *c) break;
  const bool inside = r == root.end() && c != resolved.end();
  if (!inside) return std::unexpected(RequestError{403, "", fmt::format("{}: leaves the maps folder", what)});
  return resolved;
}

std::expected<fs::path, RequestError> map_folder(const fs::path& maps_dir, std::string_view name) {
  if (auto ok = app::check_map_name(name); !ok) return std::unexpected(RequestError{400, "map", ok.error().message});
  auto folder = inside_folder(maps_dir, maps_dir / std::string(name), fmt::format("map '{}'", name));
  if (!folder) return folder;
  std::error_code ec;
  if (!fs::is_directory(*folder, ec))
    return std::unexpected(RequestError{404, "map", fmt::format("map '{}': no such map in the maps folder", name)});
  return folder;
}

std::expected<std::uint32_t, RequestError> parse_node_id(std::string_view text) {
  const auto refuse = [&] {
    return std::unexpected(RequestError{400, "node", fmt::format("node '{}': not a node id (1 to 9 decimal digits)", clip(text))});
  };
  if (text.empty() || text.size() > 9) return refuse();
  std::uint32_t id = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') return refuse();
    id = id * 10 + static_cast<std::uint32_t>(c - '0');
  }
  return id;
}

std::expected<fs::path, RequestError> node_frame_file(const fs::path& maps_dir, std::string_view map, std::string_view node) {
  auto folder = map_folder(maps_dir, map);
  if (!folder) return folder;
  auto id = parse_node_id(node);
  if (!id) return std::unexpected(id.error());
  const std::string what = fmt::format("map '{}' node {}", map, *id);
  auto file = inside_folder(maps_dir, *folder / frame_file_name(*id), what);
  if (!file) return file;
  std::error_code ec;
  if (!fs::is_regular_file(*file, ec)) return std::unexpected(RequestError{404, "node", what + ": no stored frame"});
  return file;
}

}  // namespace evtr::web
