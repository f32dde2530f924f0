// The GUI's panels (gui_app.hpp): a tiled layout computed from the window size, so that at
// 1280x800 every panel is on screen whole; lists that grow (maps, settings, log) scroll inside
// their panel.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>

#include <fmt/format.h>
#include <imgui.h>

#include "gui_app.hpp"
#include "evtr/ui/plot.hpp"

namespace evtr::ui {

namespace {

const ImVec4 kRed{0.85f, 0.15f, 0.15f, 1.0f};
const ImVec4 kGreen{0.35f, 0.85f, 0.45f, 1.0f};
const ImVec4 kAmber{1.0f, 0.75f, 0.2f, 1.0f};
const ImVec4 kGrey{0.6f, 0.6f, 0.65f, 1.0f};
constexpr const char* kMethods[] = {"event", "event-time", "odom"};
// Where the robot is believed to be when a repeat starts (docs/repeat.md, "Starting").
constexpr const char* kStartPriors[] = {"at start", "near node", "anywhere"};

ImVec4 state_colour(MissionState s) {
  switch (s) {
    case MissionState::teaching:
    case MissionState::repeating:
    case MissionState::localising: return kGreen;
    case MissionState::paused:
    case MissionState::lost: return kAmber;
    case MissionState::estop:
    case MissionState::fault: return kRed;
    default: return kGrey;
  }
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// What the robot does now, and why.
std::string describe(const app::RuntimeSnapshot& s) {
  std::string what;
  switch (s.state) {
    case MissionState::idle: what = "idle: nothing runs, the robot stands"; break;
    case MissionState::teaching:
      what = fmt::format("teaching {}: {} nodes, {}", s.map, s.nodes, s.teleop_active ? "driven by hand" : "recording");
      break;
    case MissionState::localising: what = fmt::format("localising on {}: matching against the map", s.map); break;
    case MissionState::repeating:
      what = fmt::format("repeating {}: goal {} of {}, lap {} of {}", s.map, std::max<std::int64_t>(s.goal, 0), s.nodes,
                         std::min(s.laps_completed + 1, s.laps), s.laps);
      break;
    case MissionState::paused: what = fmt::format("paused on {} at goal {}", s.map, s.goal); break;
    case MissionState::lost: what = fmt::format("lost on {}: stopped at goal {}", s.map, s.goal); break;
    case MissionState::finished: what = "finished"; break;
    case MissionState::estop: what = "e-stop: the robot is stopped (reset to clear)"; break;
    case MissionState::fault: what = "fault: the robot is stopped (reset to clear)"; break;
  }
  if (s.command.v_mps != 0.0 || s.command.w_radps != 0.0)
    what += fmt::format(", driving {:.2f} m/s {:+.2f} rad/s", s.command.v_mps, s.command.w_radps);
  return what;
}

// `text` cut to `width` pixels with "..." (the whole text is the item's tooltip).
void text_fit(const std::string& text, float width, const ImVec4* colour = nullptr) {
  std::string t = text;
  if (ImGui::CalcTextSize(t.c_str()).x > width) {
    std::size_t lo = 0, hi = t.size();
    while (lo + 1 < hi) {  // the longest prefix that fits with the ellipsis
      const std::size_t mid = (lo + hi) / 2;
      if (ImGui::CalcTextSize((t.substr(0, mid) + "...").c_str()).x <= width) lo = mid;
      else hi = mid;
    }
    t = t.substr(0, lo) + "...";
  }
  if (colour) ImGui::TextColored(*colour, "%s", t.c_str());
  else ImGui::TextUnformatted(t.c_str());
  if (t != text && ImGui::IsItemHovered()) ImGui::SetTooltip("%s", text.c_str());
}

std::string base_label(const char* label) {
  std::string s(label);
  if (const auto p = s.find("##"); p != std::string::npos) s.erase(p);
  return s;
}

void image_or_placeholder(const Texture& tex, bool have, ImVec2 size, const char* empty) {
  if (have && tex.width() > 0) {
    ImGui::Image(tex.id(), size);
  } else {
    const ImVec2 p = ImGui::GetCursorScreenPos();
    ImGui::Dummy(size);
    ImDrawList* dl = ImGui::GetWindowDrawList();
    dl->AddRectFilled(p, {p.x + size.x, p.y + size.y}, IM_COL32(30, 30, 38, 255));
    const ImVec2 ts = ImGui::CalcTextSize(empty);
    dl->AddText({p.x + (size.x - ts.x) * 0.5f, p.y + (size.y - ts.y) * 0.5f}, IM_COL32(150, 150, 160, 255), empty);
  }
}

}  // namespace

void GuiApp::note_item(const char* label, bool enabled, std::string text) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  items_.push_back({base_label(label), a.x, a.y, b.x - a.x, b.y - a.y, enabled, std::move(text)});
}

bool GuiApp::button(const char* label, bool enabled, ImVec2 size) {
  ImGui::BeginDisabled(!enabled);
  const bool pressed = ImGui::Button(label, size);
  ImGui::EndDisabled();
  note_item(label, enabled);
  return pressed && enabled;
}

bool GuiApp::begin_panel(const char* name, const ImVec2& pos, const ImVec2& size, bool title) {
  ImGui::SetNextWindowPos(pos, ImGuiCond_Always);
  ImGui::SetNextWindowSize(size, ImGuiCond_Always);
  ImGuiWindowFlags flags = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse |
                           ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoBringToFrontOnFocus;
  if (!title) flags |= ImGuiWindowFlags_NoTitleBar;
  return ImGui::Begin(name, nullptr, flags);
}

void GuiApp::layout(const ImVec2& d) {
  const float header_h = 64.0f, status_h = 24.0f;
  const float mid_y = header_h, mid_h = d.y - header_h - status_h;
  const float left_w = std::floor(d.x * 0.25f), center_w = std::floor(d.x * 0.42f);
  const float right_x = left_w + center_w, right_w = d.x - right_x;
  header_ = {{0, 0}, {d.x, header_h}};
  status_ = {{0, d.y - status_h}, {d.x, status_h}};
  const float src_h = std::floor(mid_h * 0.32f), teach_h = std::floor(mid_h * 0.31f);
  sources_ = {{0, mid_y}, {left_w, src_h}};
  teach_ = {{0, mid_y + src_h}, {left_w, teach_h}};
  params_ = {{0, mid_y + src_h + teach_h}, {left_w, mid_h - src_h - teach_h}};
  repeat_ = {{left_w, mid_y}, {center_w, mid_h}};
  const float maps_h = std::floor(mid_h * 0.64f);
  maps_ = {{right_x, mid_y}, {right_w, maps_h}};
  log_ = {{right_x, mid_y + maps_h}, {right_w, mid_h - maps_h}};
}

void GuiApp::frame(double now_s) {
  now_s_ = now_s;
  items_.clear();
  worker_.drain();
  snap_ = rt_.snapshot();
  take_snapshot_log();
  follow_control();
  if (snap_->state != last_state_) {
    last_state_ = snap_->state;
    refresh_maps();  // a run ended or began: a map may have appeared or grown
  } else if (now_s - maps_at_s_ > 2.0) {
    refresh_maps();
  }
  request_map(selected_map_);
  if (!snap_->map.empty() && snap_->state != MissionState::teaching) request_map(snap_->map);
  teleop(now_s);
  state_line_ = upper(to_string(snap_->state)) + "  " + describe(*snap_) + (snap_->reason.empty() ? "" : " -- " + snap_->reason);

  display_ = ImGui::GetIO().DisplaySize;
  layout(display_);
  header_panel();
  sources_panel();
  teach_panel();
  parameters_panel();
  repeat_panel();
  map_panel();
  log_panel();
  status_bar();
}

void GuiApp::header_panel() {
  begin_panel("##header", header_.pos, header_.size, false);
  const float estop_w = 150.0f, reset_w = 70.0f;
  ImGui::BeginGroup();
  const float width = header_.size.x - estop_w - reset_w - 36.0f;
  const std::string state = upper(to_string(snap_->state));
  ImGui::TextColored(state_colour(snap_->state), "%s", state.c_str());
  ImGui::SameLine();
  text_fit(describe(*snap_), width - ImGui::CalcTextSize(state.c_str()).x - 8.0f);
  note_item("state line", true);
  // Why: the mission's reason, or the last run's outcome between runs.
  if (snap_->reason.empty()) ImGui::TextDisabled("no reason reported");
  else text_fit(snap_->reason, width);
  note_item("reason", true);
  const bool mine = drives();
  const std::string control =
      mine ? "Control: this window drives"
           : holder_ ? fmt::format("Control: '{}' drives{} (this window watches; e-stop works from here)", holder_->client,
                                   holder_->silent ? ", silent" : "")
                     : std::string("Control: nobody drives (this window watches; e-stop works from here)");
  const ImVec4 control_colour = mine ? kGreen : kAmber;
  const float take_w = mine ? 0.0f : ImGui::CalcTextSize("Take control").x + 2.0f * ImGui::GetStyle().FramePadding.x + 8.0f;
  text_fit(control, width * 0.45f - take_w, &control_colour);
  note_item("control", true, control);
  if (!mine) {
    ImGui::SameLine();
    if (button("Take control", true)) take_control();
  }
  if (!last_refusal_.empty()) {
    ImGui::SameLine();
    text_fit("last refusal: " + last_refusal_, width * 0.55f - 8.0f, &kRed);
  }
  ImGui::EndGroup();

  ImGui::SetCursorPos({header_.size.x - estop_w - reset_w - 18.0f, 8.0f});
  ImGui::BeginDisabled(!allowed("reset") || !drives());
  const bool reset = ImGui::Button("Reset", {reset_w, 44.0f});
  ImGui::EndDisabled();
  note_item("Reset", allowed("reset") && drives());
  if (reset) post(app::ResetCommand{});
  ImGui::SameLine();
  // E-stop is always there and always works, from any front-end, in any state.
  ImGui::PushStyleColor(ImGuiCol_Button, ImVec4{0.75f, 0.08f, 0.08f, 1.0f});
  ImGui::PushStyleColor(ImGuiCol_ButtonHovered, ImVec4{0.9f, 0.15f, 0.15f, 1.0f});
  ImGui::PushStyleColor(ImGuiCol_ButtonActive, ImVec4{1.0f, 0.25f, 0.25f, 1.0f});
  const bool estop = ImGui::Button("E-STOP", {estop_w, 44.0f});
  ImGui::PopStyleColor(3);
  note_item("E-STOP", true);
  if (estop) post(app::EStopCommand{});
  ImGui::End();
}

void GuiApp::sources_panel() {
  begin_panel("Sources", sources_.pos, sources_.size);
  const auto& s = *snap_;
  const float w = ImGui::GetContentRegionAvail().x;
  text_fit(options_.devices, w, &kGrey);
  const bool cam_ok = s.camera.find("ok") != std::string::npos;
  text_fit("camera: " + (s.camera.empty() ? std::string("not connected (no run)") : s.camera), w, cam_ok ? &kGreen : &kGrey);
  ImGui::Text("  %.2f Mev/s, %.0f frames/s", s.event_rate_hz * 1e-6, s.frame_rate_hz);
  const bool base_ok = s.base.find("ok") != std::string::npos;
  text_fit("base: " + (s.base.empty() ? std::string("not connected (no run)") : s.base), w, base_ok ? &kGreen : &kGrey);
  ImGui::Text("  odometry %.2f m/s %+.2f rad/s", s.odometry.v_mps, s.odometry.w_radps);
  ImGui::TextDisabled("  battery: not reported by this base");
  ImGui::Text("real-time factor %.2f", s.realtime_factor);
  if (ImGui::BeginTable("queues", 4, ImGuiTableFlags_SizingStretchProp | ImGuiTableFlags_RowBg)) {
    ImGui::TableSetupColumn("queue");
    ImGui::TableSetupColumn("depth");
    ImGui::TableSetupColumn("pushed");
    ImGui::TableSetupColumn("dropped");
    ImGui::TableHeadersRow();
    for (const app::QueueStats& q : s.queues) {
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(q.name.c_str());
      ImGui::TableNextColumn();
      ImGui::Text("%zu/%zu", q.depth, q.capacity);
      ImGui::TableNextColumn();
      ImGui::Text("%llu", static_cast<unsigned long long>(q.pushed));
      ImGui::TableNextColumn();
      ImGui::TextColored(q.dropped > 0 && q.policy == "must-keep" ? kRed : ImVec4{1, 1, 1, 1}, "%llu",
                         static_cast<unsigned long long>(q.dropped));
    }
    if (s.queues.empty()) {
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::TextDisabled("(no run)");
    }
    ImGui::EndTable();
  }
  ImGui::End();
}

void GuiApp::teach_panel() {
  begin_panel("Teach", teach_.pos, teach_.size);
  const auto& s = *snap_;
  const bool may = drives();
  ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x * 0.55f);
  if (ImGui::InputText("map name", map_name_, sizeof map_name_)) map_name_edited_ = true;
  note_item("map name", true);
  ImGui::Checkbox("drive by hand (teleop)", &teach_teleop_);
  note_item("drive by hand (teleop)", true);
  if (button("Start teach", may && allowed("teach_start") && map_name_[0] != '\0'))
    post(app::TeachStartCommand{map_name_, teach_teleop_});
  ImGui::SameLine();
  if (button("Stop teach", may && allowed("teach_stop"))) post(app::TeachStopCommand{});
  ImGui::SameLine();
  if (s.state == MissionState::teaching) ImGui::TextColored(kGreen, "%zu nodes", s.nodes);
  else ImGui::TextDisabled("not teaching");
  ImGui::TextWrapped("Teleop: hold arrows or WASD, or a gamepad's LB (dead-man) and the sticks");
  if (pad_) {
    const bool held = pad_->buttons[kDeadmanButton] == GLFW_PRESS;
    ImGui::TextColored(held ? kGreen : kGrey, "gamepad %s: LB %s", pad_name_.c_str(), held ? "held (sticks drive)" : "released");
  } else {
    ImGui::TextDisabled("gamepad: none connected");
  }
  const bool can = allowed("teleop");
  ImGui::TextColored(intent_.active ? kGreen : kGrey, "asking %.2f m/s %+.2f rad/s%s", intent_.v_mps, intent_.w_radps,
                     intent_.active && !can ? " (teleop not allowed now)" : "");
  ImGui::TextColored(s.teleop_active ? kGreen : kGrey, "teleop %s; %llu sent, 20 Hz held",
                     s.teleop_active ? "in force" : "not in force", static_cast<unsigned long long>(repeater_.sent()));
  const auto& lim = config_.control.limits;
  text_fit(fmt::format("limits {:.2f} m/s {:.2f} rad/s (base {:.1f} m/s {:.1f} rad/s {:.1f} m/s^2)", teleop_limits_.v_max_mps,
                       teleop_limits_.w_max_radps, lim.v_max_mps, lim.w_max_radps, lim.a_max_mps2),
           ImGui::GetContentRegionAvail().x, &kGrey);
  ImGui::End();
}

