// Writers for EVT 3.0 RAW, DAT and CSV. Each validates a whole span before encoding any of it,
// so a rejected write() leaves the file exactly as it was.

#include "evtr/events/file_writer.hpp"

#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>
#include <string>
#include <system_error>

namespace evtr {

namespace {

namespace fs = std::filesystem;

// Encoded bytes are collected and written in blocks of about this size.
constexpr std::size_t kFlushBytes = std::size_t{1} << 20;

// Time limits of an encoding.
struct TimeLimits {
  TimeUs min_t = std::numeric_limits<TimeUs>::min();        // smallest storable t
  TimeUs max_t = std::numeric_limits<TimeUs>::max();        // largest storable t
  TimeUs max_first_t = std::numeric_limits<TimeUs>::max();  // largest t of the first event
  TimeUs max_gap = std::numeric_limits<TimeUs>::max();      // largest step between neighbours
  const char* why = "";                                     // for messages
};

class FileWriter : public EventWriter {
 public:
  FileWriter(fs::path path, fs::path write_path, bool atomic, Geometry geometry,
             TimeLimits limits, std::ofstream file)
      : geometry_(geometry),
        path_(std::move(path)),
        write_path_(std::move(write_path)),
        name_(path_.string()),
        atomic_(atomic),
        limits_(limits),
        file_(std::move(file)) {}

  ~FileWriter() override {
    if (closed_) return;
    try {
      if (atomic_) {
        // Abandoned without close(): never leave a half file behind.
        file_.close();
        std::error_code ec;
        fs::remove(write_path_, ec);
      } else {
        // Live recordings keep whatever was written.
        flush();
        file_.close();
      }
    } catch (...) {
      // A destructor has nobody to report to.
    }
  }

  Result<void> write(std::span<const Event> events) final {
    if (closed_) return fail(ErrorCode::state, name_ + ": write after close()");
    if (failed_) return fail(ErrorCode::state, name_ + ": write after an earlier I/O error");
    if (auto ok = validate(events); !ok) return ok;
    try {
      encode(events);
    } catch (const std::exception& e) {
      failed_ = true;
      return fail(ErrorCode::io, name_ + ": cannot encode: " + e.what());
    }
    if (!events.empty()) {
      has_last_ = true;
      last_t_ = events.back().t_us;
    }
    written_ += events.size();
    if (out_.size() >= kFlushBytes) return flush();
    return {};
  }

  Result<void> close() final {
    if (closed_) return {};
    closed_ = true;
    auto flushed = flush();
    file_.close();
    if (flushed && file_.fail())
      flushed = fail(ErrorCode::io, name_ + ": close failed: " + std::strerror(errno));
    if (!flushed) {
      if (atomic_) {
        std::error_code ec;
        fs::remove(write_path_, ec);
      }
      return flushed;
    }
    if (atomic_) {
      std::error_code ec;
      fs::rename(write_path_, path_, ec);
      if (ec) {
        fs::remove(write_path_, ec);
        return fail(ErrorCode::io, name_ + ": cannot rename " + write_path_.string() +
                                       " into place: " + ec.message());
      }
    }
    return {};
  }

  std::uint64_t events_written() const noexcept final { return written_; }

 protected:
  // Appends the encoding of already validated events to out_.
  virtual void encode(std::span<const Event> events) = 0;

  std::string out_;  // encoded bytes not yet written to file_
  Geometry geometry_;

 private:
  Result<void> validate(std::span<const Event> events) const {
    bool has_prev = has_last_;
    TimeUs prev = last_t_;
    for (std::size_t i = 0; i < events.size(); ++i) {
      const Event& e = events[i];
      const std::string index = "event " + std::to_string(written_ + i);
      if (e.x >= geometry_.width || e.y >= geometry_.height)
        return fail(ErrorCode::invalid_argument,
                    name_ + ": " + index + " at (" + std::to_string(e.x) + ", " +
                        std::to_string(e.y) + ") is outside the " + std::to_string(geometry_.width) +
                        "x" + std::to_string(geometry_.height) + " geometry");
      if (e.polarity > 1)
        return fail(ErrorCode::invalid_argument, name_ + ": " + index + " has polarity " +
                                                     std::to_string(e.polarity) + " (must be 0 or 1)");
      if (has_prev && e.t_us < prev)
        return fail(ErrorCode::invalid_argument,
                    name_ + ": " + index + " goes back in time (t " + std::to_string(e.t_us) +
                        " us after " + std::to_string(prev) + " us)");
      if (e.t_us < limits_.min_t || e.t_us > limits_.max_t || (!has_prev && e.t_us > limits_.max_first_t))
        return fail(ErrorCode::invalid_argument, name_ + ": " + index + " has t " +
                                                     std::to_string(e.t_us) + " us, " + limits_.why);
      if (has_prev && e.t_us - prev > limits_.max_gap)
        return fail(ErrorCode::invalid_argument,
                    name_ + ": " + index + " comes " + std::to_string(e.t_us - prev) +
                        " us after the previous event, " + limits_.why);
      has_prev = true;
      prev = e.t_us;
    }
    return {};
  }

