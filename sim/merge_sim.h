// The closed-loop merge of the paper's Section V in one process, on the stack's own code: per car
// the same FarmNode, PlannerNode and TrackerNode that mpog-ne-farm, mpog-planner and mpog-tracker
// run (nodes/), the tracker driving the same emulated VESC over a mem: CAN bus, on the same Plant
// and PlantRunner::pump that mpog-plant runs (sim/plant.h), held at the start as mpog-plant
// --wait-commands holds them (PlantRunner::pump_held, SimOptions::hold), the outcome from the same
// MergeRecorder that mpog-monitor runs. Between them an in-process transport with a manual clock:
// simulated time, deterministic, at the stack's rates (plant 200 Hz, VehicleState 100 Hz, tracker
// per own state, planner 50 Hz, farm 10 Hz) with the stack's message contents, and optional
// per-topic latencies. Nothing here decides what a car does: that is the nodes' code.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/merge.h"
#include "common/merge_scenario.h"
#include "common/planner.h"
#include "nodes/merge_recorder.h"
#include "sim/plant_runner.h"

namespace mpog {

// kSine, kNoise: a(t) added to car 1's planned acceleration. kAmbiguous: car 1's planner weighs
// its own two modes by w(t) (mode 0, car 0 first) and 1 - w(t) instead of by its belief (below).
enum class Perturbation { kNone, kSine, kNoise, kAmbiguous };
const char* to_string(Perturbation p);

// One injected fault (issue "No collision under faults", docs/operations.md "Faults"): what the
// fault campaign (run_faults, deploy/faults.sh over the stack) injects into one car's stack.
//   kill_*: the service dies at at_s (kill -9): no ticks, nothing delivered; supervision restarts
//     it restart_s later as a new process would start (a new node: no state, cold solves).
//   stop_*: the service is paused for duration_s (SIGSTOP, then SIGCONT): no ticks, and what
//     would have reached it meanwhile is lost; then it goes on with its state.
//   can_outage: the car's CAN bus delivers nothing, either way, for duration_s.
//   dds_blackout: the car's host is cut off the network for duration_s: no VehicleState reaches
//     its services, its TrackerStatus reaches no one, the others' reach it not; on the host
//     (farm -> planner -> tracker) samples still flow.
enum class FaultKind {
  kNone,
  kKillFarm,
  kKillPlanner,
  kKillTracker,
  kStopFarm,
  kStopPlanner,
  kCanOutage,
  kDdsBlackout
};
inline constexpr int kNumFaultKinds = 8;
const char* to_string(FaultKind k);
std::optional<FaultKind> parse_fault_kind(const std::string& name);

struct SimFault {
  FaultKind kind = FaultKind::kNone;
  int car = 0;
  double at_s = 1.0;        // into the run
  double duration_s = 0.0;  // stop_*, can_outage, dds_blackout
};

struct SimOptions {
  // Each car's strategy: car 0 (the ego), car 1 (the other), and the further cars of a scenario
  // of more (merge3, merge4). Cars past the scenario's count are not read.
  std::array<Strategy, kMaxPlayers> strategy = {Strategy::kMpogames, Strategy::kMpogames,
                                                Strategy::kMpogames, Strategy::kMpogames};
  Inference inference = Inference::kMaxEnt;
  // Car 1's (the non-ego's) acceleration perturbed: its EgoPlans reach its tracker with a(t) added
  // to their accelerations and its integral (from the plan's start) to their speeds and positions,
  // so the car drives its plan plus a(t) (a driver or actuator that does not do what was planned).
  Perturbation perturb = Perturbation::kNone;
  double perturb_amplitude_mps2 = 1.0;  // sine amplitude, or the noise's std
  double perturb_frequency_hz = 1.0;    // the sine's, and the ambiguous weight's (f)
  // kAmbiguous (issue 13, the paper's Section V: "perturb the non-ego agent's controls slightly
  // such that there is large uncertainty regarding the non-ego agent's mode"): car 1's planner
  // applies the blend of its own two modes (from its own farm, the solutions it sees anyway) with
  // weight w(t) = 0.5 + a sin(2 pi f t) + e_k on mode 0 and 1 - w(t) on mode 1 (its QMDP control
  // over them, PlannerNode::impose_weights, rolled out into its plan as always), e_k Gaussian of
  // std perturb_weight_noise held per planner tick (seeded), w clipped to [0, 1]. a in [0, 0.5].
  double perturb_weight_amplitude = 0.25;
  double perturb_weight_noise = 0.0;
  double observation_latency_s = 0.0;  // VehicleState: plant -> farm, planner, tracker, recorder
  double actuation_latency_s = 0.0;    // EgoPlan: planner -> tracker
  double modes_latency_s = 0.0;        // GameModes: farm -> planner (the solve itself takes none)
  // Processing and actuation latency in the nodes themselves (nodes/delay_line.h), as the
  // services' plan_delay_ms / command_delay_ms: every planner's EgoPlans published plan_delay_s
  // after they were built (at its next tick from then: rounded up to whole planner periods), every
  // tracker's VESC commands sent command_delay_s after they were decided. In [0, T dt].
  double plan_delay_s = 0.0;
  double command_delay_s = 0.0;
  // The ego's acceleration oscillation (nodes::RecorderParams, sampled at the planner rate): the
  // window from the start and the lowest frequency of the band.
  double oscillation_window_s = nodes::RecorderParams{}.oscillation_window_s;
  double oscillation_min_hz = nodes::RecorderParams{}.oscillation_min_hz;
  // The scenario file (docs/scenarios.md): lanes, the cars' starts, horizon, dt, beta, the rates
  // (plant, VehicleState, planner, farm) and the vehicle (its radius decides a collision). The
  // strategies above replace the file's.
  std::string scenario = kDefaultScenario;
  uint64_t seed = 1;
  bool randomize = true;  // the starts jittered by the scenario's amplitudes from the seed
  double duration_s = 10.0;
  int threads = 1;                // the farms' thread pool (the result does not depend on it)
  double beta = NAN;              // the MaxEnt inverse temperature; NaN: the scenario's
  double freeze_speed_mps = 0.1;  // freeze: a car slower than this before its merge point
  SimFault fault;  // one fault (above); kill_planner without a restart: --kill-planner CAR:T
  // A killed service restarts this long after (launch.sh --restart-sec); < 0: never (launch.sh
  // --restart no).
  double restart_s = 1.0;
  // The trackers' safety layer: -1 the scenario's ([safety] enabled), 0 off, 1 on.
  int safety = -1;
  // The farms solve a car its own stack is stopping as a fixed obstacle (FarmParams::
  // fix_stopped_cars): false makes it a player as in the paper (the control run of the tests).
  bool fix_stopped_cars = true;
  // The farms spread their first solves over ticks (FarmParams::spread_first_solves), as the
  // stack's NE farm can (its key spread_first_solves) so that no tick waits for a whole cold solve.
  // Off by default here: the simulator's solves take no simulated time, so the modes exist at the
  // first tick; on, the first plans come a few farm ticks later, as on the stack (the hold below
  // keeps the cars at their starts meanwhile; docs/stack.md).
  bool spread_first_solves = false;
  // The farms' iteration budget per tick (FarmParams::tick_iterations, mpog-ne-farm's key
  // tick_iterations; 0: none).
  int farm_tick_iterations = 0;
  double merged_margin_m = 0.5;  // success: every car this far past the merge point
  bool record = true;            // keep the per-tick trace (CSV, plots, belief)
  // The plant holds the cars at their starts until every car's stack has sent its VESC a motor
  // command (its first plan reached its tracker), as mpog-plant --wait-commands does under
  // deploy/launch.sh (sim/plant_runner.h, the same code): the nodes run, the states carry
  // kStateHeld, nothing moves. The run (duration_s, the fault's at_s, the trace's t = 0, the
  // perturbation's phase, the recorder's outcome) counts from the release, as the stack's does.
  // At most hold_timeout_s, then the run starts anyway. false: the cars start at once, at speed,
  // before any plan (as the simulator did before it had the hold; mpog-sim --no-hold).
  bool hold = true;
  double hold_timeout_s = sim::kDefaultHoldTimeoutS;
};

// Throws std::invalid_argument naming the offending option.
void validate(const SimOptions& options);

// Every car's state, car k's at CarDims<N>::state_offset(k) = 8 k, whatever the run's N.
using SimJointState = CarDims<kMaxPlayers>::State;

struct SimTick {  // one per planner tick
  double t_s = 0.0;
  SimJointState x = SimJointState::Zero();             // true state (the plant's), every car
  std::array<double, kMaxPlayers> accel_mps2{};        // the plant's (what VehicleState carries)
  std::array<double, kMaxPlayers> steer_rate_radps{};  // the steering angle's change since then
  // Each of cars 0 and 1's belief in its mode 0 (two cars: that car 0 goes first; mpogames/ml;
  // NaN for a single mode).
  std::array<double, 2> belief_car0_first{};
  // Car 0's (the ego's) belief over its modes (belief_modes of them; GameModes' mode order).
  std::array<double, kMaxModes> ego_belief{};
  int belief_modes = 0;
  // Car 0's estimate of car 1's acceleration, car 1's of car 0's.
  std::array<double, 2> estimated_other_accel_mps2{};
  // kAmbiguous: the weight w(t) car 1's planner was given on its mode 0 this tick (else NaN).
  double other_imposed_weight = NAN;
  // Car 0's log-odds of its mode 0 against its mode 1, log b(0) - log b(1) (NaN for one mode):
  // the evidence without the rounding of the probabilities near 0 and 1.
  double ego_log_odds = NAN;
  // How many of car 0's modes are valid in its planner (an invalid mode's log-belief is the
  // floor, ModeBelief::kLogFloor: the log-odds then jumps by ~700, which is no evidence).
  int ego_valid_modes = 0;
};

struct SimResult {
  bool success = false;
  bool collision = false;
  bool freeze = false;
  bool merged = false;  // every car merged_margin_m past the merge point at the end
  int num_cars = 2;
  double min_dist_m = 0.0;        // over every pair of cars
  int merge_order = 0;            // +1 car 0 (ego) passed before car 1, -1 car 1 first, 0 undecided
  std::vector<int> pass_order;    // the cars in the order they passed the merge point
  double time_to_merge_s = -1.0;  // when the last car passed the merge point (-1: never)
  // Each car's total variation of its acceleration (VehicleState) and largest |change of
  // acceleration| / dt between samples.
  std::array<double, kMaxPlayers> accel_tv{};
  std::array<double, kMaxPlayers> peak_jerk_mps3{};
  // The ego's (car 0's) final belief over its modes (belief_modes of them; two cars: car 0
  // first, car 1 first).
  std::array<double, kMaxModes> belief_final{};
  int belief_modes = 0;
  // Car 0's farm's last solve: how many of its modes were valid (Z varies from solve to solve).
  int valid_modes_final = 0;
  double ne_solve_ms_mean = 0.0;  // wall time of a farm's solve (the one non-simulated figure)
  int64_t ne_solves = 0;
  int64_t ne_iterations = 0;  // iLQR iterations over every mode solve
  int64_t ne_recoveries = 0;  // warm starts that collapsed into another mode (re-solved cold)
  int64_t invalid_modes = 0;
  int64_t degenerate_updates = 0;
  int64_t bounded_estimates = 0;  // control estimates by bounded least squares (every car)
  int64_t watchdog_stops = 0;     // every tracker's latched stops
  // Car 0's acceleration oscillation (nodes::MergeOutcome): every frequency, and the band.
  nodes::DominantComponent ego_dominant;
  nodes::DominantComponent ego_oscillation;
  int64_t safety_overrides = 0;  // every tracker's safety-layer engagements
  // The fault's effect on its car (SimOptions::fault): whether the car stopped (< 0.05 m/s) after
  // the fault began and how long that took; how long after the fault ended (the restart, the end
  // of the pause or outage) it drove on again (> 0.5 m/s; 0 when it never stopped, -1 when it did
  // not drive on within the run); the samples and frames the fault lost.
  double first_collision_s = -1.0;  // when two cars first touched (planner ticks; -1: never)
  bool fault_stopped = false;
  double fault_time_to_stop_s = -1.0;
  double fault_time_to_recover_s = -1.0;
  int64_t fault_samples_lost = 0;
  // SimOptions::hold: how long the cars were held (simulated time), and whether the timeout ended
  // the hold before every car's stack commanded.
  double hold_s = 0.0;
  bool hold_timed_out = false;
  double wall_s = 0.0;         // wall time of the run
  std::vector<SimTick> trace;  // one per policy tick (when record)
};

// Runs one merge of options.scenario: its 2 to kMaxPlayers cars on the merge road, each car's
// nodes playing the scenario's game of N cars (CarProblem<N>). Deterministic for given options (the
// seed drives every random choice). Throws std::invalid_argument (options, rates that are no whole
// number of plant steps) or ScenarioError (the scenario).
SimResult run_merge(const SimOptions& options);
// The same with the scenario already loaded (options.scenario is not read).
SimResult run_merge(const SimOptions& options, const MergeSetup& setup);

// The per-tick trace as CSV (header + one row per tick).
bool write_trace_csv(const SimResult& result, const std::string& path, std::string* error);

// The paper's Table I: every ego x other pair of `strategies` over `trials` randomised starts.
// Trial n of every pair uses seed * 1000003 + n. The trials are independent runs, spread over
// `jobs` threads (the calling thread counts); the result does not depend on `jobs`.
struct MatrixOptions {
  std::vector<Strategy> strategies = {Strategy::kYield, Strategy::kNoYield, Strategy::kMl,
                                      Strategy::kMpogames};
  int trials = 10;
  uint64_t seed = 1;
  int jobs = 1;
  SimOptions base;  // every other option of the runs (strategies, seed and record are set)
};

struct MatrixCell {
  double success = 0.0;  // rates over the trials
  double collision = 0.0;
  double freeze = 0.0;
  std::vector<SimResult> runs;  // one per trial, in trial order (without traces)
};

struct MatrixResult {
  std::vector<Strategy> strategies;
  int trials = 0;
  std::vector<MatrixCell> cells;  // row-major: ego index * strategies.size() + other index
  const MatrixCell& cell(size_t ego, size_t other) const {
    return cells[ego * strategies.size() + other];
  }
};

// Throws std::invalid_argument naming the bad value (trials < 1, jobs < 1, no strategies).
MatrixResult run_matrix(const MatrixOptions& options);

// The fault campaign in the simulator: every kind x pair x car for `trials` trials each, the fault
// at a time uniform in [at_min_s, at_max_s] (the merge) and a duration uniform in [0.2, 2] s, both
// from the trial's seed (seed * 1000003 + trial index); the starts randomised from it too.
struct FaultCampaignOptions {
  std::vector<FaultKind> kinds = {FaultKind::kKillFarm,    FaultKind::kKillPlanner,
                                  FaultKind::kKillTracker, FaultKind::kStopFarm,
                                  FaultKind::kStopPlanner, FaultKind::kCanOutage,
                                  FaultKind::kDdsBlackout};
  std::vector<std::array<Strategy, 2>> pairs = {{Strategy::kMpogames, Strategy::kYield},
                                                {Strategy::kMpogames, Strategy::kMpogames},
                                                {Strategy::kMl, Strategy::kMl}};
  int trials = 10;  // per kind, pair and car
  uint64_t seed = 1;
  int jobs = 1;
  double at_min_s = 0.5;
  double at_max_s = 3.0;
  double min_duration_s = 0.2;
  double max_duration_s = 2.0;
  SimOptions base;  // duration, restart, scenario...; strategies, seed, fault, record are set
};

struct FaultTrial {
  FaultKind kind = FaultKind::kNone;
  std::array<Strategy, 2> pair{};
  SimFault fault;
  SimResult result;  // without its trace
};

struct FaultKindSummary {
  FaultKind kind = FaultKind::kNone;
  int trials = 0;
  int collisions = 0;         // the cars touched at or after the fault's time
  int collisions_before = 0;  // ... before it: not the fault's (the pair's own failure)
  int recovered = 0;   // both cars merged by the end, despite the fault (stops on the way count)
  int safe_stops = 0;  // no collision, not merged: a car stopped and stayed stopped
  int stopped = 0;     // trials in which the faulted car came to a stop
  double time_to_stop_p50_s = -1, time_to_stop_p99_s = -1;        // over the stopped
  double time_to_recover_p50_s = -1, time_to_recover_p99_s = -1;  // over those that drove on
  int64_t samples_lost = 0;
};

struct FaultCampaignResult {
  std::vector<FaultTrial> trials;  // kind-major, then pair, car, trial
  std::vector<FaultKindSummary> kinds;
};

// Throws std::invalid_argument naming the bad value.
FaultCampaignResult run_faults(const FaultCampaignOptions& options);

}  // namespace mpog