void GuiApp::parameters_panel() {
  begin_panel("Parameters", params_.pos, params_.size);
  ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x * 0.4f);
  ImGui::InputTextWithHint("##filter", "filter", filter_, sizeof filter_, ImGuiInputTextFlags_AutoSelectAll);
  note_item("filter", true);
  ImGui::SameLine();
  ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x - 44.0f);
  ImGui::InputText("##save path", save_path_, sizeof save_path_);
  note_item("save path", true);
  ImGui::SameLine();
  if (button("Save", save_path_[0] != '\0')) save_config();
  const float status_h = ImGui::GetTextLineHeightWithSpacing() * 2.0f;
  ImGui::BeginChild("settings", {0, ImGui::GetContentRegionAvail().y - status_h}, true);
  if (ImGui::BeginTable("settings table", 2, ImGuiTableFlags_SizingStretchProp | ImGuiTableFlags_RowBg)) {
    ImGui::TableSetupColumn("key", ImGuiTableColumnFlags_WidthStretch, 0.62f);
    ImGui::TableSetupColumn("value", ImGuiTableColumnFlags_WidthStretch, 0.38f);
    SettingRow* to_apply = nullptr;  // applied after the loop: applying rebuilds the rows
    for (SettingRow& row : settings_) {
      if (filter_[0] != '\0' && row.key.find(filter_) == std::string::npos) continue;
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      if (row.live) ImGui::TextColored(kGreen, "%s", row.key.c_str());
      else ImGui::TextUnformatted(row.key.c_str());
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s%s", row.comment.c_str(), row.live ? " (changes live)" : " (next start)");
      ImGui::TableNextColumn();
      char buf[128];
      std::snprintf(buf, sizeof buf, "%s", row.edit.c_str());
      ImGui::SetNextItemWidth(-1);
      ImGui::PushID(row.key.c_str());
      const bool entered = ImGui::InputText("##v", buf, sizeof buf, ImGuiInputTextFlags_EnterReturnsTrue | ImGuiInputTextFlags_AutoSelectAll);
      note_item(row.key.c_str(), true);
      row.edit = buf;
      if (entered || (ImGui::IsItemDeactivated() && row.edit != row.value)) to_apply = &row;
      ImGui::PopID();
    }
    ImGui::EndTable();
    if (to_apply) apply_setting(*to_apply);
  }
  ImGui::EndChild();
  ImGui::PushTextWrapPos(0.0f);
  if (params_status_.empty()) ImGui::TextDisabled("green: changes live (set_param); Enter applies, the config's rules check");
  else ImGui::TextUnformatted(params_status_.c_str());
  ImGui::PopTextWrapPos();
  ImGui::End();
}

