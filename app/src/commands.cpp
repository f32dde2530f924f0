#include "commands.hpp"

#include <cstdio>
#include <unistd.h>

#include "evtr/common/log.hpp"

namespace evtr::cli {

Result<app::Config> effective_config(const GlobalOptions& global) {
  app::Config config;
  if (!global.config_path.empty()) {
    auto loaded = app::load_config(global.config_path);
    if (!loaded) return std::unexpected(loaded.error());
    config = *loaded;
  }
  if (!global.log_level.empty()) {
    config.log_level = global.log_level;
    if (auto ok = app::validate(config, "--log-level"); !ok) return std::unexpected(ok.error());
  }
  set_log_level(config.log_level);
  return config;
}

int report(const Error& error) {
  std::fprintf(stderr, "evtr: error: %s\n", error.message.c_str());
  return 1;
}

bool stderr_is_tty() noexcept { return ::isatty(STDERR_FILENO) == 1; }

void register_all(CLI::App& app, Registry& registry) {
  app.add_option("--config", registry.global.config_path, "YAML config file (defaults: the paper's Table III)")
      ->check(CLI::ExistingFile);
  app.add_option("--log-level", registry.global.log_level, "trace, debug, info, warn, error or off");
  register_info(app, registry);
  register_convert(app, registry);
  register_match(app, registry);
  register_bench(app, registry);
  register_config(app, registry);
  register_sim(app, registry);
  register_map(app, registry);
  register_eval(app, registry);
  register_live(app, registry);
  register_can(app, registry);
  register_hw(app, registry);
  register_serve(app, registry);
  register_gui(app, registry);
}

void register_config(CLI::App& app, Registry& registry) {
  auto* cmd = app.add_subcommand("config", "Show the configuration");
  cmd->require_subcommand(1);
  auto* dump = cmd->add_subcommand("dump", "Print the effective configuration as commented YAML");
  dump->callback([&registry] {
    registry.action = [&registry] {
      auto config = effective_config(registry.global);
      if (!config) return report(config.error());
      std::fputs(app::dump_config(*config).c_str(), stdout);
      return 0;
    };
  });
}

}  // namespace evtr::cli
