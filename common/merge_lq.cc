// Explicit instantiations declared extern in merge.h (part 2 of 2): the MaxEnt LQ game, the mode
// solver and QMDP for the merge.
#include "common/merge.h"

namespace mpog {

template struct LqGameSolution<MergeDims>;
template class MaxEntLqGame<MergeDims>;
template class MultiModeSolver<MergeDims>;
template bool ego_q_function<MergeDims>(const LqGameSolution<MergeDims>&, int, int,
                                        const MergeState&, MergeDims::PlayerControlMatrix*,
                                        MergeDims::PlayerControl*);
template EgoPolicy<MergeDims> qmdp_policy<MergeDims>(const LqGameSolution<MergeDims>* const*,
                                                     const double*, const int*, int,
                                                     const MergeState&, int, double);
template double value_sum<MergeDims>(const LqGameSolution<MergeDims>&, int, const MergeState&);

}  // namespace mpog
