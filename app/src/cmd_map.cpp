// evtr map info / validate / build: inspect, check and rebuild topometric maps (docs/map-format.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <optional>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/logs.hpp"
#include "evtr/app/teach_pipeline.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/map/teach_recorder.hpp"
#include "progress.hpp"

namespace evtr::cli {

namespace {

namespace fs = std::filesystem;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

const char* window_name(FrameWindow w) { return w == FrameWindow::count ? "count" : "time"; }
const char* values_name(FrameValues v) { return v == FrameValues::zero_one ? "zero_one" : "signed"; }

// ---------------------------------------------------------------------------------------------
// evtr map info

struct InfoOptions {
  std::string map;
  bool json = false;
};

int run_info(const InfoOptions& opt, const GlobalOptions& global) {
  if (auto config = effective_config(global); !config) return report(config.error());
  auto m = read_map_nodes(opt.map);
  if (!m) return report(m.error());
  const MapParameters& p = m->parameters;
  const double duration_s = m->nodes.size() > 1 ? to_seconds(m->nodes.back().t_us - m->nodes.front().t_us) : 0.0;
  if (opt.json) {
    nlohmann::json j{{"map", opt.map},
                     {"format_version", p.format_version},
                     {"complete", p.complete},
                     {"nodes", m->nodes.size()},
                     {"turning_nodes", m->turning_nodes()},
                     {"length_m", m->length_m()},
                     {"duration_s", duration_s},
                     {"sensor", {{"width", p.sensor.width}, {"height", p.sensor.height}}},
                     {"binning", p.binning},
                     {"frame", {{"width", p.frame.width}, {"height", p.frame.height}}},
                     {"window", window_name(p.window)},
                     {"n_events", p.n_events},
                     {"stride_events", p.stride_events},
                     {"time_window_us", p.time_window_us},
                     {"time_stride_us", p.time_stride_us},
                     {"values", values_name(p.values)},
                     {"compress", p.compress},
                     {"fov_deg", p.fov_rad * kDegPerRad},
                     {"delta_d_m", p.delta_d_m},
                     {"delta_alpha_deg", p.delta_alpha_rad * kDegPerRad},
                     {"files", {{"teach_events", p.files.teach_events}, {"odometry", p.files.odometry},
                                {"groundtruth", p.files.groundtruth}}}};
    std::puts(j.dump().c_str());
    return 0;
  }
  fmt::print("map {}\n", opt.map);
  fmt::print("  format      version {}, {}\n", p.format_version,
             p.complete ? "complete" : "INCOMPLETE (the teach did not finish; nodes up to the last complete one)");
  fmt::print("  nodes       {} ({} turning), {:.2f} m, {:.1f} s\n", m->nodes.size(), m->turning_nodes(), m->length_m(),
             duration_s);
  fmt::print("  frames      {}x{} from a {}x{} sensor, binning {}\n", p.frame.width, p.frame.height, p.sensor.width,
             p.sensor.height, p.binning);
  if (p.window == FrameWindow::count)
    fmt::print("  window      count: N = {} events, M = {} events\n", p.n_events, p.stride_events);
  else
    fmt::print("  window      time: {} us, stride {} us\n", p.time_window_us, p.time_stride_us);
  fmt::print("  matching    values {}, C_k = {}, FOV {:.1f} deg\n", values_name(p.values), p.compress, p.fov_rad * kDegPerRad);
  fmt::print("  teach       Delta_d = {} m, Delta_alpha = {:.1f} deg\n", p.delta_d_m, p.delta_alpha_rad * kDegPerRad);
  if (!p.files.teach_events.empty()) fmt::print("  events      {}\n", p.files.teach_events);
  if (!p.files.odometry.empty()) fmt::print("  odometry    {}\n", p.files.odometry);
  if (!p.files.groundtruth.empty()) fmt::print("  groundtruth {}\n", p.files.groundtruth);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// evtr map validate

struct ValidateOptions {
  std::string map;
  bool json = false;
};

int run_validate(const ValidateOptions& opt, const GlobalOptions& global) {
  if (auto config = effective_config(global); !config) return report(config.error());
  const MapReport r = validate_map(opt.map);
  if (opt.json) {
    nlohmann::json issues = nlohmann::json::array();
    for (const auto& i : r.issues)
      issues.push_back({{"severity", i.severity == IssueSeverity::error ? "error" : "warning"},
                        {"file", i.file},
                        {"line", i.line},
                        {"message", i.message}});
    nlohmann::json j{{"map", opt.map},    {"nodes", r.nodes},      {"complete", r.complete},
                     {"errors", r.errors()}, {"warnings", r.warnings()}, {"issues", issues}};
    std::puts(j.dump().c_str());
  } else {
    for (const auto& i : r.issues) std::puts(i.to_string().c_str());
    fmt::print("{}: {} nodes, {} errors, {} warnings{}\n", opt.map, r.nodes, r.errors(), r.warnings(),
               r.errors() == 0 ? (r.complete ? "" : " (incomplete teach: loads up to the last complete node)") : "");
  }
  if (r.errors() > 0)
    return report({ErrorCode::format, fmt::format("{}: {} errors: the map does not load", opt.map, r.errors())});
  return 0;
}

// ---------------------------------------------------------------------------------------------
// evtr map build

struct BuildOptions {
  std::string events, odom, groundtruth, out;
  std::int64_t n_events = 0;  // 0: from config
  std::int64_t stride = 0;
  int binning = 0;
  std::string values, window;  // empty: from config
  double delta_d_m = 0.2;
  double delta_alpha_deg = 15.0;
  bool force = false;
  bool copy_inputs = false;
};

int run_build(const BuildOptions& opt, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  app::Config& c = *config;
  if (opt.n_events > 0) c.frames.n_events = opt.n_events;
  if (opt.stride > 0) c.frames.stride_events = opt.stride;
  if (opt.binning > 0) c.frames.binning = opt.binning;
  if (opt.values == "zero_one") c.frames.values = FrameValues::zero_one;
  if (opt.values == "signed") c.frames.values = FrameValues::signed_pm1;
  if (opt.window == "count") c.frames.window = app::WindowKind::count;
  if (opt.window == "time") c.frames.window = app::WindowKind::time;
  if (auto ok = app::validate(c, "options"); !ok) return report(ok.error());

  // The recording is replayed through the teach pipeline, as `evtr teach --source file:` does
  // (a test checks they make the same map).
  auto dev = app::make_file_devices(app::RecordingFiles{opt.events, opt.odom, {}}, {false, c.open_options()});
  if (!dev) return report(dev.error());
  app::Devices& recording = **dev;
  auto binning = Binning::make(recording.sensor(), c.frames.binning);
  if (!binning) return report(binning.error());

  c.teach.delta_d_m = opt.delta_d_m;
  c.teach.delta_alpha_deg = opt.delta_alpha_deg;
  const MapParameters p = c.map_parameters(recording.sensor(), binning->frame());

  MapWriterOptions wo;
  wo.overwrite = opt.force;
  wo.config_yaml = app::dump_config(c);
  auto writer = MapWriter::create(opt.out, p, wo);
  if (!writer) return report(writer.error());
  auto pipeline = app::TeachPipeline::make(p, *binning, {}, [&](app::TaughtNode&& n) { return writer->append(n.node, n.frame.view()); });
  if (!pipeline) return report(pipeline.error());

  std::optional<Error> failure;
  const auto sink = [&](std::span<const Event> ev, const app::OdometrySpan& odometry) {
    if (failure) return;
    if (auto ok = pipeline->push(ev, odometry); !ok) failure = ok.error();
  };
  const TimeUs t0 = recording.now_us();
  Progress progress("map build, seconds of the recording", 0);
  for (TimeUs t = t0 + 1'000'000; !recording.ended() && !failure; t += 1'000'000) {
    if (auto ok = recording.step_to(t, sink); !ok) return report(ok.error());
    progress.update(static_cast<std::uint64_t>(to_seconds(recording.now_us() - t0)));
  }
  progress.done();
  if (failure) return report(*failure);
  const std::uint64_t frames = pipeline->frames(), outside = pipeline->frames_without_pose();
  if (writer->nodes() == 0)
    return report({ErrorCode::invalid_argument,
                   fmt::format("{}: no frame within the odometry's time span ({} frames made, {} outside)", opt.events,
                               frames, outside)});

  // Inputs are referenced where they are, or copied into the map so it is self-contained.
  MapFiles files;
  auto place = [&](const std::string& from, const std::string& name, std::string& field) -> Result<void> {
    if (from.empty()) return {};
    if (!opt.copy_inputs) {
      field = fs::absolute(from).lexically_normal().string();
      return {};
    }
    std::error_code cec;
    fs::copy_file(from, fs::path(opt.out) / name, fs::copy_options::overwrite_existing, cec);
    if (cec) return fail(ErrorCode::io, fmt::format("{}: cannot copy into the map: {}", from, cec.message()));
    field = name;
    return {};
  };
  const std::string events_name = "teach" + fs::path(opt.events).extension().string();
  for (auto ok : {place(opt.events, events_name, files.teach_events), place(opt.odom, "odometry.csv", files.odometry),
                  place(opt.groundtruth, "groundtruth.csv", files.groundtruth)})
    if (!ok) return report(ok.error());
  writer->set_files(files);
  if (auto ok = writer->finish(); !ok) return report(ok.error());

  auto built = read_map_nodes(opt.out);
  if (!built) return report(built.error());
  fmt::print("{}: {} nodes ({} turning), {:.2f} m, from {} frames", opt.out, built->nodes.size(),
             built->turning_nodes(), built->length_m(), frames);
  if (outside > 0) fmt::print(" ({} outside the odometry's time span, skipped)", outside);
  fmt::print("\n");
  return 0;
}

}  // namespace

void register_map(CLI::App& app, Registry& registry) {
  auto* cmd = app.add_subcommand("map", "Inspect, check and build topometric maps");
  cmd->require_subcommand(1);

  auto info = std::make_shared<InfoOptions>();
  auto* i = cmd->add_subcommand("info", "Nodes, length, turning nodes, parameters and completeness of a map");
  i->add_option("MAP", info->map, "map directory")->required();
  i->add_flag("--json", info->json, "print one JSON object");
  i->callback([info, &registry] { registry.action = [info, &registry] { return run_info(*info, registry.global); }; });

  auto val = std::make_shared<ValidateOptions>();
  auto* v = cmd->add_subcommand("validate", "Report every problem of a map with file and line (exit 1 on errors)");
  v->add_option("MAP", val->map, "map directory")->required();
  v->add_flag("--json", val->json, "print one JSON object");
  v->callback([val, &registry] { registry.action = [val, &registry] { return run_validate(*val, registry.global); }; });

  auto b = std::make_shared<BuildOptions>();
  auto* build = cmd->add_subcommand("build", "Build a map from a recording: events + odometry log -> map directory");
  build->add_option("--events", b->events, "teach events (RAW, DAT or CSV)")->required()->check(CLI::ExistingFile);
  build->add_option("--odom", b->odom, "odometry log: CSV with columns t_us,x_m,y_m,yaw_rad (others ignored)")
      ->required()->check(CLI::ExistingFile);
  build->add_option("--groundtruth", b->groundtruth, "ground-truth log to reference or copy with the map")
      ->check(CLI::ExistingFile);
  build->add_option("--out", b->out, "map directory to create")->required();
  build->add_option("--n-events", b->n_events, "N: events per count window (default from config)")->check(CLI::PositiveNumber);
  build->add_option("--stride", b->stride, "M: events the count window advances by (default from config)")
      ->check(CLI::PositiveNumber);
  build->add_option("--binning", b->binning, "sensor pixels per frame pixel (default from config)")->check(CLI::Range(1, 64));
  build->add_option("--values", b->values, "zero_one or signed (default from config)")
      ->check(CLI::IsMember({"zero_one", "signed"}));
  build->add_option("--window", b->window, "count or time (default from config)")->check(CLI::IsMember({"count", "time"}));
  build->add_option("--delta-d", b->delta_d_m, "Delta_d: metres between nodes")->check(CLI::Range(1e-6, 1e6));
  build->add_option("--delta-alpha-deg", b->delta_alpha_deg, "Delta_alpha: degrees of turn between nodes")
      ->check(CLI::Range(1e-6, 360.0));
  build->add_flag("--force", b->force, "replace an existing map directory");
  build->add_flag("--copy-inputs", b->copy_inputs, "copy events and logs into the map (default: reference them)");
  build->callback([b, &registry] { registry.action = [b, &registry] { return run_build(*b, registry.global); }; });
}

}  // namespace evtr::cli
