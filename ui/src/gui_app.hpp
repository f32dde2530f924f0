#pragma once
// The GUI's state and panels (gui.cpp runs the window, panels.cpp draws). Everything here is
// owned by the UI thread; the worker only hands results back through Worker::drain().

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <GLFW/glfw3.h>
#include <imgui.h>

#include "evtr/app/config.hpp"
#include "evtr/app/runtime.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/metrics/nearest.hpp"
#include "evtr/ui/gui.hpp"
#include "evtr/ui/teleop.hpp"
#include "worker.hpp"

namespace evtr::ui {

/// An OpenGL texture for one frame image. UI thread only (it owns the GL context).
class Texture {
 public:
  Texture() = default;
  ~Texture();
  Texture(const Texture&) = delete;
  Texture& operator=(const Texture&) = delete;
  /// Uploads a binary frame (0/1 per pixel) as grey on dark.
  void upload(const BinaryFrame& frame);
  /// For ImGui::Image (null before the first upload).
  ImTextureID id() const noexcept;
  /// Size of the last upload.
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }

 private:
  unsigned int id_ = 0;
  int width_ = 0, height_ = 0;
  std::vector<std::uint8_t> rgba_;
};

/// A map loaded by the worker: its nodes and frames, and in the simulator its ground truth for
/// the cross-track error. Immutable once handed to the UI.
struct LoadedMap {
  std::string name;                          ///< folder name
  std::string error;                         ///< non-empty: did not load, and why
  TopometricMap map;                         ///< nodes and frames
  std::optional<NearestPointIndex> truth;    ///< the teach's ground-truth path (simulator maps)
  std::string world, route;                  ///< the simulator's world and route ("" on devices)
  std::size_t turning = 0;                   ///< turning nodes
};

/// One settings row of the Parameters panel (from dump_config: key, value, comment).
struct SettingRow {
  std::string key;      ///< dotted ("repeat.g_theta")
  std::string value;    ///< its YAML text as in the config
  std::string comment;  ///< dump_config's one-line comment
  bool live = false;    ///< set_param may change it while running
  std::string edit;     ///< the text in its field
};

/// A GUI log line (runtime warnings and the GUI's own messages).
struct GuiLogLine {
  double t_s = 0.0;     ///< runtime time
  std::string level;    ///< info, warn, error
  std::string message;  ///< text
};

/// The GUI's state and panels. UI thread only.
class GuiApp {
 public:
  GuiApp(app::Runtime& runtime, const GuiOptions& options);
  ~GuiApp();

  /// Builds one frame's panels (between ImGui::NewFrame and ImGui::Render).
  void frame(double now_s);
  /// True while things change (a run, held input, work in flight): the loop runs at 60 Hz, else a few Hz.
  bool busy() const;
  /// The state line as drawn last.
  const std::string& state_line() const noexcept { return state_line_; }
  /// Labelled items drawn in the last frame.
  const std::vector<ItemReport>& items() const noexcept { return items_; }
  /// The snapshot the last frame showed.
  const std::shared_ptr<const app::RuntimeSnapshot>& snapshot() const noexcept { return snap_; }
  /// The status bar's frame time (ms, smoothed) and rate.
  void set_frame_stats(double frame_ms, double rate_hz, bool busy_mode);
  /// Keyboard teleop keys (from ImGui's key state, so scripted input drives as a person's would).
  void set_keys(const TeleopKeys& keys, const GLFWgamepadstate* pad, const std::string& pad_name);

 private:
  // panels.cpp
  void layout(const ImVec2& display);
  void header_panel();
  void sources_panel();
  void teach_panel();
  void map_panel();
  void repeat_panel();
  void localisation_block(const app::LocalisationSnapshot& l);
  void parameters_panel();
  void log_panel();
  void status_bar();
  bool button(const char* label, bool enabled, ImVec2 size = {0, 0});
  void note_item(const char* label, bool enabled, std::string text = {});
  bool begin_panel(const char* name, const ImVec2& pos, const ImVec2& size, bool title = true);

  // gui.cpp
  void post(app::RuntimeCommand command);
  void log(const std::string& level, const std::string& message);
  void refresh_maps();
  void request_map(const std::string& name);
  void take_snapshot_log();
  void teleop(double now_s);
  void rebuild_settings();
  void apply_setting(SettingRow& row);
  void save_config();
  bool allowed(const char* command) const;
  bool drives() const;
  void follow_control();
  void take_control();
  std::shared_ptr<const LoadedMap> loaded(const std::string& name) const;

  app::Runtime& rt_;
  GuiOptions options_;
  std::shared_ptr<const app::RuntimeSnapshot> snap_;
  std::string state_line_;
  std::optional<app::ControlHolder> holder_;  // who drives, as of this frame
  std::vector<ItemReport> items_;
  ImVec2 display_{1280, 800};

  // layout rectangles (pos, size) of the panels
  struct Rect { ImVec2 pos, size; };
  Rect header_, sources_, teach_, params_, repeat_, maps_, log_, status_;

  // maps
  std::vector<app::MapSummary> maps_list_;
  bool maps_pending_ = false;
  double maps_at_s_ = -1e9;
  std::map<std::string, std::shared_ptr<const LoadedMap>> loaded_;
  std::set<std::string> loading_;
  std::string selected_map_;
  int selected_node_ = -1;
  Texture node_tex_;
  int node_tex_for_ = -1;
  std::string node_tex_map_;

  // teach
  char map_name_[65] = "";
  bool map_name_edited_ = false;
  bool teach_teleop_ = true;
  TeleopKeys keys_;
  std::optional<GLFWgamepadstate> pad_;
  std::string pad_name_;
  TeleopLimits teleop_limits_;
  TeleopIntent intent_;
  TeleopRepeater repeater_;

  // repeat
  int method_ = 0;
  int laps_ = 1;
  float speed_mps_ = 0.0f;
  bool global_localisation_ = true;
  int start_prior_ = 0;     // kStartPriors: at-start, near, anywhere
  int near_node_ = 0;       // the node of "near"
  int shown_hypothesis_ = 0;  // which of the snapshot's best hypotheses the stored-frame image shows
  int seed_ = 2;
  Texture live_tex_;
  const BinaryFrame* live_tex_for_ = nullptr;
  std::shared_ptr<const BinaryFrame> live_frame_;
  Texture teach_tex_;
  std::int64_t teach_tex_for_ = -1;
  std::string teach_tex_map_;
  std::deque<float> xte_cm_;
  std::string xte_run_;
  std::uint64_t xte_seq_ = 0;

  // parameters
  app::Config config_;
  std::vector<SettingRow> settings_;
  char save_path_[512] = "";
  char filter_[64] = "";
  std::string params_status_;

  // log
  std::deque<GuiLogLine> log_lines_;
  TimeUs last_rt_log_us_ = -1;
  std::string last_rt_log_msg_;
  std::string last_refusal_;

  // status
  double frame_ms_ = 0.0, rate_hz_ = 0.0;
  bool busy_mode_ = false;
  double now_s_ = 0.0;
  MissionState last_state_ = MissionState::idle;

  Worker worker_;  // last: joined first, before the state its results would touch
};

}  // namespace evtr::ui
