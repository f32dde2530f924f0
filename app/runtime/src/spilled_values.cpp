#include "evtr/app/spilled_values.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "evtr/metrics/summary.hpp"

namespace evtr::app {

namespace {

// Order-preserving keys: key(a) < key(b) exactly when a < b (both zeros are one key).
std::uint64_t key_of(double v) noexcept {
  const std::uint64_t bits = std::bit_cast<std::uint64_t>(v == 0.0 ? 0.0 : v);
  return (bits >> 63) != 0 ? ~bits : bits | (std::uint64_t{1} << 63);
}

double value_of(std::uint64_t key) noexcept {
  return std::bit_cast<double>((key >> 63) != 0 ? key & ~(std::uint64_t{1} << 63) : ~key);
}

}  // namespace

SpilledValues::SpilledValues(std::filesystem::path dir, std::string what, std::size_t buffer)
    : dir_(std::move(dir)), what_(std::move(what)), capacity_(std::max<std::size_t>(1, buffer)) {
  buffer_.reserve(capacity_);
}

void SpilledValues::add(double value) noexcept {
  if (error_) return;
  if (buffer_.size() == capacity_) {
    if (!file_) {
      // Unlinked at once: nothing is left behind, however the process ends.
      const std::filesystem::path path = dir_ / fmt::format(".{}.scratch", what_);
      file_.reset(std::fopen(path.c_str(), "w+b"));
      if (!file_) {
        error_ = Error{ErrorCode::io, fmt::format("{}: cannot create the scratch file of the {}: {}", path.string(), what_,
                                                  std::strerror(errno))};
        return;
      }
      std::remove(path.c_str());
    }
    if (std::fwrite(buffer_.data(), sizeof(double), buffer_.size(), file_.get()) != buffer_.size()) {
      error_ = Error{ErrorCode::io, fmt::format("{}: writing the scratch file of the {} failed", dir_.string(), what_)};
      return;
    }
    spilled_ += buffer_.size();
    buffer_.clear();
  }
  buffer_.push_back(value);
}

Result<void> SpilledValues::scan(const std::function<void(double)>& f) {
  if (error_) return std::unexpected(*error_);
  if (file_) {
    std::FILE* fp = file_.get();
    if (std::fflush(fp) != 0 || std::fseek(fp, 0, SEEK_SET) != 0)
      return fail(ErrorCode::io, fmt::format("{}: cannot read back the scratch file of the {}", dir_.string(), what_));
    std::array<double, 8192> chunk{};
    std::uint64_t left = spilled_;
    while (left > 0) {
      const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(left, chunk.size()));
      if (std::fread(chunk.data(), sizeof(double), want, fp) != want)
        return fail(ErrorCode::io, fmt::format("{}: the scratch file of the {} is short", dir_.string(), what_));
      for (std::size_t i = 0; i < want; ++i) f(chunk[i]);
      left -= want;
    }
    if (std::fseek(fp, 0, SEEK_END) != 0)  // further add()s append
      return fail(ErrorCode::io, fmt::format("{}: cannot seek the scratch file of the {}", dir_.string(), what_));
  }
  for (const double v : buffer_) f(v);
  return {};
}

Result<void> SpilledValues::replay(const std::function<void(double)>& f) { return scan(f); }

Result<double> SpilledValues::percentile(double p) {
  if (error_) return std::unexpected(*error_);
  const std::uint64_t n = size();
  if (n == 0) return 0.0;
  std::uint64_t k = nearest_rank_index(static_cast<std::size_t>(n), p);
  if (!file_) {  // all in memory: exactly percentile_nearest_rank()
    std::vector<double> copy(buffer_);
    std::nth_element(copy.begin(), copy.begin() + static_cast<std::ptrdiff_t>(k), copy.end());
    return copy[static_cast<std::size_t>(k)];
  }
  // Radix selection: the k-th smallest key among those whose top `bits` bits are `prefix`.
  std::uint64_t prefix = 0, candidates = n;
  int bits = 0;
  const auto matches = [&](std::uint64_t key) { return bits == 0 || (key >> (64 - bits)) == prefix; };
  while (bits < 64) {
    if (candidates <= capacity_) {  // few enough to select in memory
      std::vector<double> left;
      left.reserve(static_cast<std::size_t>(candidates));
      if (auto ok = scan([&](double v) {
            if (matches(key_of(v))) left.push_back(v);
          });
          !ok)
        return std::unexpected(ok.error());
      std::nth_element(left.begin(), left.begin() + static_cast<std::ptrdiff_t>(k), left.end());
      return left[static_cast<std::size_t>(k)];
    }
    std::vector<std::uint64_t> histogram(std::size_t{1} << 16, 0);
    const int shift = 64 - bits - 16;
    if (auto ok = scan([&](double v) {
          const std::uint64_t key = key_of(v);
          if (matches(key)) ++histogram[static_cast<std::size_t>((key >> shift) & 0xffff)];
        });
        !ok)
      return std::unexpected(ok.error());
    std::size_t bucket = 0;
    while (k >= histogram[bucket]) k -= histogram[bucket++];
    prefix = (prefix << 16) | bucket;
    bits += 16;
    candidates = histogram[bucket];
  }
  return value_of(prefix);  // more equal keys than fit in memory: their common value
}

}  // namespace evtr::app
