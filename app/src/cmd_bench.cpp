// evtr bench: benchmarks that measure real work and report ratios against a baseline measured in
// the same run (the machines are shared and noisy, so absolute figures alone mean little).
//   bench correlation: the paper's Table II (four paper-faithful configurations) plus the fast
//                      path, OpenCV matchTemplate and the naive spatial version.
//   bench ingest FILE: decode throughput and decode + framing throughput.
//   bench live:        a recording through the threaded live driver (app/src/cmd_bench_live.cpp).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <random>
#include <spanstream>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/frames/compression.hpp"
#include "evtr/frames/window.hpp"
#include "evtr/match/matcher.hpp"
#include "evtr/match/peak.hpp"

namespace evtr::cli {

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// ---------------------------------------------------------------------------------------------
// bench correlation

struct CorrelationOptions {
  int candidates = 9;        // 2s + 1 with the paper's s = 4
  int width = 320;           // frame size after binning
  int height = 180;
  double density = 0.12;     // fraction of active pixels in the synthetic frames
  double seconds = 0.8;      // measuring time per configuration
  std::uint32_t seed = 1;
  bool json = false;
};

// Seeded random binary frames with a shared structure, so the candidates look like neighbouring
// views of one scene (the cost of every method here does not depend on the content).
std::vector<BinaryFrame> make_frames(const CorrelationOptions& o) {
  std::mt19937 rng(o.seed);
  std::bernoulli_distribution active(o.density);
  BinaryFrame scene{o.width * 2, o.height, {}};
  scene.data.resize(static_cast<std::size_t>(scene.width) * static_cast<std::size_t>(scene.height));
  for (auto& p : scene.data) p = active(rng) ? 1 : 0;
  std::vector<BinaryFrame> frames;
  for (int k = 0; k <= o.candidates; ++k) {
    BinaryFrame f{o.width, o.height, std::vector<std::uint8_t>(static_cast<std::size_t>(o.width) * static_cast<std::size_t>(o.height))};
    const int shift = 3 * k;
    for (int y = 0; y < o.height; ++y)
      for (int x = 0; x < o.width; ++x)
        f.data[static_cast<std::size_t>(y * o.width + x)] = scene.data[static_cast<std::size_t>(y * scene.width + x + shift)];
    frames.push_back(std::move(f));
  }
  return frames;
}

struct Config {
  std::string name;
  std::string description;
  std::function<Result<void>()> search;  // one full search: repeat frame -> offsets and scores of all candidates
};

// A full search through the Matcher (value mapping, compression, correlation, peaks, scores).
Result<Config> matcher_config(std::string name, std::string description, CorrelationMethod method, int compress,
                              const std::vector<BinaryFrame>& frames, int candidates) {
  MatchConfig mc;
  mc.method = method;
  mc.compress = compress;
  mc.max_candidates = candidates;
  auto matcher = Matcher::make(mc, frames[0].width, frames[0].height);
  if (!matcher) return std::unexpected(matcher.error());
  auto prepared = std::make_shared<std::vector<PreparedTeach>>();
  for (int k = 1; k <= candidates; ++k) {
    auto p = matcher->prepare(frames[static_cast<std::size_t>(k)].view());
    if (!p) return std::unexpected(p.error());
    prepared->push_back(std::move(*p));
  }
  auto ptrs = std::make_shared<std::vector<const PreparedTeach*>>();
  for (const auto& p : *prepared) ptrs->push_back(&p);
  auto shared_matcher = std::make_shared<Matcher>(std::move(*matcher));
  auto out = std::make_shared<std::vector<CandidateMatch>>();
  const FrameView repeat = frames[0].view();
  return Config{std::move(name), std::move(description),
                // `prepared` is captured to keep the teach frames that `ptrs` points to alive.
                [prepared, ptrs, shared_matcher, out, repeat]() -> Result<void> {
                  return shared_matcher->match(repeat, *ptrs, *out);
                }};
}

// OpenCV's matchTemplate (TM_CCORR) on the same compressed frames: the repeat frame zero-padded by
// w/2 on each side is the image, each teach frame the template; result i is P(i - w/2).
Config opencv_config(const std::vector<BinaryFrame>& frames, int candidates, int compress) {
  struct State {
    std::vector<cv::Mat> teach;
    FloatImage repeat;
    cv::Mat padded, result;
    std::vector<Peak> peaks;
  };
  auto st = std::make_shared<State>();
  for (int k = 1; k <= candidates; ++k) {
    FloatImage t;
    compress_into(frames[static_cast<std::size_t>(k)].view(), compress, FrameValues::zero_one, t);
    st->teach.push_back(cv::Mat(t.height, t.width, CV_32F, t.data.data()).clone());
  }
  const FrameView repeat = frames[0].view();
  return Config{"opencv_matchtemplate", "OpenCV matchTemplate TM_CCORR, compressed", [st, repeat, compress]() -> Result<void> {
                  compress_into(repeat, compress, FrameValues::zero_one, st->repeat);
                  const int w = st->repeat.width, h = st->repeat.height, half = w / 2;
                  cv::Mat r(h, w, CV_32F, st->repeat.data.data());
                  cv::copyMakeBorder(r, st->padded, 0, 0, half, half, cv::BORDER_CONSTANT, 0);
                  st->peaks.clear();
                  for (const auto& t : st->teach) {
                    cv::matchTemplate(st->padded, t, st->result, cv::TM_CCORR);
                    st->peaks.push_back(find_peak({st->result.ptr<float>(0), static_cast<std::size_t>(st->result.cols)}, half));
                  }
                  return {};
                }};
}

int run_correlation(const CorrelationOptions& o, const GlobalOptions& global) {
  auto cfg = effective_config(global);
  if (!cfg) return report(cfg.error());
  const int ck = cfg->match.compress;
  const auto frames = make_frames(o);
  std::vector<Config> configs;
  struct Spec { const char* name; const char* description; CorrelationMethod method; int compress; };
  const Spec specs[] = {
      {"paper_none", "paper: per-candidate 2D FFT, no compression", CorrelationMethod::reference, 1},
      {"paper_compress", "paper: per-candidate 2D FFT, compressed", CorrelationMethod::reference, ck},
      {"paper_concat", "paper: concatenated 2D FFT, no compression", CorrelationMethod::concatenated, 1},
      {"paper_both", "paper: concatenated 2D FFT, compressed", CorrelationMethod::concatenated, ck},
      {"fast", "evtr: row spectra, cached teach spectra, compressed", CorrelationMethod::fast, ck},
  };
  for (const auto& s : specs) {
    auto c = matcher_config(s.name, s.description, s.method, s.compress, frames, o.candidates);
    if (!c) return report(c.error());
    configs.push_back(std::move(*c));
  }
  configs.push_back(opencv_config(frames, o.candidates, ck));
  {
    auto c = matcher_config("naive", "spatial double loop, compressed", CorrelationMethod::naive, ck, frames, o.candidates);
    if (!c) return report(c.error());
    configs.push_back(std::move(*c));
  }

  // Interleaved rounds, so that a slow spell of the shared machine hits every configuration alike.
  constexpr int kRounds = 5;
  std::vector<std::vector<double>> samples(configs.size());
  // Every configuration runs on one core, OpenCV included, so that the ratios compare algorithms.
  cv::setNumThreads(1);
  for (auto& c : configs)
    for (int i = 0; i < 3; ++i)  // warm-up: caches, lazy allocations; and a check that it works
      if (auto ok = c.search(); !ok) return report(ok.error());
  const auto per_round = std::chrono::duration<double>(o.seconds / kRounds);
  for (int round = 0; round < kRounds; ++round) {
    for (std::size_t i = 0; i < configs.size(); ++i) {
      const auto round_start = Clock::now();
      do {
        const auto t0 = Clock::now();
        (void)configs[i].search();  // checked in the warm-up
        samples[i].push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      } while (Clock::now() - round_start < per_round || samples[i].size() < static_cast<std::size_t>(round + 1));
    }
    if (!o.json) std::fprintf(stderr, "\rbench correlation: round %d of %d", round + 1, kRounds);
  }
  if (!o.json) std::fprintf(stderr, "\r%40s\r", "");

  std::vector<double> med;
  for (const auto& s : samples) med.push_back(median(s));
  const double base = med[3];  // paper_both
  nlohmann::json results = nlohmann::json::array();
  for (std::size_t i = 0; i < configs.size(); ++i)
    results.push_back({{"name", configs[i].name},
                       {"median_us", med[i]},
                       {"ratio_to_paper_both", med[i] / base},
                       {"samples", samples[i].size()}});
  if (o.json) {
    nlohmann::json j{{"benchmark", "correlation"},
                     {"frame", {o.width, o.height}},
                     {"compress", ck},
                     {"candidates", o.candidates},
                     {"results", results}};
    std::puts(j.dump(2).c_str());
    return 0;
  }
  fmt::print("Full search: {} candidates, {}x{} binary frames, C_k = {} ({} columns)\n", o.candidates, o.width,
             o.height, ck, o.width / ck);
  fmt::print("{:<22} {:>12} {:>12} {:>9}  {}\n", "name", "median [us]", "x paper_both", "samples", "what");
  for (std::size_t i = 0; i < configs.size(); ++i)
    fmt::print("{:<22} {:>12.1f} {:>12.3f} {:>9}  {}\n", configs[i].name, med[i], med[i] / base, samples[i].size(),
               configs[i].description);
  fmt::print("fast path: {:.1f}x faster than paper_both\n", base / med[4]);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// bench ingest

struct IngestOptions {
  std::string file;
  double seconds = 1.0;  // measuring time per figure
  bool json = false;
};

constexpr std::uintmax_t kMaxIngestBytes = std::uintmax_t{256} << 20;

int run_ingest(const IngestOptions& o, const GlobalOptions& global) {
  auto cfg = effective_config(global);
  if (!cfg) return report(cfg.error());
  std::error_code ec;
  const auto size = std::filesystem::file_size(o.file, ec);
  if (ec) return report({ErrorCode::not_found, fmt::format("{}: cannot read: {}", o.file, ec.message())});
  if (size > kMaxIngestBytes)
    return report({ErrorCode::invalid_argument,
                   fmt::format("{}: {} bytes; bench ingest decodes from memory and takes recordings up to 256 MiB",
                               o.file, size)});
  std::vector<char> bytes(static_cast<std::size_t>(size));
  {
    std::ifstream in(o.file, std::ios::binary);
    if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size())))
      return report({ErrorCode::io, fmt::format("{}: cannot read", o.file)});
  }
  const FileKind kind = file_kind_from_path(o.file);
  const OpenOptions open_opt = cfg->open_options();

  // One pass over the in-memory recording; `frame` decides whether events are also framed.
  std::vector<Event> buffer(1 << 16);
  auto pass = [&](CountWindowFramer* framer, std::uint64_t& events, std::uint64_t& frames) -> Result<void> {
    auto src = open_event_stream(std::make_unique<std::ispanstream>(std::span<char>(bytes)), o.file, kind, open_opt);
    if (!src) return std::unexpected(src.error());
    if (framer) framer->reset();  // each pass frames the recording from its start
    while (true) {
      auto n = (*src)->read(buffer);
      if (!n) return std::unexpected(n.error());
      if (*n == 0) break;
      events += *n;
      if (framer) {
        std::span<const Event> rest(buffer.data(), *n);
        while (!rest.empty()) {
          rest = rest.subspan(framer->push(rest));
          if (framer->frame_ready()) ++frames;
        }
      }
    }
    return {};
  };

  auto measure = [&](bool with_frames, double& rate_mev_s, std::uint64_t& frames_per_pass) -> Result<void> {
    std::optional<CountWindowFramer> framer;
    if (with_frames) {
      auto probe = open_event_stream(std::make_unique<std::ispanstream>(std::span<char>(bytes)), o.file, kind, open_opt);
      if (!probe) return std::unexpected(probe.error());
      auto binning = Binning::make((*probe)->geometry(), cfg->frames.binning);
      if (!binning) return std::unexpected(binning.error());
      auto f = CountWindowFramer::make(*binning, static_cast<std::size_t>(cfg->frames.n_events),
                                       static_cast<std::size_t>(cfg->frames.stride_events));
      if (!f) return std::unexpected(f.error());
      framer.emplace(std::move(*f));
    }
    std::vector<double> rates;
    const auto start = Clock::now();
    do {
      std::uint64_t events = 0, frames = 0;
      const auto t0 = Clock::now();
      if (auto ok = pass(framer ? &*framer : nullptr, events, frames); !ok) return ok;
      const double s = std::chrono::duration<double>(Clock::now() - t0).count();
      rates.push_back(static_cast<double>(events) / s / 1e6);
      frames_per_pass = frames;
    } while (Clock::now() - start < std::chrono::duration<double>(o.seconds) || rates.size() < 3);
    rate_mev_s = median(rates);
    return {};
  };

  double decode = 0, decode_frame = 0;
  std::uint64_t unused = 0, frames = 0;
  if (auto ok = measure(false, decode, unused); !ok) return report(ok.error());
  if (auto ok = measure(true, decode_frame, frames); !ok) return report(ok.error());
  std::uint64_t events = 0, ignored = 0;
  if (auto ok = pass(nullptr, events, ignored); !ok) return report(ok.error());

  if (o.json) {
    nlohmann::json j{{"file", o.file},
                     {"events", events},
                     {"decode_mev_s", decode},
                     {"decode_frame_mev_s", decode_frame},
                     {"frames_per_pass", frames},
                     {"n_events", cfg->frames.n_events},
                     {"stride_events", cfg->frames.stride_events}};
    std::puts(j.dump(2).c_str());
    return 0;
  }
  fmt::print("{}: {} events, {:.1f} MiB, decoded from memory, one core\n", o.file, events,
             static_cast<double>(size) / (1 << 20));
  fmt::print("decode           {:8.1f} Mev/s\n", decode);
  fmt::print("decode + frames  {:8.1f} Mev/s  (N = {}, M = {}, binning {}; {} frames per pass)\n", decode_frame,
             cfg->frames.n_events, cfg->frames.stride_events, cfg->frames.binning, frames);
  return 0;
}

}  // namespace

