// Every FFT implementation against the spatial double loop.
#include <gtest/gtest.h>

#include <functional>
#include <ostream>
#include <stdexcept>
#include <string>

#include "evtr/match/correlation.hpp"
#include "match_util.hpp"

namespace evtr {
namespace {

using test::pointers;
using test::relative_error;

constexpr double kTolerance = 1e-4;  // max |P - P_naive| / max |P_naive|

// S = 1 .. n.
std::vector<std::size_t> all_up_to(std::size_t n) {
  std::vector<std::size_t> v;
  for (std::size_t s = 1; s <= n; ++s) v.push_back(s);
  return v;
}

// The candidate counts to try for a width: all of 1 .. 9 where planning is cheap. Each S is a new
// concatenated frame width, whose 2D plans FFTW measures for seconds when w is in the hundreds.
std::vector<std::size_t> counts_for(int w) { return w >= 100 ? std::vector<std::size_t>{1, 2, 9} : all_up_to(9); }

// Correlates `repeat` against the first S of `teach` for each S in `counts` with all three FFT
// implementations and compares every curve with the naive one.
void expect_agreement(const FloatImage& repeat, const std::vector<FloatImage>& teach, const std::string& what,
                      const std::vector<std::size_t>& counts) {
  SCOPED_TRACE(what);
  const int w = repeat.width, h = repeat.height;
  const auto all = pointers(teach, teach.size());
  CorrelationCurves naive;
  naive_correlate(repeat, all, naive);
  ASSERT_EQ(naive.half, w / 2);
  ASSERT_EQ(naive.candidates, static_cast<int>(teach.size()));
  ReferenceCorrelator reference(w, h);
  ConcatenatedCorrelator concatenated(w, h, static_cast<int>(teach.size()));
  FastCorrelator fast(w, h, static_cast<int>(teach.size()));
  CorrelationCurves out;
  double worst = 0.0;
  for (std::size_t s : counts) {
    const auto some = pointers(teach, s);
    struct Run { const char* name; std::function<void()> run; };
    const Run runs[] = {{"reference", [&] { reference.correlate(repeat, some, out); }},
                        {"concatenated", [&] { concatenated.correlate(repeat, some, out); }},
                        {"fast", [&] { fast.correlate(repeat, some, out); }}};
    for (const auto& r : runs) {
      r.run();
      ASSERT_EQ(out.candidates, static_cast<int>(s)) << r.name;
      ASSERT_EQ(out.half, naive.half) << r.name;
      for (int j = 0; j < static_cast<int>(s); ++j) {
        const double e = relative_error(out, naive, j);
        worst = std::max(worst, e);
        EXPECT_LT(e, kTolerance) << r.name << ", S = " << s << ", candidate " << j;
      }
    }
  }
  ::testing::Test::RecordProperty("worst_relative_error_" + what, std::to_string(worst));
}

struct RandomCase {
  int w, h;   // binary frame size
  int ck;     // compression
  double density;
};

std::string describe(const RandomCase& c, FrameValues v) {
  return std::to_string(c.w) + "x" + std::to_string(c.h) + "_ck" + std::to_string(c.ck) +
         (v == FrameValues::signed_pm1 ? "_pm1" : "_01");
}

void PrintTo(const RandomCase& c, std::ostream* os) {
  *os << c.w << "x" << c.h << "_ck" << c.ck << "_to" << c.w / c.ck << "cols_p" << static_cast<int>(c.density * 100);
}

class CorrelationRandom : public ::testing::TestWithParam<RandomCase> {};

TEST_P(CorrelationRandom, AllImplementationsAgreeWithNaive) {
  const RandomCase c = GetParam();
  for (FrameValues values : {FrameValues::zero_one, FrameValues::signed_pm1}) {
    const FloatImage repeat = test::to_image(test::random_binary(c.w, c.h, c.density, 100), c.ck, values);
    std::vector<FloatImage> teach;
    for (std::uint32_t j = 0; j < 9; ++j)
      teach.push_back(test::to_image(test::random_binary(c.w, c.h, c.density, 200 + j), c.ck, values));
    expect_agreement(repeat, teach, describe(c, values), counts_for(repeat.width));
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, CorrelationRandom,
                         ::testing::Values(RandomCase{320, 180, 8, 0.15},  // the default: 40 x 180
                                           RandomCase{320, 180, 1, 0.15},  // uncompressed
                                           RandomCase{321, 180, 3, 0.3},   // 107 columns (odd)
                                           RandomCase{41, 13, 1, 0.5},     // odd width
                                           RandomCase{33, 20, 1, 0.2},
                                           RandomCase{7, 3, 1, 0.5},
                                           RandomCase{2, 2, 1, 0.5},
                                           RandomCase{1, 5, 1, 0.6}));     // a single column

TEST(Correlation, RealFramesAgreeWithNaive) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto& frames = test::real_frames();
  ASSERT_EQ(frames.size(), 120u);
  for (int ck : {8, 1})
    for (FrameValues values : {FrameValues::zero_one, FrameValues::signed_pm1}) {
      const FloatImage repeat = test::to_image(frames[45], ck, values);
      std::vector<FloatImage> teach;
      for (std::size_t j = 0; j < 9; ++j) teach.push_back(test::to_image(frames[j * 13], ck, values));
      expect_agreement(repeat, teach,
                       "real_ck" + std::to_string(ck) + (values == FrameValues::signed_pm1 ? "_pm1" : "_01"),
                       ck == 1 ? std::vector<std::size_t>{1, 9} : all_up_to(9));
    }
}

TEST(Correlation, NaiveMatchesTheDefinitionOnAHandExample) {
  // R = [0 1 2], T = [1 0 0] (one row): P(d) = R(0 + d) T(0) = R(d) for d in [-1, 1].
  FloatImage r, t;
  r.reset(3, 1);
  t.reset(3, 1);
  r.data = {0, 1, 2};
  t.data = {1, 0, 0};
  const std::vector<const FloatImage*> teach{&t};
  CorrelationCurves out;
  naive_correlate(r, teach, out);
  ASSERT_EQ(out.half, 1);
  EXPECT_EQ(std::vector<float>(out.curve(0).begin(), out.curve(0).end()), (std::vector<float>{0, 0, 1}));
  FastCorrelator fast(3, 1, 1);
  fast.correlate(r, teach, out);
  EXPECT_NEAR(out.curve(0)[0], 0.0f, 1e-6f);
  EXPECT_NEAR(out.curve(0)[1], 0.0f, 1e-6f);
  EXPECT_NEAR(out.curve(0)[2], 1.0f, 1e-6f);
}

TEST(Correlation, FastLengthIsAFastLengthWithoutWrap) {
  for (int w : {1, 2, 7, 40, 41, 107, 320, 640}) {
    FastCorrelator fast(w, 2, 1);
    const int l = fast.fft_length();
    EXPECT_GE(2 * l, 3 * w + 2) << w;  // L >= 1.5 w + 1
    int r = l;
    for (int f : {2, 3, 5})
      while (r % f == 0) r /= f;
    EXPECT_EQ(r, 1) << "L = " << l << " is not 2^a 3^b 5^c";
  }
  EXPECT_EQ(FastCorrelator(40, 180).fft_length(), 64);
}

TEST(Correlation, EmptyCandidateListGivesNoCurves) {
  const FloatImage repeat = test::to_image(test::random_binary(40, 10, 0.3, 1), 1, FrameValues::zero_one);
  const std::vector<const FloatImage*> none;
  CorrelationCurves out;
  ReferenceCorrelator(40, 10).correlate(repeat, none, out);
  EXPECT_EQ(out.candidates, 0);
  ConcatenatedCorrelator(40, 10, 4).correlate(repeat, none, out);
  EXPECT_EQ(out.candidates, 0);
  FastCorrelator(40, 10, 4).correlate(repeat, none, out);
  EXPECT_EQ(out.candidates, 0);
  naive_correlate(repeat, none, out);
  EXPECT_EQ(out.candidates, 0);
}

TEST(Correlation, PreparedSpectraAreReusable) {
  // Spectra prepared once give the same curves match after match, in any candidate order.
  const int w = 40, h = 30;
  FastCorrelator fast(w, h, 3);
  std::vector<FloatImage> teach;
  for (std::uint32_t j = 0; j < 3; ++j) teach.push_back(test::to_image(test::random_binary(w, h, 0.3, j), 1, FrameValues::zero_one));
  std::vector<TeachSpectrum> spectra;
  for (const auto& t : teach) spectra.push_back(fast.prepare(t));
  EXPECT_EQ(spectra[0].width, w);
  EXPECT_EQ(spectra[0].height, h);
  double e = 0;
  for (float v : teach[0].data) e += static_cast<double>(v) * v;
  EXPECT_DOUBLE_EQ(spectra[0].energy, e);
  CorrelationCurves naive, out;
  for (int round = 0; round < 3; ++round) {
    const FloatImage repeat = test::to_image(test::random_binary(w, h, 0.3, 50u + static_cast<std::uint32_t>(round)), 1, FrameValues::zero_one);
    const std::vector<const TeachSpectrum*> order{&spectra[2], &spectra[0], &spectra[1]};
    const std::vector<const FloatImage*> images{&teach[2], &teach[0], &teach[1]};
    fast.correlate(repeat, order, out);
    naive_correlate(repeat, images, naive);
    for (int j = 0; j < 3; ++j) EXPECT_LT(relative_error(out, naive, j), kTolerance);
  }
}

}  // namespace
}  // namespace evtr

namespace evtr {
namespace {

TEST(Correlation, ConstructorsRejectEmptySizes) {
  EXPECT_THROW(ReferenceCorrelator(0, 10), std::invalid_argument);
  EXPECT_THROW(ConcatenatedCorrelator(10, 0, 3), std::invalid_argument);
  EXPECT_THROW(ConcatenatedCorrelator(10, 10, 0), std::invalid_argument);
  EXPECT_THROW(FastCorrelator(-1, 10, 3), std::invalid_argument);
  EXPECT_THROW(FastCorrelator(10, 10, 0), std::invalid_argument);
}

}  // namespace
}  // namespace evtr
