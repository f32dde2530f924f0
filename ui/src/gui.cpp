// The GUI's window, frame loop, scripted input and screenshots (gui.hpp), and the non-drawing
// half of GuiApp: commands, the worker's jobs, teleop, settings.
#include "evtr/ui/gui.hpp"

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <imgui.h>
#include <imgui_internal.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <stb_image_write.h>

#include "gui_app.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/metrics/xte.hpp"

namespace evtr::ui {

namespace fs = std::filesystem;

// ---- Texture ---------------------------------------------------------------------------------

Texture::~Texture() {
  if (id_ != 0) glDeleteTextures(1, &id_);
}

void Texture::upload(const BinaryFrame& frame) {
  if (frame.width <= 0 || frame.height <= 0) return;
  rgba_.resize(static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(frame.height) * 4);
  for (std::size_t i = 0; i < frame.data.size() && i * 4 + 3 < rgba_.size(); ++i) {
    const bool on = frame.data[i] != 0;
    rgba_[i * 4 + 0] = on ? 235 : 18;
    rgba_[i * 4 + 1] = on ? 235 : 20;
    rgba_[i * 4 + 2] = on ? 235 : 28;
    rgba_[i * 4 + 3] = 255;
  }
  if (id_ == 0) glGenTextures(1, &id_);
  glBindTexture(GL_TEXTURE_2D, id_);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, frame.width, frame.height, 0, GL_RGBA, GL_UNSIGNED_BYTE, rgba_.data());
  width_ = frame.width;
  height_ = frame.height;
}

ImTextureID Texture::id() const noexcept {
  return reinterpret_cast<ImTextureID>(static_cast<std::uintptr_t>(id_));
}

// ---- GuiApp: state, commands, worker jobs ----------------------------------------------------

GuiApp::GuiApp(app::Runtime& runtime, const GuiOptions& options)
    : rt_(runtime), options_(options), snap_(runtime.snapshot()), config_(runtime.config()) {
  const fs::path save = options.config_path.empty() ? fs::path("evtr-config.yaml") : options.config_path;
  std::snprintf(save_path_, sizeof save_path_, "%s", save.string().c_str());
  teleop_limits_.v_max_mps = std::min(config_.control.speed_mps, config_.control.limits.v_max_mps);
  teleop_limits_.w_max_radps = std::min(1.0, config_.control.limits.w_max_radps);
  rebuild_settings();
  log("info", fmt::format("maps folder {}", rt_.maps_dir().string()));
  if (options_.take_control) {
    if (auto taken = rt_.control().take(options_.client, false); taken) log("info", "control: this window drives");
    else log("info", taken.error().message);
  }
  refresh_maps();
}

GuiApp::~GuiApp() = default;

bool GuiApp::allowed(const char* command) const {
  return std::find(snap_->allowed.begin(), snap_->allowed.end(), command) != snap_->allowed.end();
}

bool GuiApp::drives() const { return rt_.control().holds(options_.client); }

void GuiApp::follow_control() {
  // An open window that holds control is heard from every frame, as a page is by its requests.
  if (drives()) rt_.control().heard(options_.client);
  while (auto notice = rt_.control().take_notice(options_.client)) log("warn", *notice);
  holder_ = rt_.control().holder();
}

void GuiApp::take_control() {
  auto taken = rt_.control().take(options_.client, true);
  if (!taken) {
    last_refusal_ = taken.error().message;
    log("error", "take control: " + taken.error().message);
  } else {
    log("info", taken->previous.empty() ? std::string("control: this window drives")
                                        : fmt::format("control: this window drives, taken from '{}'", taken->previous));
  }
  holder_ = rt_.control().holder();
}

void GuiApp::log(const std::string& level, const std::string& message) {
  log_lines_.push_back({static_cast<double>(snap_->t_us) * 1e-6, level, message});
  while (log_lines_.size() > 500) log_lines_.pop_front();
}

void GuiApp::post(app::RuntimeCommand command) {
  const std::string name(app::command_name(command));
  auto r = rt_.post_as(options_.client, std::move(command));
  if (r) {
    if (name != "teleop") log("info", name + ": sent");
  } else {
    last_refusal_ = r.error().message;
    log("error", "refused: " + r.error().message);
  }
}

