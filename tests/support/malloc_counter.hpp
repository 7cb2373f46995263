#pragma once
// Counts heap allocations made by this thread while a MallocCounter is alive.
//
// Why not only Eigen::internal::set_is_malloc_allowed(false): its check is an eigen_assert, which
// NDEBUG compiles out, so in a Release build it catches nothing. Interposing malloc (glibc) counts
// every allocation, Eigen's and operator new's alike, in any build type.

#include <cstdint>

namespace cdcr::test {

bool malloc_counting_supported() noexcept;

class MallocCounter {
 public:
  MallocCounter() noexcept;
  ~MallocCounter();
  MallocCounter(const MallocCounter&) = delete;
  MallocCounter& operator=(const MallocCounter&) = delete;
  std::uint64_t count() const noexcept;
};

}  // namespace cdcr::test
