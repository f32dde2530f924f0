// The real recordings in ../shared/data against the known-good figures of its README.

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <spanstream>

#include "events_test_util.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/events/file_writer.hpp"
#include "test_data.hpp"

namespace evtr {
namespace {

using test::drain;

struct Figures {
  std::uint64_t events = 0;
  TimeUs first_t = 0;
  TimeUs last_t = 0;
  std::uint64_t sum_x = 0;
  std::uint64_t sum_y = 0;
  std::uint64_t on = 0;
  bool monotonic = true;
};

Figures figures(const std::vector<Event>& events) {
  Figures f;
  f.events = events.size();
  if (!events.empty()) {
    f.first_t = events.front().t_us;
    f.last_t = events.back().t_us;
  }
  for (std::size_t i = 0; i < events.size(); ++i) {
    f.sum_x += events[i].x;
    f.sum_y += events[i].y;
    f.on += events[i].polarity;
    if (i > 0 && events[i].t_us < events[i - 1].t_us) f.monotonic = false;
  }
  return f;
}

test::Decoded decode_file(const std::filesystem::path& path, std::size_t chunk_bytes = 1 << 20,
                          std::size_t out_size = 65536) {
  OpenOptions options;
  options.chunk_bytes = chunk_bytes;
  auto src = open_event_file(path, options);
  if (!src) {
    ADD_FAILURE() << src.error().message;
    return {};
  }
  return drain(**src, out_size);
}

std::string file_bytes(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

TEST(RealData, Evt3SampleMatchesKnownFigures) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto d = decode_file(test::shared_file("evt3_sample.raw"));
  ASSERT_FALSE(d.error) << d.error->message;
  EXPECT_EQ(d.encoding, Encoding::evt3);
  EXPECT_EQ(d.geometry, (Geometry{1280, 720}));
  const Figures f = figures(d.events);
  EXPECT_EQ(f.events, 219'596u);
  EXPECT_EQ(f.first_t, 11'718'656);
  EXPECT_EQ(f.last_t, 11'727'457);
  EXPECT_EQ(f.sum_x, 159'113'225u);
  EXPECT_EQ(f.sum_y, 85'638'051u);
  EXPECT_EQ(f.on, 115'532u);
  EXPECT_TRUE(f.monotonic);
  EXPECT_EQ(d.stats.events, 219'596u);
  EXPECT_EQ(d.stats.out_of_geometry, 0u);
  std::ifstream in(test::shared_file("evt3_sample.raw"), std::ios::binary);
  const auto header = parse_raw_header(in, "evt3_sample.raw");
  ASSERT_TRUE(header);
  EXPECT_EQ(d.stats.bytes, 618'052u - header->data_offset);
}

TEST(RealData, Evt2SampleMatchesKnownFigures) {
  EVTR_REQUIRE_SHARED("evt2_sample.raw");
  const auto d = decode_file(test::shared_file("evt2_sample.raw"));
  ASSERT_FALSE(d.error) << d.error->message;
  EXPECT_EQ(d.encoding, Encoding::evt2);
  EXPECT_EQ(d.geometry, (Geometry{640, 480}));
  const Figures f = figures(d.events);
  EXPECT_EQ(f.events, 539'481u);
  EXPECT_EQ(f.first_t, 1'317'888);
  EXPECT_EQ(f.last_t, 1'367'888);
  EXPECT_EQ(f.sum_x, 171'811'022u);
  EXPECT_EQ(f.sum_y, 110'162'026u);
  EXPECT_EQ(f.on, 367'855u);
  EXPECT_TRUE(f.monotonic);
  EXPECT_EQ(d.stats.out_of_geometry, 0u);
}

TEST(RealData, HeadersInferEncodingAndGeometryFromSystemId) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  EVTR_REQUIRE_SHARED("evt2_sample.raw");
  {
    std::ifstream f(test::shared_file("evt3_sample.raw"), std::ios::binary);
    auto h = parse_raw_header(f, "evt3_sample.raw");
    ASSERT_TRUE(h) << h.error().message;
    EXPECT_EQ(h->find("format"), nullptr);
    EXPECT_EQ(h->find("geometry"), nullptr);
    ASSERT_NE(h->find("system_ID"), nullptr);
    EXPECT_EQ(*h->find("system_ID"), "48");
    ASSERT_NE(h->find("Date"), nullptr);
    EXPECT_EQ(*h->find("Date"), "2020-09-25 07:48:29");
    EXPECT_EQ(h->encoding, Encoding::evt3);
    EXPECT_EQ(h->geometry, (Geometry{1280, 720}));
    EXPECT_EQ(static_cast<std::uint64_t>(f.tellg()), h->data_offset);
  }
  {
    std::ifstream f(test::shared_file("evt2_sample.raw"), std::ios::binary);
    auto h = parse_raw_header(f, "evt2_sample.raw");
    ASSERT_TRUE(h) << h.error().message;
    EXPECT_EQ(*h->find("system_ID"), "21");
    EXPECT_EQ(*h->find("evt"), "2.0");
    EXPECT_EQ(h->encoding, Encoding::evt2);
    EXPECT_EQ(h->geometry, (Geometry{640, 480}));
  }
}

// Bytes per chunk must not change a single event: partial words and vector state straddle chunks.
TEST(RealData, TinyChunksGiveIdenticalEvents) {
  for (const char* file : {"evt3_sample.raw", "evt2_sample.raw"}) {
    EVTR_REQUIRE_SHARED(file);
    const auto reference = decode_file(test::shared_file(file));
    ASSERT_FALSE(reference.error);
    for (std::size_t chunk : {1u, 2u, 3u, 7u, 64u}) {
      const auto d = decode_file(test::shared_file(file), chunk, 1000);
      ASSERT_FALSE(d.error) << d.error->message;
      EXPECT_EQ(d.events == reference.events, true) << file << " chunk " << chunk;
      EXPECT_EQ(d.stats.bytes, reference.stats.bytes);
      EXPECT_EQ(d.stats.skipped_words, reference.stats.skipped_words);
    }
  }
}

// Spans smaller than one vector word go through the source's staging.
TEST(RealData, SmallOutputSpansGiveIdenticalEvents) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const auto reference = decode_file(test::shared_file("evt3_sample.raw"));
  for (std::size_t out : {1u, 5u, 11u, 12u, 13u, 100u}) {
    const auto d = decode_file(test::shared_file("evt3_sample.raw"), 4093, out);
    ASSERT_FALSE(d.error);
    EXPECT_TRUE(d.events == reference.events) << "out span " << out;
  }
}

TEST(RealData, DecodesFromMemoryStream) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  const std::string bytes = file_bytes(test::shared_file("evt3_sample.raw"));
  auto src = open_event_stream(std::make_unique<std::ispanstream>(std::span<const char>(bytes)),
                               "evt3_sample.raw", FileKind::raw);
  ASSERT_TRUE(src) << src.error().message;
  const auto d = drain(**src, 65536);
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.events.size(), 219'596u);
  EXPECT_EQ(d.stats.bytes + 166, bytes.size());  // the header is 166 bytes
}

// Reader -> writer -> reader must give back the same events for all three writers.
TEST(RealData, RoundTripsThroughEveryWriter) {
  for (const char* file : {"evt3_sample.raw", "evt2_sample.raw"}) {
    EVTR_REQUIRE_SHARED(file);
    const auto original = decode_file(test::shared_file(file));
    ASSERT_FALSE(original.error);
    const auto dir = test::temp_dir("real_round_trip");
    for (const char* out_name : {"copy.raw", "copy.dat", "copy.csv"}) {
      const auto out = dir / out_name;
      auto enc = encoding_from_extension(out);
      ASSERT_TRUE(enc);
      auto writer = create_event_writer(out, *enc, original.geometry);
      ASSERT_TRUE(writer) << writer.error().message;
      // Several writes, so runs split across calls too.
      const std::span<const Event> all(original.events);
      for (std::size_t i = 0; i < all.size(); i += 77'777) {
        auto ok = (*writer)->write(all.subspan(i, std::min<std::size_t>(77'777, all.size() - i)));
        ASSERT_TRUE(ok) << ok.error().message;
      }
      ASSERT_TRUE((*writer)->close());
      EXPECT_EQ((*writer)->events_written(), original.events.size());
      OpenOptions options;
      options.csv_geometry = original.geometry;
      auto src = open_event_file(out, options);
      ASSERT_TRUE(src) << src.error().message;
      const auto back = drain(**src);
      ASSERT_FALSE(back.error) << back.error->message;
      EXPECT_EQ(back.geometry, original.geometry) << out_name;
      EXPECT_TRUE(back.events == original.events) << file << " -> " << out_name;
      if (std::string(out_name) == "copy.raw") {
        // Vectorised EVT3 is no larger than the camera's own encoding (EVT3) or EVT2's 4 B/event.
        EXPECT_LE(std::filesystem::file_size(out), std::filesystem::file_size(test::shared_file(file)))
            << file;
      }
    }
    std::filesystem::remove_all(dir);
  }
}

}  // namespace
}  // namespace evtr
