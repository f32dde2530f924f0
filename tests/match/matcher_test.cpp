#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <thread>

#include "alloc_counter.hpp"
#include "evtr/match/matcher.hpp"
#include "match_util.hpp"

namespace evtr {
namespace {

constexpr CorrelationMethod kMethods[] = {CorrelationMethod::fast, CorrelationMethod::reference,
                                          CorrelationMethod::concatenated, CorrelationMethod::naive};

Matcher make_matcher(CorrelationMethod method, int w = 320, int h = 180, int max_candidates = 9,
                     FrameValues values = FrameValues::zero_one, int ck = 8) {
  MatchConfig mc;
  mc.method = method;
  mc.max_candidates = max_candidates;
  mc.values = values;
  mc.compress = ck;
  auto m = Matcher::make(mc, w, h);
  EXPECT_TRUE(m.has_value()) << (m ? "" : m.error().message);
  return std::move(*m);
}

TEST(Matcher, DefaultsAreThePapers) {
  const MatchConfig mc;
  EXPECT_EQ(mc.compress, 8);
  EXPECT_EQ(mc.values, FrameValues::zero_one);
  EXPECT_NEAR(mc.fov_rad * 180.0 / std::numbers::pi, 70.0, 1e-9);
  EXPECT_EQ(mc.method, CorrelationMethod::fast);
  auto m = Matcher::make(mc, 320, 180);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->compressed_width(), 40);
  EXPECT_EQ(m->config().compress, 8);
}

TEST(Matcher, InvalidConfigurationsAreErrors) {
  auto expect_error = [](MatchConfig mc, int w, int h, const char* what) {
    auto m = Matcher::make(mc, w, h);
    ASSERT_FALSE(m.has_value()) << what;
    EXPECT_EQ(m.error().code, ErrorCode::invalid_argument) << what;
    EXPECT_FALSE(m.error().message.empty());
  };
  MatchConfig mc;
  expect_error(mc, 0, 180, "empty width");
  expect_error(mc, 320, 0, "empty height");
  mc.compress = 0;
  expect_error(mc, 320, 180, "C_k 0");
  mc.compress = 321;
  expect_error(mc, 320, 180, "C_k wider than the frame");
  mc = {};
  mc.max_candidates = 0;
  expect_error(mc, 320, 180, "no candidates");
  mc = {};
  mc.fov_rad = 0.0;
  expect_error(mc, 320, 180, "zero FOV");
  mc.fov_rad = std::nan("");
  expect_error(mc, 320, 180, "NaN FOV");
  mc = {};
  mc.method = static_cast<CorrelationMethod>(42);
  expect_error(mc, 320, 180, "unknown method");
}

TEST(Matcher, WrongSizesAndTooManyCandidatesAreErrors) {
  for (CorrelationMethod method : kMethods) {
    Matcher m = make_matcher(method, 320, 180, 3);
    const BinaryFrame good = test::random_binary(320, 180, 0.2, 1);
    const BinaryFrame small = test::random_binary(160, 180, 0.2, 2);
    auto bad_teach = m.prepare(small.view());
    ASSERT_FALSE(bad_teach.has_value());
    EXPECT_EQ(bad_teach.error().code, ErrorCode::invalid_argument);
    auto p = m.prepare(good.view());
    ASSERT_TRUE(p.has_value());
    std::vector<CandidateMatch> out;
    const std::vector<const PreparedTeach*> one{&*p};
    auto wrong_repeat = m.match(small.view(), one, out);
    ASSERT_FALSE(wrong_repeat.has_value());
    EXPECT_EQ(wrong_repeat.error().code, ErrorCode::invalid_argument);
    EXPECT_NE(wrong_repeat.error().message.find("160x180"), std::string::npos) << wrong_repeat.error().message;
    const std::vector<const PreparedTeach*> four{&*p, &*p, &*p, &*p};
    auto too_many = m.match(good.view(), four, out);
    ASSERT_FALSE(too_many.has_value());
    EXPECT_EQ(too_many.error().code, ErrorCode::invalid_argument);
    const std::vector<const PreparedTeach*> null{nullptr};
    EXPECT_FALSE(m.match(good.view(), null, out).has_value());
    EXPECT_TRUE(m.match(good.view(), one, out).has_value());
    const std::vector<const PreparedTeach*> none;
    ASSERT_TRUE(m.match(good.view(), none, out).has_value());
    EXPECT_TRUE(out.empty());
  }
}

TEST(Matcher, CandidatesFromAnotherConfigurationAreErrors) {
  Matcher m8 = make_matcher(CorrelationMethod::fast, 320, 180, 2, FrameValues::zero_one, 8);
  Matcher m4 = make_matcher(CorrelationMethod::fast, 320, 180, 2, FrameValues::zero_one, 4);
  Matcher ref = make_matcher(CorrelationMethod::reference, 320, 180, 2);
  const BinaryFrame f = test::random_binary(320, 180, 0.2, 1);
  auto from4 = m4.prepare(f.view());
  auto from_ref = ref.prepare(f.view());
  ASSERT_TRUE(from4.has_value() && from_ref.has_value());
  std::vector<CandidateMatch> out;
  EXPECT_FALSE(m8.match(f.view(), std::vector<const PreparedTeach*>{&*from4}, out).has_value());
  // A reference matcher's candidate has no spectrum, which the fast method needs.
  EXPECT_FALSE(m8.match(f.view(), std::vector<const PreparedTeach*>{&*from_ref}, out).has_value());
  // The other way round works: the image is all the reference method needs.
  auto from8 = m8.prepare(f.view());
  ASSERT_TRUE(from8.has_value());
  EXPECT_TRUE(ref.match(f.view(), std::vector<const PreparedTeach*>{&*from8}, out).has_value());
}

TEST(Matcher, IdenticalFramesScoreOne) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto& frames = test::real_frames();
  ASSERT_FALSE(frames.empty());
  for (CorrelationMethod method : kMethods)
    for (FrameValues values : {FrameValues::zero_one, FrameValues::signed_pm1})
      for (int ck : {8, 1}) {
        Matcher m = make_matcher(method, 320, 180, 3, values, ck);
        std::vector<PreparedTeach> prepared;
        for (std::size_t k : {50u, 0u, 100u}) prepared.push_back(*m.prepare(frames[k].view()));
        const auto ptrs = test::pointers(prepared, prepared.size());
        std::vector<CandidateMatch> out;
        CorrelationCurves curves;
        ASSERT_TRUE(m.match(frames[50].view(), ptrs, out, &curves).has_value());
        ASSERT_EQ(out.size(), 3u);
        EXPECT_EQ(curves.candidates, 3);
        EXPECT_EQ(curves.half, m.compressed_width() / 2);
        EXPECT_NEAR(out[0].score, 1.0, 1e-5) << static_cast<int>(method) << " ck " << ck;
        EXPECT_EQ(out[0].offset_px, 0);
        EXPECT_NEAR(out[0].theta_rad, 0.0, 1e-12);
        EXPECT_DOUBLE_EQ(out[0].rho, curves.curve(0)[static_cast<std::size_t>(curves.half)]);
        if (values == FrameValues::zero_one) {
          // Other frames of the same burst score lower, and never above 1.
          EXPECT_LT(out[1].score, out[0].score);
          EXPECT_LT(out[2].score, out[0].score);
          EXPECT_GE(out[1].score, 0.0);
        }
      }
}

