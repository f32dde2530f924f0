// evtr bench live: a recording through the threaded live driver as fast as it goes
// (docs/performance.md). Measured in the same run, as the baseline: one thread decoding and
// framing the same file with nothing else, so the driver's rate is also a ratio to it.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <stdlib.h>

#include "commands.hpp"
#include "sim_common.hpp"
#include "evtr/hw/clock.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/framing.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/frames/binning.hpp"

namespace evtr::cli {

namespace {

struct BenchLiveOptions {
  std::string source, map, method = "event";
  int repeats = 3;
  bool json = false;
  bool realtime = false;
};

// Decodes and frames the recording's events on this thread alone: the rate the source thread
// could reach with no matcher and no control loop beside it.
Result<double> decode_and_frame_mev_s(const app::RecordingFiles& files, const app::SimMap& map, const app::Config& config) {
  auto src = open_event_file(files.events, config.open_options());
  if (!src) return std::unexpected(src.error());
  auto binning = Binning::make((*src)->geometry(), map.map.parameters.binning);
  if (!binning) return std::unexpected(binning.error());
  auto framer = app::MapFramer::make(map.map.parameters, *binning, map.map.parameters.window);
  if (!framer) return std::unexpected(framer.error());
  std::vector<Event> buffer(1 << 16);
  std::uint64_t events = 0, frames = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (true) {
    auto n = (*src)->read(buffer);
    if (!n) return std::unexpected(n.error());
    if (*n == 0) break;
    events += *n;
    std::span<const Event> rest(buffer.data(), *n);
    while (!rest.empty()) {
      rest = rest.subspan(framer->push(rest));
      if (framer->frame_ready()) ++frames;
    }
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (frames == 0) return fail(ErrorCode::invalid_argument, files.events.string() + ": no frame made");
  return static_cast<double>(events) / s / 1e6;
}

struct Pass {
  app::LiveRunStats stats;
  app::SimRepeatResult result;
  double baseline_mev_s = 0.0;
};

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

int run_bench_live(const BenchLiveOptions& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto spec = app::parse_devices(o.source, "");
  if (!spec) return report(spec.error());
  if (spec->kind != app::DeviceSpec::Kind::file)
    return report({ErrorCode::invalid_argument, "--source " + o.source + ": bench live replays a recording (file:DIR)"});
  auto files = app::find_recording(spec->dir);
  if (!files) return report(files.error());
  auto method = app::parse_method(o.method);
  if (!method) return report(method.error());
  auto map = app::load_sim_map(o.map);
  if (!map) return report(map.error());
  app::LiveRepeatOptions opt;
  opt.run.method = *method;
  if (auto ok = app::check(opt); !ok) return report(ok.error());

  // Alternate the baseline and the driver so both see the same machine.
  std::vector<Pass> passes;
  for (int k = 0; k < o.repeats; ++k) {
    std::fprintf(stderr, "bench live: pass %d of %d\n", k + 1, o.repeats);
    Pass p;
    auto base = decode_and_frame_mev_s(*files, *map, *config);
    if (!base) return report(base.error());
    p.baseline_mev_s = *base;
    auto dev = app::make_file_devices(spec->dir, {o.realtime, config->open_options()});
    if (!dev) return report(dev.error());
    SteadyClock clock;
    // The run's outputs go to a scratch directory, removed after the pass.
    std::string scratch = (std::filesystem::temp_directory_path() / "evtr-bench-live-XXXXXX").string();
    if (::mkdtemp(scratch.data()) == nullptr) return report({ErrorCode::io, "bench live: cannot make a scratch directory"});
    struct Remove {
      std::filesystem::path p;
      ~Remove() {
        std::error_code ec;
        std::filesystem::remove_all(p, ec);
      }
    } remove{scratch};
    auto live = app::LiveRepeat::make(*map, *config, opt, std::filesystem::path(scratch) / "run", clock, std::move(*dev));
    if (!live) return report(live.error());
    auto run = (*live)->run();
    if (!run) return report(run.error());
    p.stats = (*live)->stats();
    p.result = std::move(*run);
    passes.push_back(std::move(p));
  }
  // The median pass by event rate is reported whole (its queues, latencies and outcome).
  std::vector<double> rates, ratios;
  for (const Pass& p : passes) {
    const double r = static_cast<double>(p.stats.events) / p.stats.wall_s / 1e6;
    rates.push_back(r);
    ratios.push_back(r / p.baseline_mev_s);
  }
  const double rate = median_of(rates);
  const Pass* mid = &passes.front();
  for (std::size_t i = 0; i < passes.size(); ++i)
    if (rates[i] == rate) mid = &passes[i];
  const app::LiveRunStats& s = mid->stats;
  const RunSummary& sum = mid->result.evaluation.summary;
  if (o.json) {
    nlohmann::json queues = nlohmann::json::array();
    for (const auto& q : {s.frame_slot, s.command_ring})
      queues.push_back({{"name", q.name}, {"policy", q.policy}, {"pushed", q.pushed}, {"dropped", q.dropped}});
    nlohmann::json j{{"source", o.source},
                     {"map", o.map},
                     {"method", o.method},
                     {"passes", passes.size()},
                     {"events", s.events},
                     {"sustained_mev_s", rate},
                     {"baseline_decode_frame_mev_s", median_of([&] {
                        std::vector<double> b;
                        for (const Pass& p : passes) b.push_back(p.baseline_mev_s);
                        return b;
                      }())},
                     {"ratio_to_baseline", median_of(ratios)},
                     {"realtime_factor", s.devices_s / s.wall_s},
                     {"paced", o.realtime},
                     {"frames", s.frames},
                     {"corrections", s.corrections},
                     {"frame_to_correction_us_p50", s.frame_to_correction_p50_us},
                     {"frame_to_correction_us_p99", s.frame_to_correction_p99_us},
                     {"frame_to_correction_us_max", s.frame_to_correction_max_us},
                     {"match_latency_us_p50", sum.match_latency_us_p50},
                     {"match_latency_us_p99", sum.match_latency_us_p99},
                     {"correction_to_command_us_p50", s.correction_to_command_p50_us},
                     {"correction_to_command_us_p99", s.correction_to_command_p99_us},
                     {"queues", queues},
                     {"success", sum.success},
                     {"detail", mid->result.detail}};
    std::puts(j.dump(2).c_str());
    return 0;
  }
  fmt::print("{}: {} events over {:.1f} s of recording, map {} ({}), {} passes (median by event rate)\n", o.source, s.events,
             s.devices_s, o.map, o.method, passes.size());
  fmt::print("sustained event rate   {:8.1f} Mev/s  ({:.1f}x real time; {:.2f}x one thread decoding and framing alone, "
             "which made {:.1f} Mev/s)\n",
             rate, s.devices_s / s.wall_s, median_of(ratios), mid->baseline_mev_s);
  fmt::print("frame -> correction    p50 {:.0f} us, p99 {:.0f} us, max {:.0f} us over {} corrections (the match alone: "
             "p50 {:.0f} us, p99 {:.0f} us)\n",
             s.frame_to_correction_p50_us, s.frame_to_correction_p99_us, s.frame_to_correction_max_us, s.corrections,
             sum.match_latency_us_p50, sum.match_latency_us_p99);
  fmt::print("correction -> command  p50 {:.0f} us, p99 {:.0f} us of recording time: the newest correction's age when a control tick used it (the period: {:.0f} ms){}\n",
             s.correction_to_command_p50_us, s.correction_to_command_p99_us, 1e3 / opt.control_rate_hz,
             o.realtime ? "" : "; as fast as it goes the source runs ahead to the next tick, so see --realtime");
  for (const auto& q : {s.frame_slot, s.command_ring})
    fmt::print("queue {:<16} {:<13} {} pushed, {} {}\n", q.name, q.policy, q.pushed, q.dropped,
               q.policy == "newest-wins" ? "replaced (the matcher was busy)" : "dropped");
  fmt::print("repeat: {} ({}), {} frames, {} matched\n", sum.success ? "success" : "FAILED", mid->result.detail,
             mid->result.frames, mid->result.matches);
  return 0;
}

}  // namespace

void register_bench_live(CLI::App& bench, Registry& registry) {
  auto o = std::make_shared<BenchLiveOptions>();
  auto* cmd = bench.add_subcommand("live", "A recording through the threaded live driver as fast as it goes: event rate, "
                                           "queue drops, frame-to-correction latency");
  cmd->add_option("--source", o->source, "file:DIR, a recording (`evtr sim record` writes one)")->required();
  cmd->add_option("--map", o->map, "Map of the recording's route (`evtr sim teach`, `evtr teach`)")->required();
  cmd->add_option("--method", o->method, "event or event-time")->capture_default_str();
  cmd->add_option("--repeats", o->repeats, "Passes (the median is reported)")->check(CLI::Range(1, 50))->capture_default_str();
  cmd->add_flag("--json", o->json, "Print one JSON object");
  cmd->add_flag("--realtime", o->realtime, "Replay at the recording's pace (for the correction-to-command figure)");
  cmd->footer("docs/performance.md");
  cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_bench_live(*o, registry.global); }; });
}

}  // namespace evtr::cli
