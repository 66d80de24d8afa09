#include "sim/merge_sim.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/check.h"
#include "common/clock.h"
#include "common/thread_pool.h"
#include "common/vehicle.h"
#include "hw/can_bus.h"
#include "hw/vesc_client.h"
#include "nodes/farm_node.h"
#include "nodes/merge_recorder.h"
#include "nodes/planner_node.h"
#include "nodes/setup.h"
#include "nodes/tracker_node.h"
#include "runtime/runtime.h"
#include "sim/plant.h"
#include "sim/plant_runner.h"

namespace mpog {

const char* to_string(FaultKind k) {
  switch (k) {
    case FaultKind::kNone:
      return "none";
    case FaultKind::kKillFarm:
      return "kill_farm";
    case FaultKind::kKillPlanner:
      return "kill_planner";
    case FaultKind::kKillTracker:
      return "kill_tracker";
    case FaultKind::kStopFarm:
      return "stop_farm";
    case FaultKind::kStopPlanner:
      return "stop_planner";
    case FaultKind::kCanOutage:
      return "can_outage";
    case FaultKind::kDdsBlackout:
      return "dds_blackout";
  }
  return "unknown";
}

std::optional<FaultKind> parse_fault_kind(const std::string& name) {
  for (int i = 0; i < kNumFaultKinds; ++i) {
    const auto k = static_cast<FaultKind>(i);
    if (name == to_string(k)) return k;
  }
  return std::nullopt;
}

const char* to_string(Perturbation p) {
  switch (p) {
    case Perturbation::kNone:
      return "none";
    case Perturbation::kSine:
      return "sine";
    case Perturbation::kNoise:
      return "noise";
    case Perturbation::kAmbiguous:
      return "ambiguous";
  }
  return "unknown";
}

void validate(const SimOptions& o) {
  MPOG_THROW_UNLESS(o.observation_latency_s >= 0,
                    "observation latency must be >= 0 s, got " << o.observation_latency_s);
  MPOG_THROW_UNLESS(o.actuation_latency_s >= 0,
                    "actuation latency must be >= 0 s, got " << o.actuation_latency_s);
  MPOG_THROW_UNLESS(o.duration_s > 0, "duration must be > 0 s, got " << o.duration_s);
  MPOG_THROW_UNLESS(o.modes_latency_s >= 0,
                    "modes latency must be >= 0 s, got " << o.modes_latency_s);
  MPOG_THROW_UNLESS(std::isfinite(o.plan_delay_s) && o.plan_delay_s >= 0,
                    "plan delay must be >= 0 s, got " << o.plan_delay_s);
  MPOG_THROW_UNLESS(std::isfinite(o.command_delay_s) && o.command_delay_s >= 0,
                    "command delay must be >= 0 s, got " << o.command_delay_s);
  MPOG_THROW_UNLESS(o.threads >= 1, "threads must be >= 1, got " << o.threads);
  MPOG_THROW_UNLESS(o.safety >= -1 && o.safety <= 1, "safety must be -1, 0 or 1, got " << o.safety);
  MPOG_THROW_UNLESS(std::isnan(o.beta) || (o.beta > 0 && std::isfinite(o.beta)),
                    "beta must be > 0 (or NaN: the scenario's), got " << o.beta);
  MPOG_THROW_UNLESS(o.perturb_amplitude_mps2 >= 0,
                    "perturbation amplitude must be >= 0, got " << o.perturb_amplitude_mps2);
  MPOG_THROW_UNLESS(std::isfinite(o.perturb_frequency_hz) && o.perturb_frequency_hz >= 0,
                    "perturbation frequency must be >= 0 Hz, got " << o.perturb_frequency_hz);
  MPOG_THROW_UNLESS(
      o.perturb_weight_amplitude >= 0 && o.perturb_weight_amplitude <= 0.5,
      "perturbation weight amplitude must be in [0, 0.5], got " << o.perturb_weight_amplitude);
  MPOG_THROW_UNLESS(std::isfinite(o.perturb_weight_noise) && o.perturb_weight_noise >= 0,
                    "perturbation weight noise must be >= 0, got " << o.perturb_weight_noise);
  MPOG_THROW_UNLESS(o.fault.car >= 0 && o.fault.car < kMaxPlayers, "the fault's car must be in [0, "
                                                                       << kMaxPlayers - 1
                                                                       << "], got " << o.fault.car);
  MPOG_THROW_UNLESS(std::isfinite(o.fault.at_s) && o.fault.at_s >= 0,
                    "the fault's time must be >= 0 s, got " << o.fault.at_s);
  MPOG_THROW_UNLESS(std::isfinite(o.fault.duration_s) && o.fault.duration_s >= 0,
                    "the fault's duration must be >= 0 s, got " << o.fault.duration_s);
  MPOG_THROW_UNLESS(std::isfinite(o.restart_s), "restart_s must be finite, got " << o.restart_s);
  MPOG_THROW_UNLESS(std::isfinite(o.hold_timeout_s) && o.hold_timeout_s > 0,
                    "the hold's timeout must be > 0 s, got " << o.hold_timeout_s);
}

namespace {
// The scenario's rates: one simulated instant per plant step, so every other period must be a
// whole number of them.
void validate_rates(const ScenarioRates& r) {
  const double plant_s = 1.0 / r.plant_hz;
  for (const double hz : {r.state_hz, r.planner_hz, r.farm_hz}) {
    const double n = (1.0 / hz) / plant_s;
    MPOG_THROW_UNLESS(n >= 1 - 1e-9 && std::abs(n - std::round(n)) < 1e-9,
                      "the scenario's rate " << hz << " Hz has no whole number of plant steps ("
                                             << plant_s << " s) per period");
  }
}
}  // namespace

namespace {

constexpr double kStoppedSpeedMps = 0.05;  // the faulted car stands
constexpr double kDrivingSpeedMps = 0.5;   // ... and drives again

int64_t to_ns(double s) {
  return static_cast<int64_t>(std::llround(s * 1e9));
}

// One topic of the in-process transport: a sample published at t is delivered at t + latency, in
// publication order (one writer per topic and car, as in the stack).
template <typename T>
class Topic {
 public:
  explicit Topic(int64_t latency_ns) : latency_ns_(latency_ns) {}
  void publish(int64_t t_ns, const T& sample) { queue_.push_back({t_ns + latency_ns_, sample}); }
  template <typename F>
  void deliver(int64_t now_ns, F&& to) {
    while (!queue_.empty() && queue_.front().at_ns <= now_ns) {
      to(queue_.front().sample);
      queue_.pop_front();
    }
  }

