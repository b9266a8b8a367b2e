// Counting the heap calls the test thread makes while it asks to: malloc,
// calloc, realloc and free replaced for the whole binary, passing through to
// glibc's. Include it in one source file of a test binary only (it defines
// them). Not under the sanitizers, which replace them themselves: there
// CUBISM_COUNTS_ALLOCATIONS is not defined and a test skips.
//
//   counting_allocations = true;  ...  counting_allocations = false;
//   EXPECT_EQ(allocations, 0u);
#pragma once

#include <cstddef>
#include <cstdint>

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define CUBISM_COUNTS_ALLOCATIONS 1
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
}
namespace {
thread_local bool counting_allocations = false;
thread_local std::uint64_t allocations = 0;
}  // namespace
extern "C" {
void* malloc(std::size_t n) {
  if (counting_allocations) ++allocations;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  if (counting_allocations) ++allocations;
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  if (counting_allocations) ++allocations;
  return __libc_realloc(p, n);
}
void free(void* p) {
  if (counting_allocations && p) ++allocations;
  __libc_free(p);
}
}
#endif
