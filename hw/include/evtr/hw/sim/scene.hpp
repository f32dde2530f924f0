#pragma once
/// The render- and collision-ready form of a World: primitives in a uniform grid, baked textures,
/// a floor raster (surface and illumination per cell) and the moving distractors.

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/hw/sim/texture.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::sim {

/// A vertical surface: a segment (walls, box sides) or a circle (cylinders, distractors).
struct Primitive {
  bool circle = false;        ///< false: segment a-b; true: circle at a with radius
  Eigen::Vector2d a{0, 0};    ///< segment start / circle centre
  Eigen::Vector2d b{0, 0};    ///< segment end
  double radius_m = 0.0;      ///< circle radius
  double base_m = 0.0;        ///< bottom above the floor
  double top_m = 0.0;         ///< top above the floor
  int texture = 0;            ///< index into Scene::textures()
  double u_offset_m = 0.0;    ///< texture offset along the surface (seeded per surface)
  bool solid = true;          ///< collides with the robot
};

/// When a hit hides everything behind it: grounded and reaching the ceiling, or reaching above
/// the top image row at its depth (camera height + depth * slope).
struct OccluderTest {
  double ceiling_m = 1e9;   ///< ceiling height (1e9 = open sky)
  double camera_z_m = 0.0;  ///< camera height
  double slope = 0.0;       ///< elevation gain of the top image row per metre of depth
};

/// A ray hit: depth along the camera axis and the texture coordinate along the surface.
struct Hit {
  float depth_m = 0.0f;   ///< distance along the optical axis
  float u_m = 0.0f;       ///< texture coordinate along the surface
  int primitive = -1;     ///< index into Scene::primitives(), or -(1 + distractor index)
};

/// A rectangular robot footprint in world coordinates (for collision tests).
struct Footprint {
  Pose2 T_world_base;      ///< centre and heading
  double length_m = 0.61;  ///< along the heading
  double width_m = 0.58;   ///< across
};

/// Scene geometry and appearance. Immutable after make(), except the distractor positions that
/// update_distractors() moves; single-threaded.
class Scene {
 public:
  /// Builds the scene (bakes textures, rasterises the floor). Errors for an empty world.
  static Result<std::unique_ptr<Scene>> make(const World& world);

  /// The world it was built from.
  const World& world() const noexcept { return world_; }
  /// All static primitives.
  std::span<const Primitive> primitives() const noexcept { return prims_; }
  /// Baked textures, wall use, indexed like World::textures.
  const BakedTexture& wall_texture(int id) const noexcept { return wall_tex_[static_cast<std::size_t>(id)]; }
  /// Baked textures, floor use, indexed like World::textures.
  const BakedTexture& floor_texture(int id) const noexcept { return floor_tex_[static_cast<std::size_t>(id)]; }

  /// Surface index (into World::surfaces) under a point.
  int surface_at(const Eigen::Vector2d& p) const noexcept {
    const std::int64_t c = cell_of(p);
    return c < 0 ? world_.default_surface : floor_surface_[static_cast<std::size_t>(c)];
  }
  /// Illumination (0..1+) at a point on the floor.
  float light_at(const Eigen::Vector2d& p) const noexcept {
    if (uniform_light_) return ambient_;
    const std::int64_t c = cell_of(p);
    return c < 0 ? ambient_ : floor_light_[static_cast<std::size_t>(c)];
  }
  /// The floor raster cell of a point, or -1 outside (row-major, floor_cell_m() cells).
  std::int64_t cell_of(const Eigen::Vector2d& p) const noexcept {
    const double fx = (p.x() - origin_.x()) * inv_floor_cell_, fy = (p.y() - origin_.y()) * inv_floor_cell_;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < floor_w_ && fy < floor_h_)) return -1;
    return static_cast<std::int64_t>(fy) * static_cast<std::int64_t>(floor_w_) + static_cast<std::int64_t>(fx);
  }
  /// Raw floor raster (for the renderer's inner loop).
  const std::uint8_t* floor_surfaces() const noexcept { return floor_surface_.data(); }
  /// Raw illumination raster, or nullptr when uniform.
  const float* floor_lights() const noexcept { return uniform_light_ ? nullptr : floor_light_.data(); }
  /// Raster origin (world metres of cell (0, 0)'s corner).
  Eigen::Vector2d floor_origin() const noexcept { return origin_; }
  /// Raster width and height in cells.
  int floor_width() const noexcept { return floor_w_; }
  /// Raster height in cells.
  int floor_height() const noexcept { return floor_h_; }
  /// Raster cell size.
  double floor_cell_m() const noexcept { return floor_cell_; }
  /// Ambient illumination.
  float ambient() const noexcept { return ambient_; }

  /// Moves the distractors to their positions at time t_s, and sways the canopies in the wind.
  void update_distractors(double t_s) noexcept;
  /// Distractor cylinders at the last update.
  std::span<const Primitive> distractors() const noexcept { return dyn_; }

  /// Casts a horizontal ray from `origin` along `dir` (forward component scaled to 1 along the
  /// camera axis: depth = parameter). Writes up to out.size() nearest hits (sorted by depth) and
  /// returns how many. Stops at the first full-height surface. `stamp` is scratch for
  /// de-duplication (size primitives().size()), `ray_id` must be unique per call.
  std::size_t cast(const Eigen::Vector2d& origin, const Eigen::Vector2d& dir, double max_depth_m,
                   const OccluderTest& occluder, std::span<Hit> out, std::vector<std::uint32_t>& stamp,
                   std::uint32_t ray_id) const noexcept;

  /// True when the footprint overlaps any solid primitive.
  bool collides(const Footprint& fp) const noexcept;

 private:
  Scene() = default;
  void add_primitive(Primitive p);
  void build_grid();
  void rasterise_floor();

  World world_;
  std::vector<Primitive> prims_;
  std::vector<Primitive> dyn_;
  struct Sway { std::size_t primitive; double base_u_m, phase_rad; };
  std::vector<Sway> sway_;  // tree canopies, which move with the wind
  std::vector<BakedTexture> wall_tex_;
  std::vector<BakedTexture> floor_tex_;
  // uniform grid of primitive indices
  Eigen::Vector2d origin_{0, 0};
  double cell_ = 2.0, inv_cell_ = 0.5;
  int grid_w_ = 0, grid_h_ = 0;
  std::vector<std::uint32_t> cell_start_;  // CSR offsets, grid_w_ * grid_h_ + 1
  std::vector<std::uint32_t> cell_items_;
  // floor raster
  double floor_cell_ = 0.1, inv_floor_cell_ = 10.0;
  int floor_w_ = 0, floor_h_ = 0;
  std::vector<std::uint8_t> floor_surface_;
  std::vector<float> floor_light_;
  bool uniform_light_ = true;
  float ambient_ = 1.0f;
};

}  // namespace evtr::sim