 private:
  struct Item {
    int64_t at_ns;
    T sample;
  };
  int64_t latency_ns_;
  std::deque<Item> queue_;
};

// Car 1's perturbation a(t) (SimOptions::perturb): a sine, or Gaussian noise held for one planner
// period, drawn in order from the run's generator (deterministic for a seed).
class Perturber {
 public:
  Perturber(const SimOptions& o, std::mt19937_64* rng, int64_t t0_ns, int64_t slot_ns)
      : o_(o), rng_(rng), t0_ns_(t0_ns), slot_ns_(slot_ns) {}
  // The run's t = 0 (the plant's release): the sine's phase and the noise's slots count from it.
  void start_at(int64_t t0_ns) { t0_ns_ = t0_ns; }
  double accel(int64_t t_ns) {
    const double t = static_cast<double>(t_ns - t0_ns_) * 1e-9;
    if (o_.perturb == Perturbation::kSine) {
      return o_.perturb_amplitude_mps2 * std::sin(2.0 * M_PI * o_.perturb_frequency_hz * t);
    }
    const int64_t slot = std::max<int64_t>(0, (t_ns - t0_ns_) / slot_ns_);
    while (static_cast<int64_t>(noise_.size()) <= slot) noise_.push_back(normal_(*rng_));
    return o_.perturb_amplitude_mps2 * noise_[static_cast<std::size_t>(slot)];
  }
  // kAmbiguous: the weight on car 1's mode 0 at t_ns (its noise held per planner period).
  double weight(int64_t t_ns) {
    const double t = static_cast<double>(t_ns - t0_ns_) * 1e-9;
    double w =
        0.5 + o_.perturb_weight_amplitude * std::sin(2.0 * M_PI * o_.perturb_frequency_hz * t);
    if (o_.perturb_weight_noise > 0) {
      const int64_t slot = std::max<int64_t>(0, (t_ns - t0_ns_) / slot_ns_);
      while (static_cast<int64_t>(noise_.size()) <= slot) noise_.push_back(normal_(*rng_));
      w += o_.perturb_weight_noise * noise_[static_cast<std::size_t>(slot)];
    }
    return std::clamp(w, 0.0, 1.0);
  }
  // The plan as the perturbed car drives it: a(t) on every point's acceleration, its integral
  // from the plan's start on the speeds (never below 0) and, along the heading, the positions.
  void apply(nodes::EgoPlan* p) {
    const int64_t dt_ns = to_ns(p->dt_s);
    const int sub = 10;  // integration sub-steps per plan step
    double dv = 0.0, ds = 0.0;
    for (int k = 0; k < p->num_points; ++k) {
      nodes::PlanPoint& q = p->points[static_cast<std::size_t>(k)];
      const int64_t t = p->start_stamp_ns + k * dt_ns;
      if (k > 0) {
        for (int j = 0; j < sub; ++j) {
          const double a = accel(t - dt_ns + (2 * j + 1) * dt_ns / (2 * sub));
          ds += (dv + 0.5 * a * p->dt_s / sub) * p->dt_s / sub;
          dv += a * p->dt_s / sub;
        }
      }
      q.accel_mps2 += accel(t);
      q.speed_mps = std::max(0.0, q.speed_mps + dv);
      q.px_m += ds * std::cos(q.heading_rad);
      q.py_m += ds * std::sin(q.heading_rad);
    }
  }

