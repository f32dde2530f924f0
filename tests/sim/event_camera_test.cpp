#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "evtr/hw/sim/event_camera.hpp"

namespace {

using evtr::Event;
using evtr::TimeUs;
using evtr::sim::EventCamera;
using evtr::sim::EventCameraConfig;

EventCameraConfig ideal() {
  EventCameraConfig c;
  c.c_pos = c.c_neg = 0.2;
  c.c_sigma = 0.0;
  c.refractory_us = 0;
  c.leak_hz = 0.0;
  c.shot_noise_hz = 0.0;
  return c;
}

TEST(EventCamera, FastLnIsAccurate) {
  for (float x = 1e-4f; x < 2.0f; x *= 1.37f) EXPECT_NEAR(evtr::sim::fast_ln(x), std::log(x), 5e-5f) << x;
}

TEST(EventCamera, RejectsNonMultipleGeometry) {
  EXPECT_FALSE(EventCamera::make({1280, 720}, 300, 180, ideal()).has_value());
  EXPECT_FALSE(EventCamera::make({1280, 720}, 320, 90, ideal()).has_value());
  EXPECT_TRUE(EventCamera::make({1280, 720}, 320, 180, ideal()).has_value());
}

TEST(EventCamera, BrightnessStepGivesPredictedEventsPolarityAndTimes) {
  // 2x2 render pixels onto an 8x8 sensor: each render pixel drives a 4x4 block.
  auto cam = EventCamera::make({8, 8}, 2, 2, ideal());
  ASSERT_TRUE(cam.has_value());
  const double eps = 0.001;
  const float i0 = 0.2f;
  std::vector<float> img(4, i0);
  cam->reset(img, 1000);
  // Pixel (1, 0) brightens so that ln(eps + I) rises by 0.5: 2 crossings of C = 0.2, at 0.4 and
  // 0.8 of the step (linear interpolation in log intensity).
  const double l0 = std::log(eps + i0);
  const double i1 = std::exp(l0 + 0.5) - eps;
  img[1] = static_cast<float>(i1);
  std::vector<Event> out;
  cam->step(img, 2000, out);
  ASSERT_EQ(out.size(), 2u * 16u);
  std::map<TimeUs, int> at;
  for (const Event& e : out) {
    EXPECT_EQ(e.polarity, 1);
    EXPECT_GE(e.x, 4);  // render column 1 = sensor columns 4..7
    EXPECT_LT(e.x, 8);
    EXPECT_LT(e.y, 4);
    ++at[e.t_us];
  }
  ASSERT_EQ(at.size(), 2u);
  EXPECT_EQ(at.begin()->first, 1400);
  EXPECT_EQ(at.rbegin()->first, 1800);
  for (std::size_t i = 1; i < out.size(); ++i) EXPECT_LE(out[i - 1].t_us, out[i].t_us);
  // Back down by 0.8: the reference sits at +0.4, so crossings at +0.2, 0.0, -0.2 (3 OFF events).
  img[1] = static_cast<float>(std::exp(l0 - 0.3) - eps);
  out.clear();
  cam->step(img, 3000, out);
  ASSERT_EQ(out.size(), 3u * 16u);
  for (const Event& e : out) EXPECT_EQ(e.polarity, 0);
  // From +0.5, the first OFF crossing (+0.2) is 0.3 / 0.8 of the way.
  EXPECT_EQ(out.front().t_us, 2000 + static_cast<TimeUs>(std::lround(1000.0 * 0.3 / 0.8)));
  EXPECT_EQ(cam->stats().signal, 5u * 16u);
}

TEST(EventCamera, FixedPatternSpreadsThresholds) {
  EventCameraConfig c = ideal();
  c.c_sigma = 0.03;
  auto cam = EventCamera::make({64, 64}, 16, 16, c);
  std::vector<float> img(256, 0.2f);
  cam->reset(img, 0);
  // A rise of 1.1 in log gives floor(1.1 / C) events: 5 for C in (0.183, 0.22] (46 % of the
  // pixels), 4 above (25 %), 6 below (21 %).
  for (auto& v : img) v = static_cast<float>(std::exp(std::log(0.201) + 1.1) - 0.001);
  std::vector<Event> out;
  cam->step(img, 1000, out);
  std::map<int, int> per_pixel;
  for (const Event& e : out) ++per_pixel[e.y * 64 + e.x];
  int fours = 0, fives = 0, sixes = 0;
  for (const auto& [p, n] : per_pixel) fours += n == 4, fives += n == 5, sixes += n == 6;
  EXPECT_NEAR(fives, 0.458 * 4096, 150);
  EXPECT_NEAR(fours, 0.247 * 4096, 150);
  EXPECT_NEAR(sixes, 0.213 * 4096, 150);
}

// Shot noise is Poisson at the configured rate per pixel; with a non-paralysable dead time
// (refractory) the surviving rate is r / (1 + r * t_ref).
TEST(EventCamera, ShotNoiseAndRefractoryMatchTheirRatesStatistically) {
  EventCameraConfig c = ideal();
  c.shot_noise_hz = 50.0;
  auto cam = EventCamera::make({128, 128}, 32, 32, c);
  std::vector<float> img(32 * 32, 0.3f);
  cam->reset(img, 0);
  std::vector<Event> out;
  for (TimeUs t = 1000; t <= 1'000'000; t += 1000) cam->step(img, t, out);
  const double expected = 50.0 * 128 * 128 * 1.0;
  EXPECT_NEAR(static_cast<double>(out.size()), expected, 5.0 * std::sqrt(expected));
  std::size_t on = 0;
  for (const Event& e : out) on += e.polarity;
  EXPECT_NEAR(static_cast<double>(on), 0.5 * expected, 5.0 * std::sqrt(0.25 * expected));
  for (std::size_t i = 1; i < out.size(); ++i) ASSERT_LE(out[i - 1].t_us, out[i].t_us);

  c.shot_noise_hz = 1000.0;
  c.refractory_us = 1000;  // expected survivors: 1000 / (1 + 1) = 500 Hz per pixel
  auto cam2 = EventCamera::make({64, 64}, 16, 16, c);
  std::vector<float> img2(256, 0.3f);
  cam2->reset(img2, 0);
  out.clear();
  for (TimeUs t = 1000; t <= 500'000; t += 1000) cam2->step(img2, t, out);
  const double survivors = 500.0 * 64 * 64 * 0.5;
  EXPECT_NEAR(static_cast<double>(out.size()), survivors, 0.03 * survivors);
  std::vector<TimeUs> last(64 * 64, -1'000'000);
  for (const Event& e : out) {
    const std::size_t p = static_cast<std::size_t>(e.y) * 64 + e.x;
    ASSERT_GE(e.t_us - last[p], 1000);
    last[p] = e.t_us;
  }
}

TEST(EventCamera, LeakMakesOnEventsAtItsRate) {
  EventCameraConfig c = ideal();
  c.leak_hz = 20.0;
  auto cam = EventCamera::make({64, 64}, 16, 16, c);
  std::vector<float> img(256, 0.3f);
  cam->reset(img, 0);
  std::vector<Event> out;
  for (TimeUs t = 2000; t <= 1'000'000; t += 2000) cam->step(img, t, out);
  const double expected = 20.0 * 64 * 64;
  EXPECT_NEAR(static_cast<double>(out.size()), expected, 5.0 * std::sqrt(expected));
  for (const Event& e : out) ASSERT_EQ(e.polarity, 1);
  EXPECT_EQ(cam->stats().noise, out.size());
}

TEST(EventCamera, SameSeedSameEvents) {
  EventCameraConfig c = EventCameraConfig::night();
  auto a = EventCamera::make({64, 64}, 16, 16, c);
  auto b = EventCamera::make({64, 64}, 16, 16, c);
  std::vector<float> img(256, 0.2f);
  a->reset(img, 0);
  b->reset(img, 0);
  std::vector<Event> ea, eb;
  for (int k = 1; k <= 50; ++k) {
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = 0.2f + 0.15f * std::sin(0.3f * static_cast<float>(i) + 0.2f * static_cast<float>(k));
    a->step(img, k * 1000, ea);
    b->step(img, k * 1000, eb);
  }
  EXPECT_GT(ea.size(), 1000u);
  EXPECT_EQ(ea, eb);
}

}  // namespace
