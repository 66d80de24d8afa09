#include "sim/merge_sim.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <memory>
#include <random>

#include "common/check.h"
#include "common/thread_pool.h"

namespace mpog {

const char* to_string(Perturbation p) {
  switch (p) {
    case Perturbation::kNone:
      return "none";
    case Perturbation::kSine:
      return "sine";
    case Perturbation::kNoise:
      return "noise";
  }
  return "unknown";
}

void validate(const SimOptions& o) {
  MPOG_THROW_UNLESS(o.observation_latency_s >= 0,
                    "observation latency must be >= 0 s, got " << o.observation_latency_s);
  MPOG_THROW_UNLESS(o.actuation_latency_s >= 0,
                    "actuation latency must be >= 0 s, got " << o.actuation_latency_s);
  MPOG_THROW_UNLESS(o.duration_s > 0, "duration must be > 0 s, got " << o.duration_s);
  MPOG_THROW_UNLESS(o.ne_rate_hz > 0, "ne rate must be > 0 Hz, got " << o.ne_rate_hz);
  MPOG_THROW_UNLESS(
      o.policy_rate_hz >= o.ne_rate_hz,
      "policy rate " << o.policy_rate_hz << " Hz must be >= the NE rate " << o.ne_rate_hz << " Hz");
  MPOG_THROW_UNLESS(o.plant_rate_hz >= o.policy_rate_hz,
                    "plant rate " << o.plant_rate_hz << " Hz must be >= the policy rate "
                                  << o.policy_rate_hz << " Hz");
  MPOG_THROW_UNLESS(o.beta > 0 && std::isfinite(o.beta), "beta must be > 0, got " << o.beta);
  MPOG_THROW_UNLESS(o.perturb_amplitude_mps2 >= 0,
                    "perturbation amplitude must be >= 0, got " << o.perturb_amplitude_mps2);
  MPOG_THROW_UNLESS(o.start_distance_m > 0,
                    "start distance must be > 0 m, got " << o.start_distance_m);
  MPOG_THROW_UNLESS(o.start_speed_mps >= 0, "start speed must be >= 0, got " << o.start_speed_mps);
}

namespace {

// One car's planning stack: its own NE solver over its own modes, its belief and strategy.
struct Agent {
  Agent(const MergeProblem* problem, int car, Strategy s, const SimOptions& o, ThreadPool* pool)
      : init(&problem->scenario(), &problem->game(), problem->params(),
             strategy_num_modes(s) == 2
                 ? std::initializer_list<MergeModeKind>{strategy_mode_kind(s, car, 0),
                                                        strategy_mode_kind(s, car, 1)}
                 : std::initializer_list<MergeModeKind>{strategy_mode_kind(s, car, 0)}),
        solver(&problem->game(), &init, mode_options(s, o), pool),
        planner(problem, planner_params(car, s, o)) {}

  static ModeOptions mode_options(Strategy s, const SimOptions& o) {
    ModeOptions m;
    m.num_modes = strategy_num_modes(s);
    m.beta = o.beta;
    return m;
  }
  static PlannerParams planner_params(int car, Strategy s, const SimOptions& o) {
    PlannerParams p;
    p.car = car;
    p.strategy = s;
    p.inference = o.inference;
    return p;
  }

  MergeInitializer init;
  MultiModeSolver<MergeDims> solver;
  MergePlanner planner;
  bool solved_once = false;
  int64_t base_ns = 0;
};

int64_t to_ns(double s) {
  return static_cast<int64_t>(std::llround(s * 1e9));
}

}  // namespace

SimResult run_merge(const SimOptions& o, const MergeParams& params) {
  validate(o);
  MergeProblem problem(params);
  const MergeScenario& scenario = problem.scenario();
  const double dt_s = params.game.bicycle.dt_s;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);

