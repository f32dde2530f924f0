// SpilledValues keeps a run's values exactly in bounded memory: its percentiles and its replay
// agree with keeping every value, whether the values fit in its buffer or spill to its file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

#include "evtr/app/spilled_values.hpp"
#include "evtr/metrics/summary.hpp"
#include "temp_dir.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

std::size_t files_in(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(SpilledValues, PercentilesAndReplayAreExactBeyondTheBuffer) {
  test::TempDir dir;
  std::mt19937 rng(11);
  std::lognormal_distribution<double> latency(3.3, 0.4);
  std::uniform_int_distribution<int> coarse(-50, 50);
  for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{99}, std::size_t{100}, std::size_t{101},
                              std::size_t{5000}, std::size_t{40'000}}) {
    SCOPED_TRACE(n);
    SpilledValues v(dir.path(), "test values", 100);
    std::vector<double> all;
    for (std::size_t i = 0; i < n; ++i) {
      // Continuous values, many duplicates, negatives and both zeros.
      const double x = i % 3 == 0 ? latency(rng) : i % 3 == 1 ? coarse(rng) * 0.25 : (i % 2 ? -0.0 : 0.0);
      v.add(x);
      all.push_back(x);
    }
    EXPECT_EQ(v.size(), n);
    EXPECT_EQ(v.spilled() > 0, n > 100);
    for (const double p : {0.0, 1.0, 37.3, 50.0, 99.0, 99.9, 100.0}) {
      std::vector<double> copy(all);
      const double want = percentile_nearest_rank(copy, p);
      auto got = v.percentile(p);
      ASSERT_TRUE(got) << got.error().message;
      EXPECT_EQ(*got, want) << "p" << p;
    }
    std::vector<double> back;
    ASSERT_TRUE(v.replay([&](double x) { back.push_back(x); }));
    ASSERT_EQ(back.size(), all.size());
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(std::signbit(back[i]), std::signbit(all[i])) << i;
    EXPECT_EQ(back, all);
    // Values added after a read append (the file is not overwritten).
    v.add(1e9);
    all.push_back(1e9);
    auto top = v.percentile(100.0);
    ASSERT_TRUE(top);
    EXPECT_EQ(*top, 1e9);
    back.clear();
    ASSERT_TRUE(v.replay([&](double x) { back.push_back(x); }));
    EXPECT_EQ(back, all);
  }
  // The scratch files were unlinked as soon as they were made.
  EXPECT_EQ(files_in(dir.path()), 0u);
}

TEST(SpilledValues, MoreEqualValuesThanFitInMemory) {
  test::TempDir dir;
  SpilledValues v(dir.path(), "equal values", 64);
  for (int i = 0; i < 1000; ++i) v.add(i < 10 ? 1.0 : 7.25);
  auto p50 = v.percentile(50.0);
  ASSERT_TRUE(p50);
  EXPECT_EQ(*p50, 7.25);
  auto p0 = v.percentile(0.0);
  ASSERT_TRUE(p0);
  EXPECT_EQ(*p0, 1.0);
}

TEST(SpilledValues, AScratchFileThatCannotBeMadeIsAnError) {
  SpilledValues v("/nonexistent/evtr-dir", "latencies", 4);
  for (int i = 0; i < 10; ++i) v.add(i);
  auto p = v.percentile(50.0);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("/nonexistent/evtr-dir/.latencies.scratch: cannot create the scratch file of the latencies"),
            std::string::npos)
      << p.error().message;
  EXPECT_FALSE(v.replay([](double) {}));
}

}  // namespace
}  // namespace evtr::app
