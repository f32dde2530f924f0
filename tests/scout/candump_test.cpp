// candump -l lines and logs: what parses, what is refused and how errors name the line.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>

#include "evtr/hw/scout/candump.hpp"
#include "scout_test_util.hpp"

namespace evtr::test {
namespace {

using namespace evtr::scout;

CanFrame frame_of(const Result<CandumpRecord>& r) {
  EXPECT_TRUE(r) << (r ? "" : r.error().message);
  if (!r) return {};
  const auto* f = std::get_if<CanFrame>(&r->event);
  EXPECT_NE(f, nullptr);
  return f ? *f : CanFrame{};
}

TEST(Candump, ParsesTheReferenceLine) {
  auto r = parse_candump_line("(1699999999.123456) can0 221#01F4FF3800000000");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->t_us, 1699999999123456);
  EXPECT_EQ(r->interface, "can0");
  EXPECT_EQ(frame_of(r), frame(0x221, {0x01, 0xF4, 0xFF, 0x38, 0, 0, 0, 0}));
}

TEST(Candump, AcceptsWhatCandumpWrites) {
  // Padded interface names, lower-case hex, short and empty payloads, -x's direction, CRLF.
  EXPECT_EQ(frame_of(parse_candump_line("(0000000001.000001)  vcan0 4a1#01")), frame(0x4A1, {0x01}));
  EXPECT_EQ(frame_of(parse_candump_line("(1.5) can0 123#")), frame(0x123, {}));
  EXPECT_EQ(frame_of(parse_candump_line("(1700000000.000000) can0 111#01F4 T")), frame(0x111, {0x01, 0xF4}));
  EXPECT_EQ(frame_of(parse_candump_line("(1700000000.000000) can0 111#01f4\tR\r")), frame(0x111, {0x01, 0xF4}));
  auto short_fraction = parse_candump_line("(1.5) can0 123#");
  ASSERT_TRUE(short_fraction);
  EXPECT_EQ(short_fraction->t_us, 1'500'000);
}

TEST(Candump, ExtendedAndErrorFrames) {
  CanFrame ext = frame_of(parse_candump_line("(1.000000) can0 18FF1234#AABB"));
  EXPECT_TRUE(ext.extended);
  EXPECT_EQ(ext.id, 0x18FF1234u);
  EXPECT_EQ(ext.dlc, 2);

  auto err = parse_candump_line("(1.000000) can0 20000060#0000000000000000");
  ASSERT_TRUE(err) << err.error().message;
  const auto* bus = std::get_if<BusError>(&err->event);
  ASSERT_NE(bus, nullptr);
  EXPECT_EQ(bus->classes, bus_error::no_ack | bus_error::bus_off);
}

TEST(Candump, MalformedLinesSayWhatIsWrong) {
  struct Case {
    const char* line;
    const char* says;
  };
  for (const Case& c : {Case{"1700000000.1 can0 221#00", "timestamp"},
                        Case{"(1700000000.1234567) can0 221#00", "timestamp"},
                        Case{"(17x.1) can0 221#00", "timestamp"},
                        Case{"(1700000000.123456) can0 22100", "ID#DATA"},
                        Case{"(1700000000.123456) can0 2211#00", "3 or 8 hex digits"},
                        Case{"(1700000000.123456) can0 2G1#00", "3 or 8 hex digits"},
                        Case{"(1700000000.123456) can0 821#00", "out of range"},
                        Case{"(1700000000.123456) can0 221#0", "0-8 bytes"},
                        Case{"(1700000000.123456) can0 221#0011223344556677889", "0-8 bytes"},
                        Case{"(1700000000.123456) can0 221#001122334455667788", "0-8 bytes"},
                        Case{"(1700000000.123456) can0 221#00ZZ", "0-8 bytes"},
                        Case{"(1700000000.123456) can0", "INTERFACE"},
                        Case{"(1700000000.123456) can0 221#00 X", "after the frame"}}) {
    auto r = parse_candump_line(c.line);
    ASSERT_FALSE(r) << c.line;
    EXPECT_EQ(r.error().code, ErrorCode::format) << c.line;
    EXPECT_NE(r.error().message.find(c.says), std::string::npos) << c.line << ": " << r.error().message;
  }
}

TEST(Candump, RemoteAndFdFramesAreUnsupported) {
  auto rtr = parse_candump_line("(1.000000) can0 221#R");
  ASSERT_FALSE(rtr);
  EXPECT_EQ(rtr.error().code, ErrorCode::unsupported);
  auto fd = parse_candump_line("(1.000000) can0 221##100");
  ASSERT_FALSE(fd);
  EXPECT_EQ(fd.error().code, ErrorCode::unsupported);
  EXPECT_NE(fd.error().message.find("CAN FD"), std::string::npos);
}

TEST(Candump, ReaderNumbersLinesAndGoesOnAfterErrors) {
  const auto log = std::filesystem::temp_directory_path() / ("evtr_candump_test_" + std::to_string(::getpid()) + ".log");
  const std::unique_ptr<const std::filesystem::path, void (*)(const std::filesystem::path*)> remove_log(
      &log, [](const std::filesystem::path* p) {
        std::error_code ec;
        std::filesystem::remove(*p, ec);
      });
  std::ofstream(log) << "(1.000000) can0 221#01F4FF3800000000\n"
                        "\n"
                        "garbage\n"
                        "(2.000000) can0 311#0000303900000000\n";
  auto reader = CandumpReader::open(log);
  ASSERT_TRUE(reader) << reader.error().message;
  auto first = reader->next();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->line_no, 1u);
  EXPECT_TRUE(first->record);
  auto bad = reader->next();
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->line_no, 3u);
  ASSERT_FALSE(bad->record);
  EXPECT_EQ(bad->record.error().message.rfind(log.string() + ":3: ", 0), 0u) << bad->record.error().message;
  auto last = reader->next();
  ASSERT_TRUE(last);
  EXPECT_EQ(last->line_no, 4u);
  ASSERT_TRUE(last->record);
  EXPECT_EQ(last->record->t_us, 2'000'000);
  EXPECT_FALSE(reader->next());
  EXPECT_FALSE(reader->next());
}

TEST(Candump, MissingLogIsNotFound) {
  auto reader = CandumpReader::open("/nonexistent/bus.log");
  ASSERT_FALSE(reader);
  EXPECT_EQ(reader.error().code, ErrorCode::not_found);
  EXPECT_NE(reader.error().message.find("/nonexistent/bus.log"), std::string::npos);
}

}  // namespace
}  // namespace evtr::test
