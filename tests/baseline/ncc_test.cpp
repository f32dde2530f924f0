// Dall'Osto et al.'s NCC sweep: equal to a naive per-offset Pearson recomputation, known shifts
// recovered with the event matcher's sign, candidate ranking, degenerate images, errors, no
// allocation per match, and a (reported, not asserted) timing of preprocessing + 7 candidates.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "alloc_counter.hpp"
#include "baseline_util.hpp"
#include "evtr/baseline/ncc.hpp"
#include "evtr/baseline/preprocess.hpp"

namespace evtr {
namespace {

std::vector<NccTeach> prepare_all(const NccMatcher& m, const std::vector<FloatImage>& images) {
  std::vector<NccTeach> out;
  for (const auto& img : images) {
    auto t = m.prepare(img);
    EXPECT_TRUE(t) << t.error().message;
    out.push_back(std::move(*t));
  }
  return out;
}

std::size_t area_of(int w, int h) { return static_cast<std::size_t>(w) * static_cast<std::size_t>(h); }

template <class T>
std::vector<const T*> pointers(const std::vector<T>& v) {
  std::vector<const T*> p;
  for (const auto& x : v) p.push_back(&x);
  return p;
}

void expect_equal_to_naive(int w, int h, std::uint32_t seed, bool normalised) {
  auto m = NccMatcher::make({.width = w, .height = h, .max_candidates = 8});
  ASSERT_TRUE(m) << m.error().message;
  std::vector<FloatImage> teach;
  FloatImage query;
  if (normalised) {
    // What the matcher sees in use: patch-normalised random images.
    std::vector<std::int64_t> scratch;
    for (std::uint32_t j = 0; j < 4; ++j) {
      FloatImage img;
      patch_normalise(test::random_bytes(w, h, seed + j), w, h, 9, img, scratch);
      teach.push_back(img);
    }
    patch_normalise(test::random_bytes(w, h, seed + 99), w, h, 9, query, scratch);
  } else {
    // Off-centre values: the running sums must not lose the mean.
    for (std::uint32_t j = 0; j < 4; ++j) teach.push_back(test::random_image(w, h, seed + j, 2.0f, 3.0f));
    query = test::random_image(w, h, seed + 99, -0.5f, 4.0f);
  }
  const auto prepared = prepare_all(*m, teach);
  std::vector<CandidateMatch> out;
  CorrelationCurves fast, naive;
  ASSERT_TRUE(m->match(query, pointers(prepared), out, &fast));
  naive_ncc(query, pointers(teach), naive);
  ASSERT_EQ(fast.half, w / 2);
  ASSERT_EQ(fast.length(), 2 * (w / 2) + 1);
  ASSERT_EQ(fast.values.size(), naive.values.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < naive.values.size(); ++i)
    worst = std::max(worst, std::abs(static_cast<double>(fast.values[i]) - naive.values[i]));
  EXPECT_LE(worst, 1e-5) << w << "x" << h << (normalised ? " normalised" : " raw");
  // The peak reported is the curve's.
  for (int j = 0; j < 4; ++j) {
    const auto c = fast.curve(j);
    const auto best = std::max_element(c.begin(), c.end());
    EXPECT_EQ(out[static_cast<std::size_t>(j)].rho, *best);
    EXPECT_EQ(out[static_cast<std::size_t>(j)].score, *best);
  }
}

TEST(Ncc, EqualsNaivePearsonOnRandomImages) {
  expect_equal_to_naive(115, 44, 1, true);
  expect_equal_to_naive(115, 44, 2, false);
  expect_equal_to_naive(116, 44, 3, true);  // even width: 117 offsets
  for (const auto& [w, h] : {std::pair{1, 1}, {2, 3}, {11, 5}, {30, 1}}) {
    expect_equal_to_naive(w, h, static_cast<std::uint32_t>(w * h), false);
  }
}

// QVPR/teach-repeat's normxcorr2_horizontal_sweep written out per offset, quirks included: the
// padded teach image made positive (minus its minimum when that is negative, padding included)
// and window sums that leave out each window's first column, over n = h W.
void their_sweep(const FloatImage& query, const FloatImage& teach, std::vector<double>& curve_d_order) {
  const int w = query.width, h = query.height, half = w / 2, wp = w + 2 * half, len = 2 * half + 1;
  std::vector<double> ref(area_of(wp, h), 0.0);
  double lowest = 0.0;
  for (int r = 0; r < h; ++r)
    for (int x = 0; x < w; ++x) {
      ref[static_cast<std::size_t>(r * wp + x + half)] = teach.at(x, r);
      lowest = std::min(lowest, static_cast<double>(teach.at(x, r)));
    }
  for (double& v : ref) v -= lowest;
  double qmean = 0.0;
  for (const float v : query.data) qmean += v;
  qmean /= static_cast<double>(query.data.size());
  double qq = 0.0;
  for (const float v : query.data) qq += (v - qmean) * (v - qmean);
  const double n = static_cast<double>(w) * h;
  curve_d_order.assign(static_cast<std::size_t>(len), 0.0);
  for (int i = 0; i < len; ++i) {
    double num = 0.0, s1 = 0.0, s2 = 0.0;
    for (int r = 0; r < h; ++r)
      for (int x = 0; x < w; ++x) {
        const double t = ref[static_cast<std::size_t>(r * wp + i + x)];
        num += t * (query.at(x, r) - qmean);
        if (x > 0) {
          s1 += t;
          s2 += t * t;
        }
      }
    curve_d_order[static_cast<std::size_t>(len - 1 - i)] = num / std::sqrt((s2 - s1 * s1 / n) * qq);
  }
}

TEST(Ncc, TeachRepeatWindowSumsReproduceTheirCode) {
  std::vector<std::int64_t> scratch;
  for (const int w : {115, 116, 21}) {
    auto m = NccMatcher::make({.width = w, .height = 44, .teach_repeat_window_sums = true});
    ASSERT_TRUE(m);
    FloatImage teach, query;
    patch_normalise(test::random_bytes(w, 44, static_cast<std::uint32_t>(w)), w, 44, 9, teach, scratch);
    patch_normalise(test::random_bytes(w, 44, static_cast<std::uint32_t>(w + 1)), w, 44, 9, query, scratch);
    for (const FloatImage& q : {query, test::shift_image(teach, 5)}) {
      auto t = m->prepare(teach);
      ASSERT_TRUE(t);
      const NccTeach* cands[] = {&*t};
      std::vector<CandidateMatch> out;
      CorrelationCurves curves;
      ASSERT_TRUE(m->match(q, cands, out, &curves));
      std::vector<double> theirs;
      their_sweep(q, teach, theirs);
      const auto ours = curves.curve(0);
      double worst = 0.0;
      for (std::size_t i = 0; i < theirs.size(); ++i) worst = std::max(worst, std::abs(ours[i] - theirs[i]));
      EXPECT_LE(worst, 1e-5) << "w " << w;
    }
  }
}

// A textured scene seen by a 460 x 176 camera from two headings: the query view is the teach
// view moved right by 4 s pixels, s after the 4x area resize. Sign as the event matcher:
// Q(x + s) = T(x) gives d = +s, theta = FOV * s / W.
TEST(Ncc, KnownShiftOfATexturedImageIsRecoveredWithTheEventMatchersSign) {
  const int margin = 4 * 30;
  const GrayFrame scene = test::texture(460 + 2 * margin, 176, 7);
  auto pre = NccPreprocessor::make();
  auto m = NccMatcher::make();
  ASSERT_TRUE(pre && m);
  FloatImage teach_img, query_img;
  ASSERT_TRUE(pre->process(test::crop(scene, margin, 460), teach_img));
  auto teach = m->prepare(teach_img);
  ASSERT_TRUE(teach);
  const NccTeach* cands[] = {&*teach};
  std::vector<CandidateMatch> out;
  for (int s = -30; s <= 30; ++s) {
    ASSERT_TRUE(pre->process(test::crop(scene, margin - 4 * s, 460), query_img));
    ASSERT_TRUE(m->match(query_img, cands, out));
    EXPECT_EQ(out[0].offset_px, s);
    EXPECT_NEAR(out[0].theta_rad, s * (70.0 * std::numbers::pi / 180.0) / 115.0, 1e-12);
    EXPECT_GT(out[0].score, 0.5) << s;
    if (s == 0) {
      EXPECT_NEAR(out[0].score, 1.0, 1e-6);
    }
  }
}

TEST(Ncc, ShiftedNormalisedImageIsRecoveredOverTheWholeRange) {
  std::vector<std::int64_t> scratch;
  FloatImage teach_img;
  patch_normalise(test::random_bytes(115, 44, 11), 115, 44, 9, teach_img, scratch);
  auto m = NccMatcher::make();
  ASSERT_TRUE(m);
  auto teach = m->prepare(teach_img);
  ASSERT_TRUE(teach);
  const NccTeach* cands[] = {&*teach};
  std::vector<CandidateMatch> out;
  int wrong = 0;
  for (int d = -55; d <= 55; ++d) {
    ASSERT_TRUE(m->match(test::shift_image(teach_img, d), cands, out));
    if (out[0].offset_px != d && ++wrong <= 5) ADD_FAILURE() << "shift " << d << " found as " << out[0].offset_px;
  }
  EXPECT_EQ(wrong, 0);
}

TEST(Ncc, BestCandidateAndSubpixel) {
  std::vector<std::int64_t> scratch;
  std::vector<FloatImage> teach(7);
  for (std::uint32_t j = 0; j < 7; ++j) patch_normalise(test::random_bytes(115, 44, 20 + j), 115, 44, 9, teach[j], scratch);
  auto m = NccMatcher::make({.subpixel = true});
  ASSERT_TRUE(m);
  const auto prepared = prepare_all(*m, teach);
  std::vector<CandidateMatch> out;
  ASSERT_TRUE(m->match(test::shift_image(teach[3], -4), pointers(prepared), out));
  ASSERT_EQ(out.size(), 7u);
  for (std::size_t j = 0; j < 7; ++j)
    if (j != 3) {
      EXPECT_LT(out[j].score, out[3].score - 0.5) << j;
    }
  EXPECT_EQ(out[3].offset_px, -4);
  EXPECT_NEAR(out[3].offset_subpx, -4.0, 0.5);
  EXPECT_DOUBLE_EQ(out[3].theta_rad, out[3].offset_subpx * m->config().fov_rad / 115.0);
}

TEST(Ncc, FlatImagesCorrelateAtZeroWithoutNaN) {
  auto m = NccMatcher::make();
  ASSERT_TRUE(m);
  FloatImage flat;
  flat.reset(115, 44);
  std::vector<std::int64_t> scratch;
  FloatImage textured;
  patch_normalise(test::random_bytes(115, 44, 5), 115, 44, 9, textured, scratch);
  auto t_flat = m->prepare(flat), t_tex = m->prepare(textured);
  ASSERT_TRUE(t_flat && t_tex);
  const NccTeach* cands[] = {&*t_flat, &*t_tex};
  std::vector<CandidateMatch> out;
  CorrelationCurves curves;
  for (const FloatImage* q : {&flat, &textured}) {
    ASSERT_TRUE(m->match(*q, cands, out, &curves));
    for (const float v : curves.curve(0)) ASSERT_EQ(v, 0.0f);  // flat teach
    if (q == &flat) {
      for (const float v : curves.curve(1)) ASSERT_EQ(v, 0.0f);  // flat query
    }
    EXPECT_EQ(out[0].offset_px, 0);
    EXPECT_EQ(out[0].score, 0.0);
  }
}

TEST(Ncc, RejectsWrongSizesAndTooManyCandidates) {
  EXPECT_FALSE(NccMatcher::make({.width = 0}));
  EXPECT_FALSE(NccMatcher::make({.max_candidates = 0}));
  EXPECT_FALSE(NccMatcher::make({.fov_rad = 0.0}));
  auto m = NccMatcher::make({.max_candidates = 2});
  ASSERT_TRUE(m);
  EXPECT_FALSE(m->prepare(test::random_image(114, 44, 1)));
  const FloatImage q = test::random_image(115, 44, 2);
  auto t = m->prepare(q);
  ASSERT_TRUE(t);
  std::vector<CandidateMatch> out;
  const NccTeach* three[] = {&*t, &*t, &*t};
  auto r = m->match(q, three, out);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);
  const NccTeach* one[] = {&*t};
  EXPECT_FALSE(m->match(test::random_image(115, 43, 3), one, out));
  const NccTeach* null[] = {nullptr};
  EXPECT_FALSE(m->match(q, null, out));
  NccTeach broken = *t;
  broken.col_sum.pop_back();
  const NccTeach* bad[] = {&broken};
  EXPECT_FALSE(m->match(q, bad, out));
  EXPECT_TRUE(m->match(q, std::span<const NccTeach* const>{}, out));
  EXPECT_TRUE(out.empty());
}

TEST(Ncc, AllocationFreeAfterWarmUp) {
  auto m = NccMatcher::make({.max_candidates = 7});
  ASSERT_TRUE(m);
  std::vector<FloatImage> teach;
  for (std::uint32_t j = 0; j < 7; ++j) teach.push_back(test::random_image(115, 44, j));
  const auto prepared = prepare_all(*m, teach);
  const auto cands = pointers(prepared);
  const FloatImage q = test::random_image(115, 44, 100);
  std::vector<CandidateMatch> out;
  CorrelationCurves curves;
  ASSERT_TRUE(m->match(q, cands, out, &curves));
  ASSERT_TRUE(m->match(q, cands, out));
  const std::size_t before = test::allocations();
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(m->match(q, std::span(cands).first(static_cast<std::size_t>(1 + i % 7)), out, i % 2 ? &curves : nullptr));
  }
  EXPECT_EQ(test::allocations(), before);
}