std::shared_ptr<const LoadedMap> GuiApp::loaded(const std::string& name) const {
  const auto it = loaded_.find(name);
  return it == loaded_.end() ? nullptr : it->second;
}

void GuiApp::refresh_maps() {
  if (maps_pending_) return;
  maps_pending_ = true;
  maps_at_s_ = now_s_;
  worker_.post([this] {
    auto list = rt_.maps();  // reads every map's map.yaml and nodes.csv: the worker's job
    return Worker::Apply([this, list = std::move(list)]() mutable {
      maps_pending_ = false;
      // A map whose node count changed (a teach went on) is loaded afresh when next needed.
      for (const app::MapSummary& m : list) {
        const auto it = loaded_.find(m.name);
        if (it != loaded_.end() && it->second->map.nodes.size() != m.nodes) loaded_.erase(it);
      }
      maps_list_ = std::move(list);
      if (selected_map_.empty() || std::none_of(maps_list_.begin(), maps_list_.end(), [&](const auto& m) { return m.name == selected_map_; })) {
        selected_map_.clear();
        selected_node_ = -1;
        for (const app::MapSummary& m : maps_list_)
          if (m.error.empty()) selected_map_ = m.name;  // the last good one
      }
      if (!map_name_edited_) {
        for (int n = 1; n < 10000; ++n) {
          const std::string candidate = fmt::format("map-{}", n);
          if (std::none_of(maps_list_.begin(), maps_list_.end(), [&](const auto& m) { return m.name == candidate; })) {
            std::snprintf(map_name_, sizeof map_name_, "%s", candidate.c_str());
            break;
          }
        }
      }
    });
  });
}

void GuiApp::request_map(const std::string& name) {
  if (name.empty() || loaded_.count(name) || loading_.count(name)) return;
  // A map being taught is still growing: it is loaded once the teach has ended.
  if (snap_->state == MissionState::teaching && snap_->map == name) return;
  loading_.insert(name);
  const fs::path dir = rt_.maps_dir() / name;
  worker_.post([this, name, dir] {
    auto m = std::make_shared<LoadedMap>();
    m->name = name;
    std::error_code ec;
    if (fs::exists(dir / "sim.yaml", ec)) {
      auto sm = app::load_sim_map(dir);
      if (!sm) {
        m->error = sm.error().message;
      } else {
        m->map = std::move(sm->map);
        m->world = sm->world.name;
        m->route = sm->route;
        const auto pts = positions(sm->truth);
        if (!pts.empty())
          if (auto idx = NearestPointIndex::make(pts); idx) m->truth = std::move(*idx);
      }
    } else {
      auto tm = load_map(dir);
      if (!tm) m->error = tm.error().message;
      else m->map = std::move(*tm);
    }
    m->turning = m->map.turning_nodes();
    return Worker::Apply([this, name, m = std::shared_ptr<const LoadedMap>(std::move(m))] {
      loading_.erase(name);
      loaded_[name] = m;
      if (!m->error.empty()) log("error", fmt::format("map {}: {}", name, m->error));
    });
  });
}

void GuiApp::take_snapshot_log() {
  // The snapshot's log is a ring of the newest lines: append those after the last one seen (all
  // of them when it is gone: a new run's times may start again from zero).
  const auto& lines = snap_->log;
  std::size_t start = 0;
  for (std::size_t i = lines.size(); i-- > 0;) {
    if (lines[i].t_us == last_rt_log_us_ && lines[i].message == last_rt_log_msg_) {
      start = i + 1;
      break;
    }
  }
  for (std::size_t i = start; i < lines.size(); ++i) {
    log_lines_.push_back({static_cast<double>(lines[i].t_us) * 1e-6, lines[i].level, lines[i].message});
    last_rt_log_us_ = lines[i].t_us;
    last_rt_log_msg_ = lines[i].message;
  }
  while (log_lines_.size() > 500) log_lines_.pop_front();
}

