#pragma once
/// The desktop GUI (docs/gui.md): one GLFW window with Dear ImGui panels over the long-lived
/// runtime (app::Runtime). The UI thread only reads snapshots and posts commands; map loading,
/// the maps listing and file writes run on a small worker thread, so nothing on the UI thread
/// blocks. Scripted input (tests, `--script FILE`) goes through ImGui's own input state
/// (io.MousePos, io.MouseDown, io.KeysDown), as a person's would.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "evtr/app/runtime.hpp"
#include "evtr/common/result.hpp"

namespace evtr::ui {

/// One step of an input script. The text form, one step a line ('#' starts a comment):
///   click LABEL              move the mouse onto the button or item LABEL, press, release
///                            (items: buttons by their label, settings by key, maps by name,
///                            the route's nodes as "node N")
///   press KEY / release KEY  hold or let go a key: up down left right w a s d space enter
///   type TEXT                type TEXT into the focused field
///   wait SECONDS             let time pass (frames keep coming)
///   frames N                 let N frames pass
///   until state STATE [S]    wait until the mission is in STATE (idle, teaching, repeating, ...), at most S seconds (10)
///   until nodes N [S]        wait until the snapshot counts N nodes
///   until teleop [S]         wait until a teleop command is in force
///   until refused [S]        wait until the start's localisation has refused (waiting for the operator)
///   screenshot FILE          save a PNG of the window now
/// A wait that runs out fails the script, and the GUI exits with the step's line in the error.
struct ScriptStep {
  /// What the step does.
  enum class Kind { click, press, release, type, wait, frames, until_state, until_nodes, until_teleop, until_refused, screenshot };
  Kind kind = Kind::frames;  ///< the step
  std::string arg;           ///< label, key, state name or file
  double value = 0.0;        ///< seconds, frames or nodes
  double timeout_s = 10.0;   ///< for until
  int line = 0;              ///< 1-based line in the script text
};

/// Parses a script; errors name the line ("script.txt:3: unknown key 'q'").
Result<std::vector<ScriptStep>> parse_script(const std::string& text, const std::string& name);

/// One ImGui window as laid out in the last frame (for tests: nothing may scroll or be clipped).
struct WindowReport {
  std::string name;                   ///< title
  float x = 0, y = 0, w = 0, h = 0;   ///< rectangle, pixels
  float scroll_max_x = 0, scroll_max_y = 0;  ///< > 0: the content does not fit
};

/// One labelled widget as drawn in the last frame (what `click` aims at).
struct ItemReport {
  std::string label;                  ///< its label
  float x = 0, y = 0, w = 0, h = 0;   ///< rectangle, pixels
  bool enabled = true;                ///< not greyed out
  std::string text;                   ///< what it shows, for texts that tests read ("node 3 (turning)")
};

/// What the last frame showed; handed to GuiOptions::on_frame after every frame.
struct FrameReport {
  std::uint64_t frame = 0;              ///< frames so far
  int width = 0, height = 0;            ///< framebuffer size
  std::vector<WindowReport> windows;    ///< every panel
  std::vector<ItemReport> items;        ///< every labelled button and item
  std::string state_line;               ///< the state line's text
  double frame_ms = 0.0;                ///< CPU time of the frame (building and drawing)
  std::shared_ptr<const app::RuntimeSnapshot> snapshot;  ///< the snapshot the frame showed
};

/// How the GUI runs.
struct GuiOptions {
  int width = 1280;                        ///< window size, pixels
  int height = 800;                        ///< see width
  std::string devices;                     ///< "--source sim:smoke --base sim", shown in Sources
  std::filesystem::path config_path;       ///< where Parameters saves (empty: ./evtr-config.yaml)
  std::filesystem::path screenshot;        ///< with frames: save a PNG after that many frames, then exit
  int frames = 0;                          ///< 0: run until the window is closed (or the script ends)
  std::vector<ScriptStep> script;          ///< scripted input; the GUI exits when it ends
  std::string script_name = "script";      ///< its file, for the errors of its steps ("steps.txt:3: ...")
  /// This window's client id with the runtime's control arbiter (Runtime::control()): one client
  /// drives at a time, a browser tab or this window alike.
  std::string client = "desktop";
  bool take_control = true;                ///< take control at start when nobody holds it
  /// Called after every frame; returning false closes the window (tests).
  std::function<bool(const FrameReport&)> on_frame;
};

/// Opens the window and runs until it is closed, the frames are done or the script ends.
/// Errors: no display ("cannot open a window: no X display (DISPLAY is not set)"), no OpenGL 3,
/// a failed script step, a screenshot that cannot be written.
Result<void> run_gui(app::Runtime& runtime, const GuiOptions& options);

/// Writes RGBA pixels (top row first) as an RGB PNG (the alpha is dropped: the window is opaque).
Result<void> write_png_rgba(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgba);

}  // namespace evtr::ui
