#include "evtr/app/variants.hpp"

#include <fmt/format.h>

namespace evtr::app {

std::vector<MethodVariant> method_variants(RepeatMethod method) {
  switch (method) {
    case RepeatMethod::event:
    case RepeatMethod::event_time:
      // The paper's Table III gains and Eq. 8 as it writes it: the weighted mean of the scores
      // above a noise threshold. The paper gives no value for the threshold and follows Dall'Osto
      // et al., whose 0.1 is on the normalised correlation; so is this one. And every addition of
      // ours off (docs/repeat.md; docs/results.md, "The defaults the paper leaves open").
      return {{"paper",
               "as in the paper: g_theta 1.5e-3, g_rho 1.5e-5, Eq. 8 along-path (normalised scores, threshold 0.1), "
               "integer offsets, none of our additions",
               {{"repeat.g_theta", "0.0015"},
                {"repeat.g_rho", "0.000015"},
                {"repeat.threshold_on", "score"},
                {"repeat.rho_bar", "0.1"},
                {"match.subpixel", "false"},
                {"repeat.turn_correction", "false"},
                {"repeat.min_correction_speed_mps", "0"},
                {"repeat.driven_past", "false"},
                {"control.brake_for_stops", "false"}}}};
    case RepeatMethod::dallosto:
    case RepeatMethod::nourizadeh:
      // QVPR/teach-repeat's launch files (../shared/reference/baselines.md): K_theta and K_p per
      // image, search range 3, thresholds 0.1, and 0.5 to start; from data_matching_jackal.launch
      // the lookahead (1.3 x its 0.3 m goal separation), the 15 degree goal tolerance and the
      // polar controller's max_v 0.35 m/s and max_w 0.93 rad/s; the SMC's output saturation from
      // skid_steer_sliding_mode_controller's default.yaml (0.4 m/s, 0.9425 rad/s).
      return {{"published",
               "as published: their launch files' K_theta 0.01 and K_p 0.01 per image, search range 3, "
               "thresholds 0.1, start threshold 0.5, lookahead 0.39 m, goal tolerance 15 deg, their controllers' speed and turn caps",
               {{"baseline.k_theta_per_image", "0.01"},
                {"baseline.k_rho_per_image", "0.01"},
                {"baseline.search_half_width", "3"},
                {"baseline.min_score", "0.1"},
                {"baseline.rho_bar", "0.1"},
                {"baseline.global_min_score", "0.5"},
                {"baseline.lookahead_m", "0.39"},
                {"baseline.goal_heading_tolerance_deg", "15"},
                {"control.polar.max_v_mps", "0.35"},
                {"control.polar.max_w_radps", "0.93"},
                {"control.smc.max_v_mps", "0.4"},
                {"control.smc.max_w_radps", "0.9425"}}}};
    case RepeatMethod::odom: return {};
  }
  return {};
}

namespace {

std::string variant_list(RepeatMethod method) {
  std::string names;
  for (const auto& v : method_variants(method)) names += (names.empty() ? "" : ", ") + v.name;
  return names.empty() ? std::string("none") : names;
}

}  // namespace

Result<Config> variant_config(const Config& config, RepeatMethod method, std::string_view variant) {
  if (variant.empty()) return config;
  for (const auto& v : method_variants(method)) {
    if (v.name != variant) continue;
    Config out = config;
    for (const auto& [key, value] : v.settings) {
      auto next = with_setting(out, key, value);
      if (!next) return std::unexpected(next.error());
      out = std::move(*next);
    }
    return out;
  }
  return fail(ErrorCode::invalid_argument,
              fmt::format("method {} has no variant '{}' (its variants: {})", method_name(method), variant, variant_list(method)));
}

std::string MethodSpec::label() const {
  return variant.empty() ? std::string(method_name(method)) : fmt::format("{}:{}", method_name(method), variant);
}

Result<MethodSpec> parse_method_spec(const std::string& text) {
  const auto colon = text.find(':');
  auto method = parse_method(text.substr(0, colon));
  if (!method) return std::unexpected(method.error());
  MethodSpec spec{*method, colon == std::string::npos ? std::string() : text.substr(colon + 1)};
  if (colon != std::string::npos && spec.variant.empty())
    return fail(ErrorCode::invalid_argument, fmt::format("'{}': no variant after the colon (variants of {}: {})", text,
                                                         method_name(spec.method), variant_list(spec.method)));
  if (!spec.variant.empty())
    if (auto ok = variant_config(Config{}, spec.method, spec.variant); !ok) return std::unexpected(ok.error());
  return spec;
}

}  // namespace evtr::app
