#include "common/ilqr.h"

namespace mpog {

const char* to_string(SolveStatus status) {
  switch (status) {
    case SolveStatus::kConverged:
      return "converged";
    case SolveStatus::kMaxIterations:
      return "max_iterations";
    case SolveStatus::kTimeBudget:
      return "time_budget";
    case SolveStatus::kStalled:
      return "stalled";
    case SolveStatus::kDiverged:
      return "diverged";
    case SolveStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

}  // namespace mpog
