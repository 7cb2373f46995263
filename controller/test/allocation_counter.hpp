#pragma once
// Counts every global operator new/delete of the executable that links allocation_counter.cpp (it
// replaces them): link it only into a test executable of its own, so nothing else is affected.

namespace cdcr::test {

/// Allocations plus deallocations since the start of the process.
long allocation_count() noexcept;

}  // namespace cdcr::test
