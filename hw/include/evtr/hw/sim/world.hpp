#pragma once
/// Simulator worlds: the YAML world format (docs/worlds.md) and its validating loader.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"

namespace evtr::sim {

/// The procedural texture families; each is seeded and generated at load time.
enum class TextureKind {
  plain,    ///< near-uniform albedo with faint noise (texture-poor building walls)
  noise,    ///< multi-octave value noise (generic)
  cubicle,  ///< repetitive office cubicles: partitions, desks, monitors (period_m)
  facade,   ///< building facade: low-contrast panels and a window grid (period_m)
  bark,     ///< vertical streaks (tree trunks)
  foliage,  ///< high-contrast blotches (tree canopies, hedges)
  carpet,   ///< fine isotropic speckle
  tile,     ///< square tiles with grout lines (period_m)
  paving,   ///< staggered paving stones (period_m)
  grass,    ///< fine high-frequency noise with patches
  ceiling,  ///< ceiling panels with bright lights (period_m)
  stripes,  ///< vertical stripes (calibration, tests)
};

/// Name of a texture kind as written in world files.
std::string_view to_string(TextureKind kind) noexcept;

/// A named procedural texture.
struct TextureSpec {
  std::string name;                         ///< key under `textures`
  TextureKind kind = TextureKind::noise;    ///< family
  std::uint64_t seed = 1;                   ///< generator seed (mixed with the world seed)
  double mean = 0.5;                        ///< mean albedo, 0..1
  double contrast = 0.3;                    ///< relative amplitude, 0..1
  double period_m = 1.6;                    ///< repeat period of the repetitive kinds
  double scale_m = 0.15;                    ///< feature size of the noisy kinds
};

/// A vertical wall segment from a to b (its front is both sides).
struct Wall {
  Eigen::Vector2d a{0, 0};   ///< first end, world metres
  Eigen::Vector2d b{0, 0};   ///< second end, world metres
  double base_m = 0.0;       ///< bottom above the floor
  double height_m = 2.5;     ///< top above the floor
  int texture = 0;           ///< index into World::textures
};

/// Prop shapes.
enum class PropShape { box, cylinder };

/// A box (desk, cabinet, bollard) or cylinder (pillar, tree trunk, canopy).
struct Prop {
  PropShape shape = PropShape::box;  ///< shape
  Eigen::Vector2d center{0, 0};      ///< centre, world metres
  Eigen::Vector2d size_m{1, 1};      ///< box: extent along its x and y axes
  double yaw_rad = 0.0;              ///< box: rotation
  double radius_m = 0.2;             ///< cylinder: radius
  double base_m = 0.0;               ///< bottom above the floor (canopies float)
  double height_m = 1.0;             ///< top above the floor
  int texture = 0;                   ///< index into World::textures
  bool solid = true;                 ///< collides with the robot (false for canopies above it)
  bool sways = false;                ///< moves in the wind (tree canopies)
};

/// A floor surface type: its look and what it does to the wheels and the odometry.
struct Surface {
  std::string name;                ///< key under `surfaces` (carpet, tile, paving, grass, ...)
  int texture = 0;                 ///< index into World::textures
  double long_slip = 0.0;          ///< fraction of wheel speed lost forwards
  double yaw_slip = 0.0;           ///< fraction of commanded yaw rate lost (skid steer)
  double yaw_slip_sigma = 0.0;     ///< run-to-run standard deviation of yaw_slip
  double scale_left = 0.0;         ///< left encoder scale error (measured = true * (1 + e))
  double scale_right = 0.0;        ///< right encoder scale error
  double scale_sigma = 0.0;        ///< run-to-run standard deviation of each scale error
  double noise_mps = 0.0;          ///< white noise on each measured wheel speed, per 50 Hz tick
};

/// A polygonal region of the floor with its own surface; later regions cover earlier ones.
struct FloorRegion {
  int surface = 0;                          ///< index into World::surfaces
  std::vector<Eigen::Vector2d> polygon;     ///< vertices, world metres
};

/// A street or ceiling light (night lighting).
struct Lamp {
  Eigen::Vector2d position{0, 0};  ///< world metres
  double intensity = 0.6;          ///< added illumination at the lamp's foot
  double radius_m = 4.0;           ///< distance at which the contribution halves
};

/// Scene illumination.
struct Lighting {
  bool night = false;          ///< the night preset (event camera night parameters too)
  double ambient = 1.0;        ///< illumination everywhere, 0..1
  double sky = 0.9;            ///< sky brightness (outdoor, no ceiling)
  std::vector<Lamp> lamps;     ///< lights added to the ambient
};

/// A moving distractor (pedestrian): a cylinder walking along a path at constant speed.
struct Distractor {
  std::vector<Eigen::Vector2d> path;  ///< polyline, world metres
  double speed_mps = 1.2;             ///< walking speed
  double radius_m = 0.25;             ///< body radius
  double height_m = 1.7;              ///< body height
  double start_s = 0.0;               ///< time at which it starts at the path's beginning
  bool loop = true;                   ///< walk back and forth forever
  int texture = 0;                    ///< index into World::textures
};

/// One step of a route: drive to a waypoint or turn in place.
struct RouteStep {
  bool is_turn = false;              ///< true: in-place turn by turn_rad
  Eigen::Vector2d point{0, 0};       ///< waypoint, world metres
  double turn_rad = 0.0;             ///< turn angle, CCW positive (may exceed 2 pi)
  double speed_mps = 0.0;            ///< drive speed for this step (0: the route's)
};

/// A named route that the scripted operator drives during teach.
struct Route {
  std::string name;                 ///< key under `routes`
  Pose2 start;                      ///< start pose of the robot
  double speed_mps = 0.5;           ///< default drive speed
  double turn_radps = 0.6;          ///< in-place turn rate
  std::vector<RouteStep> steps;     ///< in order
  /// Driven length: the sum of the waypoint legs.
  double length_m() const noexcept;
};

/// A loaded, validated world.
struct World {
  std::string name;                          ///< from `name`
  std::string description;                   ///< from `description`
  std::uint64_t seed = 1;                    ///< world seed (textures)
  std::vector<TextureSpec> textures;         ///< built-ins first, then the file's
  std::vector<Surface> surfaces;             ///< built-ins first, then the file's
  int default_surface = 0;                   ///< surface outside every region
  std::vector<FloorRegion> floor_regions;    ///< in file order
  std::vector<Wall> walls;                   ///< explicit walls plus corridor walls
  std::vector<Prop> props;                   ///< boxes and cylinders
  std::vector<Distractor> distractors;       ///< moving pedestrians
  Lighting lighting;                         ///< day / night
  double sway_m = 0.0;                       ///< wind: amplitude of the canopies' sway (0 = calm)
  double sway_hz = 0.7;                      ///< wind: sway frequency
  double ceiling_m = 0.0;                    ///< ceiling height; 0 = open sky
  int ceiling_texture = 0;                   ///< index into textures (when ceiling_m > 0)
  std::vector<Route> routes;                 ///< named routes
  std::string source;                        ///< the YAML text it was loaded from

  /// The route with this name, or nullptr.
  const Route* find_route(std::string_view route_name) const noexcept;
  /// The texture with this name, or -1.
  int find_texture(std::string_view texture_name) const noexcept;
};

/// Parses and validates a world from YAML text; `name` (usually the path) prefixes errors, which
/// name the key path, e.g. "w.yaml: walls[3].height_m: expected a number > 0, got 'tall'".
Result<World> parse_world(std::string_view yaml_text, const std::string& name);

/// Reads and parses a world file.
Result<World> load_world(const std::filesystem::path& path);

}  // namespace evtr::sim