void GuiApp::repeat_panel() {
  begin_panel("Repeat", repeat_.pos, repeat_.size);
  const auto& s = *snap_;
  const bool may = drives();
  ImGui::Text("map: %s", selected_map_.empty() ? "(none: teach one, or pick one in Maps)" : selected_map_.c_str());
  ImGui::SetNextItemWidth(100);
  ImGui::Combo("method", &method_, kMethods, 3);
  ImGui::SameLine();
  ImGui::SetNextItemWidth(70);
  if (ImGui::InputInt("laps", &laps_, 1)) laps_ = std::clamp(laps_, 1, 1000);
  ImGui::SameLine();
  ImGui::SetNextItemWidth(60);
  ImGui::InputFloat("m/s", &speed_mps_, 0.0f, 0.0f, "%.2f");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("repeat speed (0: the teach's)");
  ImGui::SameLine();
  ImGui::Checkbox("global localisation", &global_localisation_);
  note_item("global localisation", true);
  ImGui::SetNextItemWidth(110);
  ImGui::Combo("start", &start_prior_, kStartPriors, 3);
  note_item("start", true, kStartPriors[start_prior_]);
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("where the robot is: at the route's start (within localise.start_radius_m), near a node, or anywhere");
  if (start_prior_ == 1) {
    ImGui::SameLine();
    ImGui::SetNextItemWidth(90);
    if (ImGui::InputInt("node##near", &near_node_, 1)) near_node_ = std::max(0, near_node_);
    note_item("node##near", true, std::to_string(near_node_));
  }
  if (button("Start repeat", may && allowed("repeat_start") && !selected_map_.empty())) {
    app::RepeatStartCommand c;
    c.map = selected_map_;
    c.method = kMethods[method_];
    c.seed = static_cast<std::uint64_t>(seed_);
    c.laps = static_cast<std::uint32_t>(laps_);
    c.global_localisation = global_localisation_;
    c.speed_mps = std::max(0.0, static_cast<double>(speed_mps_));
    c.start = start_prior_ == 0 ? "at-start" : start_prior_ == 2 ? "anywhere" : fmt::format("near:{}", near_node_);
    post(c);
  }
  ImGui::SameLine();
  if (button("Pause", may && allowed("pause"))) post(app::PauseCommand{});
  ImGui::SameLine();
  if (button("Resume", may && allowed("resume"))) post(app::ResumeCommand{});
  ImGui::SameLine();
  if (button("Abort", may && allowed("abort"))) post(app::AbortCommand{});

  const bool repeating = s.state == MissionState::repeating || s.state == MissionState::paused || s.state == MissionState::lost ||
                         s.state == MissionState::localising || (s.match.has_value() && !s.run.empty());
  const float progress = s.nodes > 0 && s.goal >= 0 ? static_cast<float>(s.goal) / static_cast<float>(std::max<std::size_t>(s.nodes - 1, 1)) : 0.0f;
  const std::string overlay = repeating ? fmt::format("goal {} of {}, lap {}/{}", std::max<std::int64_t>(s.goal, 0), s.nodes,
                                                      std::min(s.laps_completed + 1, s.laps), s.laps)
                                        : std::string("no repeat");
  ImGui::ProgressBar(repeating ? std::clamp(progress, 0.0f, 1.0f) : 0.0f, {-1, 0}, overlay.c_str());

  // The live frame beside the matched teach frame.
  const float img_w = (ImGui::GetContentRegionAvail().x - 6.0f) * 0.5f;
  const ImVec2 img{img_w, img_w * 9.0f / 16.0f};
  if (s.frame && s.frame.get() != live_tex_for_) {
    live_tex_.upload(*s.frame);
    live_tex_for_ = s.frame.get();
    live_frame_ = s.frame;  // keeps the pointer valid for the comparison
  }
  std::shared_ptr<const LoadedMap> map = loaded(s.map);
  // The best candidate: Correction::best_node is a node id; its index in the window.
  std::int64_t best = -1;
  std::size_t best_index = SIZE_MAX;
  const bool hypotheses = s.localisation && !s.localisation->best.empty();
  if (hypotheses) {
    shown_hypothesis_ = std::clamp(shown_hypothesis_, 0, static_cast<int>(s.localisation->best.size()) - 1);
    best = s.localisation->best[static_cast<std::size_t>(shown_hypothesis_)].node;
  } else if (s.match && s.state != MissionState::localising) {
    for (std::size_t j = 0; j < s.match->nodes.size(); ++j)
      if (s.match->nodes[j] == s.match->correction.best_node) best_index = j;
    if (best_index != SIZE_MAX) best = s.match->nodes[best_index];
  }
  if (map && best >= 0 && static_cast<std::size_t>(best) < map->map.frames.size() && (best != teach_tex_for_ || teach_tex_map_ != map->name)) {
    teach_tex_.upload(map->map.frames[static_cast<std::size_t>(best)]);
    teach_tex_for_ = best;
    teach_tex_map_ = map->name;
  }
  ImGui::BeginGroup();
  ImGui::TextUnformatted(s.state == MissionState::teaching ? "newest teach node" : "live frame");
  image_or_placeholder(live_tex_, s.frame != nullptr, img, "no frame yet");
  ImGui::EndGroup();
  ImGui::SameLine();
  ImGui::BeginGroup();
  if (hypotheses) ImGui::Text("hypothesis %d: stored frame of node %lld", shown_hypothesis_ + 1, static_cast<long long>(best));
  else if (best >= 0) ImGui::Text("matched teach frame: node %lld", static_cast<long long>(best));
  else ImGui::TextUnformatted("matched teach frame");
  note_item("matched node", true, best >= 0 ? std::to_string(best) : std::string());
  image_or_placeholder(teach_tex_, best >= 0 && teach_tex_for_ == best && map != nullptr, img, map || best < 0 ? "no match yet" : "loading map");
  ImGui::EndGroup();

  if (s.localisation) {
    localisation_block(*s.localisation);
    ImGui::End();
    return;
  }

  // Every candidate's correlation curve, the chosen peak as a vertical line.
  PlotSpec corr;
  corr.x_label = "offset d (compressed columns); yellow: best node, line: its peak";
  if (s.match && s.match->curves.candidates > 0) {
    const auto& c = s.match->curves;
    const std::size_t bi = best_index;
    for (int j = 0; j < c.candidates; ++j) {
      const bool is_best = static_cast<std::size_t>(j) == bi;
      const float t = c.candidates > 1 ? static_cast<float>(j) / static_cast<float>(c.candidates - 1) : 0.0f;
      const ImU32 col = is_best ? IM_COL32(255, 215, 0, 255)
                                : ImGui::ColorConvertFloat4ToU32({0.25f + 0.35f * t, 0.55f, 1.0f - 0.5f * t, 0.75f});
      corr.lines.push_back({c.curve(j), static_cast<double>(-c.half), 1.0, col, is_best ? 2.5f : 1.2f, false});
    }
    // Drawn last so it lies on top.
    if (bi < static_cast<std::size_t>(c.candidates)) std::rotate(corr.lines.begin() + static_cast<std::ptrdiff_t>(bi), corr.lines.begin() + static_cast<std::ptrdiff_t>(bi) + 1, corr.lines.end());
    if (bi < s.match->matches.size()) corr.markers.push_back({s.match->matches[bi].offset_subpx});
  }
  plot("correlation", {ImGui::GetContentRegionAvail().x, 150.0f}, corr);
  note_item("correlation", true);

  // Per window node: offset, score, along-path weight.
  const float stats_h = ImGui::GetTextLineHeightWithSpacing() * 3.2f;
  const float table_h = ImGui::GetContentRegionAvail().y - stats_h;
  if (ImGui::BeginTable("candidates", 6, ImGuiTableFlags_SizingStretchProp | ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY, {0, table_h})) {
    ImGui::TableSetupScrollFreeze(0, 1);
    ImGui::TableSetupColumn("node", ImGuiTableColumnFlags_WidthStretch, 1.3f);  // room for " T" (turning)
    for (const char* h : {"offset d", "angle deg", "rho", "score", "weight"}) ImGui::TableSetupColumn(h, ImGuiTableColumnFlags_WidthStretch, 1.0f);
    ImGui::TableHeadersRow();
    if (s.match) {
      const auto& m = *s.match;
      for (std::size_t j = 0; j < m.matches.size() && j < m.nodes.size(); ++j) {
        ImGui::TableNextRow();
        if (j == best_index) ImGui::TableSetBgColor(ImGuiTableBgTarget_RowBg1, IM_COL32(90, 80, 20, 160));
        ImGui::TableNextColumn();
        const bool turning = map && m.nodes[j] < map->map.nodes.size() && map->map.nodes[m.nodes[j]].kind == NodeKind::turning;
        ImGui::Text("%u%s", m.nodes[j], turning ? " T" : "");
        ImGui::TableNextColumn();
        ImGui::Text("%+.2f", m.matches[j].offset_subpx);
        ImGui::TableNextColumn();
        ImGui::Text("%+.2f", m.matches[j].theta_rad * 180.0 / std::numbers::pi);
        ImGui::TableNextColumn();
        ImGui::Text("%.0f", m.matches[j].rho);
        ImGui::TableNextColumn();
        ImGui::Text("%.3f", m.matches[j].score);
        ImGui::TableNextColumn();
        ImGui::Text("%.3f", j < m.weights.size() ? m.weights[j] : 0.0);
      }
    }
    ImGui::EndTable();
  }

  // XTE in the simulator: the robot's true position against the teach's true path.
  if (map && map->truth && s.truth && s.seq != xte_seq_ && (s.state == MissionState::repeating || s.state == MissionState::localising)) {
    xte_seq_ = s.seq;
    if (xte_run_ != s.run) {
      xte_cm_.clear();
      xte_run_ = s.run;
    }
    xte_cm_.push_back(static_cast<float>(100.0 * map->truth->nearest(s.truth->t()).distance_m));
    while (xte_cm_.size() > 2000) xte_cm_.pop_front();
  }
  if (s.match) {
    const auto& c = s.match->correction;
    ImGui::Text("u %.2f  dtheta %+.2f deg  drho %+.3f nodes  %s", c.u, c.dtheta_rad * 180.0 / std::numbers::pi, c.drho,
                c.applied ? "applied" : "not applied");
  } else {
    ImGui::TextDisabled("no match yet");
  }
  ImGui::Text("corrections %.0f /s   match latency p50 %.0f us, p99 %.0f us", s.correction_rate_hz, s.match_latency_p50_us,
              s.match_latency_p99_us);
  if (!xte_cm_.empty()) {
    const float mx = *std::max_element(xte_cm_.begin(), xte_cm_.end());
    ImGui::Text("cross-track error %.1f cm (max %.1f cm this run)", xte_cm_.back(), mx);
  } else {
    ImGui::TextDisabled(map && map->truth ? "cross-track error: when a repeat runs" : "cross-track error: simulator maps only");
  }
  ImGui::End();
}

