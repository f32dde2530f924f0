#pragma once
// Small helpers shared by the teach and repeat drivers: atomic text files, streamed CSV files
// and odometry interpolation between two control steps.

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include <fmt/format.h>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/control/robot_base.hpp"

namespace evtr::app::detail {

/// Writes `text` to path.partial, then renames it onto `path`.
Result<void> write_text_atomic(const std::filesystem::path& path, const std::string& text);

/// The odometry pose at t_us, interpolated between two readings (a before b); clamped to them.
Pose2 interpolate(const OdometrySample& a, const OdometrySample& b, TimeUs t_us) noexcept;

/// A CSV file written as rows come (run outputs, the live teach's pose logs): formatted into a buffer, written out in chunks to
/// NAME.partial, renamed onto NAME when complete.
class CsvStream {
 public:
  static Result<CsvStream> open(const std::filesystem::path& path, const char* header) {
    CsvStream s;
    s.path_ = path;
    s.partial_ = path.string() + ".partial";
    s.file_ = std::fopen(s.partial_.c_str(), "wb");
    if (s.file_ == nullptr) return fail(ErrorCode::io, fmt::format("{}: cannot create: {}", s.partial_.string(), std::strerror(errno)));
    s.buffer_.reserve(kChunk + 4096);
    s.buffer_.append(std::string_view(header));
    return s;
  }
  CsvStream() = default;
  CsvStream(CsvStream&& o) noexcept { *this = std::move(o); }
  CsvStream& operator=(CsvStream&& o) noexcept {
    std::swap(file_, o.file_);
    path_ = std::move(o.path_);
    partial_ = std::move(o.partial_);
    buffer_ = std::move(o.buffer_);
    error_ = std::move(o.error_);
    return *this;
  }
  ~CsvStream() {
    if (file_ != nullptr) std::fclose(file_);
  }

  fmt::memory_buffer& buffer() noexcept { return buffer_; }
  // After each row: writes the buffer out once it holds a chunk.
  void row_done() noexcept {
    if (buffer_.size() >= kChunk) flush();
  }
  // Writes what is left, closes and renames into place.
  Result<void> close() {
    flush();
    if (file_ != nullptr && std::fclose(file_) != 0 && !error_)
      error_ = Error{ErrorCode::io, partial_.string() + ": write failed"};
    file_ = nullptr;
    if (error_) return std::unexpected(*error_);
    std::error_code ec;
    std::filesystem::rename(partial_, path_, ec);
    if (ec) return fail(ErrorCode::io, path_.string() + ": cannot rename into place: " + ec.message());
    return {};
  }

 private:
  static constexpr std::size_t kChunk = 256 * 1024;
  void flush() noexcept {
    if (!error_ && file_ != nullptr && buffer_.size() > 0 && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
      error_ = Error{ErrorCode::io, fmt::format("{}: write failed: {}", partial_.string(), std::strerror(errno))};
    buffer_.clear();
  }
  std::FILE* file_ = nullptr;
  std::filesystem::path path_, partial_;
  fmt::memory_buffer buffer_;
  std::optional<Error> error_;
};


}  // namespace evtr::app::detail
