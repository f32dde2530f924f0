#pragma once
/// The 2.5D ray caster: one horizontal ray per image column against the scene's vertical
/// surfaces, a textured floor and a ceiling or sky, rendering linear intensity through a pinhole.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/hw/sim/scene.hpp"

namespace evtr::sim {

/// Pinhole camera and its mounting on the robot base (no pitch or roll: the horizon is the
/// middle row).
struct PinholeConfig {
  int width = 320;            ///< render columns (the sensor's 1280 must be a multiple)
  int height = 180;           ///< render rows (the sensor's 720 must be the same multiple)
  double hfov_deg = 70.0;     ///< horizontal field of view
  double height_m = 0.45;     ///< optical centre above the floor
  double forward_m = 0.25;    ///< optical centre ahead of the base centre
  double lateral_m = 0.0;     ///< optical centre left of the base centre
  double yaw_deg = 0.0;       ///< optical axis relative to the base heading, CCW positive
  double max_depth_m = 80.0;  ///< nothing is drawn beyond this depth (fog to the mean albedo)

  /// Focal length in render pixels.
  double focal_px() const noexcept;
  /// The camera in the base frame.
  Pose2 T_base_camera() const noexcept;
};

/// Renders a Scene. Owns scratch buffers sized at make(); render() does not allocate.
/// Single-threaded: one renderer per thread.
class Renderer {
 public:
  /// Errors for non-positive sizes, a FOV outside (1, 170) degrees or a camera below 5 cm.
  static Result<Renderer> make(const Scene& scene, const PinholeConfig& config);

  /// Renders the view from T_world_camera into `out` (width * height linear intensities,
  /// row-major). Distractors are drawn where Scene::update_distractors() last put them.
  void render(const Pose2& T_world_camera, std::span<float> out) noexcept;

  /// Renders only the columns [c0, c1) (everything they need is per column); `part` (0 or 1)
  /// selects the scratch, so two threads may render disjoint column ranges at once.
  void render_columns(const Pose2& T_world_camera, std::span<float> out, int c0, int c1, int part) noexcept;

  /// Upper bound of the image motion (render pixels per second) for a camera moving at
  /// v_fwd / v_left m/s and turning at w rad/s, using the depths of the last render.
  double max_flow_px_per_s(double v_fwd_mps, double v_left_mps, double w_radps) const noexcept;

  /// Upper bound of the image motion (render pixels per second) that the distractors' own
  /// walking adds, from where each one is: a pedestrian 10 m away moves a tenth as many pixels
  /// as one 1 m away, and one behind the camera none.
  double distractor_flow_px_per_s(const Pose2& T_world_camera) const noexcept;

  /// Nearest depth per column in the last render (walls, props, and the floor at the bottom row).
  std::span<const float> column_min_depth() const noexcept { return min_depth_; }
  /// The configuration.
  const PinholeConfig& config() const noexcept { return config_; }

 private:
  Renderer() = default;
  static constexpr std::size_t kMaxHits = 8;
  static constexpr std::size_t kMaxSurfaces = 32;
  const Scene* scene_ = nullptr;
  PinholeConfig config_;
  double f_ = 1.0, cx_ = 0.0, cy_ = 0.0;
  std::vector<double> xn_;                 // per column: (c + 0.5 - cx) / f, right positive
  std::vector<float> row_depth_;           // per row: floor / ceiling depth along the axis (0 = sky)
  std::vector<std::vector<std::uint8_t>> floor_level_;  // [texture][row] mip level for floor rows
  std::vector<Hit> hits_;                  // kMaxHits per column
  std::vector<std::uint8_t> hit_count_;
  std::vector<int> cover_top_, cover_bot_; // rows hidden behind the nearest grounded hit
  std::vector<float> min_depth_;
  std::vector<std::uint32_t> stamp_[2];   // per part: primitive de-duplication stamps
  std::uint32_t ray_id_[2] = {0, 0};
};

}  // namespace evtr::sim
