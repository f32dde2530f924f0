#pragma once
// Frames written as the reference writes them: an identifier and its bytes.

#include <cstdint>
#include <initializer_list>

#include "evtr/hw/scout/can_frame.hpp"

namespace evtr::test {

/// A standard data frame with these bytes (DLC = their count).
inline scout::CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  scout::CanFrame f;
  f.id = id;
  for (auto b : bytes) f.data[f.dlc++] = b;
  return f;
}

}  // namespace evtr::test
