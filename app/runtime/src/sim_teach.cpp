// Teach in the simulator: the scripted operator drives a route on ground truth while the count
// window makes the map's frames; the same nodes also get the fixed-time-window frame and the
// conventional camera frame of that moment, so one teach serves every method of the suite.
#include <chrono>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "evtr/app/sim_runs.hpp"
#include "evtr/app/teach_pipeline.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/frames/png.hpp"
#include "evtr/hw/sim/image_io.hpp"
#include "evtr/hw/sim/operator.hpp"
#include "evtr/hw/sim/recorder.hpp"
#include "run_io.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

namespace {

std::string pose_line(TimeUs t_us, const Pose2& p) {
  return fmt::format("{},{:.6f},{:.6f},{:.6f}\n", t_us, p.x_m, p.y_m, p.yaw_rad);
}

}  // namespace

std::string teach_sim_yaml(const sim::World& world, const sim::Route& route, const sim::SimConfig& config, bool speed_overridden,
                           double control_rate_hz) {
  return fmt::format("# evtr sim teach: the world, route and seed this map was taught with.\n"
                     "world: {}\nroute: {}\nteach_seed: {}\nteach_speed_mps: {}\nspeed_overridden: {}\n"
                     "control_rate_hz: {}\n",
                     world.name, route.name, config.seed, route.speed_mps, speed_overridden, control_rate_hz) +
         sim::sim_config_yaml(config, world, route);
}

sim::Route with_speed(sim::Route route, double speed_mps) {
  if (speed_mps > 0.0) {
    route.speed_mps = speed_mps;
    for (auto& s : route.steps) s.speed_mps = 0.0;
  }
  return route;
}