// Global localisation while a repeat starts: how far it has crept, and the best hypotheses, each
// with its stored frame (shown above beside the live frame) and a button that starts there.
void GuiApp::localisation_block(const app::LocalisationSnapshot& l) {
  const float frac = l.max_creep_m > 0.0 ? static_cast<float>(std::clamp(l.crept_m / l.max_creep_m, 0.0, 1.0)) : 0.0f;
  const std::string overlay =
      l.max_creep_m > 0.0 ? fmt::format("localising ({} start, {} hypotheses): crept {:.2f} of at most {:.1f} m", l.prior,
                                        l.hypotheses, l.crept_m, l.max_creep_m)
                          : fmt::format("localising ({} start, {} hypotheses)", l.prior, l.hypotheses);
  ImGui::ProgressBar(frac, {-1, 0}, overlay.c_str());
  note_item("localisation progress", true, overlay);
  if (l.refused) {
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4{1.0f, 0.7f, 0.3f, 1.0f});
    ImGui::TextWrapped("Not localised: the hypotheses did not separate (margin %.3f < %.3f). Compare the live frame with each "
                       "stored frame; start where the robot is, or abort.", l.margin, l.margin_needed);
    ImGui::PopStyleColor();
  } else {
    ImGui::Text("%d frames scored, margin %.3f (needs %.3f), best score needs %.2f", l.frames, l.margin, l.margin_needed, l.min_score);
  }
  const bool may = drives() && allowed("localise_at");
  if (ImGui::BeginTable("hypotheses", 3, ImGuiTableFlags_SizingStretchProp | ImGuiTableFlags_RowBg)) {
    ImGui::TableSetupColumn("hypothesis", ImGuiTableColumnFlags_WidthStretch, 1.2f);
    ImGui::TableSetupColumn("mean score", ImGuiTableColumnFlags_WidthStretch, 1.0f);
    ImGui::TableSetupColumn("", ImGuiTableColumnFlags_WidthStretch, 1.6f);
    ImGui::TableHeadersRow();
    for (std::size_t i = 0; i < l.best.size(); ++i) {
      const Hypothesis& h = l.best[i];
      ImGui::TableNextRow();
      if (static_cast<int>(i) == shown_hypothesis_) ImGui::TableSetBgColor(ImGuiTableBgTarget_RowBg1, IM_COL32(90, 80, 20, 160));
      ImGui::TableNextColumn();
      const std::string show = fmt::format("node {}##show{}", h.node, i);
      if (ImGui::Selectable(show.c_str(), static_cast<int>(i) == shown_hypothesis_)) shown_hypothesis_ = static_cast<int>(i);
      note_item(show.c_str(), true, fmt::format("{:.3f}", h.score));
      ImGui::TableNextColumn();
      ImGui::Text("%.3f", h.score);
      ImGui::TableNextColumn();
      // Shown as "Start at node N"; a script clicks it as "start hypothesis K" (the node is not known in advance).
      const std::string start = fmt::format("Start at node {}##at{}", h.node, i);
      ImGui::BeginDisabled(!may);
      const bool pressed = ImGui::Button(start.c_str());
      ImGui::EndDisabled();
      note_item(fmt::format("start hypothesis {}", i + 1).c_str(), may, std::to_string(h.node));
      if (pressed && may) post(app::LocaliseAtCommand{h.node});
    }
    ImGui::EndTable();
  }
}

