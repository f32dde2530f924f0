// Writers: headers, lossless round trips (long gaps included), vectorisation, atomic mode, errors.

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

#include "events_test_util.hpp"
#include "evtr/events/file_reader.hpp"
#include "evtr/events/file_writer.hpp"

namespace evtr {
namespace {

namespace fs = std::filesystem;

Event ev(TimeUs t, int x, int y, int p) {
  return Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), static_cast<std::uint8_t>(p)};
}

std::string slurp(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

class WriterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes, reads back and returns what came back.
  test::Decoded round_trip(const std::string& file, const std::vector<Event>& events,
                           Geometry g = kImx636Geometry) {
    const auto path = dir_ / file;
    auto enc = encoding_from_extension(path);
    EXPECT_TRUE(enc);
    auto w = create_event_writer(path, *enc, g);
    EXPECT_TRUE(w) << w.error().message;
    if (!w) return {};
    auto ok = (*w)->write(events);
    EXPECT_TRUE(ok) << ok.error().message;
    EXPECT_TRUE((*w)->close());
    OpenOptions options;
    options.csv_geometry = g;
    options.chunk_bytes = 777;
    auto src = open_event_file(path, options);
    EXPECT_TRUE(src) << src.error().message;
    if (!src) return {};
    return test::drain(**src, 1000);
  }

  fs::path dir_;
};

TEST_F(WriterTest, Evt3HeaderIsComplete) {
  const auto path = dir_ / "h.raw";
  auto w = create_event_writer(path, Encoding::evt3, Geometry{640, 480});
  ASSERT_TRUE(w);
  ASSERT_TRUE((*w)->close());
  const std::string text = slurp(path);
  EXPECT_NE(text.find("% evt 3.0\n"), std::string::npos);
  EXPECT_NE(text.find("% format EVT3;height=480;width=640\n"), std::string::npos);
  EXPECT_NE(text.find("% geometry 640x480\n"), std::string::npos);
  EXPECT_EQ(text.substr(text.size() - 6), "% end\n");
  std::ifstream in(path, std::ios::binary);
  auto h = parse_raw_header(in, path.string());
  ASSERT_TRUE(h);
  EXPECT_EQ(h->encoding, Encoding::evt3);
  EXPECT_EQ(h->geometry, (Geometry{640, 480}));
}

TEST_F(WriterTest, DatHeaderIsOpenEbStyle) {
  const auto path = dir_ / "h.dat";
  auto w = create_event_writer(path, Encoding::dat, Geometry{640, 480});
  ASSERT_TRUE(w);
  ASSERT_TRUE((*w)->write(std::vector<Event>{ev(5, 1, 2, 1)}));
  ASSERT_TRUE((*w)->close());
  const std::string bytes = slurp(path);
  EXPECT_NE(bytes.find("% Version 2\n"), std::string::npos);
  EXPECT_NE(bytes.find("% Date "), std::string::npos);
  EXPECT_NE(bytes.find("% Width 640\n"), std::string::npos);
  EXPECT_NE(bytes.find("% Height 480\n"), std::string::npos);
  const auto end = bytes.find("% end\n");
  ASSERT_NE(end, std::string::npos);
  ASSERT_EQ(bytes.size(), end + 6 + 2 + 8);
  EXPECT_EQ(bytes[end + 6], 12);
  EXPECT_EQ(bytes[end + 7], 8);
  // t = 5, then x | y << 14 | p << 28
  EXPECT_EQ(bytes.substr(end + 8), std::string("\x05\x00\x00\x00\x01\x80\x00\x10", 8));
}

TEST_F(WriterTest, CsvIsOneLinePerEvent) {
  const auto path = dir_ / "e.csv";
  auto w = create_event_writer(path, Encoding::csv, kImx636Geometry);
  ASSERT_TRUE(w);
  ASSERT_TRUE((*w)->write(std::vector<Event>{ev(-3, 1, 2, 1), ev(40, 1279, 719, 0)}));
  ASSERT_TRUE((*w)->close());
  EXPECT_EQ(slurp(path), "t,x,y,p\n-3,1,2,1\n40,1279,719,0\n");

  WriterOptions no_header;
  no_header.csv_header = false;
  auto w2 = create_event_writer(dir_ / "n.csv", Encoding::csv, kImx636Geometry, no_header);
  ASSERT_TRUE(w2);
  ASSERT_TRUE((*w2)->write(std::vector<Event>{ev(1, 2, 3, 0)}));
  ASSERT_TRUE((*w2)->close());
  EXPECT_EQ(slurp(dir_ / "n.csv"), "1,2,3,0\n");
}

