// mpog-plan-replay --car K --speed_mps V: NOT a planner. Publishes EgoPlan for car K along its own
// lane's centreline at a constant speed, starting from the car's latest VehicleState, for
// --duration_s seconds, then stops publishing and exits 0 (the tracker's watchdog must then stop
// the car). For tests where the NE farm and planner cannot keep their rates (the qemu guest under
// TCG, tests/vcan/stack_vcan.sh): it exercises the tracker, CAN and DDS, not the game.
// docs/stack.md.
#include <spdlog/spdlog.h>

#include <cmath>
#include <exception>

#include "EgoPlanTopic.h"
#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/security.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "common/merge.h"
#include "idl/convert.h"
#include "runtime/loop.h"
#include "runtime/runtime.h"
#include "services/common/service.h"

namespace {

using namespace mpog;
using namespace mpog::runtime;
using namespace mpog::services;

int run(const Config& c) {
  const MergeSetup setup = load_service_scenario(c);
  const int car = service_car(c, setup.num_cars());
  const double speed = c.get_double("speed_mps", 0.0, 3.5);
  const double rate_hz = c.get_double("rate_hz", 1.0, 200.0);
  const double duration_s = c.get_double("duration_s", 0.1, 3600.0);
  const int steps = static_cast<int>(c.get_int("plan_steps", 2, kMaxPlanPoints));
  const double dt = 0.05;
  // The car's own lane of the road, as the scenario puts it.
  const int lane_id = setup.scenario.cars[static_cast<std::size_t>(car)].lane;
  const Lane& lane = setup.road.lanes[static_cast<std::size_t>(lane_id)];

  dds::Participant participant(participant_config(c, "mpog-plan-replay-" + std::to_string(car),
                                                  dds::car_identity(car, dds::kPlannerRole)));
  {
    dds::Subscriber<msg::VehicleState> states(participant, dds::kVehicleStateTopic,
                                              dds::kStateProfile);
    dds::Publisher<msg::EgoPlan> plan_pub(participant, dds::ego_plan_topic(car), dds::kPlanProfile);
    PeriodicLoop loop(static_cast<int64_t>(1e9 / rate_hz));
    msg::EgoPlan plan;
    plan.car_id(static_cast<uint8_t>(car));
    plan.dt_s(dt);
    plan.mode_used(-1);
    plan.points().resize(static_cast<size_t>(steps));
    bool have_state = false;
    double s0 = 0.0;
    int64_t first_ns = -1;
    uint32_t seq = 0;
    spdlog::info("car {}: constant {} m/s along lane {} ({}), {} Hz, for {} s (not a planner)", car,
                 speed, lane_id, setup.scenario.lanes[static_cast<std::size_t>(lane_id)].name,
                 rate_hz, duration_s);
    while (!shutdown_requested()) {
      if (loop.wait_next() < 0) continue;
      const int64_t now = monotonic_ns();
      states.take([&](const msg::VehicleState& st) {
        if (st.car_id() == car && st.lane_id() != msg::kNoLane && std::isfinite(st.s_m())) {
          s0 = st.s_m();
          have_state = true;
        }
      });
      if (have_state) {
        if (first_ns < 0) first_ns = now;
        if (static_cast<double>(now - first_ns) * 1e-9 > duration_s) break;
        const int64_t stamp = stamp_ns();  // the stamp clock (docs/stack.md, "Time")
        plan.stamp_ns(stamp);
        plan.start_stamp_ns(stamp);
        plan.seq(seq++);
        for (int k = 0; k < steps; ++k) {
          const LanePoint p = lane.at(s0 + speed * dt * k);
          msg::PlanPoint& q = plan.points()[static_cast<size_t>(k)];
          q.px_m(p.x_m);
          q.py_m(p.y_m);
          q.heading_rad(p.heading_rad);
          q.speed_mps(speed);
          q.steer_rad(0.0);
          q.steer_rate_radps(0.0);
          q.accel_mps2(0.0);
        }
        to_msg(loop.stats().last(), &plan.loop());
        plan_pub.publish(plan);
      }
      loop.end_tick();
    }
    spdlog::info("stopping: published {} plans", seq);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Config config(with_common_keys({
      {"car", "0", "which car (0 to the scenario's cars - 1)"},
      {"speed_mps", "1.0", "the constant speed of the reference, 0..3.5"},
      {"rate_hz", "20", "publication rate"},
      {"duration_s", "10", "publish this long after the car's first state, then exit 0"},
      {"plan_steps", "20", "EgoPlan points at 0.05 s: 20 = 1 s"},
  }));
  if (auto code = start_service(&config, argc, argv, "mpog-plan-replay",
                                "NOT a planner: a constant-speed EgoPlan along the car's lane "
                                "(test stand-in where the game cannot run).")) {
    return *code;
  }
  return run_service(config, run);
}