TEST(SearchWindow, ClampsToTheMap) {
  auto range = [](std::size_t goal, std::size_t sr, std::size_t count) {
    const NodeRange r = search_window(goal, sr, count);
    return std::pair{r.first, r.last};
  };
  EXPECT_EQ(range(5, 3, 10), (std::pair<std::size_t, std::size_t>{2, 9}));
  EXPECT_EQ(range(0, 3, 10), (std::pair<std::size_t, std::size_t>{0, 4}));
  EXPECT_EQ(range(9, 3, 10), (std::pair<std::size_t, std::size_t>{6, 10}));
  EXPECT_EQ(range(20, 3, 10), (std::pair<std::size_t, std::size_t>{6, 10}));
  EXPECT_EQ(range(2, 0, 10), (std::pair<std::size_t, std::size_t>{2, 3}));
  EXPECT_EQ(range(1, 1, 2), (std::pair<std::size_t, std::size_t>{0, 2}));
  EXPECT_EQ(range(4, 2, 0), (std::pair<std::size_t, std::size_t>{0, 0}));
}

// Throwaway timing (printed, not asserted): one frame's preprocessing plus the 7-candidate sweep
// (sr = 3, their launch files), against the paper's 7.5 ms + 13.3 ms for the Python original.
TEST(Ncc, TimingOfPreprocessingAndSevenCandidates) {
  auto pre = NccPreprocessor::make();
  auto m = NccMatcher::make({.max_candidates = 7});
  ASSERT_TRUE(pre && m);
  for (const auto& [w, h] : {std::pair{640, 480}, {320, 180}}) {
    std::vector<FloatImage> teach(7);
    for (std::uint32_t j = 0; j < 7; ++j) ASSERT_TRUE(pre->process(test::texture(w, h, 40 + j), teach[j]));
    const auto prepared = prepare_all(*m, teach);
    const auto cands = pointers(prepared);
    const GrayFrame frame = test::texture(w, h, 99);
    FloatImage q;
    std::vector<CandidateMatch> out;
    ASSERT_TRUE(pre->process(frame, q));
    ASSERT_TRUE(m->match(q, cands, out));
    const int reps = 300;
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    for (int i = 0; i < reps; ++i) ASSERT_TRUE(pre->process(frame, q));
    const auto t1 = clock::now();
    for (int i = 0; i < reps; ++i) ASSERT_TRUE(m->match(q, cands, out));
    const auto t2 = clock::now();
    CorrelationCurves naive;
    naive_ncc(q, pointers(teach), naive);
    const auto t3 = clock::now();
    const double pre_us = std::chrono::duration<double, std::micro>(t1 - t0).count() / reps;
    const double match_us = std::chrono::duration<double, std::micro>(t2 - t1).count() / reps;
    const double naive_us = std::chrono::duration<double, std::micro>(t3 - t2).count();
    std::printf("[ timing ] %dx%d -> 115x44: preprocessing %.1f us, 7-candidate NCC %.1f us (%.1f us each; naive %.0f us, "
                "%.0fx); paper's Python 7500 + 13300 us\n",
                w, h, pre_us, match_us, match_us / 7.0, naive_us, naive_us / match_us);
  }
}

}  // namespace
}  // namespace evtr