std::vector<Event> random_events(std::uint32_t seed, std::size_t n, Geometry g) {
  std::mt19937 engine(seed);
  auto rng = [&] { return static_cast<unsigned>(engine()); };
  std::vector<Event> events;
  TimeUs t = 1000;
  while (events.size() < n) {
    t += static_cast<TimeUs>(rng() % 3);
    const auto y = static_cast<std::uint16_t>(rng() % static_cast<unsigned>(g.height));
    const auto p = static_cast<std::uint8_t>(rng() & 1);
    unsigned x = rng() % static_cast<unsigned>(g.width);
    // Dense runs (vectorisable), sparse runs and reversed runs (not vectorisable).
    const unsigned kind = rng() % 3;
    const unsigned len = rng() % 40 + 1;
    for (unsigned k = 0; k < len && x < static_cast<unsigned>(g.width); ++k) {
      events.push_back(Event{t, static_cast<std::uint16_t>(x), y, p});
      if (kind == 0) x += 1 + rng() % 2;
      if (kind == 1) x += 1 + rng() % 40;
      if (kind == 2) {
        if (x == 0) break;
        x -= 1;
      }
    }
  }
  return events;
}

TEST_F(WriterTest, RoundTripsAreLossless) {
  for (Geometry g : {kImx636Geometry, Geometry{640, 480}, Geometry{2048, 2048}, Geometry{33, 5}}) {
    const auto events = random_events(static_cast<std::uint32_t>(g.width), 20000, g);
    for (const char* file : {"r.raw", "r.dat", "r.csv"}) {
      const auto back = round_trip(file, events, g);
      ASSERT_FALSE(back.error) << back.error->message;
      EXPECT_EQ(back.geometry, g);
      EXPECT_TRUE(back.events == events) << file << " " << g.width << "x" << g.height;
    }
  }
}

TEST_F(WriterTest, Evt3VectorisesRunsAndKeepsOrder) {
  std::vector<Event> events;
  for (int x = 100; x < 400; ++x) events.push_back(ev(5000, x, 7, 1));       // dense run
  for (int x = 300; x > 200; --x) events.push_back(ev(5000, x, 8, 0));       // reversed: ADDR_X
  for (int x = 1270; x < 1280; ++x) events.push_back(ev(5001, x, 9, 1));     // at the edge
  const auto back = round_trip("v.raw", events);
  ASSERT_FALSE(back.error);
  EXPECT_EQ(back.events, events);
  const std::string bytes = slurp(dir_ / "v.raw");
  const auto data = bytes.substr(bytes.find("% end\n") + 6);
  int vect_base = 0, vect12 = 0, vect8 = 0, addr_x = 0;
  for (std::size_t i = 0; i + 1 < data.size(); i += 2) {
    switch ((static_cast<unsigned char>(data[i + 1]) >> 4)) {
      case 0x2: ++addr_x; break;
      case 0x3: ++vect_base; break;
      case 0x4: ++vect12; break;
      case 0x5: ++vect8; break;
      default: break;
    }
  }
  EXPECT_GE(vect_base, 1);
  EXPECT_EQ(vect12, 2 * vect8);  // whole 12/12/8 triples, as OpenEB expects
  EXPECT_GE(vect8, 9);
  EXPECT_EQ(addr_x, 100 + 10);
  EXPECT_LT(data.size(), 2 * events.size());
}

