#include "evtr/hw/scout/fake_can.hpp"

#include <linux/can/error.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstring>

#include "fd_can_transport.hpp"

namespace evtr::scout {

FakeCanEndpoint::FakeCanEndpoint(std::unique_ptr<detail::FdCanTransport> link) : link_(std::move(link)) {}
FakeCanEndpoint::~FakeCanEndpoint() = default;

Result<SendOutcome> FakeCanEndpoint::send(const CanFrame& frame) { return link_->send(frame); }
Result<std::optional<CanEvent>> FakeCanEndpoint::receive(int timeout_ms) { return link_->receive(timeout_ms); }
CanStats FakeCanEndpoint::stats() const { return link_->stats(); }
const std::string& FakeCanEndpoint::name() const { return link_->name(); }

Result<SendOutcome> FakeCanEndpoint::send_bus_error(const BusError& error) {
  can_frame cf{};
  cf.can_id = CAN_ERR_FLAG | (error.classes & CAN_ERR_MASK);
  cf.len = CAN_ERR_DLC;
  std::memcpy(cf.data, error.data.data(), sizeof cf.data);
  return link_->send_raw(cf);
}

Result<FakeCanPair> make_fake_can_pair() {
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fds) != 0)
    return fail(ErrorCode::io, std::string("fake CAN: socketpair failed: ") + std::strerror(errno));
  return FakeCanPair{std::make_unique<FakeCanEndpoint>(std::make_unique<detail::FdCanTransport>(fds[0], "fake-host")),
                     std::make_unique<FakeCanEndpoint>(std::make_unique<detail::FdCanTransport>(fds[1], "fake-robot"))};
}

}  // namespace evtr::scout