  Result<void> flush() {
    if (out_.empty()) return {};
    file_.write(out_.data(), static_cast<std::streamsize>(out_.size()));
    out_.clear();
    if (!file_) {
      failed_ = true;
      return fail(ErrorCode::io, name_ + ": write failed: " + std::strerror(errno));
    }
    return {};
  }

  fs::path path_;
  fs::path write_path_;
  std::string name_;
  bool atomic_;
  TimeLimits limits_;
  std::ofstream file_;
  std::uint64_t written_ = 0;
  bool has_last_ = false;
  TimeUs last_t_ = 0;
  bool closed_ = false;
  bool failed_ = false;
};

// ---- EVT 3.0 ----------------------------------------------------------------------------------

// Between two TIME_HIGH words at most this many 4096 us steps. OpenEB's loop rule needs a drop of
// at least 2048 to see a wrap; its validator also accepts a drop only within 255 of the full
// range without warning, so steps of <= 255 satisfy both.
constexpr std::uint64_t kMaxTimeHighStep = 255;

// Beyond 2^40 us (12.7 days) the TIME_HIGH steps needed to reach t stop being a few MB.
constexpr TimeUs kEvt3MaxT = TimeUs{1} << 40;

class Evt3Writer final : public FileWriter {
 public:
  using FileWriter::FileWriter;

  void start() {
    const std::string w = std::to_string(geometry_.width);
    const std::string h = std::to_string(geometry_.height);
    out_ += "% evt 3.0\n% format EVT3;height=" + h + ";width=" + w + "\n% geometry " + w + "x" +
            h + "\n% end\n";
  }

 private:
  void word(std::uint32_t type, std::uint32_t payload) {
    const auto v = static_cast<std::uint16_t>((type << 12) | (payload & 0xFFF));
    out_.push_back(static_cast<char>(v & 0xFF));
    out_.push_back(static_cast<char>(v >> 8));
  }

  void encode(std::span<const Event> ev) override {
    std::size_t i = 0;
    while (i < ev.size()) {
      // A run shares t, y and polarity with strictly increasing x: the decoder's vector order.
      std::size_t j = i + 1;
      while (j < ev.size() && ev[j].t_us == ev[i].t_us && ev[j].y == ev[i].y &&
             ev[j].polarity == ev[i].polarity && ev[j].x > ev[j - 1].x)
        ++j;
      emit_time(static_cast<std::uint64_t>(ev[i].t_us));
      if (static_cast<int>(ev[i].y) != y_) {
        word(0x0, ev[i].y);
        y_ = ev[i].y;
      }
      emit_run(ev.subspan(i, j - i));
      i = j;
    }
  }

  void emit_time(std::uint64_t t) {
    const std::uint64_t th = t >> 12;
    const std::uint32_t tl = static_cast<std::uint32_t>(t & 0xFFF);
    if (!started_) {
      started_ = true;
      // The decoder starts with no wraps: reach a later first TIME_HIGH through steps from 0.
      th_ = th < 4096 ? th : 0;
      word(0x8, static_cast<std::uint32_t>(th_ & 0xFFF));
      tl_ = 0;
    }
    if (th != th_) {
      while (th - th_ > kMaxTimeHighStep) {
        th_ += kMaxTimeHighStep;
        word(0x8, static_cast<std::uint32_t>(th_ & 0xFFF));
      }
      th_ = th;
      word(0x8, static_cast<std::uint32_t>(th_ & 0xFFF));
      // A new TIME_HIGH value resets TIME_LOW in the decoder; always restate it anyway so that
      // decoders that do not reset agree.
      word(0x6, tl);
      tl_ = tl;
    } else if (tl != tl_ || !tl_sent_) {
      word(0x6, tl);
      tl_ = tl;
    }
    tl_sent_ = true;
  }

  // OpenEB decodes VECT_12 as the first of a VECT_12, VECT_12, VECT_8 triple covering 32 pixels
  // and rejects triples that reach past the width, so vectors are always whole triples inside.
  void emit_run(std::span<const Event> run) {
    const auto width = static_cast<std::uint32_t>(geometry_.width);
    const std::uint32_t pol = run[0].polarity;
    std::size_t k = 0;
    auto count_in = [&](std::size_t from, std::uint32_t base) {
      std::size_t c = 0;
      while (from + c < run.size() && run[from + c].x < base + 32) ++c;
      return c;
    };
    while (k < run.size()) {
      std::uint32_t base = run[k].x;
      // Four words for a triple beat ADDR_X words from four events on.
      if (base + 32 > width || count_in(k, base) < 4) {
        word(0x2, (pol << 11) | run[k].x);
        ++k;
        continue;
      }
      word(0x3, (pol << 11) | base);
      do {
        std::uint32_t mask = 0;
        while (k < run.size() && run[k].x < base + 32) mask |= 1u << (run[k++].x - base);
        word(0x4, mask & 0xFFF);
        word(0x4, (mask >> 12) & 0xFFF);
        word(0x5, (mask >> 24) & 0xFF);
        base += 32;
        // Continuing costs three words: worth it from three events in the next 32 pixels.
      } while (k < run.size() && base + 32 <= width && count_in(k, base) >= 3);
    }
  }

