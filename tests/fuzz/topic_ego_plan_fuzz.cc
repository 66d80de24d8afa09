// mpog/ego_plan samples from hostile bytes (the CDR payload as the DDS layer's reader
// deserialises it, cdr_take.h) through idl/convert.h into the tracker's on_plan, then ticks of the
// tracker with a fresh own state, each checked by the motor oracle (tracker_rig.h). Property: a
// plan that breaks the rules (another car's, dt outside (0, 1] s, no points or more than the
// capacity, a non-finite number in a point, a speed outside [-0.5, 10] m/s or |steering| > 1 rad,
// a stamp <= 0; checked here field by field) is refused, and counted as a bad plan when it is
// for this car; nothing malformed reaches the motor, whatever the plan.
#include <cmath>

#include "EgoPlanTopic.h"
#include "idl/convert.h"
#include "tests/fuzz/cdr_take.h"
#include "tests/fuzz/fuzz_target.h"
#include "tests/fuzz/tracker_rig.h"

namespace {

using namespace mpog;
using mpog::fuzz::require;

bool breaks_the_rules(const nodes::EgoPlan& p) {
  if (!(p.dt_s > 0.0 && p.dt_s <= 1.0) || p.num_points < 1 || p.num_points > kMaxPlanPoints ||
      p.stamp_ns <= 0 || p.start_stamp_ns <= 0) {
    return true;
  }
  for (int k = 0; k < p.num_points; ++k) {
    const nodes::PlanPoint& q = p.points[static_cast<std::size_t>(k)];
    const double v[] = {
        q.px_m, q.py_m, q.heading_rad, q.speed_mps, q.steer_rad, q.steer_rate_radps, q.accel_mps2};
    for (double d : v) {
      if (!std::isfinite(d)) return true;
    }
    if (q.speed_mps < -0.5 || q.speed_mps > 10.0 || std::abs(q.steer_rad) > 1.0) return true;
  }
  return false;
}

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  std::vector<Input> out;
  TrackerRig rig;
  msg::EgoPlan m;
  for (double v : {0.0, 1.0, 3.0}) {
    nodes::EgoPlan p = rig.plan(0.0, v);
    for (int k = 0; k < p.num_points; ++k) {
      p.points[static_cast<std::size_t>(k)].py_m = 0.01 * k * k;
      p.points[static_cast<std::size_t>(k)].heading_rad = 0.02 * k;
      p.points[static_cast<std::size_t>(k)].steer_rad = 0.1;
    }
    msg::to_msg(p, &m);
    out.push_back(CdrTake<msg::EgoPlan>::serialize(m));
  }
  nodes::EgoPlan brake = rig.plan(0.0, 0.5);
  brake.flags = nodes::kPlanBrake;
  brake.num_points = kMaxPlanPoints;
  msg::to_msg(brake, &m);
  out.push_back(CdrTake<msg::EgoPlan>::serialize(m));
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static mpog::fuzz::CdrTake<msg::EgoPlan> reader;
  mpog::fuzz::TrackerRig rig;
  rig.node().on_state(rig.state(0.0, 1.0));
  rig.tick_and_check();  // no plan yet

  if (!reader.take(data, size)) return 0;
  nodes::EgoPlan p;
  msg::from_msg(reader.sample(), &p);
  const bool ours = p.car_id == rig.params().car;
  const bool bad = breaks_the_rules(p);
  const uint64_t before = rig.node().bad_plans();
  const bool used = rig.node().on_plan(p);
  require(!(used && (bad || !ours)), "the tracker took a bad plan or another car's");
  require(rig.node().bad_plans() == before + (bad && ours ? 1 : 0),
          "the tracker counts exactly the bad plans for its car");
  for (int k = 0; k < 5; ++k) {
    rig.node().on_state(rig.state(0.01 * k, 1.0));
    rig.tick_and_check();
  }
  return 0;
}
