// mpog/vehicle_state samples from hostile bytes: the CDR payload (encapsulation header included)
// as the DDS layer's reader deserialises it (cdr_take.h), through idl/convert.h into every node
// that takes it: the tracker (then ticked: the motor oracle of tracker_rig.h), the planner and
// the NE farm. Properties: a sample that breaks the rules of a VehicleState (a car outside the
// run, a non-finite field, |speed| > 10 m/s, |steering| > 1 rad, a stamp <= 0; checked here
// field by field) is refused and counted as a bad state by each node; nothing malformed reaches
// the motor.
#include <cmath>

#include "VehicleStateTopic.h"
#include "idl/convert.h"
#include "nodes/messages.h"
#include "tests/fuzz/cdr_take.h"
#include "tests/fuzz/fuzz_target.h"
#include "tests/fuzz/stack_rig.h"
#include "tests/fuzz/tracker_rig.h"

namespace {

using namespace mpog;
using mpog::fuzz::require;

bool breaks_the_rules(const nodes::VehicleState& s, int num_cars) {
  const double v[] = {s.px_m,           s.py_m,       s.heading_rad, s.speed_mps, s.steer_rad,
                      s.yaw_rate_radps, s.accel_mps2, s.s_m,         s.n_m,       s.xi_rad};
  bool bad = s.car_id >= num_cars || s.stamp_ns <= 0 || std::abs(s.speed_mps) > 10.0 ||
             std::abs(s.steer_rad) > 1.0;
  for (double d : v) bad = bad || !std::isfinite(d);
  return bad;
}

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  std::vector<Input> out;
  TrackerRig rig;
  msg::VehicleState m;
  for (double v : {0.0, 1.5, 3.0}) {
    nodes::VehicleState s = rig.state(0.2 * v, v);
    s.lane_id = 0;
    s.s_m = 1.0 + v;
    s.heading_rad = 0.1 * v;
    msg::to_msg(s, &m);
    out.push_back(CdrTake<msg::VehicleState>::serialize(m));
  }
  nodes::VehicleState other = rig.state(1.0, 2.0);
  other.car_id = 1;
  msg::to_msg(other, &m);
  out.push_back(CdrTake<msg::VehicleState>::serialize(m));
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static mpog::fuzz::CdrTake<msg::VehicleState> reader;
  mpog::fuzz::TrackerRig rig;
  // A fresh plan and own state first, so the sample meets a tracker that is driving.
  rig.node().on_state(rig.state(0.0, 1.0));
  require(rig.node().on_plan(rig.plan(0.0, 1.0)), "the rig's plan is accepted");
  rig.tick_and_check();

  if (!reader.take(data, size)) return 0;
  nodes::VehicleState s;
  msg::from_msg(reader.sample(), &s);
  const bool bad = breaks_the_rules(s, rig.params().num_cars);

  const uint64_t tracker_bad = rig.node().bad_states();
  const bool used = rig.node().on_state(s);
  require(rig.node().bad_states() == tracker_bad + (bad ? 1 : 0),
          "the tracker counts exactly the bad states");
  require(!(bad && used), "the tracker used a bad state");
  for (int k = 0; k < 3; ++k) rig.tick_and_check();

  mpog::fuzz::StackRig stack;
  const int64_t now = rig.clock().now_ns();
  const uint64_t planner_bad = stack.planner().bad_states();
  const bool p_used = stack.planner().on_state(s, now);
  require(stack.planner().bad_states() == planner_bad + (bad ? 1 : 0),
          "the planner counts exactly the bad states");
  require(!(bad && p_used), "the planner used a bad state");
  const uint64_t farm_bad = stack.farm().bad_states();
  const bool f_used = stack.farm().on_state(s, now);
  require(stack.farm().bad_states() == farm_bad + (bad ? 1 : 0),
          "the farm counts exactly the bad states");
  require(!(bad && f_used), "the farm used a bad state");
  return 0;
}
