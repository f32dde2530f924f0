#pragma once
// A CanTransport over a datagram file descriptor carrying one struct can_frame per message: a
// raw CAN socket, or one end of the fake's socket pair. The only place that converts between
// CanFrame / BusError and linux/can.h.

#include <linux/can.h>

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>

#include "evtr/hw/scout/can_transport.hpp"

namespace evtr::scout::detail {

class FdCanTransport final : public CanTransport {
 public:
  // Takes ownership of `fd` (closed by the destructor).
  FdCanTransport(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  ~FdCanTransport() override;
  FdCanTransport(const FdCanTransport&) = delete;
  FdCanTransport& operator=(const FdCanTransport&) = delete;

  Result<SendOutcome> send(const CanFrame& frame) override;
  Result<std::optional<CanEvent>> receive(int timeout_ms) override;
  CanStats stats() const override;
  const std::string& name() const override { return name_; }

  // Sends an already converted frame (the fake's error frames); ENOBUFS / EAGAIN drop it.
  Result<SendOutcome> send_raw(const can_frame& frame);
  // The descriptor, for socket options at open time.
  int fd() const noexcept { return fd_; }

 private:
  int fd_;
  std::string name_;
  std::atomic<std::uint64_t> sent_{0}, dropped_{0}, received_{0}, bus_errors_{0};
};

// CanFrame -> can_frame; invalid_argument for a DLC over 8 or an identifier out of range.
Result<can_frame> to_linux(const CanFrame& frame, const std::string& link_name);

}  // namespace evtr::scout::detail
