#pragma once
// Names of the set bits of a bit set, shared by the error, driver-state and bus-error decoders.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace evtr::scout::detail {

struct BitName {
  std::uint32_t bit;
  std::string_view name;
};

// The names in `table` of the bits set in `bits`, lowest first; bits without a name as "bit_N".
inline std::vector<std::string> bit_names(std::uint32_t bits, std::span<const BitName> table) {
  std::vector<std::string> names;
  for (int i = 0; i < 32; ++i) {
    const std::uint32_t bit = std::uint32_t{1} << i;
    if ((bits & bit) == 0) continue;
    std::string name = "bit_" + std::to_string(i);
    for (const auto& entry : table)
      if (entry.bit == bit) name = entry.name;
    names.push_back(std::move(name));
  }
  return names;
}

}  // namespace evtr::scout::detail