  // Initial state around the symmetric start.
  MergeState x;
  for (int i = 0; i < 2; ++i) {
    const double d = o.start_distance_m + (o.randomize ? o.start_distance_jitter_m * unit(rng) : 0);
    const double v = o.start_speed_mps + (o.randomize ? o.start_speed_jitter_mps * unit(rng) : 0);
    x.segment<car::kStateDim>(MergeDims::state_offset(i)) =
        car_state_on_lane(scenario.lanes[i], scenario.merge_s_m - d, 0.0, v);
  }

  ThreadPool pool(1);
  std::unique_ptr<Agent> agents[2] = {
      std::make_unique<Agent>(&problem, 0, o.strategy[0], o, &pool),
      std::make_unique<Agent>(&problem, 1, o.strategy[1], o, &pool)};

  const int64_t plant_ns = to_ns(1.0 / o.plant_rate_hz);
  const int64_t policy_ns = to_ns(1.0 / o.policy_rate_hz);
  const int64_t ne_ns = to_ns(1.0 / o.ne_rate_hz);
  const int64_t end_ns = to_ns(o.duration_s);
  const int64_t obs_lat_ns = to_ns(o.observation_latency_s);
  const int64_t act_lat_ns = to_ns(o.actuation_latency_s);

  // History of true states (for observation latency) and pending commands (actuation latency).
  struct Stamped {
    int64_t t_ns;
    MergeState x;
  };
  std::deque<Stamped> history;
  struct Command {
    int64_t apply_ns;
    CarControl u;
  };
  std::deque<Command> pending[2];
  CarControl applied[2] = {CarControl::Zero(), CarControl::Zero()};
  double last_accel[2] = {0, 0};
  bool have_last_accel = false;
  // The previous observation each car saw (the NE solve starts from it).
  MergeState prev_obs[2];
  int64_t prev_obs_ns[2] = {-1, -1};

  SimResult r;
  r.min_dist_m = INFINITY;
  double pass_time[2] = {-1, -1};
  double ne_ms_total = 0.0;
  if (o.record) r.trace.reserve(static_cast<size_t>(end_ns / policy_ns + 2));

  const int o0 = MergeDims::state_offset(0), o1 = MergeDims::state_offset(1);
  auto observe_at = [&](int64_t t_ns, int64_t* t_obs) -> const MergeState& {
    // The latest recorded state at or before t_ns.
    const Stamped* best = &history.front();
    for (const Stamped& h : history) {
      if (h.t_ns <= t_ns) best = &h;
    }
    *t_obs = best->t_ns;
    return best->x;
  };

