#pragma once
// Test data that a test suite makes once per build and every test process reuses: ctest runs each
// test in its own process, so a suite-level fixture (a teach, a recording) would otherwise be
// remade for every test. The data lives under the build directory in test-data/<name>-<key>, key
// the modification time of the program that makes it (a rebuild makes it anew). It is made in a
// temporary directory and renamed into place, so a concurrent test process that loses the race
// discards its copy and nothing half-made is ever reused.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <system_error>

namespace evtr::test {

/// The directory of `name`, made by `make(dir)` (returns false on failure) unless a previous
/// process made it already for the same build of `maker` (a file whose mtime keys the data).
/// Returns an empty path when making failed.
inline std::filesystem::path built_once(const std::string& name, const std::filesystem::path& maker,
                                        const std::function<bool(const std::filesystem::path&)>& make) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto stamp = fs::last_write_time(maker, ec);
  const std::string key = ec ? "0" : std::to_string(stamp.time_since_epoch().count());
  const fs::path root = fs::path(EVTR_BINARY_DIR) / "test-data";
  const fs::path dir = root / (name + "-" + key);
  if (fs::exists(dir / ".complete", ec)) return dir;
  fs::create_directories(root, ec);
  for (const auto& entry : fs::directory_iterator(root, ec))  // data of older builds
    if (entry.path().filename().string().rfind(name + "-", 0) == 0 && entry.path() != dir &&
        entry.path().string().find(".tmp-") == std::string::npos)
      fs::remove_all(entry.path(), ec);
  const fs::path tmp = root / (name + "-" + key + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (!make(tmp)) {
    fs::remove_all(tmp, ec);
    return {};
  }
  std::ofstream(tmp / ".complete") << "made by process " << ::getpid() << "\n";
  fs::rename(tmp, dir, ec);
  if (ec) fs::remove_all(tmp, ec);  // another process was first: use its copy
  return fs::exists(dir / ".complete", ec) ? dir : fs::path{};
}

}  // namespace evtr::test
