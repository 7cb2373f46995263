#include "tests/support/malloc_counter.hpp"

#include <cstddef>

namespace {
thread_local bool t_counting = false;
thread_local std::uint64_t t_count = 0;
}  // namespace

#if defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);

// Interposes the C allocator for this executable; defers to glibc's implementation.
void* malloc(std::size_t size) {
  if (t_counting) ++t_count;
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  if (t_counting) ++t_count;
  return __libc_calloc(n, size);
}
void* realloc(void* ptr, std::size_t size) {
  if (t_counting) ++t_count;
  return __libc_realloc(ptr, size);
}
}
#endif

namespace cdcr::test {

bool malloc_counting_supported() noexcept {
#if defined(__GLIBC__)
  return true;
#else
  return false;
#endif
}

MallocCounter::MallocCounter() noexcept {
  t_count = 0;
  t_counting = true;
}
MallocCounter::~MallocCounter() { t_counting = false; }
std::uint64_t MallocCounter::count() const noexcept { return t_count; }

}  // namespace cdcr::test