  bool started_ = false;
  std::uint64_t th_ = 0;   // TIME_HIGH as the decoder sees it, wraps included (t >> 12)
  std::uint32_t tl_ = 0;   // TIME_LOW last written
  bool tl_sent_ = false;
  int y_ = -1;             // EVT_ADDR_Y last written
};

// ---- DAT --------------------------------------------------------------------------------------

class DatWriter final : public FileWriter {
 public:
  using FileWriter::FileWriter;

  void start() {
    char date[32] = "";
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    if (gmtime_r(&now, &tm) != nullptr) std::strftime(date, sizeof date, "%Y-%m-%d %H:%M:%S", &tm);
    out_ += "% Data file containing CD events.\n% Version 2\n% Date " + std::string(date) +
            "\n% Height " + std::to_string(geometry_.height) + "\n% Width " +
            std::to_string(geometry_.width) + "\n% end\n";
    out_.push_back(12);  // EventCD
    out_.push_back(8);   // bytes per record
  }

 private:
  void put32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
  }

  void encode(std::span<const Event> ev) override {
    for (const Event& e : ev) {
      // Stored modulo 2^32; the reader unwraps (validation keeps the gaps unambiguous).
      put32(static_cast<std::uint32_t>(static_cast<std::uint64_t>(e.t_us) & 0xFFFFFFFFu));
      put32(std::uint32_t{e.x} | (std::uint32_t{e.y} << 14) | (std::uint32_t{e.polarity} << 28));
    }
  }
};

// ---- CSV --------------------------------------------------------------------------------------

class CsvWriter final : public FileWriter {
 public:
  using FileWriter::FileWriter;

  void start(bool header) {
    if (header) out_ += "t,x,y,p\n";
  }

 private:
  void encode(std::span<const Event> ev) override {
    char num[24];
    auto put = [&](auto v) {
      const auto r = std::to_chars(num, num + sizeof num, v);
      out_.append(num, r.ptr);
    };
    for (const Event& e : ev) {
      put(e.t_us);
      out_.push_back(',');
      put(e.x);
      out_.push_back(',');
      put(e.y);
      out_.push_back(',');
      out_.push_back(e.polarity != 0 ? '1' : '0');
      out_.push_back('\n');
    }
  }
};

}  // namespace

Result<std::unique_ptr<EventWriter>> create_event_writer(const std::filesystem::path& path,
                                                         Encoding encoding, Geometry geometry,
                                                         const WriterOptions& options) {
  const std::string name = path.string();
  int max_dimension = 0;
  TimeLimits limits;
  switch (encoding) {
    case Encoding::evt3:
      max_dimension = 2048;
      limits.min_t = 0;
      limits.max_t = kEvt3MaxT;
      limits.why = "outside what the EVT3 writer stores (0 .. 2^40 us)";
      break;
    case Encoding::dat:
      max_dimension = 1 << 14;
      limits.min_t = 0;
      limits.max_first_t = (TimeUs{1} << 32) - 1;
      limits.max_gap = (TimeUs{1} << 31) - 1;
      limits.why =
          "but DAT's 32-bit time needs t >= 0, a first t below 2^32 us and gaps below 2^31 us";
      break;
    case Encoding::csv:
      max_dimension = 1 << 16;
      break;
    case Encoding::evt2:
    case Encoding::evt21:
    case Encoding::evt21_legacy:
      return fail(ErrorCode::unsupported, name + ": cannot write " + std::string(to_string(encoding)) +
                                              " (writers: EVT3.0, DAT, CSV)");
  }
  if (geometry.width <= 0 || geometry.height <= 0 || geometry.width > max_dimension ||
      geometry.height > max_dimension)
    return fail(ErrorCode::invalid_argument,
                name + ": impossible geometry " + std::to_string(geometry.width) + "x" +
                    std::to_string(geometry.height) + " for " + std::string(to_string(encoding)) +
                    " (1 .. " + std::to_string(max_dimension) + ")");
  try {
    fs::path write_path = path;
    if (options.atomic) write_path += ".partial";
    std::ofstream file(write_path, std::ios::binary | std::ios::trunc);
    if (!file.is_open())
      return fail(ErrorCode::io, write_path.string() + ": cannot open for writing: " + std::strerror(errno));
    switch (encoding) {
      case Encoding::evt3: {
        auto w = std::make_unique<Evt3Writer>(path, write_path, options.atomic, geometry, limits,
                                              std::move(file));
        w->start();
        return w;
      }
      case Encoding::dat: {
        auto w = std::make_unique<DatWriter>(path, write_path, options.atomic, geometry, limits,
                                             std::move(file));
        w->start();
        return w;
      }
      default: {
        auto w = std::make_unique<CsvWriter>(path, write_path, options.atomic, geometry, limits,
                                             std::move(file));
        w->start(options.csv_header);
        return w;
      }
    }
  } catch (const std::exception& e) {
    return fail(ErrorCode::io, name + ": cannot create writer: " + e.what());
  }
}

}  // namespace evtr
