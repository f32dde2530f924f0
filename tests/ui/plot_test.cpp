// The plot widget's pure parts: tick choice against a brute-force search of the 1-2-5 series,
// labels, and the data <-> pixel mapping.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "evtr/ui/plot.hpp"

namespace evtr::ui {
namespace {

double ticks_inside(double lo, double hi, double step) { return std::floor(hi / step) - std::ceil(lo / step) + 1.0; }

TEST(PlotTicks, SmallestStepOfTheSeriesThatFitsAndOnlyTicksInside) {
  const std::vector<std::pair<double, double>> ranges = {
      {0, 10}, {-20, 20}, {-0.37, 0.81}, {0.001, 0.0042}, {3, 1997}, {-1e6, 2.5e6}, {99.2, 100.1}, {-40, -39.99}};
  for (const auto& [lo, hi] : ranges) {
    for (int max_ticks : {2, 3, 5, 8, 12}) {
      const Ticks t = nice_ticks(lo, hi, max_ticks);
      SCOPED_TRACE(::testing::Message() << "[" << lo << ", " << hi << "] max " << max_ticks << " step " << t.step);
      ASSERT_GT(t.step, 0.0);
      ASSERT_LE(static_cast<int>(t.values.size()), max_ticks);
      // Brute force: every step m * 10^k of the series, smallest first; the first that fits.
      double want = 0.0;
      for (int k = -12; k <= 12 && want == 0.0; ++k)
        for (double m : {1.0, 2.0, 5.0}) {
          const double s = m * std::pow(10.0, k);
          if (ticks_inside(lo, hi, s) <= static_cast<double>(max_ticks)) {
            want = s;
            break;
          }
        }
      EXPECT_NEAR(t.step, want, want * 1e-9);
      for (std::size_t i = 0; i < t.values.size(); ++i) {
        EXPECT_GE(t.values[i], lo - 1e-12 * std::abs(lo));
        EXPECT_LE(t.values[i], hi + 1e-12 * std::abs(hi));
        EXPECT_NEAR(std::remainder(t.values[i], t.step), 0.0, t.step * 1e-6);
        if (i > 0) {
          EXPECT_NEAR(t.values[i] - t.values[i - 1], t.step, t.step * 1e-6);
        }
      }
    }
  }
  // A symmetric range gets its ends and zero.
  const Ticks t = nice_ticks(-20, 20, 5);
  EXPECT_EQ(t.values, (std::vector<double>{-20, -10, 0, 10, 20}));
}

TEST(PlotTicks, DegenerateRanges) {
  EXPECT_EQ(nice_ticks(3.0, 3.0, 5).values, std::vector<double>{3.0});
  EXPECT_EQ(nice_ticks(3.0, 1.0, 5).values, std::vector<double>{3.0});
  EXPECT_TRUE(nice_ticks(std::numeric_limits<double>::quiet_NaN(), 1.0, 5).values.empty());
  EXPECT_EQ(nice_ticks(0.0, std::numeric_limits<double>::infinity(), 5).values, std::vector<double>{0.0});
  // No "-0" label from a tick that is zero up to rounding.
  const Ticks t = nice_ticks(-0.3, 0.3, 7);
  for (double v : t.values) EXPECT_NE(tick_label(v, t.step), "-0.0");
}

TEST(PlotTicks, LabelsCarryTheDecimalsTheStepNeeds) {
  EXPECT_EQ(tick_label(0.25, 0.05), "0.25");
  EXPECT_EQ(tick_label(0.5, 0.5), "0.5");
  EXPECT_EQ(tick_label(-40.0, 20.0), "-40");
  EXPECT_EQ(tick_label(2.0, 0.2), "2.0");
  EXPECT_EQ(tick_label(1e6, 5e5), "1e+06");
}

TEST(PlotMapping, LinearBothWaysAndYGrowsUp) {
  const AxisMap x{-20.0, 20.0, 100.0f, 500.0f};
  EXPECT_FLOAT_EQ(x.to_px(-20.0), 100.0f);
  EXPECT_FLOAT_EQ(x.to_px(0.0), 300.0f);
  EXPECT_FLOAT_EQ(x.to_px(20.0), 500.0f);
  EXPECT_NEAR(x.to_data(x.to_px(7.25)), 7.25, 1e-4);
  const AxisMap y{0.0, 1.0, 400.0f, 200.0f};  // data up = pixels up (smaller y)
  EXPECT_FLOAT_EQ(y.to_px(0.25), 350.0f);
  EXPECT_LT(y.to_px(0.9), y.to_px(0.1));
  EXPECT_NEAR(y.to_data(300.0f), 0.5, 1e-9);
  const AxisMap empty{2.0, 2.0, 10.0f, 20.0f};
  EXPECT_FLOAT_EQ(empty.to_px(5.0), 10.0f);
}

TEST(PlotMapping, DataRangeSkipsNonFiniteAndPads) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<float> ys = {1.0f, nan, 3.0f, 2.0f};
  const auto [lo, hi] = data_range(ys, 0.1);
  EXPECT_DOUBLE_EQ(lo, 0.8);
  EXPECT_DOUBLE_EQ(hi, 3.2);
  const std::vector<float> flat = {4.0f, 4.0f};
  EXPECT_EQ(data_range(flat, 0.1), (std::pair<double, double>{3.5, 4.5}));
  const std::vector<float> none = {nan};
  EXPECT_EQ(data_range(none, 0.1), (std::pair<double, double>{0.0, 1.0}));
}

}  // namespace
}  // namespace evtr::ui
