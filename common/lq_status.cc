#include "common/lq_game.h"

namespace mpog {

const char* to_string(LqStatus status) {
  switch (status) {
    case LqStatus::kOk:
      return "ok";
    case LqStatus::kSingular:
      return "singular";
    case LqStatus::kIndefinite:
      return "indefinite";
    case LqStatus::kNonFinite:
      return "non_finite";
    case LqStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

}  // namespace mpog