TEST_F(WriterTest, LongTimeGapsSurviveEvt3) {
  const TimeUs wrap = TimeUs{1} << 24;  // 16.777216 s
  const std::vector<Event> events = {
      ev(3, 1, 1, 1),
      ev(wrap - 1, 2, 2, 0),
      ev(wrap, 3, 3, 1),
      ev(wrap + 20'000'000, 4, 4, 1),               // > 16.7 s gap
      ev(wrap + 20'000'000 + (TimeUs{1} << 32), 5, 5, 0),  // > 2^32 us gap
      ev(TimeUs{1} << 36, 6, 6, 1),
      ev((TimeUs{1} << 36) + 8'388'608, 7, 7, 1),  // exactly half a loop
      ev((TimeUs{1} << 36) + 3 * wrap + 17, 8, 8, 1),
  };
  const auto back = round_trip("gaps.raw", events);
  ASSERT_FALSE(back.error) << back.error->message;
  EXPECT_EQ(back.events, events);
  // A first event long after zero needs the loops from the start.
  const std::vector<Event> late = {ev(40'000'000, 1, 1, 1), ev(5'000'000'000, 2, 2, 0)};
  const auto late_back = round_trip("late.raw", late);
  ASSERT_FALSE(late_back.error);
  EXPECT_EQ(late_back.events, late);
}

// Random gaps around every boundary of the EVT3 time encoding.
TEST_F(WriterTest, RandomTimeGapsSurviveEvt3AndCsv) {
  const TimeUs gaps[] = {0, 1, 4095, 4096, 4097, 255 * 4096, 256 * 4096, 2048 * 4096,
                         (TimeUs{1} << 24) - 1, TimeUs{1} << 24, (TimeUs{1} << 24) + 1,
                         3 * (TimeUs{1} << 23), TimeUs{1} << 31, (TimeUs{1} << 32) + 12345};
  std::mt19937 rng(99);
  std::vector<Event> events;
  TimeUs t = static_cast<TimeUs>(rng() % 100'000'000);
  // About 5e8 us per gap on average: 1000 events stay inside the writer's 2^40 us.
  for (int i = 0; i < 1000; ++i) {
    t += gaps[rng() % std::size(gaps)];
    events.push_back(ev(t, static_cast<int>(rng() % 1280), static_cast<int>(rng() % 720),
                        static_cast<int>(rng() & 1)));
  }
  for (const char* file : {"g.raw", "g.csv"}) {
    const auto back = round_trip(file, events);
    ASSERT_FALSE(back.error) << back.error->message;
    EXPECT_TRUE(back.events == events) << file;
  }
}

// DAT keeps 32-bit time: lossless while the first t < 2^32 us and every gap < 2^31 us.
TEST_F(WriterTest, DatUnwrapsAcrossManyWraps) {
  std::vector<Event> events;
  for (TimeUs t = 0; t < (TimeUs{1} << 35); t += (TimeUs{1} << 31) - 1) events.push_back(ev(t, 1, 2, 1));
  const auto back = round_trip("w.dat", events);
  ASSERT_FALSE(back.error);
  EXPECT_EQ(back.events, events);
}

TEST_F(WriterTest, DatRejectsWhatItCannotStore) {
  auto w = create_event_writer(dir_ / "x.dat", Encoding::dat, kImx636Geometry);
  ASSERT_TRUE(w);
  auto r = (*w)->write(std::vector<Event>{ev(10, 1, 1, 1), ev(10 + (TimeUs{1} << 31), 1, 1, 1)});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("event 1 comes 2147483648 us after"), std::string::npos)
      << r.error().message;
  r = (*w)->write(std::vector<Event>{ev(TimeUs{1} << 32, 1, 1, 1)});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("event 0 has t 4294967296"), std::string::npos) << r.error().message;
  r = (*w)->write(std::vector<Event>{ev(-1, 1, 1, 1)});
  ASSERT_FALSE(r);
  // Rejected writes leave nothing behind: the writer is still usable.
  ASSERT_TRUE((*w)->write(std::vector<Event>{ev(7, 1, 1, 1)}));
  EXPECT_EQ((*w)->events_written(), 1u);
  ASSERT_TRUE((*w)->close());
}