 private:
  const SimOptions& o_;
  std::mt19937_64* rng_;
  int64_t t0_ns_;
  int64_t slot_ns_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::vector<double> noise_;
};

std::string unique_bus_name(int car) {
  static std::atomic<uint64_t> counter{0};
  return "mem:mpog-sim-" + std::to_string(counter.fetch_add(1)) + "-" + std::to_string(car);
}

// One car's stack: the three nodes, the tracker's end of the car's CAN bus and its VESC client.
template <int N>
struct CarStack {
  std::unique_ptr<hw::CanBus> bus;
  std::unique_ptr<hw::VescClient> vesc;
  std::unique_ptr<nodes::FarmNode<N>> farm;
  std::unique_ptr<nodes::PlannerNode<N>> planner;
  std::unique_ptr<nodes::TrackerNode> tracker;
  nodes::FarmParams farm_params;  // what a restarted node is built with
  nodes::PlannerNodeParams planner_params;
  nodes::TrackerParams tracker_params;
  bool fresh_state = false;
  int64_t last_tick_ns = -1;
};

// One merge of N cars (run_merge picks N from the scenario).
template <int N>
SimResult run_cars(const SimOptions& o, const MergeSetup& setup) {
  const ScenarioRates& rates = setup.scenario.rates;
  validate_rates(rates);
  MPOG_THROW_UNLESS(o.fault.car < N,
                    "the fault's car must be in [0, " << N - 1 << "], got " << o.fault.car);
  const ScenarioVehicle& vehicle = setup.scenario.vehicle;
  const double beta = std::isnan(o.beta) ? setup.beta : o.beta;
  const auto wall0 = std::chrono::steady_clock::now();
  // The stack's game of the scenario's cars (the farms' and the planners'), as the services build
  // it.
  const CarsSetup cars_game = cars_setup(setup.scenario);
  const CarProblem<N> problem(cars_game.params);
  std::mt19937_64 rng(o.seed);  // the perturbation's noise
  if (o.perturb == Perturbation::kAmbiguous) {
    const std::size_t z = strategy(o.strategy[kOther]).orders(problem.table(), kOther).size();
    MPOG_THROW_UNLESS(z == 2, "the ambiguous perturbation blends car 1's two modes; its strategy "
                                  << to_string(o.strategy[kOther]) << " solves " << z);
  }
  const std::vector<CarStart> starts = merge_starts(setup, o.randomize ? o.seed : 0);

  const int64_t plant_ns = to_ns(1.0 / rates.plant_hz);
  const int64_t state_ns = to_ns(1.0 / rates.state_hz);
  const int64_t policy_ns = to_ns(1.0 / rates.planner_hz);
  const int64_t ne_ns = to_ns(1.0 / rates.farm_hz);
  const int64_t tracker_fallback_ns = state_ns * 3 / 2;  // as mpog-tracker: 1.5 periods
  // Stamps must be > 0 (the nodes' checks): simulated time starts at 1 s.
  const int64_t t0 = 1'000'000'000;
  // The run's end: duration_s after the release (SimOptions::hold), at t0 without a hold.
  int64_t end_ns = o.hold ? t0 + to_ns(o.hold_timeout_s + o.duration_s) : t0 + to_ns(o.duration_s);

  // The plant: both cars on their lanes, each with an emulated VESC on its own mem: bus.
  sim::PlantConfig pc;
  pc.road = setup.road;
  pc.wheelbase_m = vehicle.wheelbase_m;
  pc.rate_hz = rates.plant_hz;
  pc.car_radius_m = vehicle.radius_m;
  std::vector<sim::PlantBus> plant_buses;
  std::array<CarStack<N>, N> cars;
  for (int i = 0; i < N; ++i) {
    const CarStart& start = starts[static_cast<std::size_t>(i)];
    sim::PlantCarConfig car;
    car.car_id = static_cast<uint8_t>(i);
    car.lane = start.lane;
    car.start_s_m = start.s_m;
    car.start_n_m = start.n_m;
    car.start_speed_mps = start.speed_mps;
    car.has_vesc = true;
    set_vesc(vehicle, setup.scenario.cars[static_cast<std::size_t>(i)].vesc_id, &car.vesc);
    set_vesc_timeout(vehicle, &car.vesc);
    pc.cars.push_back(car);
    const std::string uri = unique_bus_name(i);
    cars[static_cast<std::size_t>(i)].bus = hw::open_can_bus(uri);
    sim::PlantBus pb;
    pb.bus = hw::open_can_bus(uri);
    pb.cars = {i};
    plant_buses.push_back(std::move(pb));
  }
  sim::Plant plant(pc, t0);
  sim::PlantRunnerOptions ro;
  ro.state_rate_hz = rates.state_hz;
  ro.hold_until_commanded = o.hold;
  ro.hold_timeout_s = o.hold_timeout_s;
  sim::PlantRunner runner(&plant, std::move(plant_buses), ro);
  sim::PlantRunnerStats plant_stats;

  // Per car the stack's nodes, as the services build them (their default parameters).
  ManualClock clock;
  clock.set_ns(t0);
  // Steady time for the farms' solve statistics (solve_duration_ns): the one wall-clock figure.
  const runtime::MonotonicClock steady;
  ThreadPool pool(o.threads);
  for (int i = 0; i < N; ++i) {
    CarStack<N>& c = cars[static_cast<std::size_t>(i)];
    const hw::VescClientConfig vc = nodes::vesc_client_config(setup, i);
    c.bus->set_filters(hw::vesc_feedback_filters(vc.controller_id));
    c.vesc = std::make_unique<hw::VescClient>(c.bus.get(), vc, &clock);
    nodes::FarmParams fp = nodes::farm_params(cars_game, i);
    fp.strategy = o.strategy[i];
    fp.beta = beta;
    fp.fix_stopped_cars = o.fix_stopped_cars;
    fp.spread_first_solves = o.spread_first_solves;
    fp.tick_iterations = o.farm_tick_iterations;
    c.farm = std::make_unique<nodes::FarmNode<N>>(&problem, fp, &pool);
    c.farm_params = fp;
    nodes::PlannerNodeParams pp = nodes::planner_params(cars_game, i);
    pp.strategy = o.strategy[i];
    pp.inference = o.inference;
    pp.plan_delay_s = o.plan_delay_s;
    c.planner = std::make_unique<nodes::PlannerNode<N>>(&problem, pp);
    c.planner_params = pp;
    nodes::TrackerParams tp = nodes::tracker_params(setup, i);
    if (o.safety >= 0) tp.safety.enabled = o.safety == 1;
    tp.command_delay_s = o.command_delay_s;
    c.tracker = std::make_unique<nodes::TrackerNode>(tp, c.vesc.get(), &clock);
    c.tracker_params = tp;
  }

  nodes::RecorderParams rp;
  rp.car_radius_m = vehicle.radius_m;
  rp.freeze_speed_mps = o.freeze_speed_mps;
  rp.merged_margin_m = o.merged_margin_m;
  rp.num_cars = N;
  rp.order_keys = order_keys(cars_game.params);
  rp.oscillation_rate_hz = setup.scenario.rates.planner_hz;
  rp.oscillation_window_s = o.oscillation_window_s;
  rp.oscillation_min_hz = o.oscillation_min_hz;
  nodes::MergeRecorder recorder(setup.road, rp);

  Topic<nodes::VehicleState> states(to_ns(o.observation_latency_s));
  Topic<nodes::GameModes> modes(to_ns(o.modes_latency_s));
  Topic<nodes::EgoPlan> plans(to_ns(o.actuation_latency_s));
  Topic<nodes::Belief> beliefs(0);
  Topic<nodes::TrackerStatus> statuses(0);
  Perturber perturber(o, &rng, t0, policy_ns);
  std::array<uint32_t, N> state_seq{};
  std::array<double, N> last_zeta{};

  // The fault (SimOptions::fault): which of the faulted car's services are down, and when.
  const SimFault& fault = o.fault;
  const int fk = fault.car;
  const bool kill = fault.kind == FaultKind::kKillFarm || fault.kind == FaultKind::kKillPlanner ||
                    fault.kind == FaultKind::kKillTracker;
  // From the release (the run's t = 0); nothing is active before it.
  int64_t fault_at = INT64_MAX;
  int64_t fault_end = INT64_MAX;
  int64_t release_ns = -1;  // the run's t = 0: when the plant released the cars
  auto start_run = [&](int64_t t) {
    release_ns = t;
    end_ns = t + to_ns(o.duration_s);
    fault_at = t + to_ns(fault.at_s);
    fault_end = fault.kind == FaultKind::kNone ? INT64_MAX
                : kill ? (o.restart_s >= 0 ? fault_at + to_ns(o.restart_s) : INT64_MAX)
                       : fault_at + to_ns(fault.duration_s);
    perturber.start_at(t);
  };
  // The plant's wake-up at t: held (nothing moves) until every car's stack has commanded or the
  // hold's timeout, then released at that instant; a released plant integrates to t.
  const int64_t hold_end = t0 + to_ns(o.hold_timeout_s);
  auto pump = [&](int64_t t) {
    if (!runner.held()) {
      runner.pump(t, &plant_stats, nullptr);
      return;
    }
    if (runner.pump_held(t, &plant_stats, nullptr) || t >= hold_end) {
      runner.release(t, t0, &plant_stats);
      start_run(t);
    }
  };
  if (!runner.held()) start_run(t0);
  auto active = [&](FaultKind k, int64_t t) {
    return fault.kind == k && t >= fault_at && t < fault_end;
  };
  auto farm_down = [&](int k, int64_t t) {
    return k == fk && (active(FaultKind::kKillFarm, t) || active(FaultKind::kStopFarm, t));
  };
  auto planner_down = [&](int k, int64_t t) {
    return k == fk && (active(FaultKind::kKillPlanner, t) || active(FaultKind::kStopPlanner, t));
  };
  auto tracker_down = [&](int k, int64_t t) {
    return k == fk && active(FaultKind::kKillTracker, t);
  };
  auto cut_off = [&](int k, int64_t t) { return k == fk && active(FaultKind::kDdsBlackout, t); };
  bool restarted = false;
  int64_t lost = 0;
  int64_t stopped_ns = 0;  // when the faulted car stopped
  // A CAN outage: what is on the car's bus, either end, is lost.
  auto drain = [&](hw::CanBus* bus) {
    hw::CanFrame frame;
    while (bus->receive(&frame, hw::CanBus::kNoWait) == hw::CanStatus::kOk) ++lost;
  };
  auto can_out = [&](int64_t t) { return active(FaultKind::kCanOutage, t); };
  hw::CanBus* plant_end = runner.buses()[static_cast<std::size_t>(runner.bus_of(fk))].bus.get();

  SimResult r;
  double ne_ms_total = 0.0;
  if (o.record) r.trace.reserve(static_cast<size_t>(to_ns(o.duration_s) / policy_ns + 2));

  for (int64_t t = t0; t <= end_ns; t += plant_ns) {
    clock.set_ns(t);
    // Supervision: a killed service starts again as a new process would.
    if (kill && !restarted && t >= fault_end) {
      restarted = true;
      CarStack<N>& c = cars[static_cast<std::size_t>(fk)];
      if (fault.kind == FaultKind::kKillFarm) {
        c.farm = std::make_unique<nodes::FarmNode<N>>(&problem, c.farm_params, &pool);
      } else if (fault.kind == FaultKind::kKillPlanner) {
        c.planner = std::make_unique<nodes::PlannerNode<N>>(&problem, c.planner_params);
      } else {
        drain(c.bus.get());  // a new process's socket sees none of what came before
        c.tracker.reset();
        c.vesc = std::make_unique<hw::VescClient>(c.bus.get(), nodes::vesc_client_config(setup, fk),
                                                  &clock);
        c.tracker = std::make_unique<nodes::TrackerNode>(c.tracker_params, c.vesc.get(), &clock);
        c.last_tick_ns = -1;
      }
    }
    if (can_out(t)) drain(plant_end);
    // The plant: commands on the buses applied, whole steps to t, the VESCs' STATUS frames.
    pump(t);
    const int64_t since = t - t0;
    if (since % state_ns == 0) {
      for (int i = 0; i < N; ++i) {
        nodes::VehicleState s = plant.output(i);
        s.stamp_ns = t;
        s.seq = state_seq[static_cast<std::size_t>(i)]++;
        if (runner.held()) s.flags |= nodes::kStateHeld;
        states.publish(t, s);
      }
    }
    states.deliver(t, [&](const nodes::VehicleState& s) {
      recorder.on_state(s);
      for (int k = 0; k < N; ++k) {
        CarStack<N>& c = cars[static_cast<std::size_t>(k)];
        const bool off = cut_off(k, t);
        if (off || farm_down(k, t)) {
          ++lost;
        } else {
          c.farm->on_state(s, t);
        }
        if (off || planner_down(k, t)) {
          ++lost;
        } else {
          c.planner->on_state(s, t);
        }
        if (off || tracker_down(k, t)) {
          ++lost;
        } else if (c.tracker->on_state(s)) {
          c.fresh_state = true;
        }
      }
    });
    plans.deliver(t, [&](const nodes::EgoPlan& p) {
      recorder.on_plan(p);
      for (int k = 0; k < N; ++k) {
        if (tracker_down(k, t)) {
          lost += p.car_id == k ? 1 : 0;
          continue;
        }
        cars[static_cast<std::size_t>(k)].tracker->on_plan(p);
      }
    });
    modes.deliver(t, [&](const nodes::GameModes& m) {
      recorder.on_modes(m);
      if (planner_down(m.car_id, t)) {
        ++lost;
      } else {
        cars[m.car_id].planner->on_modes(m, t);
      }
    });
    if (can_out(t)) drain(cars[static_cast<std::size_t>(fk)].bus.get());
    // The trackers: a tick per new own state, or the fallback tick (mpog-tracker's loop).
    bool commanded = false;
    for (int k = 0; k < N; ++k) {
      CarStack<N>& c = cars[static_cast<std::size_t>(k)];
      if (tracker_down(k, t)) continue;
      if (!c.fresh_state && c.last_tick_ns >= 0 && t < c.last_tick_ns + tracker_fallback_ns) {
        continue;
      }
      c.fresh_state = false;
      c.last_tick_ns = t;
      c.tracker->tick();
      statuses.publish(t, c.tracker->status());
      commanded = true;
    }
    if (commanded) {
      if (can_out(t)) drain(plant_end);
      pump(t);  // the commands reach the VESCs now
    }
    // The farms and the planners at their rates, from what they have received.
    if (since % ne_ns == 0) {
      for (int k = 0; k < N; ++k) {
        CarStack<N>& c = cars[static_cast<std::size_t>(k)];
        if (farm_down(k, t) || !c.farm->tick(t, steady)) continue;
        const nodes::GameModes& m = c.farm->modes();
        ++r.ne_solves;
        ne_ms_total += static_cast<double>(m.solve_duration_ns) * 1e-6;
        for (int z = 0; z < m.num_modes; ++z) {
          const nodes::ModeSolution& ms = m.modes[static_cast<std::size_t>(z)];
          r.ne_iterations += ms.iterations;
          r.ne_recoveries += ms.recovered ? 1 : 0;
          r.invalid_modes += ms.valid ? 0 : 1;
        }
        modes.publish(t, m);
      }
    }
    const bool running = release_ns >= 0;  // the trace and the fault's effect from the release
    if (since % policy_ns == 0) {
      SimTick tick;
      for (int k = 0; k < N; ++k) {
        const std::size_t ks = static_cast<std::size_t>(k);
        CarStack<N>& c = cars[ks];
        const bool dead = planner_down(k, t);
        if (k == kOther && o.perturb == Perturbation::kAmbiguous && !dead) {
          std::array<double, kMaxModes> w{};
          w[0] = perturber.weight(t);
          w[1] = 1.0 - w[0];
          c.planner->impose_weights(w);
          tick.other_imposed_weight = w[0];
        }
        if (!dead && c.planner->tick(t)) {
          nodes::EgoPlan p = c.planner->plan();
          if (k == kOther &&
              (o.perturb == Perturbation::kSine || o.perturb == Perturbation::kNoise)) {
            perturber.apply(&p);
          }
          plans.publish(t, p);
          beliefs.publish(t, c.planner->belief());
        }
        const auto& b = c.planner->planner().belief();
        if (k < 2) {
          tick.belief_car0_first[ks] = b.num_modes() >= 2 ? b.probability(0) : NAN;
          tick.estimated_other_accel_mps2[ks] =
              c.planner->planner().estimated_control(1 - k)[car::kAccel];
        }
        if (k == 0) {
          tick.belief_modes = b.num_modes();
          if (b.num_modes() >= 2) tick.ego_log_odds = b.log_probability(0) - b.log_probability(1);
          const auto& ms = c.planner->planner().modes();
          for (int z = 0; z < ms.num_modes; ++z) {
            tick.ego_valid_modes += ms.valid[static_cast<std::size_t>(z)] ? 1 : 0;
          }
          for (int z = 0; z < b.num_modes(); ++z) {
            tick.ego_belief[static_cast<std::size_t>(z)] = b.probability(z);
          }
        }
        const CarState& x = plant.state(k);
        tick.x.segment<car::kStateDim>(CarDims<N>::state_offset(k)) = x;
        tick.accel_mps2[ks] = plant.output(k).accel_mps2;
        tick.steer_rate_radps[ks] =
            !running || r.trace.empty() ? 0.0 : (x[car::kZeta] - last_zeta[ks]) * rates.planner_hz;
        last_zeta[ks] = x[car::kZeta];
      }
      tick.t_s = static_cast<double>(t - release_ns) * 1e-9;
      for (int a = 0; a < N && running && r.first_collision_s < 0; ++a) {
        for (int b = a + 1; b < N; ++b) {
          const CarState& xa = plant.state(a);
          const CarState& xb = plant.state(b);
          if (std::hypot(xa[car::kPx] - xb[car::kPx], xa[car::kPy] - xb[car::kPy]) <
              mpog::vehicle::contact_distance_m(vehicle.radius_m)) {
            r.first_collision_s = tick.t_s;
            break;
          }
        }
      }
      // The fault's effect on its car: when it stopped, when it drove on after the fault ended.
      if (fault.kind != FaultKind::kNone && t >= fault_at) {
        const double v = plant.state(fk)[car::kV];
        if (!r.fault_stopped && v < kStoppedSpeedMps) {
          r.fault_stopped = true;
          r.fault_time_to_stop_s = static_cast<double>(t - fault_at) * 1e-9;
          stopped_ns = t;
        }
        // Driving on: from the later of the fault's end and the stop.
        if (r.fault_stopped && r.fault_time_to_recover_s < 0 && t >= fault_end &&
            v > kDrivingSpeedMps) {
          r.fault_time_to_recover_s =
              static_cast<double>(t - std::max(fault_end, stopped_ns)) * 1e-9;
        }
      }
      if (o.record && running) r.trace.push_back(tick);
    }
    beliefs.deliver(t, [&](const nodes::Belief& b) { recorder.on_belief(b); });
    statuses.deliver(t, [&](const nodes::TrackerStatus& s) {
      // A car cut off the network: its status reaches no one (the monitor is off its host too),
      // and the others' do not reach it.
      if (cut_off(s.car_id, t)) {
        lost += 3;
        return;
      }
      recorder.on_tracker_status(s);
      for (int k = 0; k < N; ++k) {
        CarStack<N>& c = cars[static_cast<std::size_t>(k)];
        if (k == s.car_id) continue;
        if (cut_off(k, t)) {
          lost += 2;
          continue;
        }
        if (!tracker_down(k, t)) c.tracker->on_peer_status(s);
        if (!farm_down(k, t)) c.farm->on_status(s, t);
        if (!planner_down(k, t)) c.planner->on_status(s, t);
      }
    });
  }

  const nodes::MergeOutcome out = recorder.outcome();
  r.success = out.success;
  r.collision = out.collision;
  r.freeze = out.freeze;
  r.merged = recorder.all_merged();
  r.num_cars = N;
  r.min_dist_m = out.min_dist_m;
  r.merge_order = out.merge_order;
  r.pass_order = out.pass_order;
  r.time_to_merge_s = out.time_to_merge_s;
  for (int k = 0; k < N; ++k) {
    r.accel_tv[static_cast<std::size_t>(k)] = out.accel_tv[static_cast<std::size_t>(k)];
    r.peak_jerk_mps3[static_cast<std::size_t>(k)] = out.peak_jerk_mps3[static_cast<std::size_t>(k)];
  }
  r.belief_modes = out.belief_modes;
  r.belief_final = out.belief_final;
  r.ego_dominant = out.ego_dominant;
  r.ego_oscillation = out.ego_oscillation;
  const nodes::GameModes& ego_modes = cars[0].farm->modes();
  for (int z = 0; z < ego_modes.num_modes; ++z) {
    r.valid_modes_final += ego_modes.modes[static_cast<std::size_t>(z)].valid ? 1 : 0;
  }
  for (const CarStack<N>& c : cars) {
    r.degenerate_updates += c.planner->planner().counters().degenerate_updates;
    r.bounded_estimates += c.planner->planner().counters().bounded_estimates;
    r.watchdog_stops += c.tracker->status().watchdog_stops;
    r.safety_overrides += c.tracker->status().safety_overrides;
  }
  r.fault_samples_lost = lost;
  r.hold_s = plant_stats.hold_s;
  r.hold_timed_out = plant_stats.hold_timed_out;
  if (fault.kind != FaultKind::kNone && !r.fault_stopped && end_ns >= fault_end) {
    r.fault_time_to_recover_s = 0.0;  // it never stopped
  }
  r.ne_solve_ms_mean = r.ne_solves > 0 ? ne_ms_total / static_cast<double>(r.ne_solves) : 0.0;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

}  // namespace

SimResult run_merge(const SimOptions& o) {
  validate(o);
  return run_merge(o, load_merge_setup(o.scenario));
}

SimResult run_merge(const SimOptions& o, const MergeSetup& setup) {
  validate(o);
  return with_num_cars(setup.num_cars(),
                       [&](auto cars) { return run_cars<decltype(cars)::value>(o, setup); });
}

bool write_trace_csv(const SimResult& result, const std::string& path, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    if (error != nullptr) *error = "cannot write " + path;
    return false;
  }
  // Cars 2.. of a scenario of more (their state and acceleration), and the ego's belief over its
  // modes, after the two-car columns.
  int modes = 0;
  for (const SimTick& k : result.trace) modes = std::max(modes, k.belief_modes);
  std::fprintf(f,
               "t_s,ego_px_m,ego_py_m,ego_v_mps,ego_theta_rad,ego_s_m,ego_n_m,other_px_m,"
               "other_py_m,other_v_mps,other_theta_rad,other_s_m,other_n_m,ego_accel_mps2,"
               "other_accel_mps2,ego_steer_rate_radps,other_steer_rate_radps,"
               "ego_belief_ego_first,other_belief_ego_first,ego_est_other_accel_mps2");
  for (int c = 2; c < result.num_cars; ++c) {
    std::fprintf(f,
                 ",car%d_px_m,car%d_py_m,car%d_v_mps,car%d_theta_rad,car%d_s_m,car%d_n_m,"
                 "car%d_accel_mps2",
                 c, c, c, c, c, c, c);
  }
  for (int z = 0; z < modes; ++z) std::fprintf(f, ",ego_belief_mode%d", z);
  std::fprintf(f, ",other_imposed_weight,ego_log_odds\n");
  for (const SimTick& k : result.trace) {
    const int a = 0, b = car::kStateDim;
    std::fprintf(f,
                 "%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,"
                 "%.5f,%.5f,%.6f,%.6f,%.5f",
                 k.t_s, k.x[a + car::kPx], k.x[a + car::kPy], k.x[a + car::kV],
                 k.x[a + car::kTheta], k.x[a + car::kS], k.x[a + car::kN], k.x[b + car::kPx],
                 k.x[b + car::kPy], k.x[b + car::kV], k.x[b + car::kTheta], k.x[b + car::kS],
                 k.x[b + car::kN], k.accel_mps2[0], k.accel_mps2[1], k.steer_rate_radps[0],
                 k.steer_rate_radps[1], k.belief_car0_first[0], k.belief_car0_first[1],
                 k.estimated_other_accel_mps2[0]);
    for (int c = 2; c < result.num_cars; ++c) {
      const int o = c * car::kStateDim;
      std::fprintf(f, ",%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f", k.x[o + car::kPx], k.x[o + car::kPy],
                   k.x[o + car::kV], k.x[o + car::kTheta], k.x[o + car::kS], k.x[o + car::kN],
                   k.accel_mps2[static_cast<std::size_t>(c)]);
    }
    for (int z = 0; z < modes; ++z) {
      std::fprintf(f, ",%.6f",
                   z < k.belief_modes ? k.ego_belief[static_cast<std::size_t>(z)] : NAN);
    }
    std::fprintf(f, ",%.6f,%.4f\n", k.other_imposed_weight, k.ego_log_odds);
  }
  std::fclose(f);
  return true;
}

MatrixResult run_matrix(const MatrixOptions& options) {
  MPOG_THROW_UNLESS(options.trials >= 1, "trials must be >= 1, got " << options.trials);
  MPOG_THROW_UNLESS(options.jobs >= 1, "jobs must be >= 1, got " << options.jobs);
  MPOG_THROW_UNLESS(!options.strategies.empty(), "the matrix needs at least one strategy");
  validate(options.base);
  const MergeSetup setup = load_merge_setup(options.base.scenario);
  MatrixResult m;
  m.strategies = options.strategies;
  m.trials = options.trials;
  const size_t S = options.strategies.size();
  const int trials = options.trials;
  m.cells.resize(S * S);
  for (MatrixCell& c : m.cells) c.runs.resize(static_cast<size_t>(trials));
  // One task per run; each writes only its own slot, so the order of completion does not matter.
  const int n = static_cast<int>(S * S) * trials;
  auto task = [&](int i) {
    const size_t cell = static_cast<size_t>(i / trials);
    const int trial = i % trials;
    SimOptions o = options.base;
    o.strategy[0] = options.strategies[cell / S];
    o.strategy[1] = options.strategies[cell % S];
    o.seed = options.seed * 1000003ULL + static_cast<uint64_t>(trial);
    o.record = false;
    m.cells[cell].runs[static_cast<size_t>(trial)] = run_merge(o, setup);
  };
  ThreadPool pool(options.jobs);
  pool.parallel_for(n, task);  // (each run's own state; the setup is shared read-only)
  for (MatrixCell& c : m.cells) {
    for (const SimResult& r : c.runs) {
      c.success += r.success ? 1.0 : 0.0;
      c.collision += r.collision ? 1.0 : 0.0;
      c.freeze += r.freeze ? 1.0 : 0.0;
    }
    c.success /= trials;
    c.collision /= trials;
    c.freeze /= trials;
  }
  return m;
}

namespace {
// Nearest-rank percentile of a sorted sample (-1 when empty).
double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return -1.0;
  const auto n = static_cast<double>(sorted.size());
  const auto rank = static_cast<std::size_t>(std::max(0.0, std::ceil(q * n) - 1.0));
  return sorted[std::min(rank, sorted.size() - 1)];
}
}  // namespace

