#include "evtr/hw/scout/can_frame.hpp"

#include <array>

#include <fmt/format.h>

#include "bit_names.hpp"

namespace evtr::scout {

std::vector<std::string> bus_error_names(std::uint32_t classes) {
  static constexpr std::array<detail::BitName, 10> kNames{{
      {bus_error::tx_timeout, "tx_timeout"},
      {bus_error::lost_arbitration, "lost_arbitration"},
      {bus_error::controller, "controller"},
      {bus_error::protocol, "protocol"},
      {bus_error::transceiver, "transceiver"},
      {bus_error::no_ack, "no_ack"},
      {bus_error::bus_off, "bus_off"},
      {bus_error::bus_error, "bus_error"},
      {bus_error::restarted, "restarted"},
      {bus_error::error_counter, "error_counter"},
  }};
  return detail::bit_names(classes, kNames);
}

std::string format_id(const CanFrame& frame) {
  return frame.extended ? fmt::format("0x{:08X}", frame.id) : fmt::format("0x{:03X}", frame.id);
}

std::string format_hex(std::span<const std::uint8_t> bytes) {
  std::string hex;
  hex.reserve(bytes.size() * 2);
  for (auto b : bytes) hex += fmt::format("{:02X}", b);
  return hex;
}

}  // namespace evtr::scout
