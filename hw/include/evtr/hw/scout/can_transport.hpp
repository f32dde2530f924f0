#pragma once
/// The link to the CAN bus, behind an interface so the base driver runs against SocketCAN on the
/// robot and against an in-process fake (fake_can.hpp) in tests and on machines without CAN.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/hw/scout/can_frame.hpp"

namespace evtr::scout {

/// What became of a frame handed to send().
enum class SendOutcome {
  sent,     ///< queued for the bus
  dropped,  ///< no buffer space (nothing ACKs, e.g. the robot is off): dropped and counted
};

/// Counters since the link was opened.
struct CanStats {
  std::uint64_t sent = 0;        ///< frames queued
  std::uint64_t dropped = 0;     ///< frames dropped for lack of buffer space
  std::uint64_t received = 0;    ///< data frames received
  std::uint64_t bus_errors = 0;  ///< error frames received
};

/// A CAN link. send() and receive() may run at once on two threads (the base driver's TX loop
/// and its reader); neither may be called from two threads at once. The counters are atomic.
class CanTransport {
 public:
  virtual ~CanTransport() = default;

  /// Sends one data frame without blocking. Errors: invalid_argument for a DLC over 8 or an
  /// identifier too large; io / state when the link is down or the other end is gone.
  virtual Result<SendOutcome> send(const CanFrame& frame) = 0;

  /// Waits up to `timeout_ms` (0 or less: just look) for a frame or bus error; nullopt on timeout.
  virtual Result<std::optional<CanEvent>> receive(int timeout_ms) = 0;

  /// The counters so far.
  virtual CanStats stats() const = 0;

  /// The link's name for messages ("can0", "fake-host").
  virtual const std::string& name() const = 0;
};

/// A receive filter: a frame passes when (id & mask) == (filter id & mask). Standard ids only.
struct CanFilter {
  std::uint32_t id = 0;     ///< identifier to match
  std::uint32_t mask = 0;   ///< bits that must match
};

/// What the Scout base driver listens to: 0x2xx, 0x3xx, the version reply 0x4A1 and V1's 0x151.
std::vector<CanFilter> scout_receive_filters();

/// How to open a SocketCAN interface.
struct SocketCanOptions {
  std::string interface = "can0";  ///< network interface name
  std::vector<CanFilter> filters;  ///< receive filters (empty: every standard data frame)
  bool bus_errors = true;          ///< report bus-off, controller, TX timeout, no-ACK and restart errors
};

/// The CAN network interfaces of this machine (/sys/class/net/*/type is 280, ARPHRD_CAN), sorted;
/// empty where there are none or no SocketCAN at all.
std::vector<std::string> can_interfaces();

/// Opens a raw CAN socket on an interface. Errors: invalid_argument for a bad interface name,
/// unsupported when the kernel has no SocketCAN (PF_CAN), not_found for a missing interface.
Result<std::unique_ptr<CanTransport>> open_socketcan(const SocketCanOptions& options);

}  // namespace evtr::scout