Result<SimTeachSummary> sim_teach(const sim::World& world, const Config& config, const SimTeachOptions& options,
                                  const fs::path& dir, const RunProgress& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  const sim::Route* found = options.route.empty() ? (world.routes.empty() ? nullptr : &world.routes.front())
                                                  : world.find_route(options.route);
  if (found == nullptr)
    return fail(ErrorCode::not_found, options.route.empty() ? world.name + ": the world has no routes"
                                                            : world.name + ": no route named '" + options.route + "'");
  const sim::Route route = with_speed(*found, options.speed_mps);
  if (auto ok = validate(config, "config"); !ok) return std::unexpected(ok.error());

  sim::SimConfig sc;
  sc.seed = options.seed;
  sc.events = true;
  sc.gray = true;
  auto binning = Binning::make(sc.sensor, config.frames.binning);
  if (!binning) return std::unexpected(binning.error());

  Config teach_config = config;
  teach_config.frames.window = WindowKind::count;  // the map's own frames: the method's window
  MapParameters p = teach_config.map_parameters(sc.sensor, binning->frame());
  p.fov_rad = sc.camera.hfov_deg * std::numbers::pi / 180.0;  // the simulated lens
  p.delta_d_m = options.teach.delta_d_m;
  p.delta_alpha_rad = options.teach.delta_alpha_rad;

  MapWriterOptions wo;
  wo.overwrite = options.overwrite;
  wo.sync = options.sync;
  wo.config_yaml = dump_config(config);
  auto writer = MapWriter::create(dir, p, wo);
  if (!writer) return std::unexpected(writer.error());
  std::error_code ec;
  for (const char* sub : {"time", "gray"}) {
    fs::create_directories(dir / sub, ec);
    if (ec) return fail(ErrorCode::io, (dir / sub).string() + ": cannot create directory: " + ec.message());
  }
  const std::string sim_yaml = teach_sim_yaml(world, route, sc, options.speed_mps > 0.0, options.control_rate_hz);
  if (auto ok = detail::write_text_atomic(dir / "world.yaml", world.source); !ok) return std::unexpected(ok.error());
  if (auto ok = detail::write_text_atomic(dir / "sim.yaml", sim_yaml); !ok) return std::unexpected(ok.error());

  auto made = sim::Simulator::make(world, sc, route.start);
  if (!made) return std::unexpected(made.error());
  sim::Simulator& sim = **made;
  auto pipeline = TeachPipeline::make(p, *binning, {.time_frames = true}, [&](TaughtNode&& n) -> Result<void> {
    if (auto ok = writer->append(n.node, n.frame.view()); !ok) return ok;
    const std::string name = fmt::format("{:06d}.png", n.node.id);
    if (auto ok = write_frame_png(n.time_frame->view(), dir / "time" / name); !ok) return ok;
    if (!n.gray) return fail(ErrorCode::state, "teach: no conventional frame before node " + std::to_string(n.node.id));
    return sim::write_gray_png(dir / "gray" / name, n.gray->width, n.gray->height, n.gray->data);
  });
  if (!pipeline) return std::unexpected(pipeline.error());
  std::optional<Error> failure;

  sim::ScriptedOperator op(route);
  const double nominal_s = route.length_m() / std::max(0.05, route.speed_mps);
  double turns = 0.0;
  for (const auto& st : route.steps) turns += st.is_turn ? std::fabs(st.turn_rad) : std::numbers::pi / 2;
  const TimeUs end_us = from_seconds(3.0 * (nominal_s + turns / route.turn_radps) + 60.0);
  const TimeUs period = std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(1e6 / options.control_rate_hz)));

  std::string odom_csv = "t_us,x_m,y_m,yaw_rad,v_mps,w_radps\n";
  std::string truth_csv = "t_us,x_m,y_m,yaw_rad\n";
  OdometrySample prev = sim.odometry();
  SimTeachSummary sum;
  double next_report = 0.0;
  TimeUs t = 0;
  while (t < end_us && !failure) {
    const OdometrySample& o = sim.odometry();
    truth_csv += pose_line(sim.now_us(), sim.truth());
    odom_csv += fmt::format("{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", o.t_us, o.T_odom_base.x_m, o.T_odom_base.y_m,
                            o.T_odom_base.yaw_rad, o.v_mps, o.w_radps);
    if (op.done() || sim.collided()) break;
    sim.command(op.update(sim.truth()));
    prev = sim.odometry();
    t += period;
    sim.advance_to(t);
    const OdometrySample& cur = sim.odometry();

    // A node takes the newest time-window and conventional frames made up to its own time.
    auto& events = sim.pending_events();
    sum.events += events.size();
    if (auto ok = pipeline->push(events, {prev, cur, true}, &sim.pending_gray()); !ok) failure = ok.error();
    events.clear();
    if (progress) {
      const double frac = std::min(1.0, sim.robot().distance_m() / std::max(1e-9, route.length_m()));
      if (frac >= next_report) {
        progress(frac);
        next_report = frac + 0.01;
      }
    }
  }
  if (failure) return std::unexpected(*failure);
  sum.collided = sim.collided();
  if (sum.collided)
    return fail(ErrorCode::state, fmt::format("teach: the scripted operator hit something at t = {:.2f} s ({:.1f} m)",
                                              to_seconds(sim.collision_us()), sim.robot().distance_m()));
  if (!op.done())
    return fail(ErrorCode::state, fmt::format("teach: the route was not finished within {:.0f} s", to_seconds(end_us)));
  if (writer->nodes() < 2) return fail(ErrorCode::state, "teach: fewer than two map nodes were stored");

  if (auto ok = detail::write_text_atomic(dir / "odometry.csv", odom_csv); !ok) return std::unexpected(ok.error());
  if (auto ok = detail::write_text_atomic(dir / "groundtruth.csv", truth_csv); !ok) return std::unexpected(ok.error());
  writer->set_files({"", "odometry.csv", "groundtruth.csv"});
  if (auto ok = writer->finish(); !ok) return std::unexpected(ok.error());

  auto built = read_map_nodes(dir);
  if (!built) return std::unexpected(built.error());
  sum.nodes = static_cast<std::uint32_t>(built->nodes.size());
  sum.turning_nodes = static_cast<std::uint32_t>(built->turning_nodes());
  sum.length_m = sim.robot().distance_m();
  sum.duration_s = to_seconds(sim.now_us());
  sum.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (progress) progress(1.0);
  return sum;
}

}  // namespace evtr::app
