// evtr hw check: the devices this machine can reach, one line each, and a clear line for what is
// absent: the event cameras (OpenEB), the CAN interfaces, and on each the Scout's protocol,
// firmware and battery. It only listens: it asks for the firmware version and takes no control.
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "commands.hpp"
#include "evtr/hw/clock.hpp"
#include "evtr/hw/evk4/camera.hpp"
#include "evtr/hw/scout/can_transport.hpp"
#include "evtr/hw/scout/driver.hpp"
#include "evtr/hw/scout/fake_can.hpp"
#include "evtr/hw/scout/fake_robot.hpp"

namespace evtr::cli {

namespace {

struct HwCheckOptions {
  double listen_s = 2.0;
  bool fake = false;
};

// What one link answered, as a line.
std::string scout_line(const std::string& name, const scout::ScoutStatus& s, double listen_s) {
  if (s.protocol == scout::Protocol::unknown) return fmt::format("{}: up, but no Scout answered in {:.1f} s (is it on?)", name, listen_s);
  if (s.protocol == scout::Protocol::v1) return name + ": a Scout speaking CAN protocol V1, which evtr does not support (it needs V2 firmware)";
  std::string line = name + ": Scout Mini, protocol V2";
  if (!s.version.empty()) line += ", firmware '" + s.version + "'";
  if (s.system) {
    line += fmt::format(", battery {:.1f} V", s.system->battery_v);
    if (s.bms) line += fmt::format(" ({}%)", s.bms->soc_pct);
    line += fmt::format(", mode {}, {}", scout::to_string(s.system->control_mode), scout::to_string(s.system->vehicle_state));
    const auto errors = scout::system_error_names(s.system->error_code);
    line += ", errors " + (errors.empty() ? std::string("none") : fmt::format("{}", fmt::join(errors, ", ")));
  }
  return line;
}

// A base that stands still: the plant of the simulated firmware that --fake probes.
class StandingBase final : public RobotBase {
 public:
  Result<void> command(const VelocityCommand&) override { return {}; }
  Result<OdometrySample> odometry() override { return OdometrySample{}; }
  BaseLimits limits() const noexcept override { return {}; }
  bool link_ok() const noexcept override { return true; }
  Result<void> stop() override { return {}; }
  const std::string& name() const noexcept override { return name_; }

 private:
  std::string name_ = "standing";
};

int run_hw_check(const HwCheckOptions& o) {
  bool all = true;
  if (auto cameras = evk4::list_cameras(); !cameras) {
    fmt::print("camera: {}\n", cameras.error().message);
    all = false;
  } else if (cameras->empty()) {
    fmt::print("camera: OpenEB {} finds no event camera (plugged in? the udev rules installed? docs/hardware.md)\n",
               evk4::openeb_version());
    all = false;
  } else {
    for (const evk4::CameraInfo& c : *cameras)
      fmt::print("camera: {} {}, serial {}, firmware {}, {}x{} (OpenEB {}, {})\n", c.integrator, c.plugin, c.serial,
                 c.firmware.empty() ? "unknown" : c.firmware, c.geometry.width, c.geometry.height, evk4::openeb_version(),
                 c.serial.empty() ? "" : "--source evk4:" + c.serial);
  }
  SteadyClock clock;
  bool scout_found = false;
  if (o.fake) {
    auto pair = scout::make_fake_can_pair();
    if (!pair) return report(pair.error());
    StandingBase plant;
    scout::FakeScoutRobot robot(std::move(pair->robot), plant);
    std::atomic<bool> stop{false};
    std::jthread firmware([&] {  // the simulated firmware on its own 5 ms loop
      for (TimeUs t = clock.now_us(); !stop.load(); t += 5'000) {
        clock.wait_until(t, stop);
        if (!robot.step(clock.now_us())) return;
      }
    });
    auto s = scout::probe_scout(*pair->host, clock, o.listen_s);
    stop.store(true);
    if (!s) return report(s.error());
    fmt::print("{}\n", scout_line("fake0 (the simulated firmware, --base scout-fake)", *s, o.listen_s));
    scout_found = s->protocol == scout::Protocol::v2;
  } else {
    const auto interfaces = scout::can_interfaces();
    if (interfaces.empty())
      fmt::print("CAN: no CAN interfaces on this machine (bring one up: ip link set can0 up type can bitrate 500000 "
                 "restart-ms 100; docs/hardware.md)\n");
    for (const std::string& iface : interfaces) {
      auto link = scout::open_socketcan({iface, scout::scout_receive_filters()});
      if (!link) {
        fmt::print("{}: {}\n", iface, link.error().message);
        continue;
      }
      auto s = scout::probe_scout(**link, clock, o.listen_s);
      if (!s) {
        fmt::print("{}: {}\n", iface, s.error().message);
        continue;
      }
      fmt::print("{}\n", scout_line(iface, *s, o.listen_s));
      scout_found = scout_found || s->protocol == scout::Protocol::v2;
    }
  }
  if (!scout_found) all = false;
  return all ? 0 : 3;
}

}  // namespace

void register_hw(CLI::App& app, Registry& registry) {
  auto* hw = app.add_subcommand("hw", "The devices this machine can reach");
  hw->require_subcommand(1);
  auto o = std::make_shared<HwCheckOptions>();
  auto* cmd = hw->add_subcommand("check", "Cameras, CAN interfaces and the Scout on each (it only listens: no control is taken)");
  cmd->add_option("--listen-s", o->listen_s, "How long to listen on each CAN interface, seconds")
      ->check(CLI::Range(0.1, 30.0))
      ->capture_default_str();
  cmd->add_flag("--fake", o->fake, "Probe the simulated Scout firmware (--base scout-fake) instead of the CAN interfaces");
  cmd->footer("Exit codes: 0 a camera and a Scout were found, 3 something is absent (each line says what), 1 error. "
              "docs/hardware.md");
  cmd->callback([o, &registry] { registry.action = [o] { return run_hw_check(*o); }; });
}

}  // namespace evtr::cli
