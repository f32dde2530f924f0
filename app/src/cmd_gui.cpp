// evtr gui: the desktop GUI (ui/, docs/gui.md) over the long-lived runtime. The devices come from
// the same grammar as `evtr teach` and `evtr repeat` (--source/--base, or --sim WORLD).
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include <fmt/format.h>

#include "commands.hpp"
#include "sim_common.hpp"
#include "evtr/app/runtime.hpp"

#ifdef EVTR_HAVE_GUI
#include "evtr/ui/gui.hpp"
#endif

namespace evtr::cli {

namespace {

struct GuiCli {
  std::string sim, source, base, maps = "maps", runs = "runs", screenshot, script;
  int frames = 0;
  int width = 1280, height = 800;
  bool realtime = true;
};

#ifdef EVTR_HAVE_GUI
int run_gui_command(const GuiCli& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto ro = runtime_options({o.sim, o.source, o.base, o.maps, o.runs, o.realtime}, true);
  if (!ro) return report(ro.error());
  ui::GuiOptions gui;
  gui.width = o.width;
  gui.height = o.height;
  gui.devices = o.sim.empty() ? fmt::format("--source {}{}", o.source, o.base.empty() ? "" : " --base " + o.base) : "--sim " + o.sim;
  gui.config_path = global.config_path;
  gui.screenshot = o.screenshot;
  gui.frames = o.frames;
  if (!o.script.empty()) {
    std::ifstream in(o.script);
    if (!in) return report({ErrorCode::not_found, o.script + ": cannot read the script"});
    std::stringstream text;
    text << in.rdbuf();
    auto steps = ui::parse_script(text.str(), o.script);
    if (!steps) return report(steps.error());
    gui.script = std::move(*steps);
    gui.script_name = o.script;
  }
  SteadyClock clock;
  auto rt = app::Runtime::make(*config, std::move(*ro), clock);
  if (!rt) return report(rt.error());
  auto ran = ui::run_gui(**rt, gui);
  (*rt)->shutdown();
  if (!ran) return report(ran.error());
  return 0;
}
#endif

}  // namespace

void register_gui(CLI::App& app, Registry& registry) {
  auto o = std::make_shared<GuiCli>();
  auto* cmd = app.add_subcommand("gui", "The desktop GUI: teach, browse maps, repeat and watch the matcher (docs/gui.md)");
  cmd->add_option("--sim", o->sim, "The simulator's world in real time (= --source sim:WORLD --base sim)");
  cmd->add_option("--source", o->source, "Camera: sim:WORLD[:ROUTE] or file:DIR (a recording)");
  cmd->add_option("--base", o->base, "Robot base: sim or scout-fake (the Scout driver on a simulated firmware) with --source sim:, file with --source file:");
  cmd->add_option("--maps", o->maps, "The maps folder (teach writes <maps>/<name>)")->capture_default_str();
  cmd->add_option("--runs", o->runs, "The runs folder (each repeat writes <runs>/<map>-<n>)")->capture_default_str();
  cmd->add_option("--screenshot", o->screenshot, "Save a PNG of the window after --frames frames, then exit");
  cmd->add_option("--frames", o->frames, "Frames to render before the screenshot and exit (0: until closed)")
      ->check(CLI::Range(0, 1'000'000));
  cmd->add_option("--script", o->script, "Scripted input, one step a line (docs/gui.md, \"Scripts\"); exits when it ends");
  cmd->add_option("--width", o->width, "Window width, pixels")->capture_default_str()->check(CLI::Range(640, 7680));
  cmd->add_option("--height", o->height, "Window height, pixels")->capture_default_str()->check(CLI::Range(480, 4320));
  cmd->callback([&registry, o] {
    registry.action = [&registry, o]() -> int {
#ifdef EVTR_HAVE_GUI
      return run_gui_command(*o, registry.global);
#else
      (void)o;
      (void)registry;
      return report({ErrorCode::unsupported,
                     "gui: this evtr was built without the GUI (install libimgui-dev libstb-dev libglfw3-dev libgl-dev: "
                     "scripts/setup, then configure again)"});
#endif
    };
  });
}

}  // namespace evtr::cli
