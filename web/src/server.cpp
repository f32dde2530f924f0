#include "evtr/web/server.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <system_error>
#include <thread>

#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "evtr/common/log.hpp"
#include "evtr/frames/png.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/web/command_request.hpp"
#include "evtr/web/status_json.hpp"

// Last: <httplib.h> brings <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace evtr::web {
namespace fs = std::filesystem;

namespace {

using Json = nlohmann::ordered_json;
using Handled = httplib::Server::HandlerResponse;

constexpr const char* kJson = "application/json";
constexpr const char* kClientHeader = "X-Evtr-Client";
constexpr int kListenBacklog = 1024;  // connections waiting to be accepted (the kernel caps it at net.core.somaxconn)

std::string text(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

void reply(httplib::Response& res, const RequestError& e) {
  res.status = e.status;
  if (e.status == 401) res.set_header("WWW-Authenticate", "Bearer");
  res.set_content(error_json(e), kJson);
}

std::optional<std::string> header(const httplib::Request& req, const char* name) {
  if (!req.has_header(name)) return std::nullopt;
  return req.get_header_value(name);
}

// The client id of a request ("" when it sends none); the pre-routing handler has checked it.
std::string client_of(const httplib::Request& req) { return req.get_header_value(kClientHeader); }

std::string_view status_reason(int status) {
  switch (status) {
    case 400: return "bad request";
    case 401: return "no token";
    case 403: return "forbidden";
    case 404: return "no such path";
    case 405: return "method not allowed";
    case 413: return "request body too large";
    case 414: return "request URI too long";
    case 503: return "too busy";
    default: return "request failed";
  }
}

// Makes the calling thread `nicer` steps nicer than it is (once per thread): the server's threads
// then yield the CPU to the runtime's source, matcher and control threads when both want it.
void lower_this_thread(int nicer) {
  thread_local bool lowered = false;
  if (lowered || nicer <= 0) return;
  lowered = true;
  const auto tid = static_cast<id_t>(::gettid());
  errno = 0;
  const int now = ::getpriority(PRIO_PROCESS, tid);
  if (errno != 0 || ::setpriority(PRIO_PROCESS, tid, std::min(now + nicer, 19)) != 0)
    logger("web")->debug("server thread {}: cannot lower its priority ({})", tid, std::strerror(errno));
}

// cpp-httplib's pool whose threads run at the lowered priority.
class LoweredPool final : public httplib::ThreadPool {
 public:
  LoweredPool(std::size_t threads, int nicer) : ThreadPool(threads), nicer_(nicer) {}
  void enqueue(std::function<void()> fn) override {
    ThreadPool::enqueue([nicer = nicer_, fn = std::move(fn)] {
      lower_this_thread(nicer);
      fn();
    });
  }

 private:
  int nicer_;
};

Result<std::string> read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return fail(ErrorCode::io, p.string() + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

struct Server::Impl {
  Impl(app::Runtime& rt, ServerOptions o)
      : runtime(rt), options(std::move(o)), arbiter(rt.control()), origin(options.bind, options.port),
        loopback(is_loopback(options.bind)) {}

  app::Runtime& runtime;
  ServerOptions options;
  app::ControlArbiter& arbiter;  // the runtime's: the desktop GUI goes through the same one
  OriginPolicy origin;
  bool loopback;
  StatusJsonCache cache;
  httplib::Server http;
  int port = 0;
  std::thread listener;
  std::thread publisher;
  std::atomic<std::size_t> streams{0};

  // The feed every stream reads: the newest snapshot's JSON and a version that counts them.
  std::mutex feed_mutex;
  std::condition_variable feed_cv;
  std::shared_ptr<const std::string> feed_json;  // guarded by feed_mutex
  std::uint64_t feed_version = 0;                // guarded by feed_mutex
  bool stopping = false;                         // guarded by feed_mutex

  // The live frame's PNG, encoded once per frame.
  std::mutex png_mutex;
  std::shared_ptr<const BinaryFrame> png_frame;  // guarded by png_mutex
  std::shared_ptr<const std::string> png;        // guarded by png_mutex

  std::once_flag stopped;

  Json control_json(const std::string& client) const {
    const auto h = arbiter.holder();
    Json j;
    j["holder"] = h ? Json(h->client) : Json(nullptr);
    j["silent"] = h ? h->silent : false;
    j["you"] = h && !client.empty() && h->client == client;
    return j;
  }

  Json notice_json(const std::string& client) {
    if (client.empty()) return nullptr;
    auto n = arbiter.take_notice(client);
    return n ? Json(*n) : Json(nullptr);
  }

  // Host, token, Origin and client id, before any route (static files included).
  Handled screen(const httplib::Request& req, httplib::Response& res) {
    const std::string host = req.get_header_value("Host");
    if (!origin.host_allowed(host)) {
      reply(res, {403, "Host", fmt::format("Host '{}' is not this server (a loopback server answers only to localhost, "
                                           "127.x.y.z and [::1] with its port)", host.substr(0, 80))});
      return Handled::Handled;
    }
    const bool post = req.method == "POST";
    if (post || !loopback) {
      switch (check_authorization(header(req, "Authorization"), options.token.value)) {
        case Authorisation::ok: break;
        case Authorisation::missing:
          reply(res, {401, "Authorization", "this request needs 'Authorization: Bearer <token>' (the token evtr serve printed)"});
          return Handled::Handled;
        case Authorisation::wrong:
          reply(res, {403, "Authorization", "wrong token"});
          return Handled::Handled;
      }
    }
    if (post && !origin.origin_allowed(header(req, "Origin"), host)) {
      reply(res, {403, "Origin", fmt::format("Origin '{}' is not this server's own", req.get_header_value("Origin").substr(0, 80))});
      return Handled::Handled;
    }
    if (const auto client = header(req, kClientHeader)) {
      if (auto ok = app::check_client_id(*client); !ok) {
        reply(res, {400, kClientHeader, std::string(kClientHeader) + ": " + ok.error().message});
        return Handled::Handled;
      }
      arbiter.heard(*client);
    }
    return Handled::Unhandled;
  }

  void status(const httplib::Request& req, httplib::Response& res) {
    const auto json = cache.json_for(runtime.snapshot());
    const std::string client = client_of(req);
    // The shared string with this client's part spliced in before its closing brace.
    std::string body;
    body.reserve(json->size() + 128);
    body.append(*json, 0, json->size() - 1);
    body += ",\"control\":" + text(control_json(client)) + ",\"notice\":" + text(notice_json(client)) + "}";
    res.set_header("Cache-Control", "no-store");
    res.set_content(std::move(body), kJson);
  }

  void stream(const httplib::Request& req, httplib::Response& res) {
    if (streams.fetch_add(1) >= options.max_streams) {
      streams.fetch_sub(1);
      reply(res, {503, "", fmt::format("{} streams are open, the most this server keeps; try again later", options.max_streams)});
      return;
    }
    struct State {
      std::uint64_t sent = 0;
      std::string control;
    };
    auto state = std::make_shared<State>();
    const std::string client = client_of(req);
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, state, client](std::size_t, httplib::DataSink& sink) {
          std::shared_ptr<const std::string> json;
          {
            std::unique_lock lock(feed_mutex);
            feed_cv.wait_for(lock, std::chrono::seconds(1), [&] { return stopping || feed_version != state->sent; });
            if (stopping) {
              sink.done();
              return true;
            }
            if (feed_version != state->sent) {
              json = feed_json;
              state->sent = feed_version;
            }
          }
          std::string out;
          if (json) {
            out = "event: status\ndata: " + *json + "\n\n";
            std::string control = text(control_json(client));
            if (control != state->control) {
              out += "event: control\ndata: " + control + "\n\n";
              state->control = std::move(control);
            }
            if (auto notice = client.empty() ? std::nullopt : arbiter.take_notice(client))
              out += "event: notice\ndata: " + text(Json(*notice)) + "\n\n";
          } else {
            out = ": keep-alive\n\n";
          }
          // A client that cannot take this within the write timeout is dropped: false ends the stream.
          return sink.write(out.data(), out.size());
        },
        [this](bool) { streams.fetch_sub(1); });
  }

  void command(const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.matches[1];
    auto parsed = parse_command(name, req.body);
    if (!parsed) return reply(res, parsed.error());
    const std::string client = client_of(req);
    Json out;
    if (const auto* take = std::get_if<TakeControlRequest>(&*parsed)) {
      if (client.empty())
        return reply(res, {400, kClientHeader, "take_control needs an X-Evtr-Client header (the page sends one per tab)"});
      auto grant = arbiter.take(client, take->force);
      if (!grant) return reply(res, request_error(grant.error(), "control"));
      out["control"] = control_json(client);
      out["previous"] = grant->previous.empty() ? Json(nullptr) : Json(grant->previous);
      out["forced"] = grant->forced;
      res.status = 200;
    } else if (std::holds_alternative<ReleaseControlRequest>(*parsed)) {
      if (auto ok = arbiter.release(client); !ok) return reply(res, request_error(ok.error(), "control"));
      out["control"] = control_json(client);
      res.status = 200;
    } else {
      // The same path as the desktop GUI's: the runtime checks control, then the command.
      const auto& command = std::get<app::RuntimeCommand>(*parsed);
      if (auto ok = runtime.post_as(client, command); !ok) {
        const bool control = app::needs_control(command) && !arbiter.holds(client);
        return reply(res, request_error(ok.error(), control ? "control" : ""));
      }
      out["accepted"] = name;
      out["command"] = Json::parse(command_json(*parsed));
      res.status = 202;
    }
    out["notice"] = notice_json(client);
    res.set_content(text(out), kJson);
  }

  void maps(httplib::Response& res) {
    Json list = Json::array();
    for (const app::MapSummary& m : runtime.maps())
      list.push_back({{"name", m.name}, {"nodes", m.nodes}, {"length_m", m.length_m}, {"world", m.world}, {"route", m.route},
                      {"error", m.error}});
    res.set_content(text(list), kJson);
  }

  void map_info(const httplib::Request& req, httplib::Response& res, bool with_nodes) {
    auto folder = map_folder(runtime.maps_dir(), req.matches[1].str());
    if (!folder) return reply(res, folder.error());
    auto map = read_map_nodes(*folder);
    if (!map) return reply(res, {409, "map", map.error().message});  // a folder that does not load as a map (now)
    if (with_nodes) {
      Json nodes = Json::array();
      for (const MapNode& n : map->nodes)
        nodes.push_back({{"id", n.id}, {"t_us", n.t_us}, {"x_m", n.T_odom_base.x_m}, {"y_m", n.T_odom_base.y_m},
                         {"yaw_rad", n.T_odom_base.yaw_rad}, {"kind", n.kind == NodeKind::turning ? "turning" : "normal"}});
      return res.set_content(text(nodes), kJson);
    }
    const MapParameters& p = map->parameters;
    Json j;
    j["name"] = req.matches[1].str();
    j["nodes"] = map->nodes.size();
    j["length_m"] = map->length_m();
    j["turning_nodes"] = map->turning_nodes();
    j["complete"] = p.complete;
    j["format_version"] = p.format_version;
    j["sensor"] = {{"width", p.sensor.width}, {"height", p.sensor.height}};
    j["binning"] = p.binning;
    j["frame"] = {{"width", p.frame.width}, {"height", p.frame.height}};
    j["window"] = p.window == FrameWindow::count ? "count" : "time";
    j["n_events"] = p.n_events;
    j["stride_events"] = p.stride_events;
    j["time_window_us"] = p.time_window_us;
    j["time_stride_us"] = p.time_stride_us;
    j["compress"] = p.compress;
    j["fov_rad"] = p.fov_rad;
    j["delta_d_m"] = p.delta_d_m;
    j["delta_alpha_rad"] = p.delta_alpha_rad;
    res.set_content(text(j), kJson);
  }

  void node_frame(const httplib::Request& req, httplib::Response& res) {
    auto file = node_frame_file(runtime.maps_dir(), req.matches[1].str(), req.matches[2].str());
    if (!file) return reply(res, file.error());
    auto bytes = read_file(*file);
    if (!bytes) return reply(res, {500, "", bytes.error().message});
    res.set_content(std::move(*bytes), "image/png");
  }

  void live_frame(httplib::Response& res) {
    const auto snapshot = runtime.snapshot();
    if (!snapshot->frame) return reply(res, {404, "", "no live frame yet (one comes with a teach's first node or a repeat's first match)"});
    std::shared_ptr<const std::string> encoded;
    {
      std::lock_guard lock(png_mutex);
      if (snapshot->frame != png_frame) {
        auto bytes = encode_frame_png(snapshot->frame->view());
        if (!bytes) return reply(res, {500, "", bytes.error().message});
        png = std::make_shared<const std::string>(bytes->begin(), bytes->end());
        png_frame = snapshot->frame;
      }
      encoded = png;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Evtr-Frame-Us", std::to_string(snapshot->frame_us));
    res.set_content(*encoded, "image/png");
  }

  void publish_loop() {
    const auto period = std::chrono::duration<double>(1.0 / options.stream_rate_hz);
    std::shared_ptr<const app::RuntimeSnapshot> last;
    std::unique_lock lock(feed_mutex);
    while (!stopping) {
      lock.unlock();
      auto snapshot = runtime.snapshot();
      std::shared_ptr<const std::string> json;
      if (snapshot != last) {
        json = cache.json_for(snapshot);
        last = std::move(snapshot);
      }
      lock.lock();
      if (json) {
        feed_json = std::move(json);
        ++feed_version;
        feed_cv.notify_all();
      }
      feed_cv.wait_for(lock, period, [&] { return stopping; });
    }
  }

  void routes() {
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) { return screen(req, res); });
    http.Get("/api/status", [this](const httplib::Request& req, httplib::Response& res) { status(req, res); });
    http.Get("/api/stream", [this](const httplib::Request& req, httplib::Response& res) { stream(req, res); });
    http.Post(R"(/api/commands/([^/]*))", [this](const httplib::Request& req, httplib::Response& res) { command(req, res); });
    http.Get("/api/config", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(dump_config(runtime.config()), "application/yaml; charset=utf-8");
    });
    http.Get("/api/maps", [this](const httplib::Request&, httplib::Response& res) { maps(res); });
    http.Get(R"(/api/maps/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) { map_info(req, res, false); });
    http.Get(R"(/api/maps/([^/]+)/nodes)", [this](const httplib::Request& req, httplib::Response& res) { map_info(req, res, true); });
    http.Get(R"(/api/maps/([^/]+)/nodes/([^/]+)/frame\.png)",
             [this](const httplib::Request& req, httplib::Response& res) { node_frame(req, res); });
    http.Get("/api/live/frame.png", [this](const httplib::Request&, httplib::Response& res) { live_frame(res); });
    http.Get("/api/live/curves", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(match_status_json(*runtime.snapshot()), kJson);
    });
    http.Get("/api/log", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(log_status_json(*runtime.snapshot()), kJson);
    });
    // Every 4xx/5xx without a body of its own (no route, too large, ...) gets a JSON error.
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      res.set_content(error_json({res.status, "", fmt::format("{} {}: {}", req.method, req.path.substr(0, 200), status_reason(res.status))}),
                      kJson);
    });
    http.set_exception_handler([](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
      std::string what = "unknown error";
      try {
        if (ep) std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      logger("web")->error("{} {}: {}", req.method, req.path.substr(0, 200), what);
      reply(res, {500, "", "internal error: " + what});
    });
  }
};

