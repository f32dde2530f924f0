#pragma once
// Counts global operator new calls (alloc_counter.cpp replaces it for the whole test binary), so
// tests can assert that a hot path does not allocate.

#include <atomic>
#include <cstddef>

namespace evtr::test {

/// Allocations through operator new so far.
std::size_t allocations() noexcept;

}  // namespace evtr::test
