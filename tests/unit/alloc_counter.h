// Allocation counting for the services' tests (a copy of dds_alloc_test.cc's replacements, which
// stay where they are): every global operator new and (on glibc) malloc/calloc/realloc counts on
// the current thread while a CountAllocations is in scope. Include from exactly one source file of
// a test executable. Under AddressSanitizer nothing is replaced and kCountAllocations is false.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define MPOG_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MPOG_COUNT_ALLOCATIONS 0
#else
#define MPOG_COUNT_ALLOCATIONS 1
#endif
#else
#define MPOG_COUNT_ALLOCATIONS 1
#endif

namespace {
thread_local bool t_counting = false;
thread_local long t_allocations = 0;
inline void Count() {
  if (t_counting) ++t_allocations;
}
}  // namespace

#if MPOG_COUNT_ALLOCATIONS

#if defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* malloc(std::size_t size) {
  Count();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  Count();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  Count();
  return __libc_realloc(p, size);
}
}  // extern "C"
#endif

namespace {
void* NewBlock(std::size_t size) {
  Count();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* NewAlignedBlock(std::size_t size, std::align_val_t align) {
  Count();
  const std::size_t a = std::max(static_cast<std::size_t>(align), sizeof(void*));
  void* p = nullptr;
  if (posix_memalign(&p, a, size == 0 ? 1 : size) != 0) throw std::bad_alloc();
  return p;
}
}  // namespace

// GCC's -Wmismatched-new-delete cannot see that these replacements pair malloc with free.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  return NewBlock(size);
}
void* operator new[](std::size_t size) {
  return NewBlock(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return NewBlock(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return NewBlock(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t align) {
  return NewAlignedBlock(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return NewAlignedBlock(size, align);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#endif  // MPOG_COUNT_ALLOCATIONS
namespace mpog::test {
inline constexpr bool kCountAllocations = MPOG_COUNT_ALLOCATIONS != 0;
// Counts allocations on this thread while in scope.
class CountAllocations {
 public:
  CountAllocations() {
    t_allocations = 0;
    t_counting = true;
  }
  ~CountAllocations() { t_counting = false; }
  long count() const { return t_allocations; }
};
}  // namespace mpog::test