Result<std::unique_ptr<Server>> Server::make(app::Runtime& runtime, ServerOptions options) {
  if (auto ok = check_bind(options.bind, options.token.source); !ok) return std::unexpected(ok.error());
  if (auto ok = check_token(options.token.value, to_string(options.token.source)); !ok) return std::unexpected(ok.error());
  if (options.port < 0 || options.port > 65535)
    return fail(ErrorCode::invalid_argument, fmt::format("--port {}: not a port (1 to 65535)", options.port));
  if (options.max_streams < 1 || options.request_threads < 1 || !(options.stream_rate_hz > 0.0 && options.stream_rate_hz <= 1000.0) ||
      options.io_timeout_s < 1 || options.nicer < 0 || options.nicer > 19)
    return fail(ErrorCode::invalid_argument,
                "server options: streams, request threads, stream rate and timeouts must be positive, nicer 0 to 19");
  auto impl = std::make_unique<Impl>(runtime, std::move(options));
  Impl& s = *impl;
  const std::size_t threads = s.options.max_streams + s.options.request_threads;
  s.http.new_task_queue = [threads, nicer = s.options.nicer] { return new LoweredPool(threads, nicer); };
  s.http.set_payload_max_length(kMaxCommandBodyBytes);
  // A response goes out in two writes (headers, body): without TCP_NODELAY the second waits for the
  // client's delayed ACK of the first, 40 ms on Linux, on every keep-alive request.
  s.http.set_tcp_nodelay(true);
  s.http.set_read_timeout(s.options.io_timeout_s, 0);
  s.http.set_write_timeout(s.options.io_timeout_s, 0);
  s.http.set_keep_alive_timeout(s.options.io_timeout_s);
  s.routes();
  if (!s.options.page_dir.empty() && !s.http.set_mount_point("/", s.options.page_dir.string()))
    return fail(ErrorCode::not_found, s.options.page_dir.string() + ": the page's folder does not exist");
  // Debian's cpp-httplib is a shared library built to listen with a backlog of 5: 200 clients
  // connecting at once overflow it and wait out SYN retransmits (1 s, then 3 s). Listening again
  // on the bound socket with a longer backlog raises it (Linux allows it on a listening socket).
  int listening = -1;
  s.http.set_socket_options([&listening](socket_t sock) {
    httplib::default_socket_options(sock);
    listening = sock;
  });
  const bool bound = s.options.port == 0 ? (s.port = s.http.bind_to_any_port(s.options.bind)) > 0
                                         : s.http.bind_to_port(s.options.bind, s.options.port);
  if (bound && listening >= 0 && ::listen(listening, kListenBacklog) != 0)
    logger("web")->warn("listen backlog: stays at cpp-httplib's 5 ({})", std::strerror(errno));
  if (!bound)
    return fail(ErrorCode::io, fmt::format("--bind {} --port {}: cannot listen there ({})", s.options.bind, s.options.port,
                                           std::strerror(errno)));
  if (s.options.port != 0) s.port = s.options.port;
  // The Host check needs the port actually bound.
  s.origin = OriginPolicy(s.options.bind, s.port);
  s.publisher = std::thread([&s] {
    lower_this_thread(s.options.nicer);
    s.publish_loop();
  });
  s.listener = std::thread([&s] {
    lower_this_thread(s.options.nicer);
    s.http.listen_after_bind();
  });
  // stop() before the listener runs would leave it listening for ever: wait until it runs.
  for (int i = 0; i < 5000 && !s.http.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (!s.http.is_running()) {
    auto server = std::unique_ptr<Server>(new Server(std::move(impl)));
    server->stop();
    return fail(ErrorCode::io, fmt::format("--bind {} --port {}: the listener did not start", server->impl_->options.bind, server->impl_->port));
  }
  logger("web")->info("serving {} on {}:{} (token: {})", s.options.page_dir.empty() ? "the API" : "the page and the API",
                      s.options.bind, s.port, to_string(s.options.token.source));
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Server::~Server() { stop(); }

int Server::port() const noexcept { return impl_->port; }

std::string Server::url() const {
  const std::string& host = impl_->options.bind;
  const bool v6 = host.find(':') != std::string::npos;
  return fmt::format("http://{}{}{}:{}/", v6 ? "[" : "", host, v6 ? "]" : "", impl_->port);
}

std::size_t Server::open_streams() const noexcept { return impl_->streams.load(); }

void Server::stop() {
  std::call_once(impl_->stopped, [this] {
    Impl& s = *impl_;
    {
      std::lock_guard lock(s.feed_mutex);
      s.stopping = true;
    }
    s.feed_cv.notify_all();
    s.http.stop();
    if (s.listener.joinable()) s.listener.join();
    if (s.publisher.joinable()) s.publisher.join();
  });
}

Result<fs::path> find_page_dir() {
  std::error_code ec;
  if (const char* env = std::getenv("EVTR_WEB"); env != nullptr && *env != '\0') {
    if (fs::is_directory(env, ec)) return fs::path(env);
    return fail(ErrorCode::not_found, fmt::format("EVTR_WEB={}: not a directory", env));
  }
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) return fail(ErrorCode::not_found, "the page: cannot tell where the binary is (/proc/self/exe)");
  const fs::path page = exe.parent_path().parent_path() / "share" / "evtr" / "web";
  if (fs::is_directory(page, ec)) return page;
  return fail(ErrorCode::not_found, fmt::format("the page: {} does not exist (build the evtr_web_page target, or set EVTR_WEB)",
                                                page.string()));
}

}  // namespace evtr::web
