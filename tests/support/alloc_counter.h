// Heap-allocation counting for the tests: tests/support/alloc_counter.cc replaces every global
// operator new / delete variant and (on glibc) malloc, calloc and realloc, and counts the calls
// while a CountAllocations is in scope. Link the mpog_alloc_counter OBJECT library (tests/
// CMakeLists.txt) into the test executable; the replacements then apply to the whole executable.
// Under AddressSanitizer nothing is replaced (ASan owns the allocator): MPOG_COUNT_ALLOCATIONS is
// 0, kCountAllocations is false, the counts stay 0, and the tests skip their allocation assertions.
//
// operator new counts as a new call; malloc/calloc/realloc as a malloc call. The replacement
// operator new allocates with malloc, so on glibc one operator new counts once in each.
//
// One CountAllocations at a time: nested or concurrent scopes are not supported (they share the
// counters and a constructor resets them).
#pragma once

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

namespace mpog::test {

inline constexpr bool kCountAllocations = MPOG_COUNT_ALLOCATIONS != 0;

enum class AllocScope {
  kThisThread,  // only the constructing thread's allocations (thread_local counters)
  kAllThreads,  // every thread's allocations (atomic counters), e.g. a thread pool's workers
};

// RAII: counts allocations from construction until Stop() or destruction.
class CountAllocations {
 public:
  explicit CountAllocations(AllocScope scope = AllocScope::kThisThread);
  ~CountAllocations();
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;

  void Stop();  // stops counting; the counts stay readable
  long new_calls() const;
  long malloc_calls() const;  // malloc, calloc, realloc (0 where only operator new is replaced)
  long count() const { return new_calls() + malloc_calls(); }

 private:
  AllocScope scope_;
};

}  // namespace mpog::test