void GuiApp::map_panel() {
  begin_panel("Maps", maps_.pos, maps_.size);
  ImGui::TextDisabled("%s", rt_.maps_dir().string().c_str());
  ImGui::BeginChild("map list", {0, 78}, true);
  for (const app::MapSummary& m : maps_list_) {
    const std::string label = m.error.empty()
                                  ? fmt::format("{:<14} {:>4} nodes {:>6.1f} m  {}{}{}", m.name, m.nodes, m.length_m, m.world,
                                                m.route.empty() ? "" : "/", m.route)
                                  : fmt::format("{:<14} does not load: {}", m.name, m.error);
    ImGui::PushID(m.name.c_str());
    if (!m.error.empty()) ImGui::PushStyleColor(ImGuiCol_Text, kRed);
    if (ImGui::Selectable(label.c_str(), selected_map_ == m.name) && m.error.empty()) {
      selected_map_ = m.name;
      selected_node_ = -1;
    }
    if (!m.error.empty()) ImGui::PopStyleColor();
    note_item(m.name.c_str(), m.error.empty());
    ImGui::PopID();
  }
  if (maps_list_.empty()) ImGui::TextDisabled(maps_pending_ ? "listing..." : "no maps yet: teach one");
  ImGui::EndChild();

  std::shared_ptr<const LoadedMap> map = loaded(selected_map_);
  if (map && selected_node_ < 0 && !map->map.nodes.empty()) selected_node_ = 0;  // a new map shows its first node
  const float info_h = 118.0f;
  const ImVec2 canvas_size{ImGui::GetContentRegionAvail().x, ImGui::GetContentRegionAvail().y - info_h};
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("route", canvas_size);
  note_item("route", true);
  const bool clicked = ImGui::IsItemClicked();
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->AddRectFilled(origin, {origin.x + canvas_size.x, origin.y + canvas_size.y}, IM_COL32(24, 24, 30, 255));
  if (map && map->error.empty() && !map->map.nodes.empty()) {
    const auto& nodes = map->map.nodes;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const MapNode& n : nodes) {
      x0 = std::min(x0, n.T_odom_base.x_m);
      x1 = std::max(x1, n.T_odom_base.x_m);
      y0 = std::min(y0, n.T_odom_base.y_m);
      y1 = std::max(y1, n.T_odom_base.y_m);
    }
    // Equal scale on both axes, centred, y up.
    const double span = std::max({x1 - x0, y1 - y0, 1.0});
    const float pad = 14.0f;
    const double scale = std::min((canvas_size.x - 2 * pad) / std::max(x1 - x0, span * 1e-3),
                                  (canvas_size.y - 2 * pad) / std::max(y1 - y0, span * 1e-3));
    const float cx = origin.x + canvas_size.x * 0.5f, cy = origin.y + canvas_size.y * 0.5f;
    const double mx = (x0 + x1) * 0.5, my = (y0 + y1) * 0.5;
    const auto to_px = [&](const Pose2& p) {
      return ImVec2{cx + static_cast<float>((p.x_m - mx) * scale), cy - static_cast<float>((p.y_m - my) * scale)};
    };
    std::vector<ImVec2> pts;
    pts.reserve(nodes.size());
    for (const MapNode& n : nodes) pts.push_back(to_px(n.T_odom_base));
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), IM_COL32(110, 140, 200, 255), ImDrawFlags_None, 1.5f);
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      items_.push_back({fmt::format("node {}", i), pts[i].x - 3.0f, pts[i].y - 3.0f, 6.0f, 6.0f, true, {}});
      if (nodes[i].kind == NodeKind::turning) dl->AddCircle(pts[i], 4.5f, IM_COL32(255, 140, 40, 255), 10, 1.5f);
      else dl->AddCircleFilled(pts[i], 2.2f, IM_COL32(180, 200, 240, 255));
    }
    dl->AddCircleFilled(pts.front(), 4.0f, IM_COL32(80, 220, 100, 255));
    // The goal of a repeat of this map.
    if (snap_->map == map->name && snap_->goal >= 0 && static_cast<std::size_t>(snap_->goal) < pts.size())
      dl->AddCircle(pts[static_cast<std::size_t>(snap_->goal)], 7.0f, IM_COL32(255, 215, 0, 255), 16, 2.0f);
    if (clicked) {
      const ImVec2 m = ImGui::GetIO().MousePos;
      float best = 12.0f * 12.0f;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        const float d2 = (pts[i].x - m.x) * (pts[i].x - m.x) + (pts[i].y - m.y) * (pts[i].y - m.y);
        if (d2 < best) {
          best = d2;
          selected_node_ = static_cast<int>(i);
        }
      }
    }
    if (selected_node_ >= 0 && static_cast<std::size_t>(selected_node_) < pts.size())
      dl->AddCircle(pts[static_cast<std::size_t>(selected_node_)], 6.0f, IM_COL32(255, 255, 255, 255), 16, 2.0f);
    dl->AddText({origin.x + 4, origin.y + 2}, IM_COL32(160, 160, 170, 255),
                fmt::format("{}: {} nodes, {} turning (orange rings), {:.1f} m", map->name, nodes.size(), map->turning,
                            map->map.length_m()).c_str());
    dl->AddText({origin.x + 4, origin.y + 2 + ImGui::GetFontSize()}, IM_COL32(120, 120, 130, 255),
                "click a node for its frame and pose; ring: the goal");
  } else {
    const bool teaching_it = snap_->state == MissionState::teaching && snap_->map == selected_map_;
    const char* msg = selected_map_.empty() ? "no map selected"
                      : teaching_it         ? "being taught: its route shows when the teach ends"
                      : map                 ? map->error.c_str()
                                            : "loading...";
    dl->AddText({origin.x + 6, origin.y + 6}, IM_COL32(160, 160, 170, 255), msg);
  }

  // The selected node: its stored frame and pose.
  const bool have_node = map && selected_node_ >= 0 && static_cast<std::size_t>(selected_node_) < map->map.frames.size();
  if (have_node && (node_tex_for_ != selected_node_ || node_tex_map_ != map->name)) {
    node_tex_.upload(map->map.frames[static_cast<std::size_t>(selected_node_)]);
    node_tex_for_ = selected_node_;
    node_tex_map_ = map->name;
  }
  const ImVec2 img{info_h * 16.0f / 9.0f - 12.0f, info_h - 12.0f};
  image_or_placeholder(node_tex_, have_node, img, "click a node");
  ImGui::SameLine();
  ImGui::BeginGroup();
  if (have_node) {
    const MapNode& n = map->map.nodes[static_cast<std::size_t>(selected_node_)];
    const std::string title = fmt::format("node {}{}", n.id, n.kind == NodeKind::turning ? " (turning)" : "");
    ImGui::TextUnformatted(title.c_str());
    note_item("node info", true, title);
    ImGui::Text("t %.3f s", static_cast<double>(n.t_us) * 1e-6);
    ImGui::Text("x %.3f m", n.T_odom_base.x_m);
    ImGui::Text("y %.3f m", n.T_odom_base.y_m);
    ImGui::Text("yaw %.1f deg", n.T_odom_base.yaw_rad * 180.0 / std::numbers::pi);
    ImGui::TextDisabled("odometry frame");
  } else {
    ImGui::TextDisabled("no node selected");
  }
  ImGui::EndGroup();
  ImGui::End();
}

