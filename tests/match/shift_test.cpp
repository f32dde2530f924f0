// Known shifts: every implementation recovers the shift of a real frame, with the sign convention
// of DESIGN.md (d > 0: the repeat view is shifted right of the teach view, R(r, x + d) = T(r, x)),
// and the parabolic refinement recovers fractional shifts of a smooth pattern.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <memory>
#include <string>

#include "evtr/match/matcher.hpp"
#include "evtr/match/peak.hpp"
#include "match_util.hpp"

namespace evtr {
namespace {

// One way to correlate a repeat image against one teach image.
struct Method {
  std::string name;
  std::function<void(const FloatImage&, const FloatImage&, CorrelationCurves&)> correlate;
};

std::vector<Method> methods(int w, int h) {
  auto reference = std::make_shared<ReferenceCorrelator>(w, h);
  auto concatenated = std::make_shared<ConcatenatedCorrelator>(w, h, 1);
  auto fast = std::make_shared<FastCorrelator>(w, h, 1);
  auto one = [](const FloatImage& t) { return std::vector<const FloatImage*>{&t}; };
  return {
      {"naive", [=](const FloatImage& r, const FloatImage& t, CorrelationCurves& o) { naive_correlate(r, one(t), o); }},
      {"reference", [=](const FloatImage& r, const FloatImage& t, CorrelationCurves& o) { reference->correlate(r, one(t), o); }},
      {"concatenated",
       [=](const FloatImage& r, const FloatImage& t, CorrelationCurves& o) { concatenated->correlate(r, one(t), o); }},
      {"fast", [=](const FloatImage& r, const FloatImage& t, CorrelationCurves& o) { fast->correlate(r, one(t), o); }},
  };
}

// Every d in [-w/2 + 2, w/2 - 2] is recovered exactly by every method.
void expect_all_shifts_recovered(const FloatImage& teach) {
  const int w = teach.width, half = w / 2;
  CorrelationCurves curves;
  for (const auto& m : methods(w, teach.height)) {
    int wrong = 0;
    for (int d = -half + 2; d <= half - 2; ++d) {
      const FloatImage repeat = test::shift_image(teach, d);
      m.correlate(repeat, teach, curves);
      const Peak p = find_peak(curves.curve(0), curves.half);
      if (p.offset_px != d && ++wrong <= 5) ADD_FAILURE() << m.name << ": shift " << d << " found as " << p.offset_px;
    }
    EXPECT_EQ(wrong, 0) << m.name << " (w = " << w << ")";
  }
}

TEST(Shift, RealFrameShiftIsRecoveredCompressed) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto& frames = test::real_frames();
  ASSERT_FALSE(frames.empty());
  expect_all_shifts_recovered(test::to_image(frames[0], 8, FrameValues::zero_one));   // 40 x 180
  expect_all_shifts_recovered(test::to_image(frames[119], 8, FrameValues::zero_one));
}

TEST(Shift, RealFrameShiftIsRecoveredUncompressed) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto& frames = test::real_frames();
  ASSERT_FALSE(frames.empty());
  expect_all_shifts_recovered(test::to_image(frames[60], 1, FrameValues::zero_one));  // 320 x 180
}

TEST(Shift, MatcherRecoversBinaryShiftsInCompressedColumns) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto& frames = test::real_frames();
  ASSERT_FALSE(frames.empty());
  const BinaryFrame& teach = frames[30];
  for (CorrelationMethod method :
       {CorrelationMethod::fast, CorrelationMethod::reference, CorrelationMethod::concatenated, CorrelationMethod::naive}) {
    MatchConfig mc;
    mc.method = method;
    mc.max_candidates = 1;
    auto matcher = Matcher::make(mc, teach.width, teach.height);
    ASSERT_TRUE(matcher.has_value());
    auto prepared = matcher->prepare(teach.view());
    ASSERT_TRUE(prepared.has_value());
    const std::vector<const PreparedTeach*> candidates{&*prepared};
    std::vector<CandidateMatch> out;
    const int w = matcher->compressed_width();
    ASSERT_EQ(w, 40);
    for (int d = -w / 2 + 2; d <= w / 2 - 2; ++d) {
      // d compressed columns are 8 d binary columns: the repeat view moved right by that much.
      const BinaryFrame repeat = test::shift_binary(teach, 8 * d);
      ASSERT_TRUE(matcher->match(repeat.view(), candidates, out).has_value());
      ASSERT_EQ(out.size(), 1u);
      EXPECT_EQ(out[0].offset_px, d) << "method " << static_cast<int>(method);
      EXPECT_NEAR(out[0].theta_rad, mc.fov_rad * d / w, 1e-12);
      // d > 0 means the robot is turned left of its taught heading: a positive angle.
      if (d != 0) {
        EXPECT_EQ(out[0].theta_rad > 0, d > 0);
      }
    }
  }
}

// A smooth pattern: Gaussian blobs, with every blob moved right by `delta` (fractional).
FloatImage blobs(int w, int h, double delta, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> cx(w * 0.3, w * 0.7), cy(1.0, h - 2.0), amp(0.5, 2.0);
  FloatImage img;
  img.reset(w, h);
  for (int b = 0; b < 12; ++b) {
    const double x0 = cx(rng) + delta, y0 = cy(rng), a = amp(rng);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double dx = x - x0, dy = y - y0;
        img.row(y)[static_cast<std::size_t>(x)] += static_cast<float>(a * std::exp(-dx * dx / (2 * 2.0 * 2.0) - dy * dy / (2 * 1.5 * 1.5)));
      }
  }
  return img;
}

TEST(Shift, SubpixelRefinementRecoversFractionalShifts) {
  const int w = 40, h = 24;
  for (const auto& m : methods(w, h))
    for (double delta : {-6.5, -3.3, -0.75, -0.2, 0.0, 0.1, 0.45, 1.6, 2.5, 4.25, 5.9})
      for (std::uint32_t seed : {1u, 2u}) {
        const FloatImage teach = blobs(w, h, 0.0, seed), repeat = blobs(w, h, delta, seed);
        CorrelationCurves curves;
        m.correlate(repeat, teach, curves);
        const Peak p = find_peak(curves.curve(0), curves.half);
        EXPECT_NEAR(p.offset_subpx, delta, 0.1) << m.name << ", seed " << seed;
        EXPECT_LE(std::abs(p.offset_px - delta), 0.5 + 1e-6) << m.name << ": the integer peak is a nearest column";
      }
}

TEST(Shift, MatcherSubpixelAngle) {
  // With subpixel on, theta follows the refined offset.
  const BinaryFrame teach = test::random_binary(320, 180, 0.1, 3);
  MatchConfig mc;
  mc.subpixel = true;
  mc.max_candidates = 1;
  auto matcher = Matcher::make(mc, 320, 180);
  ASSERT_TRUE(matcher.has_value());
  auto prepared = matcher->prepare(teach.view());
  ASSERT_TRUE(prepared.has_value());
  const std::vector<const PreparedTeach*> candidates{&*prepared};
  std::vector<CandidateMatch> out;
  const BinaryFrame repeat = test::shift_binary(teach, 20);  // 2.5 compressed columns
  ASSERT_TRUE(matcher->match(repeat.view(), candidates, out).has_value());
  EXPECT_NEAR(out[0].theta_rad, mc.fov_rad * out[0].offset_subpx / 40, 1e-12);
  EXPECT_GE(out[0].offset_subpx, 2.0);
  EXPECT_LE(out[0].offset_subpx, 3.0);
}

}  // namespace
}  // namespace evtr
