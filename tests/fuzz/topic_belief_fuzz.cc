// mpog/belief samples from hostile bytes (the CDR payload as the DDS layer's reader deserialises
// it, cdr_take.h) through idl/convert.h into their one consumer, the merge recorder of
// mpog-monitor merge (nodes/merge_recorder.h: on_belief, then outcome() and json()). Properties:
// no crash or out-of-bounds read whatever num_modes says; the outcome reports at most kMaxModes
// modes, and only car 0's newest belief.
#include <cmath>

#include "BeliefTopic.h"
#include "common/merge_scenario.h"
#include "idl/convert.h"
#include "nodes/merge_recorder.h"
#include "tests/fuzz/cdr_take.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

using namespace mpog;
using mpog::fuzz::require;

const MergeSetup& setup() {
  static const MergeSetup s = load_merge_setup("merge2");
  return s;
}

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  std::vector<Input> out;
  msg::Belief m;
  nodes::Belief b;
  b.car_id = 0;
  b.stamp_ns = 10'000'000'000;
  b.num_modes = 2;
  b.probability[0] = 0.7;
  b.probability[1] = 0.3;
  b.order[0] = 0;
  b.order[1] = 1;
  b.num_agents = 2;
  b.belief_updates = 10;
  msg::to_msg(b, &m);
  out.push_back(CdrTake<msg::Belief>::serialize(m));
  b.num_modes = kMaxModes;
  msg::to_msg(b, &m);
  out.push_back(CdrTake<msg::Belief>::serialize(m));
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  mpog::fuzz::quiet_logging();
  static mpog::fuzz::CdrTake<msg::Belief> reader;
  if (!reader.take(data, size)) return 0;
  nodes::Belief b;
  msg::from_msg(reader.sample(), &b);
  nodes::RecorderParams params;
  params.num_cars = setup().num_cars();
  nodes::MergeRecorder recorder(setup().road, params);
  recorder.on_belief(b);
  const nodes::MergeOutcome o = recorder.outcome();
  require(o.belief_modes >= 0 && o.belief_modes <= kMaxModes, "belief_modes within the capacity");
  if (b.car_id != 0) require(o.belief_modes == 0, "a belief of another car than 0 is not car 0's");
  (void)recorder.json();
  return 0;
}
