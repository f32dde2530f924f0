#include "fd_can_transport.hpp"

#include <linux/can/error.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

namespace evtr::scout::detail {

static_assert(bus_error::tx_timeout == CAN_ERR_TX_TIMEOUT && bus_error::lost_arbitration == CAN_ERR_LOSTARB &&
              bus_error::controller == CAN_ERR_CRTL && bus_error::protocol == CAN_ERR_PROT &&
              bus_error::transceiver == CAN_ERR_TRX && bus_error::no_ack == CAN_ERR_ACK &&
              bus_error::bus_off == CAN_ERR_BUSOFF && bus_error::bus_error == CAN_ERR_BUSERROR &&
              bus_error::restarted == CAN_ERR_RESTARTED && bus_error::error_counter == CAN_ERR_CNT,
              "evtr's bus error classes are SocketCAN's");
static_assert(sizeof(can_frame) == CAN_MTU && CAN_MTU == 16, "the fake carries 16-byte classic frames");

namespace {

Error closed(const std::string& name) {
  return Error{ErrorCode::state, name + ": the other end of the link is closed"};
}

Error os_error(const std::string& name, const char* what, int err) {
  if (err == ENETDOWN)
    return Error{ErrorCode::io, fmt::format("{}: the interface is down (ip link set {} up type can bitrate 500000)",
                                            name, name)};
  return Error{ErrorCode::io, fmt::format("{}: {} failed: {}", name, what, std::strerror(err))};
}

}  // namespace

FdCanTransport::~FdCanTransport() { ::close(fd_); }

Result<can_frame> to_linux(const CanFrame& frame, const std::string& link_name) {
  if (frame.dlc > kCanMaxDlc)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: DLC {} is more than 8", link_name, frame.dlc));
  if (frame.id > (frame.extended ? kCanMaxExtendedId : kCanMaxStandardId))
    return fail(ErrorCode::invalid_argument,
                fmt::format("{}: identifier 0x{:X} does not fit {} bits", link_name, frame.id, frame.extended ? 29 : 11));
  can_frame cf{};
  cf.can_id = frame.extended ? (frame.id | CAN_EFF_FLAG) : frame.id;
  cf.len = frame.dlc;
  std::memcpy(cf.data, frame.data.data(), frame.dlc);
  return cf;
}

Result<SendOutcome> FdCanTransport::send(const CanFrame& frame) {
  auto cf = to_linux(frame, name_);
  if (!cf) return std::unexpected(cf.error());
  return send_raw(*cf);
}

Result<SendOutcome> FdCanTransport::send_raw(const can_frame& frame) {
  const ssize_t n = ::send(fd_, &frame, sizeof frame, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof frame)) {
    sent_.fetch_add(1, std::memory_order_relaxed);
    return SendOutcome::sent;
  }
  const int err = n < 0 ? errno : EMSGSIZE;
  // Nothing ACKs (robot off) or the queue is full: the next TX tick sends the newest command.
  if (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return SendOutcome::dropped;
  }
  if (err == EPIPE || err == ECONNRESET || err == ENOTCONN) return std::unexpected(closed(name_));
  return std::unexpected(os_error(name_, "send", err));
}

Result<std::optional<CanEvent>> FdCanTransport::receive(int timeout_ms) {
  pollfd p{fd_, POLLIN, 0};
  const int ready = ::poll(&p, 1, timeout_ms < 0 ? 0 : timeout_ms);
  if (ready == 0 || (ready < 0 && errno == EINTR)) return std::nullopt;
  if (ready < 0) return std::unexpected(os_error(name_, "poll", errno));

  can_frame cf{};
  const ssize_t n = ::recv(fd_, &cf, sizeof cf, MSG_DONTWAIT);
  if (n == 0) return std::unexpected(closed(name_));
  if (n < 0) {
    const int err = errno;
    if (err == EAGAIN || err == EWOULDBLOCK || err == EINTR) return std::nullopt;
    if (err == ECONNRESET) return std::unexpected(closed(name_));
    return std::unexpected(os_error(name_, "receive", err));
  }
  if (n != static_cast<ssize_t>(sizeof cf))
    return fail(ErrorCode::format, fmt::format("{}: received {} bytes, not one {}-byte can_frame", name_, n, sizeof cf));

  std::array<std::uint8_t, kCanMaxDlc> data{};
  const std::uint8_t len = cf.len <= kCanMaxDlc ? cf.len : kCanMaxDlc;
  std::memcpy(data.data(), cf.data, len);
  if ((cf.can_id & CAN_ERR_FLAG) != 0) {
    bus_errors_.fetch_add(1, std::memory_order_relaxed);
    return CanEvent{BusError{cf.can_id & CAN_ERR_MASK, data}};
  }
  if ((cf.can_id & CAN_RTR_FLAG) != 0)
    return fail(ErrorCode::format, fmt::format("{}: unexpected remote-request frame 0x{:X}", name_, cf.can_id & CAN_EFF_MASK));
  if (cf.len > kCanMaxDlc) return fail(ErrorCode::format, fmt::format("{}: received DLC {}", name_, cf.len));
  received_.fetch_add(1, std::memory_order_relaxed);
  const bool extended = (cf.can_id & CAN_EFF_FLAG) != 0;
  return CanEvent{CanFrame{cf.can_id & (extended ? CAN_EFF_MASK : CAN_SFF_MASK), len, data, extended}};
}

CanStats FdCanTransport::stats() const {
  return CanStats{sent_.load(std::memory_order_relaxed), dropped_.load(std::memory_order_relaxed),
                  received_.load(std::memory_order_relaxed), bus_errors_.load(std::memory_order_relaxed)};
}

}  // namespace evtr::scout::detail
