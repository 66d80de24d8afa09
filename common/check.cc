#include "common/check.h"

#include <cstdio>
#include <cstdlib>

namespace mpog::internal {
void abort_with(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "mpog: invariant violated: %s at %s:%d\n", condition, file, line);
  std::abort();
}
}  // namespace mpog::internal
