// evtr match REPEAT.png TEACH.png [TEACH2.png ...]: correlate a repeat frame against teach frames.
#include <cstdio>
#include <numbers>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "evtr/frames/png.hpp"
#include "evtr/match/matcher.hpp"

namespace evtr::cli {

namespace {

struct MatchOptions {
  std::string repeat;
  std::vector<std::string> teach;
  double fov_deg = 0.0;  // 0: from config
  int compress = 0;      // 0: from config
  bool json = false;
  bool subpixel = false;
};

int run_match(const MatchOptions& opt, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  MatchConfig mc = config->match_config();
  if (opt.compress > 0) mc.compress = opt.compress;
  if (opt.fov_deg > 0) mc.fov_rad = opt.fov_deg * std::numbers::pi / 180.0;
  if (opt.subpixel) mc.subpixel = true;
  mc.max_candidates = static_cast<int>(opt.teach.size());

  auto repeat = read_frame_png(opt.repeat);
  if (!repeat) return report(repeat.error());
  auto matcher = Matcher::make(mc, repeat->width, repeat->height);
  if (!matcher) return report(matcher.error());

  std::vector<PreparedTeach> prepared;
  prepared.reserve(opt.teach.size());
  for (const auto& path : opt.teach) {
    auto teach = read_frame_png(path);
    if (!teach) return report(teach.error());
    if (teach->width != repeat->width || teach->height != repeat->height)
      return report({ErrorCode::invalid_argument,
                     fmt::format("{}: frame is {}x{} but the repeat frame {} is {}x{}", path, teach->width,
                                 teach->height, opt.repeat, repeat->width, repeat->height)});
    auto p = matcher->prepare(teach->view());
    if (!p) return report(p.error());
    prepared.push_back(std::move(*p));
  }
  std::vector<const PreparedTeach*> candidates;
  for (const auto& p : prepared) candidates.push_back(&p);

  std::vector<CandidateMatch> matches;
  CorrelationCurves curves;
  if (auto ok = matcher->match(repeat->view(), candidates, matches, &curves); !ok) return report(ok.error());

  const int w = matcher->compressed_width();
  if (opt.json) {
    nlohmann::json j;
    j["width"] = w;
    j["repeat"] = opt.repeat;
    j["compress"] = mc.compress;
    j["fov_deg"] = mc.fov_rad * 180.0 / std::numbers::pi;
    j["candidates"] = nlohmann::json::array();
    for (std::size_t i = 0; i < matches.size(); ++i) {
      const auto& m = matches[i];
      const auto c = curves.curve(static_cast<int>(i));
      j["candidates"].push_back({{"file", opt.teach[i]},
                                 {"offset_px", m.offset_px},
                                 {"offset_subpx", m.offset_subpx},
                                 {"rho", m.rho},
                                 {"score", m.score},
                                 {"theta_rad", m.theta_rad},
                                 {"curve", std::vector<double>(c.begin(), c.end())}});
    }
    std::puts(j.dump().c_str());
    return 0;
  }
  fmt::print("repeat {} ({}x{} -> {} compressed columns, C_k = {}, FOV {:.1f} deg)\n", opt.repeat, repeat->width,
             repeat->height, w, mc.compress, mc.fov_rad * 180.0 / std::numbers::pi);
  fmt::print("{:>8} {:>10} {:>12} {:>8} {:>10}  {}\n", "d [px]", "d sub [px]", "rho", "score", "theta[deg]", "teach");
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const auto& m = matches[i];
    fmt::print("{:>8} {:>10.3f} {:>12.1f} {:>8.4f} {:>10.3f}  {}\n", m.offset_px, m.offset_subpx, m.rho, m.score,
               m.theta_rad * 180.0 / std::numbers::pi, opt.teach[i]);
  }
  return 0;
}

}  // namespace

void register_match(CLI::App& app, Registry& registry) {
  auto opt = std::make_shared<MatchOptions>();
  auto* cmd = app.add_subcommand("match", "Correlate a repeat frame (PNG) against teach frames (PNG): offsets, scores, angles");
  cmd->add_option("REPEAT", opt->repeat, "repeat frame: binary PNG at frame resolution (nonzero = active)")->required();
  cmd->add_option("TEACH", opt->teach, "teach frames, same size")->required();
  cmd->add_option("--fov-deg", opt->fov_deg, "horizontal field of view (default from config)")->check(CLI::Range(0.1, 359.9));
  cmd->add_option("--compress", opt->compress, "C_k, columns per compressed column; 1 = none (default from config)")
      ->check(CLI::Range(1, 4096));
  cmd->add_flag("--subpixel", opt->subpixel, "angles from the sub-pixel offset");
  cmd->add_flag("--json", opt->json, "print one JSON object with the curves");
  cmd->callback([opt, &registry] { registry.action = [opt, &registry] { return run_match(*opt, registry.global); }; });
}

}  // namespace evtr::cli
