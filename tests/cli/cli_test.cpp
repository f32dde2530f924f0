// The evtr binary, run as a user runs it: exit codes, one-line errors, and the figures it prints.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "run_cli.hpp"
#include "test_data.hpp"

namespace evtr::test {
namespace {

using nlohmann::json;

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

TEST(Cli, HelpAndVersion) {
  auto r = run_cli("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* sub : {"info", "convert", "match", "bench", "config"}) EXPECT_NE(r.out.find(sub), std::string::npos) << sub;
  EXPECT_EQ(run_cli("--version").exit_code, 0);
  EXPECT_EQ(run_cli("info --help").exit_code, 0);
}

TEST(Cli, UnknownSubcommandFails) {
  auto r = run_cli("frobnicate");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(r.err.empty());
}

TEST(Cli, InfoJsonOnTheEvt3Recording) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  auto r = run_cli("info --json " + q(shared_file("evt3_sample.raw")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = json::parse(r.out);
  EXPECT_EQ(j["encoding"], "EVT3.0");
  EXPECT_EQ(j["width"], 1280);
  EXPECT_EQ(j["height"], 720);
  EXPECT_EQ(j["events"], 219596);
  EXPECT_EQ(j["t_first_us"], 11718656);
  EXPECT_EQ(j["t_last_us"], 11727457);
  EXPECT_NEAR(j["duration_s"].get<double>(), 0.008801, 1e-9);
  // 219,596 events in 8.8 ms: about 25 Mev/s (data/README.md).
  EXPECT_NEAR(j["mean_rate_mev_s"].get<double>(), 219596 / 0.008801 / 1e6, 1e-6);
  EXPECT_GE(j["peak_rate_mev_s"].get<double>(), j["mean_rate_mev_s"].get<double>() * 0.9);
  for (const char* key : {"encoding", "width", "height", "events", "t_first_us", "t_last_us", "duration_s",
                          "mean_rate_mev_s", "peak_rate_mev_s"})
    EXPECT_TRUE(j.contains(key)) << key;
}

TEST(Cli, InfoTextOnTheEvt2Recording) {
  EVTR_REQUIRE_SHARED("evt2_sample.raw");
  auto r = run_cli("info " + q(shared_file("evt2_sample.raw")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("EVT2.0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("640x480"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("539481"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1367888"), std::string::npos) << r.out;
}

TEST(Cli, InfoOnAMissingFileNamesIt) {
  auto r = run_cli("info /nonexistent/rec.raw");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("rec.raw"), std::string::npos) << r.err;
}

TEST(Cli, InfoOnATruncatedFileFailsWithOffset) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  TempDir dir;
  const auto src = slurp(shared_file("evt3_sample.raw"));
  const auto cut = dir / "cut.raw";
  std::ofstream(cut, std::ios::binary).write(src.data(), static_cast<std::streamsize>(src.size() - 1));
  auto r = run_cli("info " + q(cut));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cut.raw"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(std::to_string(src.size() - 2)), std::string::npos) << "the byte offset of the partial word: " << r.err;
}

// Sums of a CSV written by `evtr convert`: the figures of data/README.md must survive.
struct CsvSums { std::uint64_t events = 0, sum_x = 0, sum_y = 0, on = 0; std::int64_t t_first = -1, t_last = -1; };
CsvSums sum_csv(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string line;
  CsvSums s;
  std::getline(in, line);
  EXPECT_EQ(line, "t,x,y,p");
  while (std::getline(in, line)) {
    long long t; unsigned x, y, pol;
    EXPECT_EQ(std::sscanf(line.c_str(), "%lld,%u,%u,%u", &t, &x, &y, &pol), 4) << line;
    if (s.t_first < 0) s.t_first = t;
    s.t_last = t;
    ++s.events; s.sum_x += x; s.sum_y += y; s.on += pol;
  }
  return s;
}

TEST(Cli, ConvertChainKeepsEveryEvent) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  TempDir dir;
  const auto csv = dir / "a.csv", raw = dir / "b.raw", dat = dir / "c.dat", csv2 = dir / "d.csv";
  ASSERT_EQ(run_cli("convert " + q(shared_file("evt3_sample.raw")) + " " + q(csv)).exit_code, 0);
  auto s = sum_csv(csv);
  EXPECT_EQ(s.events, 219596u);
  EXPECT_EQ(s.sum_x, 159113225u);
  EXPECT_EQ(s.sum_y, 85638051u);
  EXPECT_EQ(s.on, 115532u);
  EXPECT_EQ(s.t_first, 11718656);
  EXPECT_EQ(s.t_last, 11727457);
  ASSERT_EQ(run_cli("convert " + q(csv) + " " + q(raw)).exit_code, 0);
  ASSERT_EQ(run_cli("convert " + q(raw) + " " + q(dat)).exit_code, 0);
  auto r = run_cli("convert " + q(dat) + " " + q(csv2));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(slurp(csv), slurp(csv2)) << "RAW -> CSV -> EVT3 -> DAT -> CSV must be lossless";
  auto info = json::parse(run_cli("info --json " + q(raw)).out);
  EXPECT_EQ(info["encoding"], "EVT3.0");
  EXPECT_EQ(info["width"], 1280);
}

TEST(Cli, ConvertRefusesToOverwriteAndUnknownExtensions) {
  EVTR_REQUIRE_SHARED("evt2_sample.raw");
  TempDir dir;
  const auto out = dir / "x.csv";
  std::ofstream(out) << "keep me";
  auto r = run_cli("convert " + q(shared_file("evt2_sample.raw")) + " " + q(out));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(slurp(out), "keep me");
  r = run_cli("convert " + q(shared_file("evt2_sample.raw")) + " " + q(dir / "x.mp4"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("x.mp4"), std::string::npos) << r.err;
}

TEST(Cli, ConvertOfACorruptInputLeavesNoOutput) {
  TempDir dir;
  const auto bad = dir / "bad.raw", out = dir / "out.csv";
  {
    std::ofstream f(bad, std::ios::binary);
    f << "% evt 3.0\n% geometry 1280x720\n% end\n";
    std::mt19937 rng(7);
    for (int i = 0; i < 4096; ++i) f.put(static_cast<char>(rng()));
  }
  auto r = run_cli("convert " + q(bad) + " " + q(out));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("bad.raw"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(dir / "out.csv.partial"));
}

// A textured binary frame and the same frame shifted right by `shift` pixels.
cv::Mat random_frame(int w, int h, int shift, std::uint32_t seed) {
  std::mt19937 rng(seed);
  cv::Mat base(h, w + 64, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w + 64; ++x) base.at<std::uint8_t>(y, x) = (rng() % 7 == 0) ? 255 : 0;
  cv::Mat f = cv::Mat::zeros(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (x - shift >= 0) f.at<std::uint8_t>(y, x) = base.at<std::uint8_t>(y, x - shift + 32);
  return f;
}

TEST(Cli, MatchRecoversAShiftInJsonAndText) {
  TempDir dir;
  cv::imwrite((dir / "teach.png").string(), random_frame(320, 180, 0, 3));
  cv::imwrite((dir / "other.png").string(), random_frame(320, 180, 0, 99));
  cv::imwrite((dir / "repeat.png").string(), random_frame(320, 180, 24, 3));  // 3 compressed columns at C_k 8
  auto r = run_cli("match --json " + q(dir / "repeat.png") + " " + q(dir / "teach.png") + " " + q(dir / "other.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = json::parse(r.out);
  EXPECT_EQ(j["width"], 40);
  ASSERT_EQ(j["candidates"].size(), 2u);
  const auto& c = j["candidates"][0];
  EXPECT_EQ(c["offset_px"], 3);
  EXPECT_EQ(c["curve"].size(), 41u);
  // Sub-pixel angles are the default (match.subpixel): theta follows the refined offset, which is
  // within half a column of the integer one.
  EXPECT_NEAR(c["theta_rad"].get<double>(), c["offset_subpx"].get<double>() / 40.0 * 70.0 * M_PI / 180.0, 1e-9);
  EXPECT_NEAR(c["offset_subpx"].get<double>(), 3.0, 0.5);
  EXPECT_GT(c["score"].get<double>(), j["candidates"][1]["score"].get<double>()) << "the true teach frame scores higher";
  for (const char* key : {"file", "offset_px", "offset_subpx", "rho", "score", "theta_rad", "curve"}) EXPECT_TRUE(c.contains(key)) << key;

  r = run_cli("match --compress 1 --fov-deg 90 " + q(dir / "repeat.png") + " " + q(dir / "teach.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("320 compressed columns"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("    24 "), std::string::npos) << r.out;
}

TEST(Cli, MatchRejectsMismatchedSizesAndMissingFiles) {
  TempDir dir;
  cv::imwrite((dir / "a.png").string(), random_frame(320, 180, 0, 1));
  cv::imwrite((dir / "b.png").string(), random_frame(160, 90, 0, 1));
  auto r = run_cli("match " + q(dir / "a.png") + " " + q(dir / "b.png"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("b.png"), std::string::npos) << r.err;
  r = run_cli("match " + q(dir / "a.png") + " " + q(dir / "missing.png"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("missing.png"), std::string::npos) << r.err;
}

TEST(Cli, ConfigDumpAndBadConfig) {
  auto r = run_cli("config dump");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("n_events: 100000"), std::string::npos) << r.out;
  TempDir dir;
  std::ofstream(dir / "bad.yaml") << "match:\n  compres: 2\n";
  r = run_cli("--config " + q(dir / "bad.yaml") + " config dump");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("match.compres"), std::string::npos) << r.err;
  std::ofstream(dir / "good.yaml") << "match:\n  compress: 4\n";
  r = run_cli("--config " + q(dir / "good.yaml") + " config dump");
  EXPECT_NE(r.out.find("compress: 4"), std::string::npos) << r.out;
}

TEST(Cli, ShippedDefaultConfigIsTheBuiltInDefault) {
  const auto path = std::filesystem::path(EVTR_SOURCE_DIR) / "assets/config/default.yaml";
  auto shipped = run_cli("--config " + q(path) + " config dump");
  ASSERT_EQ(shipped.exit_code, 0) << shipped.err;
  EXPECT_EQ(shipped.out, run_cli("config dump").out);
}

TEST(Cli, BenchCorrelationJsonHasEveryConfiguration) {
  auto r = run_cli("bench correlation --seconds 0.1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = json::parse(r.out);
  std::set<std::string> names;
  for (const auto& e : j["results"]) {
    names.insert(e["name"].get<std::string>());
    EXPECT_GT(e["median_us"].get<double>(), 0.0);
    if (e["name"] == "paper_both") {
      EXPECT_DOUBLE_EQ(e["ratio_to_paper_both"].get<double>(), 1.0);
    }
  }
  EXPECT_EQ(names, (std::set<std::string>{"paper_none", "paper_compress", "paper_concat", "paper_both", "fast",
                                          "opencv_matchtemplate", "naive"}));
}

TEST(Cli, BenchIngestJson) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  auto r = run_cli("bench ingest --seconds 0.1 --json " + q(shared_file("evt3_sample.raw")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = json::parse(r.out);
  EXPECT_GT(j["decode_mev_s"].get<double>(), 0.0);
  EXPECT_GT(j["decode_frame_mev_s"].get<double>(), 0.0);
  EXPECT_EQ(j["events"], 219596);
  // 219,596 events with N = 100,000, M = 1,000: frames at 100k, 101k, ... 219k.
  EXPECT_EQ(j["frames_per_pass"], 120);
}

}  // namespace
}  // namespace evtr::test
