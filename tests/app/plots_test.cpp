#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include "evtr/app/plots.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Each test writes into its own directory; EVTR_KEEP_PLOTS=<dir> copies the PNGs there to look at.
class Plots : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("evtr_plots_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (const char* keep = std::getenv("EVTR_KEEP_PLOTS"); keep != nullptr && *keep != '\0') {
      fs::create_directories(keep);
      for (const auto& e : fs::directory_iterator(dir_))
        fs::copy_file(e.path(), fs::path(keep) / e.path().filename(), fs::copy_options::overwrite_existing);
    }
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

// Pixels of `img` within `tol` of colour c (per channel) inside the fractional rectangle.
int count_colour(const cv::Mat& img, Rgb c, double fx0, double fx1, double fy0, double fy1, int tol = 20) {
  int n = 0;
  const int x0 = static_cast<int>(fx0 * img.cols), x1 = static_cast<int>(fx1 * img.cols);
  const int y0 = static_cast<int>(fy0 * img.rows), y1 = static_cast<int>(fy1 * img.rows);
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const auto& p = img.at<cv::Vec3b>(y, x);  // BGR
      if (std::abs(p[2] - c.r) <= tol && std::abs(p[1] - c.g) <= tol && std::abs(p[0] - c.b) <= tol) ++n;
    }
  }
  return n;
}

// Share of pixels that are not white in the fractional rectangle.
double ink(const cv::Mat& img, double fx0, double fx1, double fy0, double fy1) {
  int n = 0, total = 0;
  for (int y = static_cast<int>(fy0 * img.rows); y < static_cast<int>(fy1 * img.rows); ++y) {
    for (int x = static_cast<int>(fx0 * img.cols); x < static_cast<int>(fx1 * img.cols); ++x) {
      const auto& p = img.at<cv::Vec3b>(y, x);
      ++total;
      if (p[0] < 200 || p[1] < 200 || p[2] < 200) ++n;
    }
  }
  return total > 0 ? static_cast<double>(n) / total : 0.0;
}

LinePlot trajectory_plot() {
  LinePlot p;
  p.title = "Teach and repeat trajectories (route loop_a, 0.5 m/s)";
  p.x_label = "x [m]";
  p.y_label = "y [m]";
  p.equal_aspect = true;
  Series teach{"teach (ground truth)", {}, {}, {}};
  Series a{"evtr (ours)", {}, {}, {}};
  Series b{"Dall'Osto baseline", {}, {}, {}};
  Series c{"odometry only", {}, {}, {}};
  for (int i = 0; i <= 400; ++i) {
    const double t = 2.0 * std::numbers::pi * i / 400.0;
    teach.x.push_back(6.0 * std::cos(t));
    teach.y.push_back(3.0 * std::sin(t));
    a.x.push_back(6.05 * std::cos(t) + 0.04 * std::sin(9 * t));
    a.y.push_back(3.05 * std::sin(t));
    b.x.push_back(6.2 * std::cos(t));
    b.y.push_back(3.15 * std::sin(t) + 0.08 * std::sin(5 * t));
    c.x.push_back((6.0 + 0.12 * t) * std::cos(t));
    c.y.push_back((3.0 + 0.1 * t) * std::sin(t));
  }
  p.series = {teach, a, b, c};
  p.markers = {{"start", 6.0, 0.0}, {"end", c.x.back(), c.y.back()}};
  return p;
}

TEST_F(Plots, TrajectoryHasSizeAndSeriesColours) {
  const auto png = dir_ / "trajectory.png";
  const LinePlot p = trajectory_plot();
  auto r = write_line_plot(png, p);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FALSE(fs::exists(fs::path(png.string() + ".partial")));
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1200);
  EXPECT_EQ(img.rows, 900);
  // Every series colour appears in the plot area, left of the legend.
  for (std::size_t i = 0; i < p.series.size(); ++i)
    EXPECT_GT(count_colour(img, palette_colour(i), 0.1, 0.7, 0.08, 0.9), 100) << p.series[i].label;
  // The legend (right of the plot) has text in it.
  EXPECT_GT(ink(img, 0.72, 1.0, 0.05, 0.4), 0.005);
}

TEST_F(Plots, EqualAspectMakesACircleRound) {
  LinePlot p;
  p.title = "circle";
  p.x_label = "x [m]";
  p.y_label = "y [m]";
  p.equal_aspect = true;
  Series s{"r = 1 m", {}, {}, {Rgb{0, 0, 255}, Dash::solid, 3.0}};
  for (int i = 0; i <= 360; ++i) {
    s.x.push_back(std::cos(i * std::numbers::pi / 180.0));
    s.y.push_back(std::sin(i * std::numbers::pi / 180.0));
  }
  p.series = {s};
  const auto png = dir_ / "circle.png";
  ASSERT_TRUE(write_line_plot(png, p));
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  int x_lo = img.cols, x_hi = 0, y_lo = img.rows, y_hi = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const auto& px = img.at<cv::Vec3b>(y, x);
      if (px[0] > 200 && px[1] < 60 && px[2] < 60 && x < img.cols * 0.84) {
        x_lo = std::min(x_lo, x);
        x_hi = std::max(x_hi, x);
        y_lo = std::min(y_lo, y);
        y_hi = std::max(y_hi, y);
      }
    }
  }
  ASSERT_GT(x_hi, x_lo);
  const double w = x_hi - x_lo, h = y_hi - y_lo;
  EXPECT_NEAR(w / h, 1.0, 0.03) << w << " x " << h;
}