void GuiApp::set_keys(const TeleopKeys& keys, const GLFWgamepadstate* pad, const std::string& pad_name) {
  keys_ = keys;
  pad_ = pad ? std::optional<GLFWgamepadstate>(*pad) : std::nullopt;
  pad_name_ = pad_name;
}

void GuiApp::teleop(double now_s) {
  TeleopIntent kb = keyboard_teleop(keys_, teleop_limits_);
  TeleopIntent gp = pad_ ? gamepad_teleop(*pad_, teleop_limits_) : TeleopIntent{};
  intent_ = combine(kb, gp);
  // Only when teleop is allowed now and this window drives; a release still sends its stop.
  const bool may = allowed("teleop") && drives();
  const TeleopIntent use = may ? intent_ : TeleopIntent{};
  if (auto cmd = repeater_.update(use, static_cast<TimeUs>(now_s * 1e6)))
    if (may || (cmd->v_mps == 0.0 && cmd->w_radps == 0.0 && allowed("teleop"))) post(*cmd);
}

bool GuiApp::busy() const {
  const MissionState s = snap_->state;
  const bool running = s == MissionState::teaching || s == MissionState::localising || s == MissionState::repeating;
  return running || intent_.active || worker_.pending() > 0;
}

void GuiApp::set_frame_stats(double frame_ms, double rate_hz, bool busy_mode) {
  frame_ms_ = frame_ms;
  rate_hz_ = rate_hz;
  busy_mode_ = busy_mode;
}

void GuiApp::rebuild_settings() {
  // dump_config's text is the one list of settings: "key: value  # comment", sections by indent.
  settings_.clear();
  std::istringstream in(app::dump_config(config_));
  std::string line;
  std::vector<std::pair<int, std::string>> stack;
  while (std::getline(in, line)) {
    const auto b = line.find_first_not_of(' ');
    if (b == std::string::npos || line[b] == '#') continue;
    const int indent = static_cast<int>(b);
    while (!stack.empty() && stack.back().first >= indent) stack.pop_back();
    const auto colon = line.find(':', b);
    if (colon == std::string::npos) continue;
    const std::string key = line.substr(b, colon - b);
    std::string rest = line.substr(colon + 1);
    std::string comment;
    if (const auto c = rest.find("  # "); c != std::string::npos) {
      comment = rest.substr(c + 4);
      rest.erase(c);
    }
    const auto vb = rest.find_first_not_of(' ');
    if (vb == std::string::npos) {
      stack.emplace_back(indent, key);
      continue;
    }
    std::string dotted;
    for (const auto& s : stack) dotted += s.second + ".";
    dotted += key;
    SettingRow row{dotted, rest.substr(vb), comment, app::live_setting(dotted), rest.substr(vb)};
    settings_.push_back(std::move(row));
  }
}

void GuiApp::apply_setting(SettingRow& row) {
  if (row.edit == row.value) return;
  auto next = app::with_setting(config_, row.key, row.edit);
  if (!next) {
    params_status_ = next.error().message;
    log("error", next.error().message);
    row.edit = row.value;
    return;
  }
  if (row.live) {
    auto r = rt_.post(app::SetParamCommand{row.key, row.edit});
    if (!r) {
      params_status_ = r.error().message;
      log("error", "refused: " + r.error().message);
      row.edit = row.value;
      return;
    }
    params_status_ = fmt::format("{} = {}: in force now", row.key, row.edit);
  } else {
    params_status_ = fmt::format("{} = {}: saved with Save, in force when evtr starts with that config", row.key, row.edit);
  }
  log("info", params_status_);
  config_ = std::move(*next);
  rebuild_settings();
}

void GuiApp::save_config() {
  const fs::path path = save_path_;
  const std::string text = app::dump_config(config_);
  worker_.post([this, path, text] {
    std::string result;
    const fs::path tmp = path.string() + ".tmp";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out << text;
      out.close();
      if (!out) result = fmt::format("{}: cannot write", tmp.string());
    }
    std::error_code ec;
    if (result.empty()) {
      fs::rename(tmp, path, ec);
      if (ec) result = fmt::format("{}: cannot rename into place: {}", path.string(), ec.message());
    }
    if (result.empty()) result = fmt::format("saved {}", path.string());
    return Worker::Apply([this, result] {
      params_status_ = result;
      log(result.rfind("saved", 0) == 0 ? "info" : "error", result);
    });
  });
}

