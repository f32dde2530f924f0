#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "evtr/hw/sim/renderer.hpp"
#include "evtr/hw/sim/scene.hpp"
#include "evtr/hw/sim/world.hpp"

namespace {

using namespace evtr::sim;
constexpr double kPi = std::numbers::pi;

// A single uniform wall across the view at x = 4 m, 1.5 m high, under an open sky, on a dark
// uniform floor: three intensities that the rows must show at the predicted places.
World flat_world(double wall_x, double wall_top, double wall_y_max, const char* wall_tex = "flat") {
  std::string yaml = R"(
format: evtr-world/1
name: flat
lighting: {preset: day, sky: 0.9}
textures:
  flat: {kind: plain, mean: 0.4, contrast: 0.0}
  dark: {kind: plain, mean: 0.1, contrast: 0.0}
  rough: {kind: noise, mean: 0.5, contrast: 0.8, scale_m: 0.1}
surfaces:
  carpet: {texture: dark}
walls:
  - {from: [X, -30], to: [X, YMAX], height_m: TOP, texture: TEX}
routes:
  r: {start: [0, 0, 0], steps: [[1, 0]]}
)";
  auto put = [&](const std::string& key, const std::string& v) { yaml.replace(yaml.find(key), key.size(), v); };
  put("X", std::to_string(wall_x));
  put("X", std::to_string(wall_x));
  put("YMAX", std::to_string(wall_y_max));
  put("TOP", std::to_string(wall_top));
  put("TEX", wall_tex);
  auto w = parse_world(yaml, "flat.yaml");
  EXPECT_TRUE(w.has_value()) << (w ? "" : w.error().message);
  return *w;
}

struct Rig {
  std::unique_ptr<Scene> scene;
  PinholeConfig cam;
  std::vector<float> image;
};

Rig make_rig(const World& w, int width = 320, int height = 180) {
  Rig r;
  r.scene = std::move(*Scene::make(w));
  r.cam.width = width;
  r.cam.height = height;
  r.cam.forward_m = 0.0;
  r.cam.height_m = 0.5;
  r.cam.hfov_deg = 70.0;
  r.image.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0.0f);
  return r;
}

TEST(Renderer, WallAtKnownDistanceProjectsToPredictedRowsAndColumns) {
  const double D = 4.0, top = 1.5, ymax = 1.0;
  Rig rig = make_rig(flat_world(D, top, ymax));
  auto renderer = Renderer::make(*rig.scene, rig.cam);
  ASSERT_TRUE(renderer.has_value()) << renderer.error().message;
  renderer->render(evtr::Pose2{0, 0, 0}, rig.image);
  const double f = rig.cam.focal_px(), cx = 160.0, cy = 90.0, h = rig.cam.height_m;
  const double y_top = cy + f * (h - top) / D;  // wall top edge, render rows
  const double y_bot = cy + f * h / D;          // wall foot
  // The wall's left end at y = ymax is at column cx - f * ymax / D.
  const double x_end = cx - f * ymax / D;
  const int k = 1280 / 320;  // each render pixel is a k x k block of sensor pixels
  int checked = 0;
  for (int x = 0; x < 320; ++x)
    for (int y = 0; y < 180; ++y) {
      const double px = x + 0.5, py = y + 0.5;
      if (std::fabs(py - y_top) < 0.6 || std::fabs(py - y_bot) < 0.6 || std::fabs(px - x_end) < 0.6) continue;
      const float v = rig.image[static_cast<std::size_t>(y * 320 + x)];
      const bool on_wall = px > x_end && py > y_top && py < y_bot;
      const bool sky = py < cy;
      const float expected = on_wall ? 0.4f : (sky ? -1.0f : 0.1f);
      if (expected < 0) EXPECT_GT(v, 0.8f) << "sensor x " << x * k << " y " << y * k;
      else EXPECT_NEAR(v, expected, 0.02f) << "sensor x " << x * k << " y " << y * k;
      ++checked;
    }
  EXPECT_GT(checked, 50000);
  // In sensor coordinates: top edge row y_top * k, foot y_bot * k, end column x_end * k.
  EXPECT_NEAR(y_top * k, (90.0 + f * (0.5 - 1.5) / 4.0) * 4, 1e-9);
}

// Shift of b relative to a (columns, positive = content moved right), by brute-force
// correlation over the rows [r0, r1) and a parabolic fit of the peak.
double measured_shift(const std::vector<float>& a, const std::vector<float>& b, int w, int r0, int r1, int max_shift) {
  std::vector<double> score;
  for (int d = -max_shift; d <= max_shift; ++d) {
    double s = 0.0;
    int n = 0;
    for (int r = r0; r < r1; ++r)
      for (int x = max_shift; x < w - max_shift; ++x) {
        const double u = a[static_cast<std::size_t>(r * w + x)], v = b[static_cast<std::size_t>(r * w + x + d)];
        s -= (u - v) * (u - v);
        ++n;
      }
    score.push_back(s / n);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < score.size(); ++i)
    if (score[i] > score[best]) best = i;
  double sub = 0.0;
  if (best > 0 && best + 1 < score.size()) {
    const double l = score[best - 1], c = score[best], r = score[best + 1];
    sub = 0.5 * (l - r) / (l - 2 * c + r);
  }
  return static_cast<double>(best) - max_shift + sub;
}

TEST(Renderer, SmallRotationShiftsByAngleTimesWidthOverFov) {
  // A textured wall wide enough to fill the view at 6 m.
  Rig rig = make_rig(flat_world(6.0, 4.0, 30.0, "rough"));
  auto renderer = Renderer::make(*rig.scene, rig.cam);
  ASSERT_TRUE(renderer.has_value());
  std::vector<float> a = rig.image, b = rig.image;
  const double fov = 70.0 * kPi / 180.0;
  for (double a_deg : {1.0, 2.0, -3.0}) {
    const double a_rad = a_deg * kPi / 180.0;
    renderer->render(evtr::Pose2{0, 0, 0}, a);
    renderer->render(evtr::Pose2{0, 0, a_rad}, b);
    // Turning left (CCW) moves the content right in the image.
    const double expected = a_rad * 320.0 / fov;
    const double got = measured_shift(a, b, 320, 30, 80, 20);
    EXPECT_NEAR(got, expected, 0.05 * std::fabs(expected) + 0.15) << a_deg << " deg";
  }
}

TEST(Renderer, RejectsBadCameras) {
  Rig rig = make_rig(flat_world(4.0, 1.5, 1.0));
  PinholeConfig bad = rig.cam;
  bad.hfov_deg = 0.5;
  EXPECT_FALSE(Renderer::make(*rig.scene, bad).has_value());
  bad = rig.cam;
  bad.width = 0;
  EXPECT_FALSE(Renderer::make(*rig.scene, bad).has_value());
}

TEST(Renderer, FlowBoundGrowsWithSpeed) {
  Rig rig = make_rig(flat_world(4.0, 1.5, 30.0));
  auto renderer = Renderer::make(*rig.scene, rig.cam);
  renderer->render(evtr::Pose2{0, 0, 0}, rig.image);
  const double f = rig.cam.focal_px();
  EXPECT_NEAR(renderer->max_flow_px_per_s(0, 0, 1.0), f + 160.0 * 160.0 / f * (159.5 * 159.5) / (160.0 * 160.0), 0.5);
  EXPECT_GT(renderer->max_flow_px_per_s(1.0, 0, 0), renderer->max_flow_px_per_s(0.5, 0, 0));
}

}  // namespace
