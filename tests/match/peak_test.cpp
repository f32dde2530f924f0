#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "evtr/match/peak.hpp"

namespace evtr {
namespace {

TEST(FindPeak, ArgmaxAndValue) {
  const std::vector<float> c{1, 2, 7, 3, 1};  // d = -2 .. 2
  const Peak p = find_peak(c, 2);
  EXPECT_EQ(p.offset_px, 0);
  EXPECT_DOUBLE_EQ(p.rho, 7.0);
  const std::vector<float> c2{1, 9, 7, 3, 1};
  EXPECT_EQ(find_peak(c2, 2).offset_px, -1);
}

TEST(FindPeak, TiesPreferTheSmallerOffsetThenTheNegativeOne) {
  EXPECT_EQ(find_peak(std::vector<float>{5, 1, 1, 1, 5}, 2).offset_px, -2);  // |d| equal: negative
  EXPECT_EQ(find_peak(std::vector<float>{5, 1, 1, 5, 1}, 2).offset_px, 1);   // smaller |d| first
  EXPECT_EQ(find_peak(std::vector<float>{1, 5, 1, 5, 1}, 2).offset_px, -1);
  EXPECT_EQ(find_peak(std::vector<float>{3, 3, 3, 3, 3}, 2).offset_px, 0);   // flat: no correction
  EXPECT_EQ(find_peak(std::vector<float>{1, 1, 5, 5, 5, 1, 1}, 3).offset_px, 0);
  EXPECT_EQ(find_peak(std::vector<float>{1, 5, 5, 1, 1, 1, 1}, 3).offset_px, -1);
}

TEST(FindPeak, ParabolicSubpixel) {
  // Samples of a parabola with its vertex at 0.3: the refinement is exact.
  std::vector<float> c;
  for (int d = -3; d <= 3; ++d) c.push_back(static_cast<float>(10.0 - (d - 0.3) * (d - 0.3)));
  const Peak p = find_peak(c, 3);
  EXPECT_EQ(p.offset_px, 0);
  EXPECT_NEAR(p.offset_subpx, 0.3, 1e-5);
  // At the ends there is no neighbour on one side: the integer offset.
  const Peak end = find_peak(std::vector<float>{9, 5, 1}, 1);
  EXPECT_EQ(end.offset_px, -1);
  EXPECT_DOUBLE_EQ(end.offset_subpx, -1.0);
  const Peak end2 = find_peak(std::vector<float>{1, 5, 9}, 1);
  EXPECT_DOUBLE_EQ(end2.offset_subpx, 1.0);
  // Two equal maxima: the vertex lies half-way between them.
  const Peak pair = find_peak(std::vector<float>{1, 5, 5, 1, 0}, 2);
  EXPECT_EQ(pair.offset_px, 0);
  EXPECT_DOUBLE_EQ(pair.offset_subpx, -0.5);
  // Three equal values have no vertex: the integer peak.
  const Peak flat = find_peak(std::vector<float>{1, 5, 5, 5, 0}, 2);
  EXPECT_EQ(flat.offset_px, 0);
  EXPECT_DOUBLE_EQ(flat.offset_subpx, 0.0);
}

TEST(FindPeak, SinglePointAndEmptyCurves) {
  const Peak one = find_peak(std::vector<float>{4}, 0);
  EXPECT_EQ(one.offset_px, 0);
  EXPECT_DOUBLE_EQ(one.rho, 4.0);
  const Peak none = find_peak(std::span<const float>{}, 0);
  EXPECT_EQ(none.offset_px, 0);
  EXPECT_DOUBLE_EQ(none.rho, 0.0);
}

TEST(Score, NormalisedAndZeroForEmptyFrames) {
  EXPECT_DOUBLE_EQ(normalised_score(6.0, 4.0, 9.0), 1.0);
  EXPECT_DOUBLE_EQ(normalised_score(3.0, 4.0, 9.0), 0.5);
  EXPECT_DOUBLE_EQ(normalised_score(3.0, 0.0, 9.0), 0.0);
  EXPECT_DOUBLE_EQ(normalised_score(3.0, 4.0, 0.0), 0.0);
}

TEST(Angle, FovTimesOffsetOverWidth) {
  const double fov = 70.0 * std::numbers::pi / 180.0;
  EXPECT_DOUBLE_EQ(offset_to_angle(0.0, 40, fov), 0.0);
  EXPECT_NEAR(offset_to_angle(20.0, 40, fov), fov / 2, 1e-12);
  EXPECT_NEAR(offset_to_angle(-1.0, 40, fov), -fov / 40, 1e-12);
  EXPECT_NEAR(offset_to_angle(2.5, 40, fov), 2.5 * fov / 40, 1e-12);
}

}  // namespace
}  // namespace evtr
