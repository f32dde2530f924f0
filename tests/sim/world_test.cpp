#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "evtr/hw/sim/world.hpp"

namespace {

using evtr::sim::parse_world;

const std::string kMinimal = R"(
format: evtr-world/1
name: t
walls:
  - {from: [0, 0], to: [5, 0], height_m: 2}
routes:
  r: {start: [0, 1, 0], steps: [[4, 1]]}
)";

std::string error_of(const std::string& yaml) {
  auto w = parse_world(yaml, "w.yaml");
  EXPECT_FALSE(w.has_value());
  return w ? std::string() : w.error().message;
}

TEST(World, MinimalParses) {
  auto w = parse_world(kMinimal, "w.yaml");
  ASSERT_TRUE(w.has_value()) << w.error().message;
  EXPECT_EQ(w->name, "t");
  ASSERT_EQ(w->walls.size(), 1u);
  EXPECT_DOUBLE_EQ(w->walls[0].height_m, 2.0);
  ASSERT_EQ(w->routes.size(), 1u);
  EXPECT_NEAR(w->routes[0].length_m(), 4.0, 1e-12);
  EXPECT_NE(w->find_route("r"), nullptr);
}

TEST(World, ErrorsNameTheKeyPath) {
  std::string bad = kMinimal;
  bad.replace(bad.find("height_m: 2"), 11, "height_m: tall");
  EXPECT_EQ(error_of(bad), "w.yaml: walls[0].height_m: expected a number, got 'tall'");
}

TEST(World, UnknownKeysAreRejected) {
  const std::string bad = kMinimal + "colour: red\n";
  EXPECT_NE(error_of(bad).find("w.yaml: colour: unknown key"), std::string::npos);
  std::string bad2 = kMinimal;
  bad2.replace(bad2.find("height_m: 2"), 11, "heigth_m: 2");
  EXPECT_NE(error_of(bad2).find("walls[0].heigth_m: unknown key"), std::string::npos);
}

TEST(World, RangeAndReferenceErrors) {
  std::string bad = kMinimal;
  bad.replace(bad.find("height_m: 2"), 11, "height_m: -1");
  EXPECT_NE(error_of(bad).find("walls[0].height_m: value -1 is out of range"), std::string::npos);
  std::string tex = kMinimal;
  tex.replace(tex.find("height_m: 2"), 11, "texture: marble");
  EXPECT_EQ(error_of(tex), "w.yaml: walls[0].texture: unknown texture 'marble'");
  const std::string surf = kMinimal + "floor: {default: ice}\n";
  EXPECT_EQ(error_of(surf), "w.yaml: floor.default: unknown surface 'ice'");
  const std::string route = R"(
format: evtr-world/1
name: t
walls: [{from: [0, 0], to: [5, 0]}]
routes:
  r: {start: [0, 1], steps: [[4, 1]]}
)";
  EXPECT_EQ(error_of(route), "w.yaml: routes.r.start: expected [x, y, yaw_deg]");
  const std::string step = R"(
format: evtr-world/1
name: t
walls: [{from: [0, 0], to: [5, 0]}]
routes:
  r: {start: [0, 1, 0], steps: [[4, 1], {turn_deg: 90, to: [1, 1]}]}
)";
  EXPECT_EQ(error_of(step), "w.yaml: routes.r.steps[1]: give exactly one of to or turn_deg");
}

TEST(World, MissingAndMalformed) {
  EXPECT_EQ(error_of("name: t\n"), "w.yaml: format: required key is missing");
  EXPECT_NE(error_of("format: [unclosed\n").find("w.yaml: line "), std::string::npos);
  const std::string no_routes = "format: evtr-world/1\nname: t\nwalls: [{from: [0, 0], to: [1, 0]}]\n";
  EXPECT_EQ(error_of(no_routes), "w.yaml: routes: required key is missing");
  auto missing = evtr::sim::load_world("/nonexistent/w.yaml");
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, evtr::ErrorCode::not_found);
}

TEST(World, CorridorMakesParallelWallsAndFloor) {
  const std::string c = R"(
format: evtr-world/1
name: c
corridors:
  - {path: [[0, 0], [10, 0], [10, 5]], width_m: 1.35, surface: tile}
routes:
  r: {start: [0, 0, 0], steps: [[10, 0], {turn_deg: 90}, [10, 5]]}
)";
  auto w = parse_world(c, "c.yaml");
  ASSERT_TRUE(w.has_value()) << w.error().message;
  ASSERT_EQ(w->walls.size(), 4u);
  EXPECT_NEAR(w->walls[0].a.y(), 0.675, 1e-9);   // left wall of the first leg
  EXPECT_NEAR(w->walls[2].a.y(), -0.675, 1e-9);  // right wall
  EXPECT_NEAR(w->walls[0].b.x(), 10.0 - 0.675, 1e-9);  // inner corner, mitred
  EXPECT_NEAR(w->walls[2].b.x(), 10.0 + 0.675, 1e-9);  // outer corner
  EXPECT_EQ(w->floor_regions.size(), 2u);
  EXPECT_NEAR(w->routes[0].length_m(), 15.0, 1e-12);
  EXPECT_TRUE(w->routes[0].steps[1].is_turn);
}

TEST(World, ShippedWorldsLoad) {
  const std::filesystem::path dir = std::filesystem::path(EVTR_SOURCE_DIR) / "assets" / "worlds";
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    auto w = evtr::sim::load_world(entry.path());
    ASSERT_TRUE(w.has_value()) << w.error().message;
    EXPECT_FALSE(w->routes.empty()) << entry.path();
    ++count;
  }
  EXPECT_GE(count, 1);
}

}  // namespace
