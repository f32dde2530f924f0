// The SocketCAN transport: a raw CAN socket bound to one interface, with receive and error filters.
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include <fmt/format.h>

#include "evtr/common/log.hpp"
#include "evtr/hw/scout/can_transport.hpp"
#include "evtr/hw/scout/codec.hpp"
#include "fd_can_transport.hpp"

namespace evtr::scout {

namespace {

// Only standard data frames pass: the EFF and RTR bits are part of every mask.
constexpr canid_t kStandardDataOnly = CAN_EFF_FLAG | CAN_RTR_FLAG;

Result<void> set_option(int fd, int option, const void* value, std::size_t size, const std::string& name,
                        const char* what) {
  if (::setsockopt(fd, SOL_CAN_RAW, option, value, static_cast<socklen_t>(size)) == 0) return {};
  return fail(ErrorCode::io, fmt::format("{}: setting the {} failed: {}", name, what, std::strerror(errno)));
}

Result<void> set_filters(int fd, const SocketCanOptions& options) {
  std::vector<can_filter> filters;
  for (const CanFilter& f : options.filters) {
    if (f.id > kCanMaxStandardId)
      return fail(ErrorCode::invalid_argument,
                  fmt::format("{}: filter identifier 0x{:X} is not a standard identifier", options.interface, f.id));
    filters.push_back(can_filter{f.id, (f.mask & CAN_SFF_MASK) | kStandardDataOnly});
  }
  if (filters.empty()) filters.push_back(can_filter{0, kStandardDataOnly});
  return set_option(fd, CAN_RAW_FILTER, filters.data(), filters.size() * sizeof(can_filter), options.interface,
                    "receive filters");
}

}  // namespace

std::vector<CanFilter> scout_receive_filters() {
  // 0x151 too, so that a protocol V1 robot is recognised and reported rather than silent.
  return {{0x200, 0x700},
          {0x300, 0x700},
          {can_id::version, kCanMaxStandardId},
          {can_id::v1_motion_state, kCanMaxStandardId}};
}

Result<std::unique_ptr<CanTransport>> open_socketcan(const SocketCanOptions& options) {
  const std::string& name = options.interface;
  if (name.empty() || name.size() >= IFNAMSIZ)
    return fail(ErrorCode::invalid_argument,
                fmt::format("CAN interface name '{}' must have 1 to {} characters", name, IFNAMSIZ - 1));

  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT)
      return fail(ErrorCode::unsupported,
                  fmt::format("{}: this kernel has no SocketCAN support (socket(PF_CAN, SOCK_RAW, CAN_RAW): {}); "
                              "load it with 'modprobe can_raw'",
                              name, std::strerror(err)));
    return fail(ErrorCode::io, fmt::format("{}: socket(PF_CAN) failed: {}", name, std::strerror(err)));
  }
  auto link = std::make_unique<detail::FdCanTransport>(fd, name);

  const unsigned index = ::if_nametoindex(name.c_str());
  if (index == 0)
    return fail(ErrorCode::not_found,
                fmt::format("{}: no such network interface (bring it up with: ip link set {} up type can bitrate "
                            "500000)",
                            name, name));
  if (auto ok = set_filters(fd, options); !ok) return std::unexpected(ok.error());
  const can_err_mask_t errors = options.bus_errors ? (CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_ACK |
                                                      CAN_ERR_BUSOFF | CAN_ERR_RESTARTED)
                                                   : 0;
  if (auto ok = set_option(fd, CAN_RAW_ERR_FILTER, &errors, sizeof errors, name, "error filter"); !ok)
    return std::unexpected(ok.error());

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0)
    return fail(ErrorCode::io, fmt::format("{}: bind failed: {}", name, std::strerror(errno)));
  logger("hw.can")->info("{}: SocketCAN open ({} receive filters)", name, options.filters.size());
  return link;
}

std::vector<std::string> can_interfaces() {
  constexpr int kArphrdCan = 280;  // linux/if_arp.h
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/sys/class/net", ec)) {
    std::ifstream type(e.path() / "type");
    int t = 0;
    if (type >> t && t == kArphrdCan) out.push_back(e.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace evtr::scout