TEST(Matcher, AllMethodsGiveTheSameMatches) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto& frames = test::real_frames();
  ASSERT_FALSE(frames.empty());
  std::vector<std::vector<CandidateMatch>> results;
  for (CorrelationMethod method : kMethods) {
    Matcher m = make_matcher(method);
    std::vector<PreparedTeach> prepared;
    for (std::size_t k = 0; k < 9; ++k) prepared.push_back(*m.prepare(frames[10 * k + 5].view()));
    std::vector<CandidateMatch> out;
    ASSERT_TRUE(m.match(frames[47].view(), test::pointers(prepared, 9), out).has_value());
    results.push_back(out);
  }
  for (std::size_t i = 1; i < results.size(); ++i)
    for (std::size_t j = 0; j < 9; ++j) {
      EXPECT_EQ(results[i][j].offset_px, results[0][j].offset_px) << "method " << i << " candidate " << j;
      EXPECT_NEAR(results[i][j].rho, results[0][j].rho, 1e-4 * results[0][j].rho + 1e-3);
      EXPECT_NEAR(results[i][j].score, results[0][j].score, 1e-4);
    }
}

TEST(Matcher, AllocationCounterCounts) {
  const std::size_t before = test::allocations();
  auto p = std::make_unique<std::vector<int>>(100);
  volatile int* keep = p->data();  // the allocation must really happen
  keep[0] = 1;
  EXPECT_GE(test::allocations() - before, 2u);
}

