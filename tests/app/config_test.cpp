// The YAML config: defaults are the paper's Table III, unknown keys and bad values are errors
// that name the key, and the dump parses back to the same settings.
#include <gtest/gtest.h>

#include <numbers>

#include "evtr/app/config.hpp"

namespace evtr::app {
namespace {

TEST(Config, DefaultsAreThePapersTableIII) {
  const Config c;
  EXPECT_EQ(c.frames.binning, 4);
  EXPECT_EQ(c.frames.n_events, 100'000);
  EXPECT_EQ(c.frames.stride_events, 1'000);
  EXPECT_EQ(c.frames.window, WindowKind::count);
  EXPECT_EQ(c.match.compress, 8);
  EXPECT_EQ(c.match.method, CorrelationMethod::fast);
  EXPECT_NEAR(c.match_config().fov_rad, 70.0 * std::numbers::pi / 180.0, 1e-12);
}

TEST(Config, EmptyTextGivesDefaults) {
  auto c = parse_config("", "empty.yaml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->match.compress, 8);
}

TEST(Config, ReadsNestedValuesAndEnums) {
  auto c = parse_config("frames:\n  n_events: 50000\n  values: signed\nmatch:\n  compress: 4\n  method: reference\n  subpixel: true\n",
                        "c.yaml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->frames.n_events, 50000);
  EXPECT_EQ(c->frames.values, FrameValues::signed_pm1);
  EXPECT_EQ(c->match.compress, 4);
  EXPECT_EQ(c->match.method, CorrelationMethod::reference);
  EXPECT_TRUE(c->match_config().subpixel);
}

TEST(Config, UnknownKeyIsAnErrorNamingItsPath) {
  auto c = parse_config("match:\n  compres: 4\n", "typo.yaml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("typo.yaml"), std::string::npos) << c.error().message;
  EXPECT_NE(c.error().message.find("match.compres"), std::string::npos) << c.error().message;
}

TEST(Config, UnknownTopLevelSection) {
  auto c = parse_config("matcher:\n  compress: 4\n", "c.yaml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("'matcher'"), std::string::npos) << c.error().message;
}

TEST(Config, WrongTypeNamesKeyAndValue) {
  auto c = parse_config("frames:\n  n_events: lots\n", "c.yaml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("frames.n_events"), std::string::npos) << c.error().message;
  EXPECT_NE(c.error().message.find("lots"), std::string::npos) << c.error().message;
}

TEST(Config, BadEnumListsChoices) {
  auto c = parse_config("match:\n  method: quantum\n", "c.yaml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("fast, reference, concatenated, naive"), std::string::npos) << c.error().message;
}

TEST(Config, OutOfRangeValues) {
  for (const char* text : {"frames:\n  binning: 0\n", "frames:\n  stride_events: 200000\n", "match:\n  compress: 0\n",
                           "match:\n  fov_deg: -3\n", "log_level: loud\n", "events:\n  chunk_bytes: -1\n",
                           "localise:\n  anywhere_late_margin: 2\n", "localise:\n  anywhere_margin_m: -1\n"}) {
    auto c = parse_config(text, "c.yaml");
    EXPECT_FALSE(c) << text;
  }
}

TEST(Config, MalformedYamlReportsLine) {
  auto c = parse_config("frames:\n  binning: [4\n", "broken.yaml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("broken.yaml: line"), std::string::npos) << c.error().message;
}

TEST(Config, SectionMustBeAMap) {
  auto c = parse_config("frames: 4\n", "c.yaml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("frames"), std::string::npos);
}

TEST(Config, DumpParsesBackToTheSameSettings) {
  Config c;
  c.frames.n_events = 12345;
  c.frames.values = FrameValues::signed_pm1;
  c.match.method = CorrelationMethod::concatenated;
  c.match.fov_deg = 63.5;
  const std::string text = dump_config(c);
  auto back = parse_config(text, "dump.yaml");
  ASSERT_TRUE(back) << back.error().message << "\n" << text;
  EXPECT_EQ(back->frames.n_events, 12345);
  EXPECT_EQ(back->frames.values, FrameValues::signed_pm1);
  EXPECT_EQ(back->match.method, CorrelationMethod::concatenated);
  EXPECT_DOUBLE_EQ(back->match.fov_deg, 63.5);
  EXPECT_NE(text.find("# C_k"), std::string::npos) << "every field carries its comment";
}

}  // namespace
}  // namespace evtr::app