TEST_F(WriterTest, ErrorsNameTheOffendingEvent) {
  auto w = create_event_writer(dir_ / "e.raw", Encoding::evt3, Geometry{640, 480});
  ASSERT_TRUE(w);
  ASSERT_TRUE((*w)->write(std::vector<Event>{ev(100, 1, 1, 1), ev(200, 1, 1, 1)}));
  auto r = (*w)->write(std::vector<Event>{ev(300, 1, 1, 1), ev(150, 1, 1, 1)});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);
  EXPECT_NE(r.error().message.find("e.raw: event 3 goes back in time (t 150 us after 300 us)"),
            std::string::npos)
      << r.error().message;
  r = (*w)->write(std::vector<Event>{ev(150, 1, 1, 1)});  // still behind 200
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("event 2 goes back in time"), std::string::npos);
  r = (*w)->write(std::vector<Event>{ev(300, 640, 1, 1)});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("event 2 at (640, 1) is outside the 640x480 geometry"), std::string::npos)
      << r.error().message;
  r = (*w)->write(std::vector<Event>{ev(300, 1, 1, 2)});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("polarity 2"), std::string::npos);
  ASSERT_TRUE((*w)->close());
  r = (*w)->write(std::vector<Event>{ev(400, 1, 1, 1)});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::state);

  auto neg = create_event_writer(dir_ / "n.raw", Encoding::evt3, kImx636Geometry);
  ASSERT_TRUE(neg);
  r = (*neg)->write(std::vector<Event>{ev(-1, 1, 1, 1)});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("event 0 has t -1 us"), std::string::npos);
}

TEST_F(WriterTest, CreateRejectsUnsupportedEncodingsAndGeometry) {
  for (Encoding e : {Encoding::evt2, Encoding::evt21, Encoding::evt21_legacy}) {
    auto w = create_event_writer(dir_ / "x.raw", e, kImx636Geometry);
    ASSERT_FALSE(w);
    EXPECT_EQ(w.error().code, ErrorCode::unsupported);
  }
  EXPECT_FALSE(create_event_writer(dir_ / "x.raw", Encoding::evt3, Geometry{4096, 720}));
  EXPECT_FALSE(create_event_writer(dir_ / "x.raw", Encoding::evt3, Geometry{0, 720}));
  EXPECT_FALSE(create_event_writer(dir_ / "x.dat", Encoding::dat, Geometry{640, -1}));
  auto bad_dir = create_event_writer(dir_ / "no" / "such" / "x.raw", Encoding::evt3, kImx636Geometry);
  ASSERT_FALSE(bad_dir);
  EXPECT_EQ(bad_dir.error().code, ErrorCode::io);
  EXPECT_FALSE(encoding_from_extension("x.bin"));
  EXPECT_EQ(*encoding_from_extension("x.RAW"), Encoding::evt3);
  EXPECT_EQ(*encoding_from_extension("x.dat"), Encoding::dat);
  EXPECT_EQ(*encoding_from_extension("x.txt"), Encoding::csv);
}

TEST_F(WriterTest, AtomicWritesAppearOnlyOnClose) {
  const auto path = dir_ / "a.raw";
  const auto partial = dir_ / "a.raw.partial";
  {
    auto w = create_event_writer(path, Encoding::evt3, kImx636Geometry);
    ASSERT_TRUE(w);
    ASSERT_TRUE((*w)->write(std::vector<Event>{ev(1, 1, 1, 1)}));
    EXPECT_FALSE(fs::exists(path));
    EXPECT_TRUE(fs::exists(partial));
    ASSERT_TRUE((*w)->close());
    EXPECT_TRUE(fs::exists(path));
    EXPECT_FALSE(fs::exists(partial));
  }
  {
    // Abandoned without close(): the old file stays, the partial one goes.
    auto w = create_event_writer(path, Encoding::evt3, kImx636Geometry);
    ASSERT_TRUE(w);
    ASSERT_TRUE((*w)->write(std::vector<Event>{ev(1, 1, 1, 1), ev(2, 2, 2, 0)}));
  }
  EXPECT_FALSE(fs::exists(partial));
  auto src = open_event_file(path);
  ASSERT_TRUE(src);
  EXPECT_EQ(test::drain(**src).events.size(), 1u);
}

TEST_F(WriterTest, NonAtomicKeepsWhatWasWritten) {
  const auto path = dir_ / "live.csv";
  WriterOptions options;
  options.atomic = false;
  {
    auto w = create_event_writer(path, Encoding::csv, kImx636Geometry, options);
    ASSERT_TRUE(w);
    ASSERT_TRUE((*w)->write(std::vector<Event>{ev(1, 1, 1, 1)}));
    EXPECT_TRUE(fs::exists(path));
    EXPECT_FALSE(fs::exists(dir_ / "live.csv.partial"));
  }
  EXPECT_EQ(slurp(path), "t,x,y,p\n1,1,1,1\n");
}

}  // namespace
}  // namespace evtr
