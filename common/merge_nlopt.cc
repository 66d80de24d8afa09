#include "common/merge_nlopt.h"

namespace mpog {

template class NloptOcpSolver<MergeDims>;

}  // namespace mpog
