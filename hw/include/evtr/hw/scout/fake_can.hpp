#pragma once
/// An in-process CAN link for tests and machines without CAN: two connected endpoints
/// (socketpair(AF_UNIX, SOCK_SEQPACKET) carrying one struct can_frame per message), one for the
/// base driver and one for a simulated robot. Frames keep their order and boundaries; a full
/// queue drops like a bus that nobody ACKs; closing one end is an error at the other.

#include <memory>
#include <optional>
#include <string>

#include "evtr/common/result.hpp"
#include "evtr/hw/scout/can_transport.hpp"

namespace evtr::scout {

namespace detail {
class FdCanTransport;
}  // namespace detail

/// One end of a fake link. Threading as for CanTransport.
class FakeCanEndpoint final : public CanTransport {
 public:
  /// Takes over an endpoint of the socket pair (made by make_fake_can_pair).
  explicit FakeCanEndpoint(std::unique_ptr<detail::FdCanTransport> link);
  ~FakeCanEndpoint() override;
  FakeCanEndpoint(const FakeCanEndpoint&) = delete;
  FakeCanEndpoint& operator=(const FakeCanEndpoint&) = delete;

  /// Sends one data frame to the other end.
  Result<SendOutcome> send(const CanFrame& frame) override;
  /// Waits up to `timeout_ms` for what the other end sent.
  Result<std::optional<CanEvent>> receive(int timeout_ms) override;
  /// The counters so far.
  CanStats stats() const override;
  /// "fake-host" or "fake-robot".
  const std::string& name() const override;

  /// Delivers a bus error to the other end as an error frame, as a CAN controller reports one.
  Result<SendOutcome> send_bus_error(const BusError& error);

 private:
  std::unique_ptr<detail::FdCanTransport> link_;
};

/// The two ends of a fake link.
struct FakeCanPair {
  std::unique_ptr<FakeCanEndpoint> host;   ///< the base driver's end
  std::unique_ptr<FakeCanEndpoint> robot;  ///< the simulated robot's end
};

/// Creates a connected pair (io error if the system refuses the socket pair).
Result<FakeCanPair> make_fake_can_pair();

}  // namespace evtr::scout
