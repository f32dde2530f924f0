#pragma once
/// evtr's own CAN frame and bus-error types, so that nothing above hw/src sees linux/can.h.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <variant>
#include <vector>

namespace evtr::scout {

/// Largest payload of a classic CAN frame.
inline constexpr std::uint8_t kCanMaxDlc = 8;
/// Largest standard (11-bit) identifier.
inline constexpr std::uint32_t kCanMaxStandardId = 0x7FF;
/// Largest extended (29-bit) identifier.
inline constexpr std::uint32_t kCanMaxExtendedId = 0x1FFFFFFF;

/// One classic CAN data frame.
struct CanFrame {
  std::uint32_t id = 0;                        ///< identifier: 11 bits, or 29 when `extended`
  std::uint8_t dlc = 0;                        ///< payload length, 0..8
  std::array<std::uint8_t, kCanMaxDlc> data{}; ///< payload; bytes past `dlc` are zero
  bool extended = false;                       ///< 29-bit identifier (protocol V2 uses 11-bit only)

  /// Field-wise equality (tests, golden frames).
  bool operator==(const CanFrame&) const = default;
};

/// Error classes of a bus error; the bit values are SocketCAN's CAN_ERR_* classes.
namespace bus_error {
inline constexpr std::uint32_t tx_timeout = 0x001;        ///< the driver timed out sending
inline constexpr std::uint32_t lost_arbitration = 0x002;  ///< lost arbitration (detail in data[0])
inline constexpr std::uint32_t controller = 0x004;        ///< controller problem (detail in data[1])
inline constexpr std::uint32_t protocol = 0x008;          ///< protocol violation (detail in data[2..3])
inline constexpr std::uint32_t transceiver = 0x010;       ///< transceiver status (detail in data[4])
inline constexpr std::uint32_t no_ack = 0x020;            ///< nobody acknowledged a frame (robot off?)
inline constexpr std::uint32_t bus_off = 0x040;           ///< the controller went bus-off
inline constexpr std::uint32_t bus_error = 0x080;         ///< a bus error (may flood)
inline constexpr std::uint32_t restarted = 0x100;         ///< the controller restarted after bus-off
inline constexpr std::uint32_t error_counter = 0x200;     ///< error counters changed (detail in data[6..7])
}  // namespace bus_error

/// A bus problem reported by the CAN controller (a SocketCAN error frame).
struct BusError {
  std::uint32_t classes = 0;                   ///< bus_error::* bits that are set
  std::array<std::uint8_t, kCanMaxDlc> data{}; ///< the error frame's detail bytes

  /// Field-wise equality (tests).
  bool operator==(const BusError&) const = default;
};

/// What a CAN link delivers: a data frame or a bus error.
using CanEvent = std::variant<CanFrame, BusError>;

/// Names of the classes set in `classes` ("bus_off", "no_ack", ...); unnamed bits as "bit_N".
std::vector<std::string> bus_error_names(std::uint32_t classes);

/// The identifier as people and candump write it: "0x221" (3 digits) or "0x18FF1234" (8 digits).
std::string format_id(const CanFrame& frame);

/// Bytes as upper-case hex without separators, as candump writes payloads ("01F4FF38").
std::string format_hex(std::span<const std::uint8_t> bytes);

/// The frame's payload (its first `dlc` bytes).
inline std::span<const std::uint8_t> payload(const CanFrame& frame) noexcept {
  return std::span<const std::uint8_t>(frame.data).first(frame.dlc <= kCanMaxDlc ? frame.dlc : kCanMaxDlc);
}

}  // namespace evtr::scout
