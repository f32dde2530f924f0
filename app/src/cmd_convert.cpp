// evtr convert IN OUT: re-encode a recording; the output format comes from OUT's extension.
#include <cstdio>
#include <filesystem>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/events/file_writer.hpp"
#include "progress.hpp"

namespace evtr::cli {

namespace {

struct ConvertOptions {
  std::string in;
  std::string out;
  bool no_csv_header = false;
  bool force = false;
};

int run_convert(const ConvertOptions& opt, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto encoding = encoding_from_extension(opt.out);
  if (!encoding) return report(encoding.error());
  std::error_code ec;
  if (std::filesystem::equivalent(opt.in, opt.out, ec))
    return report({ErrorCode::invalid_argument, fmt::format("{}: input and output are the same file", opt.out)});
  if (!opt.force && std::filesystem::exists(opt.out))
    return report({ErrorCode::invalid_argument, fmt::format("{}: exists (use --force to overwrite)", opt.out)});

  auto source = open_event_file(opt.in, config->open_options());
  if (!source) return report(source.error());
  EventSource& src = **source;
  WriterOptions wopt;
  wopt.csv_header = !opt.no_csv_header;
  auto writer = create_event_writer(opt.out, *encoding, src.geometry(), wopt);
  if (!writer) return report(writer.error());

  const auto in_bytes = std::filesystem::file_size(opt.in, ec);
  Progress progress("convert", ec ? 0 : in_bytes);
  std::vector<Event> buffer(1 << 16);
  while (true) {
    auto n = src.read(buffer);
    // On a read error the writer is dropped unclosed: its .partial file is removed, the
    // output name is never half-written.
    if (!n) return report(n.error());
    if (*n == 0) break;
    if (auto ok = (*writer)->write(std::span<const Event>(buffer.data(), *n)); !ok) return report(ok.error());
    progress.update(src.stats().bytes);
  }
  if (auto ok = (*writer)->close(); !ok) return report(ok.error());
  progress.done();
  const auto stats = src.stats();
  std::fprintf(stderr, "%s: %llu events written (%s %dx%d)", opt.out.c_str(),
               static_cast<unsigned long long>((*writer)->events_written()), std::string(to_string(*encoding)).c_str(),
               src.geometry().width, src.geometry().height);
  if (stats.out_of_geometry > 0)
    std::fprintf(stderr, ", %llu out-of-geometry events dropped", static_cast<unsigned long long>(stats.out_of_geometry));
  std::fprintf(stderr, "\n");
  return 0;
}

}  // namespace

void register_convert(CLI::App& app, Registry& registry) {
  auto opt = std::make_shared<ConvertOptions>();
  auto* cmd = app.add_subcommand("convert", "Convert a recording; OUT's extension picks the format (.raw EVT3, .dat, .csv)");
  cmd->add_option("IN", opt->in, "input recording")->required();
  cmd->add_option("OUT", opt->out, "output file (.raw, .dat, .csv)")->required();
  cmd->add_flag("--no-csv-header", opt->no_csv_header, "CSV: omit the first line t,x,y,p");
  cmd->add_flag("-f,--force", opt->force, "overwrite OUT if it exists");
  cmd->callback([opt, &registry] { registry.action = [opt, &registry] { return run_convert(*opt, registry.global); }; });
}

}  // namespace evtr::cli
