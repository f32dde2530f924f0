#pragma once
/// Decoded messages as named fields, for logs, `evtr can decode` and its JSON.

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "evtr/hw/scout/can_frame.hpp"
#include "evtr/hw/scout/codec.hpp"

namespace evtr::scout {

/// A field's value: flag, integer, real number, name, or list of names.
using FieldValue = std::variant<bool, std::int64_t, double, std::string, std::vector<std::string>>;

/// One named field of a decoded frame.
struct Field {
  std::string key;              ///< name with the unit as suffix ("linear_mps", "battery_v")
  FieldValue value;             ///< the value in that unit
  std::uint8_t hex_digits = 0;  ///< bit sets and codes: shown to people as 0x and this many digits (0: decimal)
};

/// The fields of a message, in frame order.
std::vector<Field> fields_of(const Message& message);

/// The fields of a bus error: its class names and detail bytes.
std::vector<Field> fields_of(const BusError& error);

/// The fields of a frame that is not protocol V2: its payload as hex ("data").
std::vector<Field> raw_fields(const CanFrame& frame);

/// One line for people, units spelled out: "linear 0.5 m/s, angular -0.2 rad/s".
std::string format_fields(const std::vector<Field>& fields);

}  // namespace evtr::scout
