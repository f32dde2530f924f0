#include "evtr/hw/sim/simulator.hpp"

#include <algorithm>
#include <cmath>

#include "evtr/hw/sim/image_io.hpp"

namespace evtr::sim {

EventCameraConfig SimConfig::event_camera_for(const World& world) const noexcept {
  EventCameraConfig c = event_camera ? *event_camera : (world.lighting.night ? EventCameraConfig::night() : EventCameraConfig::day());
  if (!event_camera) c.seed = seed;
  return c;
}

Simulator::Simulator(std::unique_ptr<Scene> scene, Renderer renderer, const SimConfig& config, const Pose2& start)
    : scene_(std::move(scene)),
      renderer_(std::move(renderer)),
      fork_(std::make_unique<ForkJoin2>(config.threads >= 2)),
      config_(config),
      robot_(config.robot, scene_->world().surfaces, config.seed),
      gray_rng_(hash_mix(config.seed, 0x6AA7)) {
  robot_.reset(start, 0);
}

Result<std::unique_ptr<Simulator>> Simulator::make(const World& world, const SimConfig& config, const Pose2& start) {
  if (config.threads < 1 || config.threads > 2 || config.max_flow_px <= 0 || config.min_step_us < 1 || config.max_step_us < config.min_step_us ||
      config.physics_step_us < 1 || config.gray_rate_hz <= 0 || config.gray_rate_hz > 1000)
    return fail(ErrorCode::invalid_argument, "simulator: step and rate parameters out of range");
  auto scene = Scene::make(world);
  if (!scene) return std::unexpected(scene.error());
  auto renderer = Renderer::make(**scene, config.camera);
  if (!renderer) return std::unexpected(renderer.error());
  std::unique_ptr<Simulator> sim(new Simulator(std::move(*scene), std::move(*renderer), config, start));
  const std::size_t npix = static_cast<std::size_t>(config.camera.width) * static_cast<std::size_t>(config.camera.height);
  sim->image_.assign(npix, 0.0f);
  if (config.events) {
    auto cam = EventCamera::make(config.sensor, config.camera.width, config.camera.height, config.event_camera_for(world));
    if (!cam) return std::unexpected(cam.error());
    sim->event_cam_.emplace(std::move(*cam));
    sim->events_.reserve(1 << 20);
  }
  const bool night = world.lighting.night;
  sim->gray_noise_ = config.gray_noise_dn >= 0 ? config.gray_noise_dn : (night ? 6.0 : 2.0);
  sim->next_odom_us_ = static_cast<TimeUs>(std::llround(1e6 / config.robot.odom_rate_hz));
  sim->scene_->update_distractors(0.0);
  sim->render_now();
  if (sim->event_cam_) sim->event_cam_->reset(sim->image_, 0);
  // Auto exposure, set once from the first view (a real camera adapts slowly; fixed keeps runs
  // comparable): bring the mean up to mid-grey, never below unity gain. At night the gain is
  // high, and so is the read noise.
  double mean = 0.0;
  for (float v : sim->image_) mean += v;
  mean /= static_cast<double>(std::max<std::size_t>(1, sim->image_.size()));
  sim->gray_gain_ = static_cast<float>(std::clamp(0.3 / std::max(1e-4, mean), 1.0, 50.0));
  sim->next_gray_us_ = 0;
  return sim;
}

void Simulator::command(const VelocityCommand& cmd) noexcept {
  if (!collided_) robot_.set_command(cmd);
}

void Simulator::render_now() {
  scene_->update_distractors(to_seconds(now_us_));
  const Pose2 pose = camera_pose();
  const int w = config_.camera.width;
  auto job = [&](int part) { renderer_.render_columns(pose, image_, part * w / 2, (part + 1) * w / 2, part); };
  fork_->run(job);
  ++stats_.renders;
}

void Simulator::render_and_detect() {
  scene_->update_distractors(to_seconds(now_us_));
  const Pose2 pose = camera_pose();
  const int w = config_.camera.width;
  // Everything per column: each half renders its columns and detects their crossings.
  auto job = [&](int part) {
    const int c0 = part * w / 2, c1 = (part + 1) * w / 2;
    renderer_.render_columns(pose, image_, c0, c1, part);
    event_cam_->detect(image_, now_us_, c0, c1, part);
  };
  fork_->run(job);
  ++stats_.renders;
  const std::size_t before = events_.size();
  event_cam_->finish(now_us_, events_);
  stats_.events += events_.size() - before;
}

void Simulator::step() { step_until(now_us_ + config_.max_step_us); }

void Simulator::step_until(TimeUs limit_us) {
  TimeUs dt = config_.physics_step_us;
  if (event_cam_) {
    // Adaptive step (ESIM): keep the image motion per render under max_flow_px render pixels,
    // using the current speeds (commanded ones too, so an acceleration does not overshoot) and
    // the distractors' walking where they are (bounding it by the nearest depth in view made
    // outdoor runs render twice as often as their scene needs).
    const double v = std::max(std::fabs(robot_.true_v_mps()), std::fabs(robot_.command().v_mps));
    const double w = std::max(std::fabs(robot_.true_w_radps()), std::fabs(robot_.command().w_radps));
    flow_px_s_ = renderer_.max_flow_px_per_s(v, 0.0, w) + renderer_.distractor_flow_px_per_s(camera_pose());
    const double dt_s = flow_px_s_ > 0 ? config_.max_flow_px / flow_px_s_ : 1.0;
    dt = std::clamp(static_cast<TimeUs>(dt_s * 1e6), config_.min_step_us, config_.max_step_us);
  }
  // Never step past the caller's limit (its commands take effect at exact times), the next
  // odometry tick or the next conventional frame.
  TimeUs next = std::min(now_us_ + dt, limit_us);
  next = std::min(next, next_odom_us_);
  const bool gray_due_soon = config_.gray && next >= next_gray_us_;
  if (gray_due_soon) next = next_gray_us_;
  if (next <= now_us_) next = now_us_ + 1;

  const int surface = scene_->surface_at(robot_.truth().t());
  robot_.advance(to_seconds(next - now_us_), surface);
  now_us_ = next;
  ++stats_.steps;
  if (!collided_ &&
      scene_->collides(Footprint{robot_.truth(), config_.robot.length_m, config_.robot.width_m})) {
    collided_ = true;
    collision_us_ = now_us_;
    robot_.halt();
  }
  if (now_us_ >= next_odom_us_) {
    robot_.odometry_tick(now_us_, scene_->surface_at(robot_.truth().t()));
    ++odom_ticks_;
    next_odom_us_ = static_cast<TimeUs>(std::llround(static_cast<double>(odom_ticks_ + 1) * 1e6 / config_.robot.odom_rate_hz));
  }
  const bool gray_now = config_.gray && now_us_ >= next_gray_us_;
  if (event_cam_) render_and_detect();
  else if (gray_now) render_now();
  if (gray_now) {
    GrayFrame f;
    if (!gray_pool_.empty()) {
      f = std::move(gray_pool_.back());
      gray_pool_.pop_back();
    }
    f.t_us = now_us_;
    f.width = config_.camera.width;
    f.height = config_.camera.height;
    f.data.resize(image_.size());
    linear_to_gray8(image_, gray_gain_, f.data);
    if (gray_noise_ > 0)
      for (auto& px : f.data)
        px = static_cast<std::uint8_t>(std::clamp(static_cast<double>(px) + gray_noise_ * gray_rng_.normal() + 0.5, 0.0, 255.0));
    gray_.push_back(std::move(f));
    ++stats_.gray_frames;
    ++gray_index_;
    next_gray_us_ = static_cast<TimeUs>(std::llround(static_cast<double>(gray_index_) * 1e6 / config_.gray_rate_hz));
  }
}

void Simulator::advance_to(TimeUs t_us) {
  while (now_us_ < t_us) step_until(t_us);
}

// --- adapters ---------------------------------------------------------------------------------

SimEventSource::SimEventSource(Simulator& sim, TimeUs end_us) : sim_(sim), end_us_(end_us) {}

Geometry SimEventSource::geometry() const noexcept { return sim_.config().sensor; }

Result<std::size_t> SimEventSource::read(std::span<Event> out) {
  if (!sim_.event_camera()) return fail(ErrorCode::state, "simulator: the event camera is disabled");
  auto& pending = sim_.pending_events();
  while (head_ >= pending.size()) {
    pending.clear();
    head_ = 0;
    if (sim_.now_us() >= end_us_ || sim_.collided()) {
      at_end_ = true;
      return 0;
    }
    sim_.advance_to(std::min(end_us_, sim_.now_us() + 1000));
  }
  const std::size_t n = std::min(out.size(), pending.size() - head_);
  std::copy_n(pending.begin() + static_cast<std::ptrdiff_t>(head_), n, out.begin());
  head_ += n;
  stats_.events += n;
  return n;
}

SimGraySource::SimGraySource(Simulator& sim, TimeUs end_us) : sim_(sim), end_us_(end_us) {}

double SimGraySource::rate_hz() const noexcept { return sim_.config().gray_rate_hz; }

Result<bool> SimGraySource::read(GrayFrame& out) {
  if (!sim_.config().gray) return fail(ErrorCode::state, "simulator: the conventional camera is disabled");
  auto& q = sim_.pending_gray();
  while (q.empty()) {
    if (sim_.now_us() >= end_us_ || sim_.collided()) return false;
    sim_.advance_to(std::min(end_us_, sim_.now_us() + 10'000));
  }
  std::swap(out, q.front());
  q.pop_front();
  return true;
}

Result<void> SimBase::command(const VelocityCommand& cmd) {
  if (sim_.collided()) return fail(ErrorCode::state, "simulator: the robot has collided and is stopped");
  sim_.command(cmd);
  return {};
}

Result<OdometrySample> SimBase::odometry() { return sim_.odometry(); }

BaseLimits SimBase::limits() const noexcept { return sim_.robot().config().limits; }

}  // namespace evtr::sim
