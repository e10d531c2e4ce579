#pragma once
// Counts every operator new of the test binary that includes this header (include it in exactly one file of the
// binary), as Drake's LimitMalloc: a hot path that allocates shows up as a non-zero difference of allocations().
#include <atomic>
#include <cstdlib>
#include <new>

namespace helisim::test {
inline std::atomic<long> g_allocations{0};
inline long allocations() { return g_allocations.load(); }
}  // namespace helisim::test

// Not inlined either: an inlined new is a bare malloc to GCC, which then flags every std::vector's sized delete in
// the binary (-Wmismatched-new-delete).
__attribute__((noinline)) void* operator new(std::size_t n) {
  ++helisim::test::g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
// Not inlined, so that GCC does not pair the probe's operator new with free() (-Wmismatched-new-delete).
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
