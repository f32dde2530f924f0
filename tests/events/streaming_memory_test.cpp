// A 1 GiB recording decodes in bounded memory: the source never holds more than a chunk.

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <fstream>
#include <istream>
#include <memory>
#include <streambuf>
#include <string>
#include <vector>

#include "events_test_util.hpp"
#include "evtr/events/file_reader.hpp"

namespace evtr {
namespace {

using namespace test::evt3;

// An endless-looking EVT3 recording generated on the fly: a header, then `blocks` blocks of
// TIME_HIGH, TIME_LOW, EVT_ADDR_Y and a full 32-pixel vector triple (32 events per block).
class GeneratedEvt3 : public std::streambuf {
 public:
  static constexpr std::size_t kWordsPerBlock = 8;

  explicit GeneratedEvt3(std::uint64_t blocks) : blocks_(blocks) {
    header_ = "% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n";
    setg(header_.data(), header_.data(), header_.data() + header_.size());
  }

 protected:
  int_type underflow() override {
    if (next_block_ >= blocks_) return traits_type::eof();
    std::size_t n = 0;
    while (n + kWordsPerBlock * 2 <= buffer_.size() && next_block_ < blocks_) {
      const std::uint64_t b = next_block_++;
      const std::uint16_t words[kWordsPerBlock] = {
          time_high(static_cast<unsigned>(b & 0xFFF)), time_low(static_cast<unsigned>(b * 5)),
          addr_y(static_cast<unsigned>(b % 720)), vect_base_x(static_cast<unsigned>(b % 1000), b & 1),
          vect_12(0xFFF), vect_12(0xFFF), vect_8(0xFF), kPadding};
      for (auto w : words) {
        buffer_[n++] = static_cast<char>(w & 0xFF);
        buffer_[n++] = static_cast<char>(w >> 8);
      }
    }
    setg(buffer_.data(), buffer_.data(), buffer_.data() + n);
    return traits_type::to_int_type(buffer_[0]);
  }

 private:
  std::string header_;
  std::array<char, 1 << 16> buffer_{};
  std::uint64_t blocks_;
  std::uint64_t next_block_ = 0;
};

class GeneratedStream : public std::istream {
 public:
  explicit GeneratedStream(std::uint64_t blocks) : std::istream(nullptr), buf_(blocks) { rdbuf(&buf_); }

 private:
  GeneratedEvt3 buf_;
};

// Resident set size in KiB, from /proc (Linux).
long rss_kib() {
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    if (key == "VmRSS:") {
      long kib = 0;
      status >> kib;
      return kib;
    }
    status.ignore(1 << 12, '\n');
  }
  return -1;
}

TEST(Streaming, OneGibibyteDecodesInBoundedMemory) {
  constexpr std::uint64_t kBytes = std::uint64_t{1} << 30;
  constexpr std::uint64_t kBlocks = kBytes / (GeneratedEvt3::kWordsPerBlock * 2);
  auto src = open_event_stream(std::make_unique<GeneratedStream>(kBlocks), "generated.raw", FileKind::raw);
  ASSERT_TRUE(src) << src.error().message;
  std::vector<Event> buf(1 << 16);
  const long rss_start = rss_kib();
  long rss_peak = rss_start;
  std::uint64_t events = 0, reads = 0;
  TimeUs last_t = -1;
  bool monotonic = true;
  while (true) {
    auto r = (*src)->read(buf);
    ASSERT_TRUE(r) << r.error().message;
    if (*r == 0) break;
    events += *r;
    if (buf[0].t_us < last_t) monotonic = false;
    last_t = buf[*r - 1].t_us;
    if (++reads % 256 == 0) rss_peak = std::max(rss_peak, rss_kib());
  }
  rss_peak = std::max(rss_peak, rss_kib());
  EXPECT_EQ(events, kBlocks * 32);
  EXPECT_EQ((*src)->stats().bytes, kBytes);
  EXPECT_TRUE(monotonic);
  // The TIME_HIGH sequence counts up through many loops.
  EXPECT_EQ(last_t >> 24, static_cast<TimeUs>((kBlocks - 1) >> 12));
  if (rss_start > 0) {
    EXPECT_LT(rss_peak - rss_start, 32 * 1024) << "RSS grew by " << (rss_peak - rss_start) << " KiB";
  }
}

}  // namespace
}  // namespace evtr
