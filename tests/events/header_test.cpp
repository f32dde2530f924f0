// RAW header parsing: where it ends and what it says about the data.

#include <gtest/gtest.h>

#include <sstream>

#include "events_test_util.hpp"
#include "evtr/events/file_reader.hpp"

namespace evtr {
namespace {

Result<RawHeader> parse(const std::string& text, std::istringstream* keep = nullptr) {
  std::istringstream local(text);
  std::istringstream& in = keep != nullptr ? *keep : local;
  if (keep != nullptr) in.str(text);
  return parse_raw_header(in, "h.raw");
}

TEST(RawHeader, FormatGivesEncodingAndGeometry) {
  auto h = parse("% format EVT3;height=480;width=640\n% end\n");
  ASSERT_TRUE(h) << h.error().message;
  EXPECT_EQ(h->encoding, Encoding::evt3);
  EXPECT_EQ(h->geometry, (Geometry{640, 480}));

  h = parse("% format EVT21;height=720;width=1280;endianness=legacy\n");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->encoding, Encoding::evt21_legacy);
  EXPECT_EQ(h->geometry, kImx636Geometry);

  h = parse("% format EVT21;height=720;width=1280\n");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->encoding, Encoding::evt21);

  h = parse("% format EVT2;height=480;width=640\n");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->encoding, Encoding::evt2);
}

TEST(RawHeader, FormatWinsOverLegacyKeys) {
  auto h = parse("% evt 2.0\n% geometry 640x480\n% format EVT3;height=720;width=1280\n% system_ID 21\n");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->encoding, Encoding::evt3);
  EXPECT_EQ(h->geometry, kImx636Geometry);
}

TEST(RawHeader, GeometryAndEvtKeys) {
  auto h = parse("% geometry 320x240\n% evt 2.1\n");
  ASSERT_TRUE(h) << h.error().message;
  EXPECT_EQ(h->encoding, Encoding::evt21);
  EXPECT_EQ(h->geometry, (Geometry{320, 240}));

  // A format without size still takes its geometry from `geometry`.
  h = parse("% format EVT3\n% geometry 1280x720\n");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->geometry, kImx636Geometry);
}

TEST(RawHeader, SystemIdOnly) {
  for (const char* id : {"48", "49", "50"}) {
    auto h = parse(std::string("% system_ID ") + id + "\n");
    ASSERT_TRUE(h) << id;
    EXPECT_EQ(h->encoding, Encoding::evt3);
    EXPECT_EQ(h->geometry, kImx636Geometry);
  }
  auto h = parse("% system_ID 21\n");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->encoding, Encoding::evt2);
  EXPECT_EQ(h->geometry, (Geometry{640, 480}));
  // evt and system_ID together: encoding from evt, size from the camera.
  h = parse("% evt 3.0\n% system_ID 21\n");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->encoding, Encoding::evt3);
  EXPECT_EQ(h->geometry, (Geometry{640, 480}));
}

TEST(RawHeader, EndsAtPercentEnd) {
  // After `% end` even bytes that look like a header line are data.
  std::istringstream in;
  const std::string head = "% evt 3.0\n% geometry 1280x720\n% end\n";
  auto h = parse(head + "% serial 1\n", &in);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->data_offset, head.size());
  EXPECT_EQ(h->fields.size(), 2u);
  EXPECT_EQ(h->find("serial"), nullptr);
  EXPECT_EQ(in.get(), '%');
}

TEST(RawHeader, EndsAtTheFirstLineNotStartingWithPercentSpace) {
  std::istringstream in;
  const std::string head = "% evt 3.0\n% geometry 1280x720\n";
  auto h = parse(head + "%\x80\x12", &in);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->data_offset, head.size());
  EXPECT_EQ(in.get(), '%');  // the `%` without a space went back to the stream
  EXPECT_EQ(in.get(), 0x80);
}

TEST(RawHeader, ValuesMayContainSpacesAndCrLf) {
  auto h = parse("% Date 2020-09-25 07:48:29\r\n% integrator_name  Prophesee  \n% evt 3.0\r\n% system_ID 48\n");
  ASSERT_TRUE(h) << h.error().message;
  ASSERT_NE(h->find("Date"), nullptr);
  EXPECT_EQ(*h->find("Date"), "2020-09-25 07:48:29");
  EXPECT_EQ(*h->find("integrator_name"), "Prophesee");
  EXPECT_EQ(*h->find("evt"), "3.0");
  EXPECT_EQ(h->find("missing"), nullptr);
  ASSERT_EQ(h->fields.size(), 4u);
  EXPECT_EQ(h->fields[0].first, "Date");
}

