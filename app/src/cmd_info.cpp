// evtr info FILE: what a recording holds (encoding, geometry, events, time span, rates).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "evtr/events/file_reader.hpp"
#include "progress.hpp"

namespace evtr::cli {

namespace {

// The peak rate is the most events in any 1 ms bin, so short bursts show.
constexpr TimeUs kPeakBinUs = 1000;

struct InfoOptions {
  std::string file;
  bool json = false;
};

int run_info(const InfoOptions& opt, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto source = open_event_file(opt.file, config->open_options());
  if (!source) return report(source.error());
  EventSource& src = **source;

  std::error_code ec;
  const auto file_bytes = std::filesystem::file_size(opt.file, ec);
  Progress progress("info", ec ? 0 : file_bytes);

  std::vector<Event> buffer(1 << 16);
  std::uint64_t events = 0;
  TimeUs t_first = 0, t_last = 0;
  TimeUs bin_start = 0;
  std::uint64_t bin_count = 0, peak_bin = 0;
  while (true) {
    auto n = src.read(buffer);
    if (!n) return report(n.error());
    if (*n == 0) break;
    for (std::size_t i = 0; i < *n; ++i) {
      const TimeUs t = buffer[i].t_us;
      if (events == 0) {
        t_first = t;
        bin_start = t;
      }
      if (t >= bin_start + kPeakBinUs) {
        peak_bin = std::max(peak_bin, bin_count);
        bin_start += (t - bin_start) / kPeakBinUs * kPeakBinUs;
        bin_count = 0;
      }
      ++bin_count;
      t_last = std::max(t_last, t);
      ++events;
    }
    progress.update(src.stats().bytes);
  }
  peak_bin = std::max(peak_bin, bin_count);
  progress.done();

  const auto stats = src.stats();
  const double duration_s = events > 0 ? to_seconds(t_last - t_first) : 0.0;
  const double mean_rate = duration_s > 0 ? static_cast<double>(events) / duration_s / 1e6 : 0.0;
  // A recording shorter than one bin has no full bin: its peak is its mean.
  const double bin_s = to_seconds(kPeakBinUs);
  const double peak_rate = duration_s >= bin_s ? static_cast<double>(peak_bin) / bin_s / 1e6 : mean_rate;
  const Geometry g = src.geometry();

  if (opt.json) {
    nlohmann::json j{{"file", opt.file},
                     {"encoding", std::string(to_string(src.encoding()))},
                     {"width", g.width},
                     {"height", g.height},
                     {"events", events},
                     {"t_first_us", t_first},
                     {"t_last_us", t_last},
                     {"duration_s", duration_s},
                     {"mean_rate_mev_s", mean_rate},
                     {"peak_rate_mev_s", peak_rate},
                     {"out_of_geometry", stats.out_of_geometry},
                     {"triggers", stats.triggers}};
    std::puts(j.dump(2).c_str());
    return 0;
  }
  fmt::print("file              {}\n", opt.file);
  fmt::print("encoding          {}\n", to_string(src.encoding()));
  fmt::print("geometry          {}x{}\n", g.width, g.height);
  fmt::print("events            {}\n", events);
  fmt::print("first t           {} us\n", t_first);
  fmt::print("last t            {} us\n", t_last);
  fmt::print("duration          {:.6f} s\n", duration_s);
  fmt::print("mean rate         {:.3f} Mev/s\n", mean_rate);
  fmt::print("peak rate (1 ms)  {:.3f} Mev/s\n", peak_rate);
  fmt::print("out of geometry   {} (dropped)\n", stats.out_of_geometry);
  fmt::print("triggers          {}\n", stats.triggers);
  return 0;
}

}  // namespace

void register_info(CLI::App& app, Registry& registry) {
  auto opt = std::make_shared<InfoOptions>();
  auto* cmd = app.add_subcommand("info", "Describe a recording (RAW EVT2/2.1/3, DAT, CSV)");
  cmd->add_option("FILE", opt->file, "recording")->required();
  cmd->add_flag("--json", opt->json, "print one JSON object");
  cmd->callback([opt, &registry] { registry.action = [opt, &registry] { return run_info(*opt, registry.global); }; });
}

}  // namespace evtr::cli
