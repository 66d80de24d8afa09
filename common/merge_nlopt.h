// The NLopt backend on the two-car merge: its instantiation is compiled once, in merge_nlopt.cc
// (library mpog_nlopt_ocp), not in every unit that solves the merge with it.
#pragma once

#include "common/merge.h"
#include "common/nlopt_ocp.h"

namespace mpog {

extern template class NloptOcpSolver<MergeDims>;

}  // namespace mpog