TEST(RawHeader, HeaderOnlyFileWithoutNewline) {
  auto h = parse("% evt 3.0\n% geometry 640x480");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->geometry, (Geometry{640, 480}));
}

struct BadHeader {
  const char* text;
  ErrorCode code;
  const char* says;
};

class RawHeaderErrors : public ::testing::TestWithParam<BadHeader> {};

TEST_P(RawHeaderErrors, NameTheFileTheProblemAndTheOffset) {
  const auto& bad = GetParam();
  auto h = parse(bad.text);
  ASSERT_FALSE(h) << bad.text;
  EXPECT_EQ(h.error().code, bad.code) << h.error().message;
  EXPECT_NE(h.error().message.find("h.raw: "), std::string::npos) << h.error().message;
  EXPECT_NE(h.error().message.find(bad.says), std::string::npos) << h.error().message;
  EXPECT_NE(h.error().message.find(" at byte "), std::string::npos) << h.error().message;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, RawHeaderErrors,
    ::testing::Values(
        BadHeader{"% date x\n% evt 4.0\n", ErrorCode::unsupported, "`% evt 4.0` at byte 9"},
        BadHeader{"% format FOO\n", ErrorCode::unsupported, "unknown encoding in `% format FOO`"},
        BadHeader{"% format FOO;height=720;width=1280\n", ErrorCode::unsupported, "FOO"},
        BadHeader{"% format EVT21;endianness=big\n% geometry 1x1\n", ErrorCode::unsupported, "endianness"},
        BadHeader{"% format EVT3;height=0;width=1280\n", ErrorCode::format, "impossible geometry 1280x0"},
        BadHeader{"% format EVT3;height=720;width=4096\n", ErrorCode::format, "impossible geometry 4096x720"},
        BadHeader{"% format EVT3;height=720;width=2049\n", ErrorCode::format, "2049x720"},
        BadHeader{"% format EVT3;height=720;width=abc\n", ErrorCode::format, "bad width/height"},
        BadHeader{"% evt 3.0\n% geometry -5x720\n", ErrorCode::format, "impossible geometry -5x720"},
        BadHeader{"% evt 3.0\n% geometry 0x0\n", ErrorCode::format, "impossible geometry 0x0"},
        BadHeader{"% evt 3.0\n% geometry abcx720\n", ErrorCode::format, "bad `% geometry abcx720`"},
        BadHeader{"% evt 3.0\n% geometry 1280\n", ErrorCode::format, "bad `% geometry 1280`"},
        BadHeader{"% evt 3.0\n", ErrorCode::format, "no geometry"},
        BadHeader{"% geometry 1280x720\n", ErrorCode::unsupported, "no encoding"},
        BadHeader{"% system_ID 999\n", ErrorCode::unsupported, "unknown system_ID 999"},
        BadHeader{"% system_ID forty\n", ErrorCode::format, "bad `% system_ID forty`"},
        BadHeader{"\x80\x12\x34\x56", ErrorCode::format, "no RAW header"}));

TEST(RawHeader, OverlongHeaderIsAnError) {
  std::string text;
  while (text.size() < (std::size_t{1} << 20) + 10) text += "% key value value value value\n";
  auto h = parse(text);
  ASSERT_FALSE(h);
  EXPECT_NE(h.error().message.find("header longer than"), std::string::npos);
}

TEST(FileKind, FromExtension) {
  EXPECT_EQ(file_kind_from_path("a/b.raw"), FileKind::raw);
  EXPECT_EQ(file_kind_from_path("b.DAT"), FileKind::dat);
  EXPECT_EQ(file_kind_from_path("b.csv"), FileKind::csv);
  EXPECT_EQ(file_kind_from_path("b.txt"), FileKind::csv);
  EXPECT_EQ(file_kind_from_path("noext"), FileKind::raw);
}

TEST(Encoding, Names) {
  EXPECT_EQ(to_string(Encoding::evt2), "EVT2.0");
  EXPECT_EQ(to_string(Encoding::evt21), "EVT2.1");
  EXPECT_EQ(to_string(Encoding::evt21_legacy), "EVT2.1-legacy");
  EXPECT_EQ(to_string(Encoding::evt3), "EVT3.0");
  EXPECT_EQ(to_string(Encoding::dat), "DAT");
  EXPECT_EQ(to_string(Encoding::csv), "CSV");
}

}  // namespace
}  // namespace evtr
