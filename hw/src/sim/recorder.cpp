#include "evtr/hw/sim/recorder.hpp"

#include <chrono>
#include <cmath>
#include <fstream>
#include <numbers>

#include <fmt/format.h>

#include "evtr/events/file_writer.hpp"
#include "evtr/hw/sim/image_io.hpp"

namespace evtr::sim {

namespace {

// A text file written in large chunks; errors are kept and reported once at close().
class TextOut {
 public:
  explicit TextOut(const std::filesystem::path& p) : path_(p), out_(p, std::ios::binary | std::ios::trunc) {}
  bool ok() const { return static_cast<bool>(out_); }
  void add(const std::string& s) {
    buf_ += s;
    if (buf_.size() > (1u << 20)) flush();
  }
  void flush() {
    out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    buf_.clear();
  }
  Result<void> close() {
    flush();
    out_.close();
    if (!out_) return fail(ErrorCode::io, path_.string() + ": write failed");
    return {};
  }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  std::string buf_;
};

Result<void> write_text(const std::filesystem::path& p, const std::string& text) {
  TextOut t(p);
  if (!t.ok()) return fail(ErrorCode::io, p.string() + ": cannot create");
  t.add(text);
  return t.close();
}

}  // namespace

std::string sim_config_yaml(const SimConfig& c, const World& world, const Route& route) {
  const EventCameraConfig e = c.event_camera_for(world);
  std::string s;
  s += "# evtr sim record parameters: with world.yaml these reproduce the dataset byte for byte.\n";
  s += fmt::format("world: {}\nroute: {}\nroute_length_m: {:.3f}\nseed: {}\n", world.name, route.name, route.length_m(), c.seed);
  s += fmt::format("sensor: {{width: {}, height: {}}}\n", c.sensor.width, c.sensor.height);
  s += fmt::format("camera: {{width: {}, height: {}, hfov_deg: {}, height_m: {}, forward_m: {}, lateral_m: {}, yaw_deg: {}, max_depth_m: {}}}\n",
                   c.camera.width, c.camera.height, c.camera.hfov_deg, c.camera.height_m, c.camera.forward_m,
                   c.camera.lateral_m, c.camera.yaw_deg, c.camera.max_depth_m);
  s += fmt::format("events: {}\nevent_camera: {{c_pos: {}, c_neg: {}, c_sigma: {}, c_min: {}, refractory_us: {}, leak_hz: {}, shot_noise_hz: {}, log_eps: {}, seed: {}}}\n",
                   c.events, e.c_pos, e.c_neg, e.c_sigma, e.c_min, e.refractory_us, e.leak_hz, e.shot_noise_hz, e.log_eps, e.seed);
  s += fmt::format("adaptive_step: {{max_flow_px: {}, min_step_us: {}, max_step_us: {}}}\n", c.max_flow_px, c.min_step_us, c.max_step_us);
  s += fmt::format("gray: {}\ngray_rate_hz: {}\ngray_noise_dn: {}\nphysics_step_us: {}\n", c.gray, c.gray_rate_hz, c.gray_noise_dn, c.physics_step_us);
  s += fmt::format("robot: {{length_m: {}, width_m: {}, b_eff_m: {}, v_max_mps: {}, w_max_radps: {}, a_max_mps2: {}, alpha_max_radps2: {}, odom_rate_hz: {}, error_scale: {}}}\n",
                   c.robot.length_m, c.robot.width_m, c.robot.b_eff_m, c.robot.limits.v_max_mps, c.robot.limits.w_max_radps,
                   c.robot.limits.a_max_mps2, c.robot.limits.alpha_max_radps2, c.robot.odom_rate_hz, c.robot.error_scale);
  return s;
}

Result<RecordSummary> record_route(const World& world, const Route& route, const SimConfig& config,
                                   const RecordOptions& options, const std::filesystem::path& dir,
                                   const ProgressFn& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail(ErrorCode::io, dir.string() + ": cannot create directory: " + ec.message());
  if (options.frames && config.gray) {
    std::filesystem::create_directories(dir / "frames", ec);
    if (ec) return fail(ErrorCode::io, (dir / "frames").string() + ": cannot create directory: " + ec.message());
  }
  if (auto ok = write_text(dir / "world.yaml", world.source); !ok) return std::unexpected(ok.error());
  if (auto ok = write_text(dir / "params.yaml", sim_config_yaml(config, world, route)); !ok) return std::unexpected(ok.error());

  auto made = Simulator::make(world, config, route.start);
  if (!made) return std::unexpected(made.error());
  Simulator& sim = **made;
  std::unique_ptr<EventWriter> writer;
  if (config.events) {
    auto w = create_event_writer(dir / "events.raw", Encoding::evt3, config.sensor);
    if (!w) return std::unexpected(w.error());
    writer = std::move(*w);
  }
  TextOut odom(dir / "odometry.csv"), gt(dir / "groundtruth.csv"), frames_csv(dir / "frames.csv");
  if (!odom.ok() || !gt.ok() || !frames_csv.ok()) return fail(ErrorCode::io, dir.string() + ": cannot create the CSV files");
  odom.add("t_us,x_m,y_m,yaw_rad,v_mps,w_radps\n");
  gt.add("t_us,x_m,y_m,yaw_rad\n");
  frames_csv.add("index,t_us,file\n");

  ScriptedOperator op(route, options.driver);
  const double nominal_s = route.length_m() / route.speed_mps;
  double turns = 0.0;
  for (const auto& st : route.steps) turns += st.is_turn ? std::fabs(st.turn_rad) : std::numbers::pi / 2;
  const double max_s = options.max_duration_s > 0 ? options.max_duration_s : 3.0 * (nominal_s + turns / route.turn_radps) + 60.0;
  const TimeUs period = std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(1e6 / options.control_rate_hz)));
  const TimeUs end_us = from_seconds(max_s);
  RecordSummary sum;
  std::uint64_t frame_index = 0;
  std::vector<GrayFrame> done_frames;
  auto drain = [&]() -> Result<void> {
    if (writer) {
      auto& ev = sim.pending_events();
      if (!ev.empty()) {
        if (auto ok = writer->write(ev); !ok) return ok;
        sum.events += ev.size();
        ev.clear();
      }
    }
    auto& q = sim.pending_gray();
    while (!q.empty()) {
      const GrayFrame& f = q.front();
      if (options.frames) {
        const std::string name = fmt::format("{:06d}.png", frame_index);
        if (auto ok = write_gray_png(dir / "frames" / name, f.width, f.height, f.data); !ok) return ok;
        frames_csv.add(fmt::format("{},{},frames/{}\n", frame_index, f.t_us, name));
        ++sum.frames;
      }
      ++frame_index;
      q.pop_front();
    }
    return {};
  };
  TimeUs t = 0;
  double next_report = 0.0;
  while (t < end_us) {
    const Pose2& p = sim.truth();
    const OdometrySample& o = sim.odometry();
    gt.add(fmt::format("{},{:.6f},{:.6f},{:.6f}\n", sim.now_us(), p.x_m, p.y_m, p.yaw_rad));
    odom.add(fmt::format("{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", o.t_us, o.T_odom_base.x_m, o.T_odom_base.y_m,
                         o.T_odom_base.yaw_rad, o.v_mps, o.w_radps));
    if (op.done() || sim.collided()) break;
    sim.command(op.update(p));
    t += period;
    sim.advance_to(t);
    if (auto ok = drain(); !ok) return std::unexpected(ok.error());
    if (progress) {
      const double frac = std::min(1.0, sim.robot().distance_m() / std::max(1e-9, route.length_m()));
      if (frac >= next_report) {
        progress(frac);
        next_report = frac + 0.01;
      }
    }
  }
  sum.completed = op.done() && !sim.collided();
  sum.collided = sim.collided();
  sum.duration_s = to_seconds(sim.now_us());
  sum.distance_m = sim.robot().distance_m();
  if (writer)
    if (auto ok = writer->close(); !ok) return std::unexpected(ok.error());
  for (TextOut* f : {&odom, &gt, &frames_csv})
    if (auto ok = f->close(); !ok) return std::unexpected(ok.error());
  sum.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  // summary.yaml holds nothing that depends on the machine, so datasets stay byte-identical.
  const std::string summary = fmt::format(
      "completed: {}\ncollided: {}\ncollision_t_us: {}\nduration_s: {:.6f}\ndistance_m: {:.4f}\nevents: {}\nframes: {}\n",
      sum.completed, sum.collided, sim.collision_us(), sum.duration_s, sum.distance_m, sum.events, sum.frames);
  if (auto ok = write_text(dir / "summary.yaml", summary); !ok) return std::unexpected(ok.error());
  if (progress) progress(1.0);
  return sum;
}

}  // namespace evtr::sim
