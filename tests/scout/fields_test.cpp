// Decoded frames as named fields (what `evtr can decode` prints) and as one line for people.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "evtr/hw/scout/fields.hpp"
#include "scout_test_util.hpp"

namespace evtr::test {
namespace {

using namespace evtr::scout;

std::map<std::string, FieldValue> by_key(const std::vector<Field>& fields) {
  std::map<std::string, FieldValue> m;
  for (const auto& f : fields) EXPECT_TRUE(m.emplace(f.key, f.value).second) << "duplicate key " << f.key;
  return m;
}

std::vector<Field> fields_of_frame(const CanFrame& f) {
  auto m = decode(f);
  EXPECT_TRUE(m) << (m ? "" : m.error().message);
  return m ? fields_of(*m) : std::vector<Field>{};
}

TEST(ScoutCanFields, SystemStateKeysAndValues) {
  auto m = by_key(fields_of_frame(frame(0x211, {0x00, 0x01, 0x01, 0x0A, 0x00, 0x05, 0x00, 0x2A})));
  EXPECT_EQ(std::get<std::string>(m.at("vehicle_state")), "normal");
  EXPECT_EQ(std::get<std::string>(m.at("control_mode")), "can");
  EXPECT_EQ(std::get<double>(m.at("battery_v")), 26.6);
  EXPECT_EQ(std::get<std::int64_t>(m.at("error_code")), 5);
  EXPECT_EQ(std::get<std::vector<std::string>>(m.at("error_flags")),
            (std::vector<std::string>{"battery_fault", "rc_signal_lost"}));
  EXPECT_EQ(std::get<std::int64_t>(m.at("count")), 42);
}

TEST(ScoutCanFields, HumanLineSpellsOutUnits) {
  EXPECT_EQ(format_fields(fields_of_frame(frame(0x221, {0x01, 0xF4, 0xFF, 0x38, 0, 0, 0, 0}))),
            "linear 0.5 m/s, angular -0.2 rad/s");
  EXPECT_EQ(format_fields(fields_of_frame(frame(0x311, {0x00, 0x00, 0x30, 0x39, 0xFF, 0xFF, 0xFF, 0x9C}))),
            "left 12345 mm, right -100 mm");
  EXPECT_EQ(format_fields(fields_of_frame(frame(0x211, {0x01, 0x03, 0x00, 0xF5, 0x01, 0x04, 0x00, 0x07}))),
            "vehicle state estop, control mode rc, battery 24.5 V, error code 0x0104, "
            "error flags rc_signal_lost|motor_driver, count 7");
  EXPECT_EQ(format_fields(fields_of_frame(frame(0x361, {0x55, 0x64, 0x01, 0x04, 0xFF, 0xEC, 0x01, 0x0E}))),
            "soc 85 %, soh 100 %, voltage 26 V, current -2 A, temperature 27 degC");
  EXPECT_EQ(format_fields(fields_of_frame(frame(0x252, {0xFC, 0x18, 0x00, 0x2D, 0x00, 0x01, 0x86, 0xA0}))),
            "motor 1, speed -1000 rpm, current 4.5 A, pulses 100000");
}

TEST(ScoutCanFields, EveryMessageHasUniqueKeys) {
  const std::vector<CanFrame> frames{
      frame(0x421, {1, 0, 0, 0, 0, 0, 0, 0}), frame(0x111, {0, 0, 0, 0, 0, 0, 0, 0}),
      frame(0x121, {1, 3, 30, 3, 40, 0, 0, 0}), frame(0x441, {0, 0, 0, 0, 0, 0, 0, 0}),
      frame(0x4A1, {1}), frame(0x4A1, {'v', '2'}), frame(0x211, {0, 0, 0, 0, 0, 0, 0, 0}),
      frame(0x221, {0, 0, 0, 0, 0, 0, 0, 0}), frame(0x231, {0, 0, 0, 0, 0, 0, 0, 0}),
      frame(0x241, {0, 0, 0, 0, 0, 0, 0, 0}), frame(0x251, {0, 0, 0, 0, 0, 0, 0, 0}),
      frame(0x261, {0, 0, 0, 0, 0, 0, 0, 0}), frame(0x311, {0, 0, 0, 0, 0, 0, 0, 0}),
      frame(0x361, {0, 0, 0, 0, 0, 0, 0, 0}), frame(0x362, {0, 0, 0, 0, 0, 0, 0, 0})};
  std::set<std::string> types;
  for (const auto& f : frames) {
    auto m = decode(f);
    ASSERT_TRUE(m) << format_id(f);
    types.insert(std::string(type_name(*m)));
    by_key(fields_of(*m));
  }
  EXPECT_EQ(types.size(), std::variant_size_v<Message>);
}

TEST(ScoutCanFields, UndefinedValuesShowTheirNumber) {
  auto m = by_key(fields_of_frame(frame(0x211, {0x07, 0x09, 0, 0, 0, 0, 0, 0})));
  EXPECT_EQ(std::get<std::string>(m.at("vehicle_state")), "unknown(7)");
  EXPECT_EQ(std::get<std::string>(m.at("control_mode")), "unknown(9)");
}

TEST(ScoutCanFields, VersionTextIsEscapedForTerminals) {
  auto m = by_key(fields_of_frame(frame(0x4A1, {'V', '1', 0x07, 0xE9, '\\', 0, 0, 0})));
  EXPECT_EQ(std::get<std::string>(m.at("text")), "V1\\x07\\xE9\\x5C");
}

TEST(ScoutCanFields, BusErrorsAndRawFrames) {
  BusError e{bus_error::bus_off | bus_error::no_ack, {0, 0x10, 0, 0, 0, 0, 0x80, 0}};
  auto m = by_key(fields_of(e));
  EXPECT_EQ(std::get<std::vector<std::string>>(m.at("classes")), (std::vector<std::string>{"no_ack", "bus_off"}));
  EXPECT_EQ(std::get<std::string>(m.at("data")), "0010000000008000");
  EXPECT_EQ(format_fields(raw_fields(frame(0x123, {0xDE, 0xAD}))), "data DEAD");
  EXPECT_EQ(format_fields(raw_fields(frame(0x123, {}))), "data -");
}

}  // namespace
}  // namespace evtr::test