void GuiApp::log_panel() {
  begin_panel("Log", log_.pos, log_.size);
  ImGui::BeginChild("log lines", {0, 0}, false, ImGuiWindowFlags_HorizontalScrollbar);
  for (const GuiLogLine& l : log_lines_) {
    const ImVec4 c = l.level == "error" ? kRed : l.level == "warn" ? kAmber : kGrey;
    ImGui::TextColored(c, "%8.2f %-5s %s", l.t_s, l.level.c_str(), l.message.c_str());
  }
  if (ImGui::GetScrollY() >= ImGui::GetScrollMaxY() - 4.0f) ImGui::SetScrollHereY(1.0f);
  ImGui::EndChild();
  ImGui::End();
}

void GuiApp::status_bar() {
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, {6.0f, 3.0f});
  begin_panel("##status", status_.pos, status_.size, false);
  ImGui::PopStyleVar();
  const auto& s = *snap_;
  text_fit(fmt::format("frame {:.2f} ms  {:.0f} Hz ({})   snapshot #{}  t {:.1f} s   maps {}   {}", frame_ms_, rate_hz_,
                       busy_mode_ ? "active: 60 Hz cap" : "idle: 4 Hz", s.seq, static_cast<double>(s.t_us) * 1e-6,
                       rt_.maps_dir().string(), s.run.empty() ? "" : "run " + s.run),
           ImGui::GetContentRegionAvail().x);
  note_item("status", true);
  ImGui::End();
}

}  // namespace evtr::ui
