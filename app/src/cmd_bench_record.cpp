// evtr bench record: recording at the rate a camera can deliver (docs/performance.md). A recording
// is replayed as fast as it goes through RecordingDevices (EVT 3.0 to disk, odometry and ground
// truth beside it), and, as the baseline in the same run, through the same file devices without
// recording: the recording's rate is also a ratio to what replaying alone reaches.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <stdlib.h>

#include "commands.hpp"
#include "sim_common.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/recording.hpp"

namespace evtr::cli {

namespace {

struct BenchRecordOptions {
  std::string source, out;
  int repeats = 3;
};

struct ReplayPass {
  std::uint64_t delivered = 0;  // events the devices handed on
  double wall_s = 0.0;
  app::RecordingStats recorded;
};

// Steps the devices to their end, 5 ms of recording time at a time, counting events.
Result<ReplayPass> replay(app::Devices& dev) {
  ReplayPass p;
  const auto t0 = std::chrono::steady_clock::now();
  for (TimeUs t = dev.now_us(); !dev.ended(); t += 5'000)
    if (auto ok = dev.step_to(t, [&](std::span<const Event> ev, const app::OdometrySpan&) { p.delivered += ev.size(); }); !ok)
      return std::unexpected(ok.error());
  p.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return p;
}

double mev_s(std::uint64_t events, double s) { return s > 0 ? static_cast<double>(events) / s / 1e6 : 0.0; }

int run_bench_record(const BenchRecordOptions& o, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto spec = app::parse_devices(o.source, "");
  if (!spec) return report(spec.error());
  if (spec->kind != app::DeviceSpec::Kind::file)
    return report({ErrorCode::invalid_argument, "--source " + o.source + ": bench record replays a recording (file:DIR)"});
  std::string scratch = o.out;
  bool remove_scratch = false;
  if (scratch.empty()) {
    scratch = (std::filesystem::temp_directory_path() / "evtr-bench-record-XXXXXX").string();
    if (::mkdtemp(scratch.data()) == nullptr) return report({ErrorCode::io, "bench record: cannot make a scratch directory"});
    remove_scratch = true;
  }
  struct Remove {
    std::filesystem::path p;
    bool on;
    ~Remove() {
      std::error_code ec;
      if (on) std::filesystem::remove_all(p, ec);
    }
  } remove{scratch, remove_scratch};

  std::vector<double> plain, recorded, ratios, blocked;
  ReplayPass last;
  for (int k = 0; k < o.repeats; ++k) {
    std::fprintf(stderr, "bench record: pass %d of %d\n", k + 1, o.repeats);
    auto dev = app::make_file_devices(spec->dir, {false, config->open_options()});
    if (!dev) return report(dev.error());
    auto base = replay(**dev);
    if (!base) return report(base.error());
    auto again = app::make_file_devices(spec->dir, {false, config->open_options()});
    if (!again) return report(again.error());
    auto rec = app::RecordingDevices::make(std::move(*again), std::filesystem::path(scratch) / "rec", true);
    if (!rec) return report(rec.error());
    auto pass = replay(**rec);
    if (!pass) return report(pass.error());
    const auto t0 = std::chrono::steady_clock::now();
    auto stats = (*rec)->finish();  // what is still queued is written before the clock stops
    if (!stats) return report(stats.error());
    pass->wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    pass->recorded = *stats;
    if (stats->events != pass->delivered)
      return report({ErrorCode::state, fmt::format("bench record: {} events delivered but {} recorded", pass->delivered, stats->events)});
    plain.push_back(mev_s(base->delivered, base->wall_s));
    recorded.push_back(mev_s(pass->delivered, pass->wall_s));
    ratios.push_back(recorded.back() / plain.back());
    blocked.push_back(stats->source_blocked_s / pass->wall_s);
    last = *pass;
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(std::filesystem::path(scratch) / "rec" / "events.raw", ec);
  fmt::print("bench record: {} ({:.1f} M events, {} odometry rows) replayed as fast as it goes, {} passes (medians)\n",
             o.source, static_cast<double>(last.delivered) / 1e6, last.recorded.odometry, o.repeats);
  fmt::print("replay alone           {:7.1f} Mev/s\n", median(plain));
  fmt::print("replay + recording     {:7.1f} Mev/s  ({:.2f} of replay alone), EVT 3.0 at {:.0f} MB/s to {}\n", median(recorded),
             median(ratios), static_cast<double>(bytes) / 1e6 / last.wall_s, scratch);
  fmt::print("dropped                none: {} of {} events recorded (must-keep); the source waited for the writer {:.0f}% of the time\n",
             last.recorded.events, last.delivered, 100.0 * median(blocked));
  return 0;
}

}  // namespace

void register_bench_record(CLI::App& bench, Registry& registry) {
  auto o = std::make_shared<BenchRecordOptions>();
  auto* cmd = bench.add_subcommand("record", "Recording (EVT 3.0 to disk) of a replayed recording as fast as it goes, "
                                             "against the replay alone");
  cmd->add_option("--source", o->source, "file:DIR, a recording (`evtr sim record` writes one)")->required();
  cmd->add_option("--out", o->out, "Where to write (default: a scratch directory in the temp dir, removed after)");
  cmd->add_option("--repeats", o->repeats, "Passes (medians are reported)")->check(CLI::Range(1, 50))->capture_default_str();
  cmd->footer("docs/performance.md");
  cmd->callback([o, &registry] { registry.action = [o, &registry] { return run_bench_record(*o, registry.global); }; });
}

}  // namespace evtr::cli