TEST_F(Plots, ErrorPlotSkipsNaNAndHandlesDegenerateSeries) {
  LinePlot p;
  p.title = "Cross-track error along the route";
  p.x_label = "distance travelled [m]";
  p.y_label = "cross-track error [cm]";
  p.y_min = 0.0;
  p.width_px = 1000;
  p.height_px = 600;
  Series a{"evtr", {}, {}, {}}, b{"baseline", {}, {}, {}};
  for (int i = 0; i <= 300; ++i) {
    const double d = 0.1 * i;
    a.x.push_back(d);
    a.y.push_back(i >= 100 && i < 120 ? kNaN : 2.0 + 1.5 * std::sin(d));
    b.x.push_back(d);
    b.y.push_back(6.0 + 3.0 * std::sin(0.5 * d) + 0.02 * d * d);
  }
  p.series = {a, b, Series{"empty", {}, {}, {}}, Series{"one point", {15.0}, {4.0}, {}}};
  const auto png = dir_ / "xte.png";
  auto r = write_line_plot(png, p);
  ASSERT_TRUE(r) << r.error().message;
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1000);
  EXPECT_EQ(img.rows, 600);
  EXPECT_GT(count_colour(img, palette_colour(0), 0.1, 0.7, 0.1, 0.88), 100);
  EXPECT_GT(count_colour(img, palette_colour(1), 0.1, 0.7, 0.1, 0.88), 100);
  EXPECT_GT(count_colour(img, palette_colour(3), 0.1, 0.7, 0.1, 0.88), 10);  // the single point's dot
}

TEST_F(Plots, AllEqualValuesAndASinglePointArePadded) {
  LinePlot flat;
  flat.title = "constant";
  flat.x_label = "t [s]";
  flat.y_label = "v [m/s]";
  flat.series = {Series{"v", {0.0, 1.0, 2.0}, {0.5, 0.5, 0.5}, {}}};
  ASSERT_TRUE(write_line_plot(dir_ / "flat.png", flat));
  LinePlot point;
  point.title = "one point";
  point.x_label = "x [m]";
  point.y_label = "y [m]";
  point.equal_aspect = true;
  point.series = {Series{"p", {0.0}, {0.0}, {}}};
  auto r = write_line_plot(dir_ / "point.png", point);
  ASSERT_TRUE(r) << r.error().message;
  const cv::Mat img = cv::imread((dir_ / "flat.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_GT(count_colour(img, palette_colour(0), 0.15, 0.7, 0.2, 0.8), 100);
}

TEST_F(Plots, SuccessRateBars) {
  BarPlot p;
  p.title = "Route completion by repeat speed (5 repeats each)";
  p.x_label = "repeat speed";
  p.y_label = "success rate [%]";
  p.groups = {"0.3 m/s", "0.5 m/s", "1.0 m/s", "1.7 m/s"};
  p.series = {BarSeries{"evtr (ours)", {100, 100, 80, 60}, {}},
              BarSeries{"Dall'Osto baseline", {100, 80, 40, 0}, {}},
              BarSeries{"odometry only", {20, kNaN, 0, 0}, {}}};
  p.y_max = 100.0;
  p.value_suffix = "%";
  const auto png = dir_ / "success.png";
  auto r = write_bar_plot(png, p);
  ASSERT_TRUE(r) << r.error().message;
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1200);
  EXPECT_EQ(img.rows, 900);
  for (std::size_t i = 0; i < p.series.size(); ++i)
    EXPECT_GT(count_colour(img, palette_colour(i + 1), 0.1, 0.75, 0.1, 0.9, 8), 200) << p.series[i].label;
}

TEST_F(Plots, ErrorsNameTheProblem) {
  LinePlot empty;
  empty.title = "nothing";
  auto r = write_line_plot(dir_ / "empty.png", empty);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);

  LinePlot nan_only = empty;
  nan_only.series = {Series{"nan", {kNaN, 1.0}, {1.0, kNaN}, {}}};
  r = write_line_plot(dir_ / "nan.png", nan_only);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);

  LinePlot mismatched = empty;
  mismatched.series = {Series{"bad", {1.0, 2.0}, {1.0}, {}}};
  r = write_line_plot(dir_ / "bad.png", mismatched);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("bad"), std::string::npos);

  const LinePlot good = trajectory_plot();
  r = write_line_plot(dir_ / "no_such_dir" / "x.png", good);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::io);
  EXPECT_NE(r.error().message.find("no_such_dir"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "no_such_dir"));

  BarPlot bars;
  auto b = write_bar_plot(dir_ / "bars.png", bars);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().code, ErrorCode::invalid_argument);
  bars.groups = {"a", "b"};
  bars.series = {BarSeries{"s", {1.0}, {}}};
  b = write_bar_plot(dir_ / "bars.png", bars);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().code, ErrorCode::invalid_argument);
  EXPECT_FALSE(fs::exists(dir_ / "bars.png"));
  EXPECT_FALSE(fs::exists(dir_ / "bars.png.partial"));
}

TEST_F(Plots, ConcurrentCallsAreSerialised) {
  const LinePlot p = trajectory_plot();
  std::vector<std::thread> threads;
  std::vector<int> ok(4, 0);
  for (std::size_t i = 0; i < 4; ++i)
    threads.emplace_back([&, i] { ok[i] = write_line_plot(dir_ / ("t" + std::to_string(i) + ".png"), p).has_value() ? 1 : 0; });
  for (auto& t : threads) t.join();
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(ok[i]);
    const cv::Mat img = cv::imread((dir_ / ("t" + std::to_string(i) + ".png")).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty());
    EXPECT_EQ(img.cols, 1200);
  }
}

}  // namespace
}  // namespace evtr::app