// ---- PNG -------------------------------------------------------------------------------------

Result<void> write_png_rgba(const fs::path& path, int width, int height, const std::vector<std::uint8_t>& rgba) {
  if (width <= 0 || height <= 0 || rgba.size() < static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4)
    return std::unexpected(Error{ErrorCode::invalid_argument, fmt::format("{}: no pixels to write", path.string())});
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  // The window is opaque: RGB, compressed hard (screenshots go into the docs).
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
  for (std::size_t i = 0, j = 0; j < rgb.size(); i += 4, j += 3) {
    rgb[j] = rgba[i];
    rgb[j + 1] = rgba[i + 1];
    rgb[j + 2] = rgba[i + 2];
  }
  stbi_flip_vertically_on_write(0);
  stbi_write_png_compression_level = 9;
  if (stbi_write_png(path.string().c_str(), width, height, 3, rgb.data(), width * 3) == 0)
    return std::unexpected(Error{ErrorCode::io, fmt::format("{}: cannot write the screenshot", path.string())});
  return {};
}

namespace {

#if defined(__SANITIZE_ADDRESS__)
// AddressSanitizer builds only: the OpenGL driver that libGL loaded for this context (Mesa's
// swrast_dri.so under Xvfb) is unloaded when the display closes, before LeakSanitizer looks, and
// two 56-byte objects that only its globals pointed to then show as leaks of "<unknown module>",
// which no suppression can name. Kept loaded, its globals still point to them: nothing leaks.
void pin_gl_drivers() {
  dl_iterate_phdr(
      [](dl_phdr_info* info, std::size_t, void*) {
        if (info->dlpi_name != nullptr && std::strstr(info->dlpi_name, "/dri/") != nullptr)
          (void)dlopen(info->dlpi_name, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
        return 0;
      },
      nullptr);
}
#else
void pin_gl_drivers() {}
#endif


// Reads the back buffer (top row first).
std::vector<std::uint8_t> read_pixels(int w, int h) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  std::vector<std::uint8_t> flipped(px.size());
  const std::size_t row = static_cast<std::size_t>(w) * 4;
  for (int y = 0; y < h; ++y)
    std::memcpy(flipped.data() + static_cast<std::size_t>(y) * row, px.data() + static_cast<std::size_t>(h - 1 - y) * row, row);
  for (std::size_t i = 3; i < flipped.size(); i += 4) flipped[i] = 255;
  return flipped;
}

std::string g_glfw_error;
extern "C" void on_glfw_error(int, const char* description) { g_glfw_error = description ? description : "unknown"; }

int key_code(const std::string& k) {
  if (k == "up") return GLFW_KEY_UP;
  if (k == "down") return GLFW_KEY_DOWN;
  if (k == "left") return GLFW_KEY_LEFT;
  if (k == "right") return GLFW_KEY_RIGHT;
  if (k == "w") return GLFW_KEY_W;
  if (k == "a") return GLFW_KEY_A;
  if (k == "s") return GLFW_KEY_S;
  if (k == "d") return GLFW_KEY_D;
  if (k == "enter") return GLFW_KEY_ENTER;
  return GLFW_KEY_SPACE;
}

// Runs an input script through ImGui's input state, one step at a time, a frame at a time.
class ScriptRunner {
 public:
  ScriptRunner(std::vector<ScriptStep> steps, std::string name) : steps_(std::move(steps)), name_(std::move(name)) {}

  bool active() const noexcept { return !steps_.empty(); }
  bool done() const noexcept { return i_ >= steps_.size(); }

  // Overrides the mouse and the held keys (after the backend's NewFrame, before ImGui's).
  void feed(ImGuiIO& io) {
    if (!active()) return;
    io.MousePos = mouse_;
    io.MouseDown[0] = mouse_down_;
    for (int k : held_) io.KeysDown[k] = true;
    for (int k : released_) io.KeysDown[k] = false;
    if (!typing_.empty()) io.AddInputCharactersUTF8(typing_.c_str());
    typing_.clear();
  }

