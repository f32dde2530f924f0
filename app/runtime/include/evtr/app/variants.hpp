#pragma once
/// Named variants of a repeat method: a fixed set of settings applied over the effective config,
/// so a table can show a method with its tuned defaults beside the settings its source published
/// (docs/results.md, Table I). `evtr sim repeat --variant NAME` and the suites' `--methods
/// METHOD:VARIANT` use them.

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "evtr/app/config.hpp"
#include "evtr/app/repeat_matcher.hpp"
#include "evtr/common/result.hpp"

namespace evtr::app {

/// One variant: its name, what it is, and its settings as config keys and values.
struct MethodVariant {
  std::string name;         ///< e.g. "paper", "published"
  std::string description;  ///< one line, for help texts and reports
  std::vector<std::pair<std::string, std::string>> settings;  ///< config key -> value, applied in order
};

/// The variants `method` has: event and event-time "paper" (the paper's Table III gains, Eq. 8
/// along-path and none of our additions); dallosto and nourizadeh "published" (their launch
/// files' localiser values); odom none.
std::vector<MethodVariant> method_variants(RepeatMethod method);

/// `config` with the variant's settings; the empty name is `config` itself. Errors name the
/// method's variants when it has no such one.
Result<Config> variant_config(const Config& config, RepeatMethod method, std::string_view variant);

/// A suite column or a run: a method and one of its variants ("" for the tuned defaults).
struct MethodSpec {
  RepeatMethod method = RepeatMethod::event;  ///< the method
  std::string variant;                        ///< "" (defaults) or a name from method_variants()
  /// "event", "event:paper", "dallosto:published".
  std::string label() const;
  bool operator==(const MethodSpec&) const = default;
};

/// Parses "METHOD" or "METHOD:VARIANT" (errors name the known methods or the method's variants).
Result<MethodSpec> parse_method_spec(const std::string& text);

}  // namespace evtr::app