  for (int64_t t = 0; t <= end_ns; t += plant_ns) {
    history.push_back({t, x});
    while (!history.empty() && history.front().t_ns < t - obs_lat_ns - 2 * policy_ns) {
      history.pop_front();
    }
    // Metrics on the true state.
    const double dist =
        std::hypot(x[o0 + car::kPx] - x[o1 + car::kPx], x[o0 + car::kPy] - x[o1 + car::kPy]);
    r.min_dist_m = std::min(r.min_dist_m, dist);
    if (dist < 2.0 * o.car_radius_m) r.collision = true;
    for (int i = 0; i < 2; ++i) {
      const int oi = MergeDims::state_offset(i);
      const double s = x[oi + car::kS];
      if (pass_time[i] < 0 && s >= scenario.merge_s_m) pass_time[i] = t * 1e-9;
      if (s < scenario.merge_s_m && x[oi + car::kV] < o.freeze_speed_mps) r.freeze = true;
    }

    if (t % policy_ns == 0) {
      SimTick tick;
      for (int k = 0; k < 2; ++k) {
        Agent& a = *agents[k];
        int64_t t_obs = 0;
        const MergeState obs = observe_at(t - obs_lat_ns, &t_obs);
        // NE at its rate, from the previous observation (one policy period old).
        const bool due = !a.solved_once || t - a.base_ns >= ne_ns + policy_ns - 1;
        if (due) {
          const bool first = !a.solved_once || prev_obs_ns[k] < 0;
          const MergeState& base = first ? obs : prev_obs[k];
          const int64_t base_ns = first ? t_obs : prev_obs_ns[k];
          MergeState base_projected = base;
          for (int i = 0; i < 2; ++i) {
            const int oi = MergeDims::state_offset(i);
            CarState xi = base_projected.segment<car::kStateDim>(oi);
            problem.game().bicycle(i).project_onto_lane(&xi, xi[car::kS]);
            base_projected.segment<car::kStateDim>(oi) = xi;
          }
          const int shift = a.solved_once
                                ? static_cast<int>(std::llround(
                                      static_cast<double>(base_ns - a.base_ns) / (dt_s * 1e9)))
                                : 0;
          const auto t0 = std::chrono::steady_clock::now();
          a.solver.solve(base_projected, shift);
          ne_ms_total +=
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                  .count();
          ++r.ne_solves;
          ModeSet set;
          set.num_modes = a.solver.num_modes();
          for (int z = 0; z < set.num_modes; ++z) {
            set.modes[z] = &a.solver.mode(z).lq;
            set.valid[z] = a.solver.mode(z).valid;
            if (!set.valid[z]) ++r.invalid_modes;
            r.ne_iterations += a.solver.mode(z).report.iterations;
            r.ne_recoveries += a.solver.mode(z).recovered ? 1 : 0;
          }
          set.base_ns = base_ns;
          a.planner.set_modes(set);
          a.base_ns = base_ns;
          a.solved_once = true;
        }
        a.planner.observe(t_obs, obs);
        prev_obs[k] = obs;
        prev_obs_ns[k] = t_obs;
        const PlannerStep step = a.planner.act(t_obs);
        CarControl u = step.control;
        if (!step.ok) {
          u[car::kDzeta] = 0.0;
          u[car::kAccel] = params.costs[k].accel_min_bound_mps2;  // no plan: brake
        }
        if (k == kOther && o.perturb != Perturbation::kNone) {
          const double ts = t * 1e-9;
          u[car::kAccel] +=
              o.perturb == Perturbation::kSine
                  ? o.perturb_amplitude_mps2 * std::sin(2.0 * M_PI * o.perturb_frequency_hz * ts)
                  : o.perturb_amplitude_mps2 * normal(rng);
        }
        pending[k].push_back({t + act_lat_ns, u});
        const double b0 =
            a.planner.belief().num_modes() == 2 ? a.planner.belief().probability(0) : NAN;
        tick.belief_car0_first[k] = b0;
        tick.estimated_other_accel_mps2[k] = a.planner.estimated_other_control()[car::kAccel];
      }
      // Commands due now become the applied controls.
      for (int k = 0; k < 2; ++k) {
        while (!pending[k].empty() && pending[k].front().apply_ns <= t) {
          applied[k] = pending[k].front().u;
          pending[k].pop_front();
        }
      }
      for (int k = 0; k < 2; ++k) {
        const double a_now = applied[k][car::kAccel];
        if (have_last_accel) {
          const double da = std::abs(a_now - last_accel[k]);
          r.accel_tv[k] += da;
          r.peak_jerk_mps3[k] = std::max(r.peak_jerk_mps3[k], da / (policy_ns * 1e-9));
        }
        last_accel[k] = a_now;
        tick.accel_mps2[k] = a_now;
        tick.steer_rate_radps[k] = applied[k][car::kDzeta];
      }
      have_last_accel = true;
      tick.t_s = t * 1e-9;
      tick.x = x;
      if (o.record) r.trace.push_back(tick);
    }

    // The plant: integrate each car with its applied (zero-order-hold) control; cars do not
    // reverse.
    for (int i = 0; i < 2; ++i) {
      const int oi = MergeDims::state_offset(i);
      const CarState xi = x.segment<car::kStateDim>(oi);
      CarState xn;
      problem.game().bicycle(i).integrate(xi, applied[i], plant_ns * 1e-9, &xn);
      if (xn[car::kV] < 0.0) xn[car::kV] = 0.0;
      x.segment<car::kStateDim>(oi) = xn;
    }
  }