  // Advances after a frame; returns an error when a step fails.
  Result<void> advance(const FrameReport& report, double now_s, const std::function<Result<void>(const fs::path&)>& shoot) {
    released_.clear();
    while (!done()) {
      const ScriptStep& s = steps_[i_];
      if (!started_) {
        started_ = true;
        t0_ = now_s;
        f0_ = report.frame;
        phase_ = 0;
      }
      const auto fail = [&](const std::string& what) {
        return std::unexpected(Error{ErrorCode::state, fmt::format("{}:{}: {}", name_, s.line, what)});
      };
      const double waited = now_s - t0_;
      bool next = false;
      switch (s.kind) {
        case ScriptStep::Kind::click: {
          const auto it = std::find_if(report.items.begin(), report.items.end(), [&](const ItemReport& x) { return x.label == s.arg; });
          if (phase_ == 0) {
            // Aim at the item as drawn in a frame after the steps before took effect (a filter typed).
            if (report.frame <= f0_) return {};
            if (it == report.items.end() || !it->enabled) {
              if (waited > 5.0)
                return fail(it == report.items.end() ? fmt::format("click '{}': no such item on screen", s.arg)
                                                     : fmt::format("click '{}': it stays disabled", s.arg));
              return {};
            }
            mouse_ = {it->x + it->w * 0.5f, it->y + it->h * 0.5f};
            phase_ = 1;  // hovered this frame
            return {};
          }
          if (phase_ == 1) {
            mouse_down_ = true;
            phase_ = 2;
            return {};
          }
          if (phase_ == 2) {
            mouse_down_ = false;  // released over the item: the click; the mouse stays for this frame
            phase_ = 3;
            return {};
          }
          next = true;
          break;
        }
        case ScriptStep::Kind::type:
          typing_ = s.arg;
          next = true;
          break;
        case ScriptStep::Kind::press:
          held_.push_back(key_code(s.arg));
          next = true;
          break;
        case ScriptStep::Kind::release: {
          const int k = key_code(s.arg);
          held_.erase(std::remove(held_.begin(), held_.end(), k), held_.end());
          released_.push_back(k);
          next = true;
          break;
        }
        case ScriptStep::Kind::wait:
          if (waited < s.value) return {};
          next = true;
          break;
        case ScriptStep::Kind::frames:
          if (static_cast<double>(report.frame - f0_) < s.value) return {};
          next = true;
          break;
        case ScriptStep::Kind::until_state:
        case ScriptStep::Kind::until_nodes:
        case ScriptStep::Kind::until_teleop:
        case ScriptStep::Kind::until_refused: {
          const auto& snap = *report.snapshot;
          bool ok = false;
          if (s.kind == ScriptStep::Kind::until_state) ok = to_string(snap.state) == s.arg;
          else if (s.kind == ScriptStep::Kind::until_nodes) ok = static_cast<double>(snap.nodes) >= s.value;
          else if (s.kind == ScriptStep::Kind::until_refused) ok = snap.localisation && snap.localisation->refused;
          else ok = snap.teleop_active;
          if (!ok) {
            if (waited > s.timeout_s)
              return fail(fmt::format("until: timed out after {:.1f} s (state {}: {}; {} nodes)", s.timeout_s,
                                      to_string(snap.state), snap.reason, snap.nodes));
            return {};
          }
          next = true;
          break;
        }
        case ScriptStep::Kind::screenshot:
          if (auto ok = shoot(s.arg); !ok) return fail(ok.error().message);
          next = true;
          break;
      }
      if (next) {
        ++i_;
        started_ = false;
      }
    }
    return {};
  }

