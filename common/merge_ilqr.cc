// Explicit instantiations declared extern in merge.h (part 1 of 2, split so that the two compile
// in parallel): the merge's potential game and its iLQR solver.
#include "common/merge.h"

namespace mpog {

template class PotentialGame<MergeDims>;
template class CarGame<2>;
template class IlqrSolver<MergeDims>;

}  // namespace mpog
