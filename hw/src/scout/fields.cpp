#include "evtr/hw/scout/fields.hpp"

#include <array>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace evtr::scout {

namespace {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};

// A protocol value's name, or "unknown(N)" for a value the protocol does not define.
template <class E>
std::string name_of(E value) {
  const std::string_view name = to_string(value);
  if (name != "unknown") return std::string(name);
  return fmt::format("unknown({})", static_cast<unsigned>(value));
}

// Printable ASCII as is, anything else as \xNN: version text goes to terminals and JSON.
std::string escaped(std::string_view text) {
  std::string out;
  for (char c : text) {
    const auto b = static_cast<unsigned char>(c);
    if (b >= 0x20 && b < 0x7F && c != '\\') out += c;
    else out += fmt::format("\\x{:02X}", b);
  }
  return out;
}

Field integer(std::string key, std::int64_t value, std::uint8_t hex_digits = 0) {
  return Field{std::move(key), value, hex_digits};
}

std::vector<Field> lights_fields(const Lights& l) {
  return {{"host_control", l.host_control},
          {"front_mode", name_of(l.front_mode)},
          integer("front_brightness_pct", l.front_brightness_pct),
          {"rear_mode", name_of(l.rear_mode)},
          integer("rear_brightness_pct", l.rear_brightness_pct),
          integer("count", l.count)};
}

std::vector<Field> velocity_fields(double linear_mps, double angular_radps) {
  return {{"linear_mps", linear_mps}, {"angular_radps", angular_radps}};
}

// Key suffix -> unit for people; keys without one of these are unitless.
constexpr std::array<std::pair<std::string_view, std::string_view>, 8> kUnits{{
    {"_mps", "m/s"},
    {"_radps", "rad/s"},
    {"_mm", "mm"},
    {"_rpm", "rpm"},
    {"_pct", "%"},
    {"_v", "V"},
    {"_a", "A"},
    {"_c", "degC"},
}};

std::string format_value(const Field& field) {
  return std::visit(Overloaded{
                        [](bool b) -> std::string { return b ? "yes" : "no"; },
                        [&](std::int64_t i) {
                          return field.hex_digits > 0 ? fmt::format("0x{:0{}X}", i, field.hex_digits)
                                                      : fmt::format("{}", i);
                        },
                        [](double d) { return fmt::format("{}", d); },
                        [](const std::string& s) { return s; },
                        [](const std::vector<std::string>& names) {
                          return names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, "|"));
                        },
                    },
                    field.value);
}

}  // namespace

std::vector<Field> fields_of(const Message& message) {
  return std::visit(
      Overloaded{
          [](const ControlModeCommand& m) { return std::vector<Field>{{"mode", name_of(m.mode)}}; },
          [](const MotionCommand& m) { return velocity_fields(m.linear_mps, m.angular_radps); },
          [](const LightCommand& m) { return lights_fields(m.lights); },
          [](const ErrorClear& m) { return std::vector<Field>{{"target", name_of(m.target)}}; },
          [](const VersionRequest&) { return std::vector<Field>{}; },
          [](const VersionReply& m) { return std::vector<Field>{{"text", escaped(m.text)}}; },
          [](const SystemState& m) {
            return std::vector<Field>{{"vehicle_state", name_of(m.vehicle_state)},
                                      {"control_mode", name_of(m.control_mode)},
                                      {"battery_v", m.battery_v},
                                      integer("error_code", m.error_code, 4),
                                      {"error_flags", system_error_names(m.error_code)},
                                      integer("count", m.count)};
          },
          [](const MotionState& m) { return velocity_fields(m.linear_mps, m.angular_radps); },
          [](const LightState& m) { return lights_fields(m.lights); },
          [](const RcState& m) {
            return std::vector<Field>{{"swa", std::string(to_string(m.swa))},
                                      {"swb", std::string(to_string(m.swb))},
                                      {"swc", std::string(to_string(m.swc))},
                                      {"swd", std::string(to_string(m.swd))},
                                      integer("right_horizontal", m.right_horizontal),
                                      integer("right_vertical", m.right_vertical),
                                      integer("left_vertical", m.left_vertical),
                                      integer("left_horizontal", m.left_horizontal),
                                      integer("vra", m.vra),
                                      integer("count", m.count)};
          },
          [](const ActuatorHighSpeed& m) {
            return std::vector<Field>{integer("motor", m.motor), integer("speed_rpm", m.speed_rpm),
                                      {"current_a", m.current_a}, integer("pulses", m.pulses)};
          },
          [](const ActuatorLowSpeed& m) {
            return std::vector<Field>{integer("motor", m.motor),
                                      {"driver_voltage_v", m.driver_voltage_v},
                                      integer("driver_temp_c", m.driver_temp_c),
                                      integer("motor_temp_c", m.motor_temp_c),
                                      integer("driver_state", m.driver_state, 2),
                                      {"driver_flags", driver_state_names(m.driver_state)}};
          },
          [](const Odometry& m) {
            return std::vector<Field>{integer("left_mm", m.left_mm), integer("right_mm", m.right_mm)};
          },
          [](const BmsState& m) {
            return std::vector<Field>{integer("soc_pct", m.soc_pct),
                                      integer("soh_pct", m.soh_pct),
                                      {"voltage_v", m.voltage_v},
                                      {"current_a", m.current_a},
                                      {"temperature_c", m.temperature_c}};
          },
          [](const BmsStatus& m) {
            return std::vector<Field>{integer("alarm1", m.alarm1, 2), integer("alarm2", m.alarm2, 2),
                                      integer("warning1", m.warning1, 2), integer("warning2", m.warning2, 2)};
          },
      },
      message);
}

std::vector<Field> fields_of(const BusError& error) {
  return {{"classes", bus_error_names(error.classes)}, {"data", format_hex(error.data)}};
}

std::vector<Field> raw_fields(const CanFrame& frame) { return {{"data", format_hex(payload(frame))}}; }

std::string format_fields(const std::vector<Field>& fields) {
  std::string line;
  for (const Field& field : fields) {
    std::string_view label = field.key, unit;
    for (const auto& [suffix, name] : kUnits) {
      if (label.size() > suffix.size() && label.ends_with(suffix)) {
        label.remove_suffix(suffix.size());
        unit = name;
        break;
      }
    }
    if (!line.empty()) line += ", ";
    for (char c : label) line += c == '_' ? ' ' : c;
    const std::string value = format_value(field);
    line += ' ';
    line += value.empty() ? "-" : value;
    if (!unit.empty()) {
      line += ' ';
      line += unit;
    }
  }
  return line;
}

}  // namespace evtr::scout