TEST(Matcher, FastMatchDoesNotAllocateAfterWarmUp) {
  Matcher m = make_matcher(CorrelationMethod::fast);
  std::vector<PreparedTeach> prepared;
  for (std::uint32_t k = 0; k < 9; ++k) prepared.push_back(*m.prepare(test::random_binary(320, 180, 0.1, k).view()));
  const auto ptrs = test::pointers(prepared, 9);
  const BinaryFrame repeat = test::random_binary(320, 180, 0.1, 99);
  std::vector<CandidateMatch> out;
  CorrelationCurves curves;
  ASSERT_TRUE(m.match(repeat.view(), ptrs, out).has_value());
  ASSERT_TRUE(m.match(repeat.view(), ptrs, out, &curves).has_value());
  const std::size_t before = test::allocations();
  for (int i = 0; i < 10; ++i) {
    auto ok = m.match(repeat.view(), ptrs, out);
    auto ok2 = m.match(repeat.view(), ptrs, out, &curves);
    if (!ok || !ok2) break;
  }
  EXPECT_EQ(test::allocations() - before, 0u);
}

TEST(Matcher, FastCorrelatorDoesNotAllocate) {
  FastCorrelator fast(40, 180, 9);
  std::vector<TeachSpectrum> spectra;
  for (std::uint32_t k = 0; k < 9; ++k)
    spectra.push_back(fast.prepare(test::to_image(test::random_binary(320, 180, 0.1, k), 8, FrameValues::zero_one)));
  std::vector<const TeachSpectrum*> ptrs;
  for (const auto& s : spectra) ptrs.push_back(&s);
  const FloatImage repeat = test::to_image(test::random_binary(320, 180, 0.1, 50), 8, FrameValues::zero_one);
  CorrelationCurves out;
  fast.correlate(repeat, ptrs, out);
  const std::size_t before = test::allocations();
  for (int i = 0; i < 10; ++i) fast.correlate(repeat, ptrs, out);
  EXPECT_EQ(test::allocations() - before, 0u);
}

TEST(Matcher, PrepareRunsBesideMatch) {
  // The teach recorder prepares nodes on its own thread while the matcher thread matches.
  Matcher m = make_matcher(CorrelationMethod::fast, 320, 180, 3);
  std::vector<BinaryFrame> frames;
  for (std::uint32_t k = 0; k < 8; ++k) frames.push_back(test::random_binary(320, 180, 0.15, k));
  std::vector<PreparedTeach> reference;
  for (const auto& f : frames) reference.push_back(*m.prepare(f.view()));
  std::vector<PreparedTeach> concurrent(frames.size());
  std::thread preparer([&] {
    for (int round = 0; round < 20; ++round)
      for (std::size_t k = 0; k < frames.size(); ++k) concurrent[k] = *m.prepare(frames[k].view());
  });
  const auto ptrs = test::pointers(reference, 3);
  std::vector<CandidateMatch> out, first;
  ASSERT_TRUE(m.match(frames[0].view(), ptrs, first).has_value());
  for (int i = 0; i < 2000; ++i) {
    ASSERT_TRUE(m.match(frames[0].view(), ptrs, out).has_value());
    ASSERT_EQ(out[1].rho, first[1].rho);
  }
  preparer.join();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(concurrent[k].spectrum.re, reference[k].spectrum.re);
    EXPECT_EQ(concurrent[k].spectrum.im, reference[k].spectrum.im);
  }
}

TEST(Matcher, MovedMatcherStillWorks) {
  Matcher a = make_matcher(CorrelationMethod::fast, 320, 180, 2);
  const BinaryFrame f = test::random_binary(320, 180, 0.2, 5);
  auto p = a.prepare(f.view());
  ASSERT_TRUE(p.has_value());
  Matcher b = std::move(a);
  std::vector<CandidateMatch> out;
  ASSERT_TRUE(b.match(f.view(), std::vector<const PreparedTeach*>{&*p}, out).has_value());
  EXPECT_NEAR(out[0].score, 1.0, 1e-5);
}

}  // namespace
}  // namespace evtr
