// mpog/game_modes samples from hostile bytes (the CDR payload as the DDS layer's reader
// deserialises it, cdr_take.h) through idl/convert.h into the planner's on_modes (which runs the
// MaxEnt LQ game pass of every valid mode), then a planner tick, and the plan it publishes into
// the tracker (tracker_rig.h's motor oracle on each tick). Properties: modes with a non-finite or
// non-positive beta, a non-finite number in a valid mode's nominal, or for another car are
// refused (and counted when for this car); a plan the planner publishes is one the tracker
// accepts (nodes::check_plan) and drives within the limits.
#include <cmath>

#include "GameModesTopic.h"
#include "idl/convert.h"
#include "nodes/messages.h"
#include "tests/fuzz/cdr_take.h"
#include "tests/fuzz/fuzz_target.h"
#include "tests/fuzz/stack_rig.h"
#include "tests/fuzz/tracker_rig.h"

namespace {

using namespace mpog;
using mpog::fuzz::require;
using mpog::fuzz::StackRig;

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kT0 = StackRig::kStartNs;

bool breaks_the_rules(const nodes::GameModes& m) {
  if (!std::isfinite(m.beta) || !(m.beta > 0.0)) return true;
  const int n = std::min<int>(m.num_modes, kMaxModes);
  for (int z = 0; z < n; ++z) {
    const nodes::ModeSolution& s = m.modes[static_cast<std::size_t>(z)];
    if (!s.valid) continue;
    for (double d : s.nominal_x) {
      if (!std::isfinite(d)) return true;
    }
    for (double d : s.nominal_u) {
      if (!std::isfinite(d)) return true;
    }
  }
  return false;
}

// The planner's modes at kT0 as its farm solves them from the start (one solve, once).
const nodes::GameModes& solved_modes() {
  static const nodes::GameModes modes = [] {
    StackRig rig;
    rig.feed_start_states(kT0 - 20 * kMs);
    rig.feed_start_states(kT0);
    require(rig.solve(kT0), "the farm solves the start");
    return rig.farm().modes();
  }();
  return modes;
}

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  msg::GameModes m;
  msg::to_msg(solved_modes(), &m);
  std::vector<Input> out{CdrTake<msg::GameModes>::serialize(m)};
  nodes::GameModes one_invalid = solved_modes();
  one_invalid.modes[0].valid = false;
  msg::to_msg(one_invalid, &m);
  out.push_back(CdrTake<msg::GameModes>::serialize(m));
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static mpog::fuzz::CdrTake<msg::GameModes> reader;
  if (!reader.take(data, size)) return 0;
  static nodes::GameModes m;  // sized once (its sequences allocate)
  msg::from_msg(reader.sample(), &m);

  StackRig stack;
  stack.feed_start_states(kT0);
  const uint64_t before = stack.planner().bad_modes();
  const bool used = stack.planner().on_modes(m, kT0);
  const bool bad = breaks_the_rules(m);
  const bool ours = m.car_id == 0;
  require(!(used && (bad || !ours)), "the planner took bad modes or another car's");
  require(stack.planner().bad_modes() >= before + (bad && ours ? 1 : 0),
          "the planner counts the bad modes for its car");
  if (!used) return 0;

  const int64_t now = kT0 + 20 * kMs;
  stack.feed_start_states(now);
  if (!stack.planner().tick(now)) return 0;
  const nodes::EgoPlan& plan = stack.planner().plan();
  const char* why = "";
  require(nodes::check_plan(plan, 0, &why) == nodes::SampleCheck::kOk,
          "the planner published a plan its tracker refuses");

  // Into the tracker, at the plan's time on the tracker's clock.
  mpog::fuzz::TrackerRig rig;
  rig.clock().set_ns(now);
  nodes::VehicleState own = rig.state(plan.points[0].px_m, plan.points[0].speed_mps);
  own.py_m = plan.points[0].py_m;
  own.heading_rad = plan.points[0].heading_rad;
  rig.node().on_state(own);
  require(rig.node().on_plan(plan), "the tracker takes the planner's plan");
  for (int k = 0; k < 5; ++k) rig.tick_and_check();
  return 0;
}
