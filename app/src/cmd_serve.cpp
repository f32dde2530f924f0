// evtr serve: the long-lived runtime headless with the operator server on it (docs/http-api.md).
// It prints the URL (and a generated token) first, serves until Ctrl-C or SIGTERM, then aborts
// what runs (a teach keeps its map, a repeat writes its outputs) and exits 0.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "commands.hpp"
#include "sim_common.hpp"
#include "evtr/app/run_plots.hpp"
#include "evtr/app/runtime.hpp"
#include "evtr/common/log.hpp"
#include "evtr/web/security.hpp"
#include "evtr/web/server.hpp"

namespace evtr::cli {

namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_stop{false};

extern "C" void on_stop_signal(int) { g_stop.store(true); }

struct ServeCli {
  std::string sim, source, base, maps = "maps", runs = "runs", bind = "127.0.0.1", token_file, token;
  int port = 8080;
  bool realtime = false;
  bool no_plots = false;
};

int run_serve(const ServeCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  // The token and the bind first: a refused start touches nothing.
  web::TokenOptions token_options;
  if (!o.token_file.empty()) token_options.file = o.token_file;
  if (!o.token.empty()) token_options.token = o.token;
  auto token = web::resolve_token(token_options, std::getenv("EVTR_TOKEN"));
  if (!token) return report(token.error());
  if (auto ok = web::check_bind(o.bind, token->source); !ok) return report(ok.error());
  if (!o.sim.empty() && !o.source.empty()) return report({ErrorCode::invalid_argument, "--sim and --source: give one of them"});
  if (o.sim.empty() && o.source.empty()) return report({ErrorCode::invalid_argument, "give --sim WORLD or --source SOURCE"});
  auto spec = o.sim.empty() ? app::parse_devices(o.source, o.base) : app::parse_devices("sim:" + o.sim, "sim");
  if (!spec) return report(spec.error());

  app::RuntimeOptions options;
  options.devices = *spec;
  options.maps = o.maps;
  options.runs = o.runs;
  options.realtime = o.realtime;
  if (spec->kind == app::DeviceSpec::Kind::sim) {
    auto world = load_named_world(spec->world);
    if (!world) return report(world.error());
    options.world = std::move(*world);
  }
  if (!o.no_plots)
    options.on_repeat_done = [](const app::SimRepeatResult& result, const fs::path& dir) {
      if (auto ok = app::write_run_plots(result, dir); !ok) logger("web")->warn("{}: plots: {}", dir.string(), ok.error().message);
    };
  app::SteadyClock clock;
  auto runtime = app::Runtime::make(*config, std::move(options), clock);
  if (!runtime) return report(runtime.error());

  web::ServerOptions so;
  so.bind = o.bind;
  so.port = o.port;
  so.token = *token;
  if (auto page = web::find_page_dir()) {
    so.page_dir = *page;
  } else {
    logger("web")->warn("{}: serving the API only", page.error().message);
  }
  auto server = web::Server::make(**runtime, so, clock);
  if (!server) return report(server.error());
  if (token->source == web::TokenSource::generated)
    fmt::print("evtr serve: {} token {}\n", (*server)->url(), token->value);
  else
    fmt::print("evtr serve: {} token from {}\n", (*server)->url(), web::to_string(token->source));
  std::fflush(stdout);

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

}  // namespace

void register_serve(CLI::App& app, Registry& registry) {
  auto o = std::make_shared<ServeCli>();
  auto* cmd = app.add_subcommand("serve", "Run the live runtime headless with the operator page and the HTTP API");
  cmd->add_option("--sim", o->sim, "The simulator in real time: WORLD[:ROUTE] (= --source sim:WORLD --base sim)");
  cmd->add_option("--source", o->source, "Camera: sim:WORLD[:ROUTE] or file:DIR (a recording)");
  cmd->add_option("--base", o->base, "Robot base: sim (the default with --source sim:) or file (with --source file:)");
  cmd->add_option("--maps", o->maps, "The maps folder: teach_start writes <maps>/<name>, repeat_start repeats one")
      ->capture_default_str();
  cmd->add_option("--runs", o->runs, "Each repeat writes a new <runs>/<map>-<n>")->capture_default_str();
  cmd->add_option("--bind", o->bind, "Address to listen on (not loopback: a token must be given)")->capture_default_str();
  cmd->add_option("--port", o->port, "Port to listen on (0: any free port)")->capture_default_str()->check(CLI::Range(0, 65535));
  cmd->add_option("--token-file", o->token_file, "Read the token from this file (keeps it out of ps)");
  cmd->add_option("--token", o->token, "The token (visible in ps; prefer --token-file or EVTR_TOKEN)");
  cmd->add_flag("--realtime", o->realtime, "With --source file: replay at the recording's pace (default: as fast as it goes)");
  cmd->add_flag("--no-plots", o->no_plots, "Do not draw a finished repeat's plots");
  cmd->footer("Without --token-file, EVTR_TOKEN or --token a token is generated and printed with the URL. Ctrl-C or SIGTERM "
              "stops it: what runs is aborted, a teach keeps its map. docs/http-api.md");
  cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_serve(*o, registry.global); }; });
}

}  // namespace evtr::cli
