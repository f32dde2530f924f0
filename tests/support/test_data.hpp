#pragma once
// Where the tests find the shared recordings, and a skip macro for when they are absent.

#include <filesystem>
#include <string>

namespace evtr::test {

/// ../shared/data beside the project root (CI has it; a user's clone may not).
inline std::filesystem::path shared_data_dir() { return EVTR_SHARED_DATA_DIR; }

/// Path of a shared recording.
inline std::filesystem::path shared_file(const std::string& name) { return shared_data_dir() / name; }

}  // namespace evtr::test

/// Skips the current test with a clear message when a shared recording is missing.
#define EVTR_REQUIRE_SHARED(file)                                                              \
  do {                                                                                         \
    if (!std::filesystem::exists(::evtr::test::shared_file(file)))                             \
      GTEST_SKIP() << "shared recording " << ::evtr::test::shared_file(file)                   \
                   << " not found: these tests need ../shared/data beside the project (CI has it)"; \
  } while (0)