void register_bench(CLI::App& app, Registry& registry) {
  auto* bench = app.add_subcommand("bench", "Benchmarks (figures are ratios against a baseline in the same run)");
  bench->require_subcommand(1);

  auto copt = std::make_shared<CorrelationOptions>();
  auto* corr = bench->add_subcommand("correlation", "Full search of 2s+1 candidates: paper's Table II, fast path, OpenCV, naive");
  corr->add_option("--candidates", copt->candidates, "candidates per search (2s + 1)")->check(CLI::Range(1, 64));
  corr->add_option("--seconds", copt->seconds, "measuring time per configuration")->check(CLI::Range(0.05, 600.0));
  corr->add_option("--seed", copt->seed, "seed of the synthetic frames");
  corr->add_flag("--json", copt->json, "print one JSON object");
  corr->callback([copt, &registry] { registry.action = [copt, &registry] { return run_correlation(*copt, registry.global); }; });

  auto iopt = std::make_shared<IngestOptions>();
  auto* ingest = bench->add_subcommand("ingest", "Decode and decode + framing throughput of a recording");
  ingest->add_option("FILE", iopt->file, "recording (up to 256 MiB; decoded from memory, looped)")->required()->check(CLI::ExistingFile);
  ingest->add_option("--seconds", iopt->seconds, "measuring time per figure")->check(CLI::Range(0.05, 600.0));
  ingest->add_flag("--json", iopt->json, "print one JSON object");
  ingest->callback([iopt, &registry] { registry.action = [iopt, &registry] { return run_ingest(*iopt, registry.global); }; });

  register_bench_sim(*bench, registry);
  register_bench_live(*bench, registry);
  register_bench_record(*bench, registry);
}

}  // namespace evtr::cli
