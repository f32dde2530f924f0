#pragma once
// Counts global operator new calls (alloc_counter_impl.hpp, included by one .cpp per test binary, replaces it), so
// tests can assert that a hot path does not allocate.

#include <atomic>
#include <cstddef>

namespace evtr::test {

/// Allocations through operator new so far.
std::size_t allocations() noexcept;

}  // namespace evtr::test
