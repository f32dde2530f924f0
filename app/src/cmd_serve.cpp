// evtr serve and evtr demo: the long-lived runtime (docs/runtime.md) with the operator server on
// it (docs/http-api.md, docs/operator-guide.md). `evtr serve` prints the URL (and a generated
// token) first, serves until Ctrl-C or SIGTERM, then aborts what runs (a teach keeps its map, a
// repeat writes its outputs) and exits 0. `evtr demo` is README's first command: it serves the
// page, teaches a world with the scripted operator, repeats it with event VT&R in real time, and
// ends with a summary line; where there is a display it shows the desktop GUI meanwhile (the
// window on the main thread, the demo's script on another).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "commands.hpp"
#include "progress.hpp"
#include "sim_common.hpp"
#include "evtr/app/run_plots.hpp"
#include "evtr/app/runtime.hpp"
#include "evtr/common/log.hpp"
#include "evtr/web/security.hpp"
#include "evtr/web/server.hpp"
#ifdef EVTR_HAVE_GUI
#include "evtr/ui/gui.hpp"
#endif

namespace evtr::cli {

// The runtime's options for `cli` (sim_common.hpp).
Result<app::RuntimeOptions> runtime_options(const RuntimeCli& d, bool plots) {
  if (!d.sim.empty() && !d.source.empty()) return fail(ErrorCode::invalid_argument, "--sim and --source: give one of them");
  if (d.sim.empty() && d.source.empty()) return fail(ErrorCode::invalid_argument, "give --sim WORLD or --source SOURCE");
  if (!d.sim.empty() && !d.base.empty() && d.base != "sim")
    return fail(ErrorCode::invalid_argument, "--base " + d.base + ": --sim WORLD is --source sim:WORLD --base sim");
  auto spec = d.sim.empty() ? app::parse_devices(d.source, d.base) : app::parse_devices("sim:" + d.sim, "sim");
  if (!spec) return std::unexpected(spec.error());
  app::RuntimeOptions options;
  options.devices = *spec;
  options.maps = d.maps;
  options.runs = d.runs;
  options.realtime = d.realtime;
  if (spec->kind == app::DeviceSpec::Kind::sim) {
    auto world = load_named_world(spec->world);
    if (!world) return std::unexpected(world.error());
    options.world = std::move(*world);
  }
  if (plots)
    options.on_repeat_done = [](const app::SimRepeatResult& result, const std::filesystem::path& dir) {
      if (auto ok = app::write_run_plots(result, dir); !ok) logger("runtime")->warn("{}: plots: {}", dir.string(), ok.error().message);
    };
  return options;
}

namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_stop{false};

extern "C" void on_stop_signal(int) { g_stop.store(true); }

// The server's options: the token (checked with the bind first, so that a refused start touches
// nothing) and the page's folder (without it, the API only).
Result<web::ServerOptions> server_options(const std::string& bind, int port, const std::string& token_file, const std::string& token) {
  web::TokenOptions token_options;
  if (!token_file.empty()) token_options.file = token_file;
  if (!token.empty()) token_options.token = token;
  auto resolved = web::resolve_token(token_options, std::getenv("EVTR_TOKEN"));
  if (!resolved) return std::unexpected(resolved.error());
  if (auto ok = web::check_bind(bind, resolved->source); !ok) return std::unexpected(ok.error());
  web::ServerOptions so;
  so.bind = bind;
  so.port = port;
  so.token = *resolved;
  if (auto page = web::find_page_dir()) so.page_dir = *page;
  else logger("web")->warn("{}: serving the API only", page.error().message);
  return so;
}

// "evtr serve: URL token T" (a generated token; a given one is not echoed), then the URL that
// hands the token to the page in its fragment, which the browser never sends.
void print_url(const web::Server& server, const web::Token& token) {
  if (token.source == web::TokenSource::generated) {
    fmt::print("evtr serve: {} token {}\n", server.url(), token.value);
    fmt::print("  open {}#token={}\n", server.url(), token.value);
  } else {
    fmt::print("evtr serve: {} token from {}\n", server.url(), web::to_string(token.source));
  }
  std::fflush(stdout);
}

void add_device_options(CLI::App* cmd, RuntimeCli& d) {
  cmd->add_option("--sim", d.sim, "The simulator in real time: WORLD[:ROUTE] (= --source sim:WORLD --base sim)");
  cmd->add_option("--source", d.source, "Camera: sim:WORLD[:ROUTE], file:DIR (a recording) or evk4[:SERIAL] (the EVK4, with --base scout:IFACE)");
  cmd->add_option("--base", d.base, "Robot base: sim (the default with --source sim:), scout-fake (the Scout driver on a simulated firmware), "
                  "file with --source file:, or scout:IFACE (the Scout Mini on SocketCAN, with --source evk4)");
  cmd->add_option("--maps", d.maps, "The maps folder: teach_start writes <maps>/<name>, repeat_start repeats one")
      ->capture_default_str();
  cmd->add_option("--runs", d.runs, "Each repeat writes a new <runs>/<map>-<n>")->capture_default_str();
  cmd->add_flag("--realtime", d.realtime, "With --source file: replay at the recording's pace (default: as fast as it goes)");
}

struct ServeCli {
  RuntimeCli devices;
  std::string bind = "127.0.0.1", token_file, token;
  int port = 8080;
  bool no_plots = false;
};

int run_serve(const ServeCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto so = server_options(o.bind, o.port, o.token_file, o.token);
  if (!so) return report(so.error());
  auto options = runtime_options(o.devices, !o.no_plots);
  if (!options) return report(options.error());
  SteadyClock clock;
  auto runtime = app::Runtime::make(*config, std::move(*options), clock);
  if (!runtime) return report(runtime.error());
  auto server = web::Server::make(**runtime, *so);
  if (!server) return report(server.error());
  print_url(**server, so->token);

  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  (*server)->stop();
  (*runtime)->shutdown();
  fmt::print("evtr serve: stopped\n");
  return 0;
}

struct DemoCli {
  std::string world = "smoke";
  std::string out = "demo";
  std::uint64_t seed = 2;
  std::string bind = "127.0.0.1";
  int port = 8080;
  bool no_web = false, no_gui = false, keep = false;
};

// Waits until `done` holds for the runtime's snapshot, showing `what` with `count` of it (out of
// `total`; 0: a bare count); false when interrupted.
template <typename Done, typename Count>
bool wait_run(const app::Runtime& rt, const std::string& what, std::uint64_t total, Done done, Count count) {
  Progress progress(what, total);
  while (!g_stop.load()) {
    auto s = rt.snapshot();
    if (done(*s)) break;
    progress.update(count(*s));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  progress.done();
  return !g_stop.load();
}

bool has_display() {
  for (const char* name : {"DISPLAY", "WAYLAND_DISPLAY"})
    if (const char* v = std::getenv(name); v != nullptr && *v != '\0') return true;
  return false;
}

int run_demo(const DemoCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  RuntimeCli d;
  d.sim = o.world;
  d.maps = (fs::path(o.out) / "maps").string();
  d.runs = (fs::path(o.out) / "runs").string();
  auto ro = runtime_options(d, true);
  if (!ro) return report(ro.error());
  // The map: <world>, or <world>-2, -3, ... when an earlier demo left one.
  std::string map = o.world;
  std::error_code ec;
  for (int n = 2; fs::exists(fs::path(d.maps) / map, ec); ++n) map = fmt::format("{}-{}", o.world, n);
  if (auto ok = app::check_map_name(map); !ok) return report(ok.error());
  std::mutex result_mutex;
  std::optional<app::SimRepeatResult> result;
  auto plots = ro->on_repeat_done;
  ro->on_repeat_done = [&](const app::SimRepeatResult& r, const fs::path& dir) {
    plots(r, dir);
    std::lock_guard lock(result_mutex);
    result = r;
  };
  std::optional<web::ServerOptions> so;
  if (!o.no_web) {
    auto made = server_options(o.bind, o.port, "", "");  // a generated token, printed
    if (!made) return report(made.error());
    so = std::move(*made);
  }
  SteadyClock clock;
  auto runtime = app::Runtime::make(*config, std::move(*ro), clock);
  if (!runtime) return report(runtime.error());
  app::Runtime& rt = **runtime;
  std::unique_ptr<web::Server> server;
  if (so) {
    auto made = web::Server::make(rt, *so);
    if (!made) return report(made.error());
    server = std::move(*made);
    print_url(*server, so->token);
    fmt::print("  open it in a browser to watch; the demo drives itself (take control there to drive it yourself)\n");
  }
  // The desktop GUI where there is a display (and the GUI is built), unless --no-gui.
  std::string no_window;
  if (o.no_gui) no_window = "--no-gui";
#ifndef EVTR_HAVE_GUI
  else no_window = "this evtr is built without the GUI (EVTR_GUI)";
#endif
  else if (!has_display()) no_window = "no display (DISPLAY is not set)";
  if (no_window.empty()) fmt::print("  desktop GUI: a window on {}; it watches (Take control there to drive)\n", std::getenv("DISPLAY") ? std::getenv("DISPLAY") : "the display");
  else fmt::print("  no desktop window: {}\n", no_window);
  std::fflush(stdout);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  const auto finish = [&](int code) {
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    if (server) server->stop();
    rt.shutdown();
    return code;
  };
  const auto wall0 = std::chrono::steady_clock::now();
  const bool window = no_window.empty();

  // The scripted operator: teach, repeat, the summary, then (--keep) wait for Ctrl-C or the window.
  const auto script = [&]() -> int {
    fmt::print("== teach: the scripted operator drives the {} route; event frames become the nodes of {}/{}\n", o.world, d.maps, map);
    std::fflush(stdout);
    if (auto ok = rt.post(app::TeachStartCommand{.map = map}); !ok) return report(ok.error());
    const auto teach_ended = [](const app::RuntimeSnapshot& s) { return s.reason.starts_with("taught ") || s.reason.starts_with("teach of "); };
    if (!wait_run(rt, "teach: nodes", 0, teach_ended, [](const app::RuntimeSnapshot& s) { return static_cast<std::uint64_t>(s.nodes); }))
      return 3;
    {
      auto s = rt.snapshot();
      fmt::print("{}\n", s->reason);
      if (!s->reason.starts_with("taught ") || s->state == MissionState::fault) return 3;
    }

    fmt::print("== repeat: event VT&R in real time, seed {} (other odometry errors than the teach's)\n", o.seed);
    std::fflush(stdout);
    if (auto ok = rt.post(app::RepeatStartCommand{.map = map, .seed = o.seed}); !ok) return report(ok.error());
    const auto nodes = static_cast<std::uint64_t>(rt.snapshot()->nodes);  // the map just taught (idle keeps the last run's snapshot)
    const auto repeat_ended = [](const app::RuntimeSnapshot& s) { return s.reason.starts_with("repeat of "); };
    if (!wait_run(rt, "repeat", nodes, repeat_ended,
                  [](const app::RuntimeSnapshot& s) { return static_cast<std::uint64_t>(std::max<std::int64_t>(s.goal, 0)); }))
      return 3;
    std::optional<app::SimRepeatResult> r;
    {
      std::lock_guard lock(result_mutex);
      r = result;
    }
    const auto snap = rt.snapshot();
    if (!r) {
      fmt::print("{}\n", snap->reason);
      return 3;
    }
    const RunSummary& s = r->evaluation.summary;
    fmt::print("demo: {} — {:.0f}% of {:.1f} m, mean cross-track error {:.1f} cm (max {:.1f}), {:.0f} corrections/s, match latency "
               "p50 {:.0f} us, p99 {:.0f} us; {:.0f} s in all; outputs in {}\n",
               s.success ? "success" : "FAILED (" + s.failure_reason.value_or("?") + ")", 100.0 * s.length_fraction,
               r->evaluation.teach_length_m, 100.0 * s.xte_mean_m, 100.0 * s.xte_max_m, s.correction_rate_hz, s.match_latency_us_p50,
               s.match_latency_us_p99, std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(), snap->run);
    std::fflush(stdout);
    if (o.keep && (server || window)) {
      if (server) fmt::print("--keep: still serving {} (Ctrl-C ends it{})\n", server->url(), window ? ", or closing the window" : "");
      else fmt::print("--keep: the window stays open (closing it or Ctrl-C ends the demo)\n");
      std::fflush(stdout);
      while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return s.success ? 0 : 3;
  };
  if (!window) return finish(script());
#ifdef EVTR_HAVE_GUI
  std::atomic<bool> script_done{false};
  int code = 0;
  std::thread operator_thread([&] {
    code = script();
    script_done = true;
  });
  ui::GuiOptions gui;
  gui.devices = "--sim " + o.world;
  gui.config_path = global.config_path;
  gui.take_control = false;  // the demo drives itself: the window watches until its operator takes control
  std::uint64_t frames = 0;
  gui.on_frame = [&](const ui::FrameReport& f) {
    frames = f.frame;
    return !script_done.load() && !g_stop.load();
  };
  auto ran = ui::run_gui(rt, gui);
  if (!ran) fmt::print(stderr, "demo: the desktop GUI stopped: {}; the demo goes on without it\n", ran.error().message);
  else if (!script_done.load()) g_stop = true;  // the window was closed: the demo ends as on Ctrl-C
  operator_thread.join();
  fmt::print("desktop GUI: closed after {} frames\n", frames);
  return finish(code);
#else
  return finish(script());
#endif
}

}  // namespace

void register_serve(CLI::App& app, Registry& registry) {
  {
    auto o = std::make_shared<ServeCli>();
    auto* cmd = app.add_subcommand("serve", "Run the live runtime headless with the operator page and the HTTP API");
    add_device_options(cmd, o->devices);
    cmd->add_option("--bind", o->bind, "Address to listen on (not loopback: a token must be given)")->capture_default_str();
    cmd->add_option("--port", o->port, "Port to listen on (0: any free port)")->capture_default_str()->check(CLI::Range(0, 65535));
    cmd->add_option("--token-file", o->token_file, "Read the token from this file (keeps it out of ps)");
    cmd->add_option("--token", o->token, "The token (visible in ps; prefer --token-file or EVTR_TOKEN)");
    cmd->add_flag("--no-plots", o->no_plots, "Do not draw a finished repeat's plots");
    cmd->footer("Without --token-file, EVTR_TOKEN or --token a token is generated and printed with the URL. Ctrl-C or SIGTERM "
                "stops it: what runs is aborted, a teach keeps its map. docs/http-api.md, docs/operator-guide.md");
    cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_serve(*o, registry.global); }; });
  }
  auto o = std::make_shared<DemoCli>();
  auto* cmd = app.add_subcommand("demo", "The simulated teach-and-repeat demo, live: serves the page, teaches, repeats, sums up");
  cmd->add_option("--world", o->world, "Shipped world (or world file) to teach and repeat")->capture_default_str();
  cmd->add_option("--out", o->out, "Folder for the maps and runs (kept: a second demo adds a map beside the first)")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Simulator seed of the repeat")->capture_default_str();
  cmd->add_option("--port", o->port, "Port of the page (0: any free one)")->capture_default_str()->check(CLI::Range(0, 65535));
  cmd->add_flag("--no-web", o->no_web, "Do not serve the page");
  cmd->add_flag("--no-gui", o->no_gui, "Do not open the desktop GUI (it opens when there is a display)");
  cmd->add_flag("--keep", o->keep, "Stay up after the repeat (Ctrl-C ends it)");
  cmd->footer("Exit codes: 0 the repeat succeeded, 3 it failed or was interrupted, 1 error.");
  cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_demo(*o, registry.global); }; });
}

}  // namespace evtr::cli