 private:
  std::vector<ScriptStep> steps_;
  std::string name_;
  std::size_t i_ = 0;
  bool started_ = false;
  double t0_ = 0.0;
  std::uint64_t f0_ = 0;
  int phase_ = 0;
  ImVec2 mouse_{-1.0f, -1.0f};
  bool mouse_down_ = false;
  std::vector<int> held_, released_;
  std::string typing_;
};

// Tears down what run_gui set up, in order, however it returns.
struct GlfwSession {
  GLFWwindow* window = nullptr;
  bool imgui = false, glfw_backend = false, gl_backend = false;
  ~GlfwSession() {
    if (gl_backend) ImGui_ImplOpenGL3_Shutdown();
    if (glfw_backend) ImGui_ImplGlfw_Shutdown();
    if (imgui) ImGui::DestroyContext();
    if (window) glfwDestroyWindow(window);
    glfwTerminate();
  }
};

std::vector<WindowReport> window_reports() {
  std::vector<WindowReport> out;
  ImGuiContext& g = *ImGui::GetCurrentContext();
  for (ImGuiWindow* w : g.Windows) {
    if (!w->Active || w->Hidden || (w->Flags & ImGuiWindowFlags_ChildWindow) || (w->Flags & ImGuiWindowFlags_Tooltip)) continue;
    out.push_back({w->Name, w->Pos.x, w->Pos.y, w->Size.x, w->Size.y, w->ScrollMax.x, w->ScrollMax.y});
  }
  return out;
}

}  // namespace