FaultCampaignResult run_faults(const FaultCampaignOptions& options) {
  MPOG_THROW_UNLESS(options.trials >= 1, "trials must be >= 1, got " << options.trials);
  MPOG_THROW_UNLESS(options.jobs >= 1, "jobs must be >= 1, got " << options.jobs);
  MPOG_THROW_UNLESS(!options.kinds.empty() && !options.pairs.empty(),
                    "the campaign needs at least one fault kind and one strategy pair");
  for (const FaultKind k : options.kinds) {
    MPOG_THROW_UNLESS(k != FaultKind::kNone, "a campaign's fault kinds must not include none");
  }
  MPOG_THROW_UNLESS(options.at_min_s >= 0 && options.at_max_s >= options.at_min_s,
                    "fault times must satisfy 0 <= at_min_s <= at_max_s, got ["
                        << options.at_min_s << ", " << options.at_max_s << "]");
  MPOG_THROW_UNLESS(options.min_duration_s >= 0 && options.max_duration_s >= options.min_duration_s,
                    "fault durations must satisfy 0 <= min <= max, got ["
                        << options.min_duration_s << ", " << options.max_duration_s << "]");
  validate(options.base);
  const MergeSetup setup = load_merge_setup(options.base.scenario);
  const int per_kind = static_cast<int>(options.pairs.size()) * 2 * options.trials;
  const int n = static_cast<int>(options.kinds.size()) * per_kind;
  FaultCampaignResult out;
  out.trials.resize(static_cast<std::size_t>(n));
  // One task per trial; each writes only its own slot, so the result does not depend on jobs.
  auto task = [&](int i) {
    const int kind = i / per_kind;
    const int rest = i % per_kind;
    const int pair = rest / (2 * options.trials);
    const int car = (rest / options.trials) % 2;
    FaultTrial& tr = out.trials[static_cast<std::size_t>(i)];
    tr.kind = options.kinds[static_cast<std::size_t>(kind)];
    tr.pair = options.pairs[static_cast<std::size_t>(pair)];
    const uint64_t seed = options.seed * 1000003ULL + static_cast<uint64_t>(i);
    std::mt19937_64 g(seed ^ 0x5eed'f417'0000'0001ULL);
    std::uniform_real_distribution<double> at(options.at_min_s, options.at_max_s);
    std::uniform_real_distribution<double> len(options.min_duration_s, options.max_duration_s);
    tr.fault.kind = tr.kind;
    tr.fault.car = car;
    tr.fault.at_s = at(g);
    tr.fault.duration_s = len(g);
    SimOptions o = options.base;
    o.strategy[0] = tr.pair[0];
    o.strategy[1] = tr.pair[1];
    o.seed = seed;
    o.fault = tr.fault;
    o.record = false;
    tr.result = run_merge(o, setup);
  };
  ThreadPool pool(options.jobs);
  pool.parallel_for(n, task);
  for (const FaultKind k : options.kinds) {
    FaultKindSummary sum;
    sum.kind = k;
    std::vector<double> stop, recover;
    for (const FaultTrial& tr : out.trials) {
      if (tr.kind != k) continue;
      const SimResult& r = tr.result;
      ++sum.trials;
      const bool before =
          r.collision && r.first_collision_s >= 0 && r.first_collision_s < tr.fault.at_s;
      sum.collisions += r.collision && !before ? 1 : 0;
      sum.collisions_before += before ? 1 : 0;
      sum.recovered += !r.collision && r.merged ? 1 : 0;
      sum.safe_stops += !r.collision && !r.merged ? 1 : 0;
      sum.samples_lost += r.fault_samples_lost;
      if (r.fault_stopped) {
        ++sum.stopped;
        stop.push_back(r.fault_time_to_stop_s);
        if (r.fault_time_to_recover_s >= 0) recover.push_back(r.fault_time_to_recover_s);
      }
    }
    std::sort(stop.begin(), stop.end());
    std::sort(recover.begin(), recover.end());
    sum.time_to_stop_p50_s = percentile(stop, 0.5);
    sum.time_to_stop_p99_s = percentile(stop, 0.99);
    sum.time_to_recover_p50_s = percentile(recover, 0.5);
    sum.time_to_recover_p99_s = percentile(recover, 0.99);
    out.kinds.push_back(sum);
  }
  return out;
}

}  // namespace mpog
