#include "common/nlopt_ocp.h"

#include <nlopt.h>

#include <sstream>

namespace mpog {

const char* nlopt_result_name(int result) {
  switch (result) {
    case NLOPT_FAILURE:
      return "FAILURE";
    case NLOPT_INVALID_ARGS:
      return "INVALID_ARGS";
    case NLOPT_OUT_OF_MEMORY:
      return "OUT_OF_MEMORY";
    case NLOPT_ROUNDOFF_LIMITED:
      return "ROUNDOFF_LIMITED";
    case NLOPT_FORCED_STOP:
      return "FORCED_STOP";
    case NLOPT_SUCCESS:
      return "SUCCESS";
    case NLOPT_STOPVAL_REACHED:
      return "STOPVAL_REACHED";
    case NLOPT_FTOL_REACHED:
      return "FTOL_REACHED";
    case NLOPT_XTOL_REACHED:
      return "XTOL_REACHED";
    case NLOPT_MAXEVAL_REACHED:
      return "MAXEVAL_REACHED";
    case NLOPT_MAXTIME_REACHED:
      return "MAXTIME_REACHED";
    default:
      return "UNKNOWN";
  }
}

std::string to_string(const NloptReport& report) {
  std::ostringstream out;
  out << nlopt_result_name(report.result) << " (" << report.result << ")"
      << (report.ok ? " ok" : " not ok") << ", " << report.evaluations << " evaluations, cost "
      << report.initial_cost << " -> " << report.cost;
  if (!report.message.empty()) out << ": " << report.message;
  return out.str();
}

}  // namespace mpog