Result<void> run_gui(app::Runtime& runtime, const GuiOptions& options) {
  const char* display = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  if ((display == nullptr || *display == '\0') && (wayland == nullptr || *wayland == '\0'))
    return std::unexpected(Error{ErrorCode::unsupported,
                                 "cannot open a window: no display (DISPLAY is not set; run under xvfb-run for a virtual one)"});
  if (!options.screenshot.empty() && options.frames <= 0 && options.script.empty())
    return std::unexpected(Error{ErrorCode::invalid_argument, "--screenshot needs --frames N (or a --script that takes it)"});
  glfwSetErrorCallback(on_glfw_error);
  GlfwSession session;
  if (!glfwInit()) return std::unexpected(Error{ErrorCode::unsupported, "cannot open a window: " + g_glfw_error});
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  session.window = glfwCreateWindow(options.width, options.height, "evtr", nullptr, nullptr);
  if (!session.window) return std::unexpected(Error{ErrorCode::unsupported, "cannot open an OpenGL 3.3 window: " + g_glfw_error});
  GLFWwindow* window = session.window;
  glfwMakeContextCurrent(window);
  glfwSwapInterval(0);  // our own cap paces the frames (Xvfb has no vsync)
  pin_gl_drivers();

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  session.imgui = true;
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // the layout is computed from the window size: nothing to remember
  ImGui::StyleColorsDark();
  ImGuiStyle& style = ImGui::GetStyle();
  style.WindowRounding = 0.0f;
  style.FrameRounding = 2.0f;
  style.WindowPadding = {6, 5};
  style.ItemSpacing = {6, 4};
  style.WindowMinSize = {16, 16};  // the status bar is thinner than the default 32
  session.glfw_backend = ImGui_ImplGlfw_InitForOpenGL(window, true);
  session.gl_backend = ImGui_ImplOpenGL3_Init("#version 330 core");
  if (!session.glfw_backend || !session.gl_backend)
    return std::unexpected(Error{ErrorCode::unsupported, "cannot set up Dear ImGui's GLFW or OpenGL 3 backend"});

  GuiApp app(runtime, options);
  ScriptRunner script(options.script, options.script_name);
  using clock = std::chrono::steady_clock;
  const auto t_start = clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(clock::now() - t_start).count(); };
  double last_frame_s = -1.0, last_input_s = -1e9, frame_ms_avg = 0.0, rate_avg = 0.0;
  std::uint64_t frame = 0;
  constexpr double kBusyPeriod = 1.0 / 60.0, kIdlePeriod = 1.0 / 4.0;
  bool pending_shot = false;
  fs::path pending_shot_path;

  while (!glfwWindowShouldClose(window)) {
    // The frame cap: 60 Hz while things change, 4 Hz idle; input wakes it early (still <= 60 Hz).
    const bool busy = script.active() || !options.screenshot.empty() || app.busy() || seconds() - last_input_s < 1.0;
    const double period = busy ? kBusyPeriod : kIdlePeriod;
    const double until = last_frame_s + period;
    if (const double now = seconds(); now < until) {
      if (busy) {
        std::this_thread::sleep_for(std::chrono::duration<double>(until - now));
      } else {
        glfwWaitEventsTimeout(until - now);
        if (seconds() < until - 1e-3) {  // woken early: input
          last_input_s = seconds();
          const double min_until = last_frame_s + kBusyPeriod;
          if (const double t = seconds(); t < min_until) std::this_thread::sleep_for(std::chrono::duration<double>(min_until - t));
        }
      }
    }
    glfwPollEvents();
    const double now_s = seconds();
    const double dt = last_frame_s < 0 ? 0.0 : now_s - last_frame_s;
    last_frame_s = now_s;
    const auto work0 = clock::now();

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    script.feed(io);
    ImGui::NewFrame();

    // Teleop keys come from ImGui's key state (so scripted keys drive as real ones do), not
    // while a text field has the keyboard; the pad from GLFW's gamepad API.
    TeleopKeys keys;
    if (!io.WantTextInput) {
      keys.forward = ImGui::IsKeyDown(GLFW_KEY_UP) || ImGui::IsKeyDown(GLFW_KEY_W);
      keys.back = ImGui::IsKeyDown(GLFW_KEY_DOWN) || ImGui::IsKeyDown(GLFW_KEY_S);
      keys.left = ImGui::IsKeyDown(GLFW_KEY_LEFT) || ImGui::IsKeyDown(GLFW_KEY_A);
      keys.right = ImGui::IsKeyDown(GLFW_KEY_RIGHT) || ImGui::IsKeyDown(GLFW_KEY_D);
    }
    GLFWgamepadstate pad;
    const bool have_pad = glfwJoystickIsGamepad(GLFW_JOYSTICK_1) && glfwGetGamepadState(GLFW_JOYSTICK_1, &pad);
    const char* pad_name = have_pad ? glfwGetGamepadName(GLFW_JOYSTICK_1) : nullptr;
    app.set_keys(keys, have_pad ? &pad : nullptr, pad_name ? pad_name : "");
    app.frame(now_s);

    ImGui::Render();
    int fb_w = 0, fb_h = 0;
    glfwGetFramebufferSize(window, &fb_w, &fb_h);
    glViewport(0, 0, fb_w, fb_h);
    glClearColor(0.08f, 0.08f, 0.10f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    ++frame;

    const auto shoot = [&](const fs::path& path) -> Result<void> {
      return write_png_rgba(path, fb_w, fb_h, read_pixels(fb_w, fb_h));
    };
    if (pending_shot) {
      pending_shot = false;
      if (auto ok = shoot(pending_shot_path); !ok) return ok;
    }
    const double work_ms = std::chrono::duration<double, std::milli>(clock::now() - work0).count();
    frame_ms_avg = frame == 1 ? work_ms : 0.9 * frame_ms_avg + 0.1 * work_ms;
    if (dt > 0) rate_avg = rate_avg == 0.0 ? 1.0 / dt : 0.9 * rate_avg + 0.1 / dt;
    app.set_frame_stats(frame_ms_avg, rate_avg, busy);

    FrameReport report;
    report.frame = frame;
    report.width = fb_w;
    report.height = fb_h;
    report.windows = window_reports();
    report.items = app.items();
    report.state_line = app.state_line();
    report.frame_ms = work_ms;
    report.snapshot = app.snapshot();

    if (!options.screenshot.empty() && options.frames > 0 && frame == static_cast<std::uint64_t>(options.frames))
      if (auto ok = shoot(options.screenshot); !ok) return ok;
    glfwSwapBuffers(window);

    if (options.on_frame && !options.on_frame(report)) break;
    if (script.active()) {
      // A screenshot step saves the next frame, which shows the state the steps before it made.
      auto ok = script.advance(report, now_s, [&](const fs::path& p) -> Result<void> {
        pending_shot = true;
        pending_shot_path = p;
        return {};
      });
      if (!ok) return ok;
      if (script.done() && !pending_shot && (options.frames <= 0 || frame >= static_cast<std::uint64_t>(options.frames))) break;
    } else if (options.frames > 0 && frame >= static_cast<std::uint64_t>(options.frames)) {
      break;
    }
  }
  return {};
}

}  // namespace evtr::ui