  r.degenerate_updates = agents[0]->planner.counters().degenerate_updates +
                         agents[1]->planner.counters().degenerate_updates;
  r.bounded_estimates = agents[0]->planner.counters().bounded_estimates +
                        agents[1]->planner.counters().bounded_estimates;
  r.ne_solve_ms_mean = r.ne_solves > 0 ? ne_ms_total / static_cast<double>(r.ne_solves) : 0.0;
  const auto& b = agents[0]->planner.belief();
  for (int z = 0; z < 2; ++z) r.belief_final[z] = z < b.num_modes() ? b.probability(z) : NAN;
  if (pass_time[0] >= 0 || pass_time[1] >= 0) {
    const double p0 = pass_time[0] < 0 ? INFINITY : pass_time[0];
    const double p1 = pass_time[1] < 0 ? INFINITY : pass_time[1];
    r.merge_order = p0 < p1 ? 1 : (p1 < p0 ? -1 : 0);
  }
  if (pass_time[0] >= 0 && pass_time[1] >= 0)
    r.time_to_merge_s = std::max(pass_time[0], pass_time[1]);
  bool merged = true;
  for (int i = 0; i < 2; ++i) {
    merged =
        merged && x[MergeDims::state_offset(i) + car::kS] >= scenario.merge_s_m + o.merged_margin_m;
  }
  r.success = merged && !r.collision && !r.freeze;
  return r;
}

bool write_trace_csv(const SimResult& result, const std::string& path, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    if (error != nullptr) *error = "cannot write " + path;
    return false;
  }
  std::fprintf(f,
               "t_s,ego_px_m,ego_py_m,ego_v_mps,ego_theta_rad,ego_s_m,ego_n_m,other_px_m,"
               "other_py_m,other_v_mps,other_theta_rad,other_s_m,other_n_m,ego_accel_mps2,"
               "other_accel_mps2,ego_steer_rate_radps,other_steer_rate_radps,"
               "ego_belief_ego_first,other_belief_ego_first,ego_est_other_accel_mps2\n");
  for (const SimTick& k : result.trace) {
    const int a = MergeDims::state_offset(0), b = MergeDims::state_offset(1);
    std::fprintf(f,
                 "%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,"
                 "%.5f,%.5f,%.6f,%.6f,%.5f\n",
                 k.t_s, k.x[a + car::kPx], k.x[a + car::kPy], k.x[a + car::kV],
                 k.x[a + car::kTheta], k.x[a + car::kS], k.x[a + car::kN], k.x[b + car::kPx],
                 k.x[b + car::kPy], k.x[b + car::kV], k.x[b + car::kTheta], k.x[b + car::kS],
                 k.x[b + car::kN], k.accel_mps2[0], k.accel_mps2[1], k.steer_rate_radps[0],
                 k.steer_rate_radps[1], k.belief_car0_first[0], k.belief_car0_first[1],
                 k.estimated_other_accel_mps2[0]);
  }
  std::fclose(f);
  return true;
}

MatrixResult run_matrix(const MatrixOptions& options) {
  MPOG_THROW_UNLESS(options.trials >= 1, "trials must be >= 1, got " << options.trials);
  MPOG_THROW_UNLESS(options.jobs >= 1, "jobs must be >= 1, got " << options.jobs);
  MPOG_THROW_UNLESS(!options.strategies.empty(), "the matrix needs at least one strategy");
  validate(options.base);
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
    m.cells[cell].runs[static_cast<size_t>(trial)] = run_merge(o);
  };
  ThreadPool pool(options.jobs);
  pool.parallel_for(n, task);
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

}  // namespace mpog
