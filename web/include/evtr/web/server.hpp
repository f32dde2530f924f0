#pragma once
/// The operator server (docs/http-api.md): HTTP and JSON over the long-lived runtime, on
/// cpp-httplib. It reads the runtime's snapshots and posts its commands; it never touches core
/// objects, and the runtime never waits for it.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

#include "evtr/app/runtime.hpp"
#include "evtr/common/result.hpp"
#include "evtr/web/security.hpp"

namespace evtr::web {

/// How the server runs.
struct ServerOptions {
  std::string bind = "127.0.0.1";    ///< --bind: address to listen on
  int port = 8080;                   ///< --port (0: any free port, for tests)
  Token token;                       ///< resolve_token(); a generated token is refused on a non-loopback bind
  std::filesystem::path page_dir;    ///< the page's files (find_page_dir()); empty: the API only
  std::size_t max_streams = 50;      ///< open /api/stream connections at most; past it 503
  /// Pool threads for requests besides the streams. Each keep-alive connection holds one between
  /// its requests, so 200 polling clients need 200 of them; idle ones cost no CPU.
  std::size_t request_threads = 256;
  double stream_rate_hz = 20.0;      ///< snapshot events per second at most (the newest, never a backlog)
  int io_timeout_s = 5;              ///< read and write timeout: a client that takes longer is dropped
  /// How much nicer than the process the server's threads run (0 to 19): under load the
  /// runtime's threads get the CPU first, clients wait (docs/performance.md, "under load").
  int nicer = 10;
};

/// The server. Thread contract: make() starts a listener thread (cpp-httplib's pool serves the
/// requests) and a publisher thread that serialises each new snapshot once for every stream, all
/// of them `ServerOptions::nicer` steps nicer than the process;
/// stop() and the destructor may be called from any one thread.
class Server {
 public:
  /// Binds and starts serving `runtime` (which must outlive the server). Errors for a
  /// non-loopback bind with a generated token, options out of range, and an address that
  /// cannot be bound.
  static Result<std::unique_ptr<Server>> make(app::Runtime& runtime, ServerOptions options);
  /// Stops and joins.
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The port it listens on.
  int port() const noexcept;
  /// "http://127.0.0.1:8080/" (IPv6 addresses bracketed).
  std::string url() const;
  /// Streams open now.
  std::size_t open_streams() const noexcept;
  /// Stops listening, ends every stream, joins (idempotent).
  void stop();

 private:
  struct Impl;
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// The page's folder: $EVTR_WEB when set, else share/evtr/web beside the binary's folder
/// (<build>/share/evtr/web for <build>/app/evtr, <prefix>/share/evtr/web for <prefix>/bin/evtr).
Result<std::filesystem::path> find_page_dir();

}  // namespace evtr::web
