#include "tests/support/alloc_counter.h"

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
// kAllThreads: atomic, seen by every thread.
std::atomic<bool> g_counting{false};
std::atomic<long> g_new_calls{0};
std::atomic<long> g_malloc_calls{0};
// kThisThread: the constructing thread's own.
thread_local bool t_counting = false;
thread_local long t_new_calls = 0;
thread_local long t_malloc_calls = 0;

#if MPOG_COUNT_ALLOCATIONS
inline void CountNew() {
  if (g_counting.load(std::memory_order_relaxed))
    g_new_calls.fetch_add(1, std::memory_order_relaxed);
  if (t_counting) ++t_new_calls;
}
#if defined(__GLIBC__)
inline void CountMalloc() {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  }
  if (t_counting) ++t_malloc_calls;
}
#endif
#endif  // MPOG_COUNT_ALLOCATIONS
}  // namespace

namespace mpog::test {

CountAllocations::CountAllocations(AllocScope scope) : scope_(scope) {
  if (scope_ == AllocScope::kAllThreads) {
    g_new_calls.store(0);
    g_malloc_calls.store(0);
    g_counting.store(true);
  } else {
    t_new_calls = 0;
    t_malloc_calls = 0;
    t_counting = true;
  }
}

CountAllocations::~CountAllocations() {
  Stop();
}

void CountAllocations::Stop() {
  if (scope_ == AllocScope::kAllThreads) {
    g_counting.store(false);
  } else {
    t_counting = false;
  }
}

long CountAllocations::new_calls() const {
  return scope_ == AllocScope::kAllThreads ? g_new_calls.load() : t_new_calls;
}

long CountAllocations::malloc_calls() const {
  return scope_ == AllocScope::kAllThreads ? g_malloc_calls.load() : t_malloc_calls;
}

}  // namespace mpog::test

#if MPOG_COUNT_ALLOCATIONS

// Eigen's aligned allocator (the solvers' workspaces) allocates with std::malloc, not operator new.
#if defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* malloc(std::size_t size) {
  CountMalloc();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  CountMalloc();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  CountMalloc();
  return __libc_realloc(p, size);
}
}  // extern "C"
#endif

namespace {
void* NewBlock(std::size_t size) {
  CountNew();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* NewAlignedBlock(std::size_t size, std::align_val_t align) {
  CountNew();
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
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  try {
    return NewAlignedBlock(size, align);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  try {
    return NewAlignedBlock(size, align);
  } catch (...) {
    return nullptr;
  }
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
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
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
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  std::free(p);
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#endif  // MPOG_COUNT_ALLOCATIONS
