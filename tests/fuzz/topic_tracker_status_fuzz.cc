// mpog/tracker_status samples from hostile bytes (the CDR payload as the DDS layer's reader
// deserialises it, cdr_take.h) through idl/convert.h into the handlers of another car's status:
// the tracker's safety layer (on_peer_status; the tracker then ticks, driving a fresh plan with
// the other car's state beside it, each tick checked by the motor oracle of tracker_rig.h), the
// planner's evidence gate (on_status) and the farm's fixed cars (on_status). Properties: a status
// of the node's own car or of a car outside the game is ignored (false); nothing malformed
// reaches the motor whatever the status says.
#include "TrackerStatusTopic.h"
#include "idl/convert.h"
#include "tests/fuzz/cdr_take.h"
#include "tests/fuzz/fuzz_target.h"
#include "tests/fuzz/stack_rig.h"
#include "tests/fuzz/tracker_rig.h"

namespace {

using namespace mpog;
using mpog::fuzz::require;

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  std::vector<Input> out;
  msg::TrackerStatus m;
  for (uint8_t wd : {nodes::kWatchdogOk, nodes::kWatchdogStalePlan, nodes::kWatchdogLatched}) {
    nodes::TrackerStatus s;
    s.car_id = 1;
    s.stamp_ns = TrackerRig::kStartNs;
    s.seq = 7;
    s.watchdog = wd;
    s.commands_sent = 100;
    s.vesc_status_fresh = wd == nodes::kWatchdogOk;
    s.speed_cmd_mps = 1.5;
    s.safety_gap_m = 2.0;
    msg::to_msg(s, &m);
    out.push_back(CdrTake<msg::TrackerStatus>::serialize(m));
  }
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static mpog::fuzz::CdrTake<msg::TrackerStatus> reader;
  if (!reader.take(data, size)) return 0;
  nodes::TrackerStatus s;
  msg::from_msg(reader.sample(), &s);

  mpog::fuzz::TrackerRig rig;
  const int cars = rig.params().num_cars;
  // The other car just ahead on the same lane, slow: the safety layer has something to judge.
  nodes::VehicleState other = rig.state(1.0, 0.2);
  other.car_id = 1;
  rig.node().on_state(other);
  rig.node().on_state(rig.state(0.0, 1.0));
  require(rig.node().on_plan(rig.plan(0.0, 1.0)), "the rig's plan is accepted");
  const bool taken = rig.node().on_peer_status(s);
  require(!taken || (s.car_id != rig.params().car && s.car_id < cars),
          "the tracker took its own car's status or an unknown car's");
  for (int k = 0; k < 5; ++k) {
    rig.node().on_state(rig.state(0.01 * k, 1.0));
    rig.tick_and_check();
  }

  mpog::fuzz::StackRig stack;
  const int64_t now = rig.clock().now_ns();
  const bool p = stack.planner().on_status(s, now);
  require(!p || (s.car_id != 0 && s.car_id < mpog::fuzz::StackRig::N),
          "the planner took its own car's status or an unknown car's");
  const bool f = stack.farm().on_status(s, now);
  require(!f || (s.car_id != 0 && s.car_id < mpog::fuzz::StackRig::N),
          "the farm took its own car's status or an unknown car's");
  return 0;
}
