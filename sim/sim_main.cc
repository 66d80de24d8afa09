// mpog-sim: in-process experiments with the game core.
//   mpog-sim modes [--distance M] [--speed V] [--beta B] [--threads N] [--json]
// solves the two local Nash equilibria of the merge (ego first, other first) from the symmetric
// start and prints, per mode, the solver's report, the merge order, the closest approach, each
// player's cost and MaxEnt value, and the prior over modes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "cli/app.h"
#include "common/car_setup.h"
#include "common/merge.h"
#include "common/qmdp.h"
#include "common/strategy.h"
#include "common/thread_pool.h"
#include "nodes/delay_line.h"
#include "runtime/runtime.h"
#include "sim/cli.h"
#include "sim/merge_sim.h"
#include "sim/orders_cmd.h"

namespace mpog {
namespace {

constexpr const char* kProgram = "mpog-sim";
// A scenario that does not load is a usage error (common/scenario.h keeps its own constant).
static_assert(kScenarioErrorExitCode == cli::kExitUsage);

struct ModesOptions {
  double distance_m = 3.0;
  double speed_mps = 2.0;
  double beta = 1.0;
  int threads = 2;
  bool json = false;
};

double min_distance_m(const Trajectory<MergeDims>& traj) {
  double best = INFINITY;
  for (const MergeState& x : traj.x) {
    const int a = MergeDims::state_offset(kEgo), b = MergeDims::state_offset(kOther);
    best = std::min(
        best, std::hypot(x[a + car::kPx] - x[b + car::kPx], x[a + car::kPy] - x[b + car::kPy]));
  }
  return best;
}

const char* label_name(int label) {
  return label == kEgoFirst ? "ego_first" : label == kOtherFirst ? "other_first" : "unknown";
}

int run_modes(const ModesOptions& o) {
  MergeProblem problem{MergeParams()};
  const MergeState x0 = problem.symmetric_start(o.distance_m, o.speed_mps);
  ThreadPool pool(o.threads);
  ModeOptions mo;
  mo.beta = o.beta;
  MultiModeSolver<MergeDims> modes(&problem.game(), &problem.initializer(), mo, &pool);
  const auto t0 = std::chrono::steady_clock::now();
  modes.solve(x0, 0);
  const double solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  const int Z = modes.num_modes();
  double sums[2] = {0, 0};
  double prior[2] = {0.5, 0.5};
  bool all_valid = true;
  for (int z = 0; z < Z; ++z) {
    all_valid = all_valid && modes.mode(z).valid;
    sums[z] = value_sum(modes.mode(z).lq, 0, x0);
  }
  if (all_valid) prior_from_values(sums, Z, o.beta, prior);

  if (o.json) {
    std::printf(
        "{\"distance_m\":%.6g,\"speed_mps\":%.6g,\"beta\":%.6g,\"threads\":%d,"
        "\"solve_ms\":%.4f,\"modes\":[",
        o.distance_m, o.speed_mps, o.beta, o.threads, solve_ms);
    for (int z = 0; z < Z; ++z) {
      const ModeResult<MergeDims>& m = modes.mode(z);
      const Trajectory<MergeDims>& n = m.lq.nominal;
      std::printf(
          "%s{\"mode\":%d,\"status\":\"%s\",\"lq_status\":\"%s\",\"iterations\":%d,"
          "\"order\":\"%s\",\"lead_m\":%.6g,\"min_dist_m\":%.6g,\"J\":[%.8g,%.8g],"
          "\"V\":[%.8g,%.8g],\"prior\":%.6g}",
          z == 0 ? "" : ",", z, to_string(m.report.status), to_string(m.lq_status),
          m.report.iterations, label_name(m.label), merge_lead_m(problem.scenario(), n.x.back()),
          min_distance_m(n), player_cost(problem.game(), kEgo, n),
          player_cost(problem.game(), kOther, n), m.lq.c[kEgo][0], m.lq.c[kOther][0], prior[z]);
    }
    std::printf("]}\n");
  } else {
    std::printf(
        "merge modes from the symmetric start: %.2f m before the merge at %.2f m/s, "
        "beta %.3g, %d thread(s): %.2f ms\n\n",
        o.distance_m, o.speed_mps, o.beta, o.threads, solve_ms);
    std::printf("%-5s %-12s %-10s %5s %-12s %8s %8s %10s %10s %10s %10s %6s\n", "mode", "status",
                "lq", "iters", "order", "lead_m", "dmin_m", "J_ego", "J_other", "V_ego", "V_other",
                "prior");
    for (int z = 0; z < Z; ++z) {
      const ModeResult<MergeDims>& m = modes.mode(z);
      const Trajectory<MergeDims>& n = m.lq.nominal;
      std::printf("%-5d %-12s %-10s %5d %-12s %8.3f %8.3f %10.4f %10.4f %10.4f %10.4f %6.3f\n", z,
                  to_string(m.report.status), to_string(m.lq_status), m.report.iterations,
                  label_name(m.label), merge_lead_m(problem.scenario(), n.x.back()),
                  min_distance_m(n), player_cost(problem.game(), kEgo, n),
                  player_cost(problem.game(), kOther, n), m.lq.c[kEgo][0], m.lq.c[kOther][0],
                  prior[z]);
    }
    std::printf(
        "\nlead_m: ego's progress past the merge point minus the other's, at the horizon's"
        " end\n(> 0: the ego went first). J: each car's own cost along the nominal; V: its"
        " MaxEnt value\nat the start (includes the entropy terms); prior ∝ exp(-beta (V_ego"
        " + V_other)).\n");
  }
  return all_valid ? 0 : 1;
}

Strategy parse_strategy_or_exit(const std::string& flag, const char* text) {
  if (text == nullptr) cli::usage_error(kProgram, flag + " needs a strategy");
  const std::optional<Strategy> s = parse_strategy(text);
  if (!s) {
    cli::usage_error(kProgram,
                     flag + ": unknown strategy '" + text + "' (one of " + strategy_names() + ")");
  }
  return *s;
}

// A JSON array of n numbers in format `fmt` (a non-finite one as -1).
std::string fmt_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

std::string json_list(const double* v, int n, const char* fmt) {
  std::string out = "[";
  char buf[64];
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof(buf), fmt, std::isfinite(v[i]) ? v[i] : -1.0);
    out += (i == 0 ? "" : ",") + std::string(buf);
  }
  return out + "]";
}

void print_merge_json(const SimResult& r, const std::vector<std::string>& mode_keys) {
  // The ego's belief over its modes (two entries, -1, for a single-mode ego as before).
  const std::string belief = r.belief_modes >= 2
                                 ? json_list(r.belief_final.data(), r.belief_modes, "%.6f")
                                 : std::string("[-1.000000,-1.000000]");
  std::string pass = "[";
  for (std::size_t i = 0; i < r.pass_order.size(); ++i) {
    pass += (i == 0 ? "" : ",") + std::to_string(r.pass_order[i]);
  }
  pass += "]";
  std::string keys = "[";
  for (std::size_t i = 0; i < mode_keys.size(); ++i) {
    keys += (i == 0 ? "\"" : ",\"") + mode_keys[i] + "\"";
  }
  keys += "]";
  const char* order = r.merge_order > 0   ? "\"ego_first\""
                      : r.merge_order < 0 ? "\"other_first\""
                                          : "null";
  std::printf(
      "{\"success\":%s,\"collision\":%s,\"freeze\":%s,\"min_dist_m\":%.4f,"
      "\"merge_order\":%s,\"time_to_merge_s\":%s,\"ego_accel_tv\":%.4f,"
      "\"other_accel_tv\":%.4f,\"ego_peak_jerk_mps3\":%.3f,\"other_peak_jerk_mps3\":%.3f,"
      "\"belief_final\":%s,\"ne_solves\":%lld,\"ne_solve_ms_mean\":%.3f,"
      "\"ne_iterations\":%lld,\"ne_recoveries\":%lld,\"degenerate_updates\":%lld,"
      "\"bounded_estimates\":%lld,\"watchdog_stops\":%lld,\"safety_overrides\":%lld,"
      "\"fault\":{\"stopped\":%s,\"time_to_stop_s\":%.3f,\"time_to_recover_s\":%.3f,"
      "\"samples_lost\":%lld},\"num_cars\":%d,\"pass_order\":%s,\"accel_tv\":%s,"
      "\"peak_jerk_mps3\":%s,\"num_modes\":%d,\"valid_modes_final\":%d,\"mode_orders\":%s,"
      "\"ego_dominant_amplitude_mps2\":%.6g,\"ego_dominant_frequency_hz\":%.4g,"
      "\"ego_oscillation_amplitude_mps2\":%.6g,\"ego_oscillation_frequency_hz\":%.4g,"
      "\"hold_s\":%.3f,\"hold_timed_out\":%s}\n",
      r.success ? "true" : "false", r.collision ? "true" : "false", r.freeze ? "true" : "false",
      r.min_dist_m, order,
      r.time_to_merge_s < 0 ? "null" : std::to_string(r.time_to_merge_s).c_str(), r.accel_tv[0],
      r.accel_tv[1], r.peak_jerk_mps3[0], r.peak_jerk_mps3[1], belief.c_str(),
      static_cast<long long>(r.ne_solves), r.ne_solve_ms_mean,
      static_cast<long long>(r.ne_iterations), static_cast<long long>(r.ne_recoveries),
      static_cast<long long>(r.degenerate_updates), static_cast<long long>(r.bounded_estimates),
      static_cast<long long>(r.watchdog_stops), static_cast<long long>(r.safety_overrides),
      r.fault_stopped ? "true" : "false", r.fault_time_to_stop_s, r.fault_time_to_recover_s,
      static_cast<long long>(r.fault_samples_lost), r.num_cars, pass.c_str(),
      json_list(r.accel_tv.data(), r.num_cars, "%.4f").c_str(),
      json_list(r.peak_jerk_mps3.data(), r.num_cars, "%.3f").c_str(),
      static_cast<int>(mode_keys.size()), r.valid_modes_final, keys.c_str(),
      r.ego_dominant.amplitude, r.ego_dominant.frequency_hz, r.ego_oscillation.amplitude,
      r.ego_oscillation.frequency_hz, r.hold_s, r.hold_timed_out ? "true" : "false");
}

// The order key of each of car 0's modes (its strategy's passing orders of the scenario's
// table: "merge:0<2<1"; "neutral" for a neutral start), for the belief plot's legend.
std::vector<std::string> ego_mode_keys(const MergeSetup& setup, Strategy ego) {
  const ModeTable table = mode_table(cars_setup(setup.scenario).params);
  std::vector<std::string> keys;
  for (const int m : strategy(ego).orders(table, 0)) {
    keys.push_back(m == kNeutralOrder ? "neutral" : table.key(m));
  }
  return keys;
}

bool write_plots(const SimResult& r, const std::string& dir, const std::string& csv,
                 const std::vector<std::string>& mode_keys) {
  const std::string script = dir + "/plot.gp";
  std::FILE* f = std::fopen(script.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "set datafile separator ','\nset terminal pngcairo size 1000,700\nset key outside\n"
               "set output '%s/trajectories.png'\nset size ratio -1\nset title 'Trajectories "
               "(gold: ego, car 0; red: other, car 1)'\nset xlabel 'x [m]'\nset ylabel 'y [m]'\n"
               "plot '%s' every ::1 using 2:3 with lines lw 2 lc rgb '#a29120' title 'ego', \\\n"
               "     '' every 25::1 using 2:3:(0.25) with circles lc rgb '#a29120' notitle, \\\n"
               "     '' every ::1 using 8:9 with lines lw 2 lc rgb '#f5494e' title 'other', \\\n"
               "     '' every 25::1 using 8:9:(0.25) with circles lc rgb '#f5494e' notitle\n"
               "set size noratio\nset output '%s/belief.png'\nset title 'Inferred probability "
               "that the ego goes first'\nset xlabel 't [s]'\nset ylabel 'P(ego first)'\n"
               "set yrange [-0.05:1.05]\nplot '%s' every ::1 using 1:18 with lines lw 2 title "
               "'ego''s belief', '' every ::1 using 1:19 with lines lw 2 title 'other''s belief'\n"
               "set autoscale y\nset output '%s/accelerations.png'\nset title 'Applied "
               "accelerations'\nset ylabel 'a [m/s^2]'\nplot '%s' every ::1 using 1:14 with lines "
               "lw 2 lc rgb '#a29120' title 'ego', '' every ::1 using 1:15 with lines lw 2 lc rgb "
               "'#f5494e' title 'other'\n",
               dir.c_str(), csv.c_str(), dir.c_str(), csv.c_str(), dir.c_str(), csv.c_str());
  // Cars 2.. (merge3, merge4) and car 0's belief over its modes (write_trace_csv's columns).
  int modes = 0;
  for (const SimTick& k : r.trace) modes = std::max(modes, k.belief_modes);
  if (r.num_cars > 2) {
    std::fprintf(f,
                 "set output '%s/trajectories_all.png'\nset size ratio -1\nset autoscale y\n"
                 "set title 'Trajectories of every car'\nset xlabel 'x [m]'\nset ylabel 'y [m]'\n"
                 "plot '%s' every ::1 using 2:3 with lines lw 2 title 'car 0', '' every ::1 "
                 "using 8:9 with lines lw 2 title 'car 1'",
                 dir.c_str(), csv.c_str());
    for (int c = 2; c < r.num_cars; ++c) {
      const int col = 21 + 7 * (c - 2);
      std::fprintf(f, ", '' every ::1 using %d:%d with lines lw 2 title 'car %d'", col, col + 1, c);
    }
    std::fprintf(f, "\nset size noratio\n");
  }
  if (modes > 0) {
    std::fprintf(f,
                 "set output '%s/belief_modes.png'\nset title \"Car 0's belief over its modes\"\n"
                 "set xlabel 't [s]'\nset ylabel 'P(mode)'\nset yrange [-0.05:1.05]\nplot ",
                 dir.c_str());
    const int first = 21 + 7 * std::max(0, r.num_cars - 2);
    for (int z = 0; z < modes; ++z) {
      const std::string title = static_cast<std::size_t>(z) < mode_keys.size()
                                    ? mode_keys[static_cast<std::size_t>(z)]
                                    : "mode " + std::to_string(z);
      std::fprintf(f, "%s'%s' every ::1 using 1:%d with lines lw 2 title '%s'", z == 0 ? "" : ", ",
                   csv.c_str(), first + z, title.c_str());
    }
    std::fprintf(f, "\n");
  }
  std::fclose(f);
  const std::string cmd = "gnuplot '" + script + "'";
  return std::system(cmd.c_str()) == 0;
}

// The ambiguous perturbation's weight amplitude a: a usage error outside [0, 0.5] (w = 0.5 +
// a sin(2 pi f t) must stay a weight).
double parse_weight_amplitude(const std::string& flag, const char* text) {
  const double a = cli::parse_double(kProgram, flag, text);
  if (a < 0 || a > 0.5) {
    cli::usage_error(kProgram, flag + " must be in [0, 0.5], got " + std::string(text));
  }
  return a;
}

// The ambiguous perturbation blends the other car's two modes: a usage error for a strategy of
// another number of modes (the single-NE ones).
void check_ambiguous_other(const MergeSetup& setup, Strategy other) {
  const ModeTable table = mode_table(cars_setup(setup.scenario).params);
  const std::size_t z = strategy(other).orders(table, kOther).size();
  if (z != 2) {
    cli::usage_error(kProgram, std::string("--perturb ambiguous blends the other car's two modes; "
                                           "its strategy ") +
                                   to_string(other) + " solves " + std::to_string(z));
  }
}

// A list of EGO-OTHER strategy pairs (faults --pairs, study latency --pairs), or a usage error.
std::vector<std::array<Strategy, 2>> parse_pairs_or_exit(const std::string& flag,
                                                         const char* next) {
  if (next == nullptr) cli::usage_error(kProgram, flag + " needs a list of EGO-OTHER");
  std::vector<std::array<Strategy, 2>> pairs;
  const std::string list = next;
  std::size_t from = 0;
  for (;;) {
    const std::size_t c = list.find(',', from);
    const std::string pair = list.substr(from, c == std::string::npos ? c : c - from);
    const std::size_t dash = pair.find('-');
    const auto ego =
        dash == std::string::npos ? std::nullopt : parse_strategy(pair.substr(0, dash));
    const auto other =
        dash == std::string::npos ? std::nullopt : parse_strategy(pair.substr(dash + 1));
    if (!ego || !other) {
      cli::usage_error(kProgram, flag + ": expected EGO-OTHER strategies (" + strategy_names() +
                                     "), got '" + pair + "'");
    }
    pairs.push_back({*ego, *other});
    if (c == std::string::npos) break;
    from = c + 1;
  }
  return pairs;
}

// --planner-delay-ms D, --actuation-delay-ms D (merge, matrix, study): the nodes' plan and
// command delays (SimOptions::plan_delay_s, command_delay_s).
void add_delay_options(CLI::App& app, SimOptions* o) {
  cli::value(app, "--planner-delay-ms", "D",
             "every planner publishes each plan D ms after it built it (its next tick from then); "
             "in [0, the horizon T dt]",
             [o](const std::string& a, const char* next) {
               o->plan_delay_s = cli::parse_double(kProgram, a, next) * 1e-3;
             });
  cli::value(app, "--actuation-delay-ms", "D",
             "every tracker's VESC commands sent D ms late; in [0, the horizon T dt]",
             [o](const std::string& a, const char* next) {
               o->command_delay_s = cli::parse_double(kProgram, a, next) * 1e-3;
             });
}

// --no-hold (merge, matrix, faults, study): SimOptions::hold off.
void add_hold_option(CLI::App& app, SimOptions* o) {
  cli::flag(app, "--no-hold",
            "start the cars at once, at speed, before any plan (default: the plant holds them "
            "until every car's stack has commanded, as mpog-plant --wait-commands under "
            "deploy/launch.sh; the run counts from the release)",
            [o] { o->hold = false; });
}

// Exits 2 naming the value when a delay is negative or longer than the scenario's horizon.
void check_delays(const MergeSetup& setup, const SimOptions& o) {
  const double horizon_s = setup.scenario.horizon * setup.scenario.dt_s;
  const std::string p = nodes::delay_error("--planner-delay-ms", o.plan_delay_s, horizon_s);
  const std::string a = nodes::delay_error("--actuation-delay-ms", o.command_delay_s, horizon_s);
  if (!p.empty() || !a.empty()) cli::usage_error(kProgram, p.empty() ? a : p);
}

int main_merge(int argc, char** argv) {
  SimOptions o;
  bool json = false;
  std::string csv, plot_dir;
  std::vector<std::pair<int, Strategy>> car_strategies;  // --ego, --other, --strategy, in order
  auto app = cli::make_app(
      "mpog-sim merge",
      "One closed-loop merge on the stack's own nodes (farm, planner, tracker; the plant with its "
      "emulated VESCs) of the scenario's 2 to 4 cars. Each car runs its own strategy, NE solves "
      "(farm 10 Hz), belief (planner 50 Hz) and tracker (per state, 100 Hz); the dynamics at 200 "
      "Hz.");
  cli::value(*app, "--ego", "S",
             "car 0's strategy (mpogames, ml, noinf, yield or noyield; default: the scenario's)",
             [&](const std::string& a, const char* next) {
               car_strategies.emplace_back(0, parse_strategy_or_exit(a, next));
             });
  cli::value(*app, "--other", "S", "car 1's strategy (default: the scenario's)",
             [&](const std::string& a, const char* next) {
               car_strategies.emplace_back(1, parse_strategy_or_exit(a, next));
             });
  cli::value(*app, "--strategy", "CAR:S", "car CAR's strategy (any car; repeatable)",
             [&](const std::string& a, const char* next) {
               const std::string v = next;
               const std::size_t colon = v.find(':');
               if (colon == std::string::npos) {
                 cli::usage_error(kProgram, "--strategy: expected CAR:NAME, got '" + v + "'");
               }
               const std::string car = v.substr(0, colon);
               const int k = static_cast<int>(cli::to_int(car, 0, kMaxPlayers - 1));
               car_strategies.emplace_back(k, parse_strategy_or_exit(a, v.c_str() + colon + 1));
             });
  cli::value(*app, "--perturb", "none|sine|noise|ambiguous",
             "perturb the other car's acceleration: a sine, Gaussian noise per planner tick, or "
             "(ambiguous) its planner applies the blend of its own two modes with weight w(t) = "
             "0.5 + a sin(2 pi f t) (+ noise) on mode 0",
             [&](const std::string&, const char* next) {
               const std::string v = next;
               if (v == "none")
                 o.perturb = Perturbation::kNone;
               else if (v == "sine")
                 o.perturb = Perturbation::kSine;
               else if (v == "noise")
                 o.perturb = Perturbation::kNoise;
               else if (v == "ambiguous")
                 o.perturb = Perturbation::kAmbiguous;
               else
                 cli::usage_error(kProgram, "--perturb: unknown value '" + v +
                                                "' (none, sine, noise, ambiguous)");
             });
  cli::value(*app, "--perturb-weight-amplitude", "A",
             "ambiguous: the weight amplitude a, in [0, 0.5] (default 0.25)",
             [&](const std::string& a, const char* next) {
               o.perturb_weight_amplitude = parse_weight_amplitude(a, next);
             });
  cli::value(*app, "--perturb-weight-noise", "S",
             "ambiguous: std of Gaussian noise on w per planner tick (default 0)",
             [&](const std::string& a, const char* next) {
               o.perturb_weight_noise = cli::parse_double(kProgram, a, next);
               if (o.perturb_weight_noise < 0) {
                 cli::usage_error(kProgram,
                                  "--perturb-weight-noise must be >= 0, got " + std::string(next));
               }
             });
  cli::value(*app, "--perturb-amplitude", "A",
             "the sine's amplitude / the noise's std in m/s^2 (default 1)",
             [&](const std::string& a, const char* next) {
               o.perturb_amplitude_mps2 = cli::parse_double(kProgram, a, next);
               if (o.perturb_amplitude_mps2 < 0) {
                 cli::usage_error(kProgram,
                                  "--perturb-amplitude must be >= 0, got " + std::string(next));
               }
             });
  cli::value(*app, "--perturb-frequency", "F",
             "the sine's frequency in Hz (default 1; also ambiguous's f)",
             [&](const std::string& a, const char* next) {
               o.perturb_frequency_hz = cli::parse_double(kProgram, a, next);
               if (o.perturb_frequency_hz < 0) {
                 cli::usage_error(kProgram,
                                  "--perturb-frequency must be >= 0, got " + std::string(next));
               }
             });
  add_delay_options(*app, &o);
  add_hold_option(*app, &o);
  cli::value(*app, "--latency-ms", "L", "VehicleState and EgoPlan latency, each L ms",
             [&](const std::string& a, const char* next) {
               const double l = cli::parse_double(kProgram, a, next);
               if (l < 0)
                 cli::usage_error(kProgram, "--latency-ms must be >= 0, got " + std::string(next));
               o.observation_latency_s = o.actuation_latency_s = l * 1e-3;
             });
  cli::value(*app, "--seed", "N", "randomises the start around the symmetric one (default 1)",
             [&](const std::string&, const char* next) {
               const long s = cli::to_int(next);
               if (s < 0)
                 cli::usage_error(kProgram, "--seed must be >= 0, got " + std::string(next));
               o.seed = static_cast<uint64_t>(s);
             });
  cli::value(*app, "--inference", "maxent|naive", "the planners' belief update (default maxent)",
             [&](const std::string&, const char* next) {
               const std::string v = next;
               if (v == "maxent")
                 o.inference = Inference::kMaxEnt;
               else if (v == "naive")
                 o.inference = Inference::kNaive;
               else
                 cli::usage_error(kProgram,
                                  "--inference: unknown value '" + v + "' (maxent, naive)");
             });
  cli::flag(*app, "--symmetric", "start exactly symmetric (no randomisation)",
            [&] { o.randomize = false; });
  cli::value(*app, "--scenario", "NAME|PATH",
             "the scenario file (a NAME of deploy/scenarios or a PATH, docs/scenarios.md): lanes, "
             "the cars' starts and strategies, horizon, dt, beta, the stack's rates, the vehicle "
             "(default merge2)",
             [&](const std::string&, const char* next) { o.scenario = next; });
  cli::value(*app, "--kill-planner", "CAR:T",
             "car CAR's planner dies T s in: its tracker's watchdog stops it",
             [&](const std::string& a, const char* next) {
               const std::string v = next;
               const std::size_t colon = v.find(':');
               const std::string car = v.substr(0, colon);
               if (colon == std::string::npos || car.size() != 1 || car[0] < '0' ||
                   car[0] >= '0' + kMaxPlayers) {
                 cli::usage_error(kProgram, "--kill-planner: expected CAR:T with CAR 0 to " +
                                                std::to_string(kMaxPlayers - 1) + ", got '" + v +
                                                "'");
               }
               const std::string t = v.substr(colon + 1);
               const double ts = cli::parse_double(kProgram, a, t.c_str());
               if (!(ts >= 0))
                 cli::usage_error(kProgram, "--kill-planner: T must be >= 0, got '" + t + "'");
               o.fault.kind = FaultKind::kKillPlanner;  // dies for good: its tracker stops the car
               o.fault.car = car[0] - '0';
               o.fault.at_s = ts;
               o.restart_s = -1.0;
             });
  cli::value(*app, "--safety", "on|off",
             "the trackers' safety layer (default: the scenario's [safety])",
             [&](const std::string&, const char* next) {
               const std::string v = next;
               if (v == "on") {
                 o.safety = 1;
               } else if (v == "off") {
                 o.safety = 0;
               } else {
                 cli::usage_error(kProgram, "--safety: expected on or off, got '" + v + "'");
               }
             });
  cli::value(
      *app, "--fault", "KIND:CAR:T[:D]",
      "one fault (a kind of the faults command's --kinds) on car CAR at T s for D s",
      [&](const std::string& a, const char* next) {
        const std::string v = next;
        std::vector<std::string> parts;
        std::size_t from = 0;
        for (std::size_t c = v.find(':');; c = v.find(':', from)) {
          parts.push_back(v.substr(from, c == std::string::npos ? std::string::npos : c - from));
          if (c == std::string::npos) break;
          from = c + 1;
        }
        const auto kind = parts.empty() ? std::nullopt : parse_fault_kind(parts[0]);
        const bool car_ok = parts.size() >= 2 && parts[1].size() == 1 && parts[1][0] >= '0' &&
                            parts[1][0] < '0' + kMaxPlayers;
        if (!kind || *kind == FaultKind::kNone || parts.size() < 3 || parts.size() > 4 || !car_ok) {
          cli::usage_error(kProgram,
                           "--fault: expected KIND:CAR:T[:D] (KIND kill_farm, ..., "
                           "dds_blackout; CAR 0 to " +
                               std::to_string(kMaxPlayers - 1) + "), got '" + v + "'");
        }
        o.fault.kind = *kind;
        o.fault.car = parts[1][0] - '0';
        o.fault.at_s = cli::parse_double(kProgram, a, parts[2].c_str());
        o.fault.duration_s =
            parts.size() == 4 ? cli::parse_double(kProgram, a, parts[3].c_str()) : 0;
      });
  cli::value(*app, "--restart-s", "S",
             "the restart delay of a killed service (default 1; < 0: never)",
             [&](const std::string& a, const char* next) {
               o.restart_s = cli::parse_double(kProgram, a, next);
             });
  cli::value(*app, "--fixed-obstacles", "on|off",
             "the farms solve a car its stack is stopping as a fixed obstacle (default on; off: a "
             "player, as in the paper)",
             [&](const std::string&, const char* next) {
               const std::string v = next;
               if (v != "on" && v != "off") {
                 cli::usage_error(kProgram,
                                  "--fixed-obstacles: expected on or off, got '" + v + "'");
               }
               o.fix_stopped_cars = v == "on";
             });
  cli::flag(*app, "--spread-first-solves",
            "the farms spread their first solves over ticks as the stack's do (default: at once, "
            "the simulator's solves taking no time)",
            [&] { o.spread_first_solves = true; });
  cli::value(*app, "--farm-tick-iterations", "N",
             "the farms' iLQR iterations per tick over all modes, as mpog-ne-farm's "
             "tick_iterations (default 0: no budget)",
             [&](const std::string&, const char* next) {
               o.farm_tick_iterations = static_cast<int>(cli::to_int(next, 0, 100000));
             });
  cli::flag(*app, "--json", "one JSON object instead of the text", [&] { json = true; });
  cli::value(*app, "--csv", "FILE", "write the per-tick trace",
             [&](const std::string&, const char* next) { csv = next; });
  cli::value(*app, "--plot", "DIR",
             "write trajectories, beliefs and accelerations as PNG (gnuplot) with the CSV",
             [&](const std::string&, const char* next) { plot_dir = next; });
  if (auto rc = cli::parse(*app, argc - 1, argv + 1)) return *rc;
  const MergeSetup setup = load_merge_setup(o.scenario);
  check_delays(setup, o);
  for (const auto& [car, st] : car_strategies) {
    if (car >= setup.num_cars()) {
      cli::usage_error(kProgram, "--strategy: car " + std::to_string(car) +
                                     ", but the scenario has " + std::to_string(setup.num_cars()) +
                                     " cars");
    }
  }
  if (o.fault.kind != FaultKind::kNone && o.fault.car >= setup.num_cars()) {
    cli::usage_error(kProgram, "the fault's car " + std::to_string(o.fault.car) +
                                   ", but the scenario has " + std::to_string(setup.num_cars()) +
                                   " cars");
  }
  for (int k = 0; k < setup.num_cars(); ++k) {
    o.strategy[static_cast<std::size_t>(k)] = setup.strategy[static_cast<std::size_t>(k)];
  }
  for (const auto& [car, st] : car_strategies) o.strategy[static_cast<std::size_t>(car)] = st;
  if (o.perturb == Perturbation::kAmbiguous) check_ambiguous_other(setup, o.strategy[kOther]);
  const SimResult r = run_merge(o, setup);
  if (!plot_dir.empty() && csv.empty()) csv = plot_dir + "/merge.csv";
  if (!csv.empty()) {
    std::string error;
    if (!write_trace_csv(r, csv, &error)) {
      std::fprintf(stderr, "mpog-sim: %s\n", error.c_str());
      return 1;
    }
  }
  if (!plot_dir.empty() && !write_plots(r, plot_dir, csv, ego_mode_keys(setup, o.strategy[0]))) {
    std::fprintf(stderr, "mpog-sim: gnuplot failed writing plots to %s\n", plot_dir.c_str());
    return 1;
  }
  if (json) {
    print_merge_json(r, ego_mode_keys(setup, o.strategy[0]));
  } else if (r.num_cars > 2) {
    std::string strategies, pass, belief;
    for (int k = 0; k < r.num_cars; ++k) {
      strategies += (k == 0 ? "" : ", ") + std::to_string(k) + " " +
                    to_string(o.strategy[static_cast<std::size_t>(k)]);
    }
    for (std::size_t i = 0; i < r.pass_order.size(); ++i) {
      pass += (i == 0 ? "" : "<") + std::to_string(r.pass_order[i]);
    }
    const std::vector<std::string> keys = ego_mode_keys(setup, o.strategy[0]);
    for (int z = 0; z < r.belief_modes; ++z) {
      const std::string key = static_cast<std::size_t>(z) < keys.size()
                                  ? keys[static_cast<std::size_t>(z)]
                                  : "mode " + std::to_string(z);
      belief += (z == 0 ? "" : ", ") + key + " " +
                fmt_double(r.belief_final[static_cast<std::size_t>(z)]);
    }
    std::printf(
        "%d cars (%s): %s  (collision %s, freeze %s, min distance %.3f m, passing order %s,"
        " all merged at %.2f s)\n  car 0's final belief over its modes: %s (%d of %zu valid at "
        "the last solve); %lld NE solves, %.3f ms mean\n  held %.3f s at the start%s\n",
        r.num_cars, strategies.c_str(), r.success ? "SUCCESS" : "FAILURE",
        r.collision ? "yes" : "no", r.freeze ? "yes" : "no", r.min_dist_m,
        pass.empty() ? "none" : pass.c_str(), r.time_to_merge_s, belief.c_str(),
        r.valid_modes_final, keys.size(), static_cast<long long>(r.ne_solves), r.ne_solve_ms_mean,
        r.hold_s, r.hold_timed_out ? " (timed out: not every car's stack commanded)" : "");
  } else {
    std::printf(
        "ego %s vs other %s: %s  (collision %s, freeze %s, min distance %.3f m, order %s,"
        " merged at %.2f s)\n  acceleration total variation: ego %.3f, other %.3f m/s^2;"
        " peak jerk ego %.1f, other %.1f m/s^3\n  ego's final belief (ego first, other "
        "first): %.3f %.3f; %lld NE solves, %.3f ms mean\n  held %.3f s at the start%s\n",
        to_string(o.strategy[0]), to_string(o.strategy[1]), r.success ? "SUCCESS" : "FAILURE",
        r.collision ? "yes" : "no", r.freeze ? "yes" : "no", r.min_dist_m,
        r.merge_order > 0   ? "ego first"
        : r.merge_order < 0 ? "other first"
                            : "none",
        r.time_to_merge_s, r.accel_tv[0], r.accel_tv[1], r.peak_jerk_mps3[0], r.peak_jerk_mps3[1],
        r.belief_final[0], r.belief_final[1], static_cast<long long>(r.ne_solves),
        r.ne_solve_ms_mean, r.hold_s,
        r.hold_timed_out ? " (timed out: not every car's stack commanded)" : "");
  }
  return 0;
}

// The options every batch of runs takes (matrix, faults): --trials N, --seed S, --jobs J.
void add_runs_options(CLI::App& app, long* trials, long* seed, long* jobs) {
  cli::value(app, "--trials", "N", "the number of randomised trials (required, >= 1)",
             [trials](const std::string&, const char* next) {
               *trials = cli::to_int(next);
               if (*trials < 1) {
                 cli::usage_error(kProgram, "--trials must be >= 1, got " + std::string(next));
               }
             });
  cli::value(app, "--seed", "S", "the first trial's seed (default 1)",
             [seed](const std::string&, const char* next) {
               *seed = cli::to_int(next);
               if (*seed < 0) {
                 cli::usage_error(kProgram, "--seed must be >= 0, got " + std::string(next));
               }
             });
  cli::value(app, "--jobs", "J",
             "run the independent trials on J threads (default 1); the results do not depend on J",
             [jobs](const std::string&, const char* next) {
               *jobs = static_cast<int>(cli::to_int(next, 1, 64));
             });
}

int main_matrix(int argc, char** argv) {
  long trials = -1;
  long seed = 1;
  long jobs = 1;
  bool json = false;
  std::string scenario = kDefaultScenario;
  MatrixOptions mo;
  auto app =
      cli::make_app("mpog-sim matrix",
                    "Every ego x other pair of yield, noyield, ml, mpogames for N randomised "
                    "trials: the success rates laid out like the paper's Table I.");
  add_runs_options(*app, &trials, &seed, &jobs);
  add_delay_options(*app, &mo.base);
  add_hold_option(*app, &mo.base);
  cli::value(*app, "--scenario", "NAME|PATH",
             "the scenario file (a NAME of deploy/scenarios or a PATH, docs/scenarios.md): lanes, "
             "the cars' starts and strategies, horizon, dt, beta, the stack's rates, the vehicle "
             "(default merge2)",
             [&](const std::string&, const char* next) { scenario = next; });
  cli::flag(*app, "--json", "one JSON object instead of the table", [&] { json = true; });
  if (auto rc = cli::parse(*app, argc - 1, argv + 1)) return *rc;
  if (trials < 1) cli::usage_error(kProgram, "matrix needs --trials N (N >= 1)");
  check_delays(load_merge_setup(scenario), mo.base);
  mo.trials = static_cast<int>(trials);
  mo.seed = static_cast<uint64_t>(seed);
  mo.jobs = static_cast<int>(jobs);
  mo.base.scenario = scenario;
  const MatrixResult m = run_matrix(mo);
  const int S = static_cast<int>(m.strategies.size());
  if (json) {
    auto grid = [&](double MatrixCell::*field) {
      std::string s = "[";
      for (int e = 0; e < S; ++e) {
        s += e ? ",[" : "[";
        for (int k = 0; k < S; ++k) {
          char buf[32];
          std::snprintf(buf, sizeof buf, "%s%.4g", k ? "," : "", m.cell(e, k).*field);
          s += buf;
        }
        s += "]";
      }
      return s + "]";
    };
    std::string names;
    for (int e = 0; e < S; ++e) {
      names += std::string(e ? "," : "") + "\"" + to_string(m.strategies[e]) + "\"";
    }
    std::printf(
        "{\"strategies\":[%s],\"trials\":%ld,\"seed\":%ld,\"success\":%s,\"collision\":%s,"
        "\"freeze\":%s}\n",
        names.c_str(), trials, seed, grid(&MatrixCell::success).c_str(),
        grid(&MatrixCell::collision).c_str(), grid(&MatrixCell::freeze).c_str());
  } else {
    std::printf("merge success rate over %ld randomised trials (rows: ego, columns: other)\n\n",
                trials);
    std::printf("%-10s", "ego\\other");
    for (const Strategy s : m.strategies) std::printf(" %9s", to_string(s));
    std::printf("\n");
    for (int e = 0; e < S; ++e) {
      std::printf("%-10s", to_string(m.strategies[e]));
      for (int k = 0; k < S; ++k) std::printf(" %9.2f", m.cell(e, k).success);
      std::printf("\n");
    }
    std::printf("\ncollision / freeze rates:\n");
    for (int e = 0; e < S; ++e) {
      std::printf("%-10s", to_string(m.strategies[e]));
      for (int k = 0; k < S; ++k) {
        std::printf("  %.2f/%.2f", m.cell(e, k).collision, m.cell(e, k).freeze);
      }
      std::printf("\n");
    }
  }
  return 0;
}

// ---- mpog-sim faults: the fault campaign ------------------------------------------------------

int main_faults(int argc, char** argv) {
  long trials = -1;
  long seed = 1;
  long jobs = 1;
  bool json = false;
  FaultCampaignOptions fo;
  fo.base.duration_s = 10.0;
  auto app = cli::make_app(
      "mpog-sim faults",
      "The fault campaign (docs/operations.md, \"Faults\"): each fault kind hits either car of "
      "mpogames-yield, mpogames-mpogames and ml-ml, N trials each, at a random time in 0.5-3 s for "
      "0.2-2 s; killed services restart after 1 s. Per kind: collisions (must be 0), recovered "
      "merges, safe stops, time to stop and to drive on (p50, p99), samples lost. Exit 3 when any "
      "trial collides.");
  add_runs_options(*app, &trials, &seed, &jobs);
  add_hold_option(*app, &fo.base);
  cli::value(*app, "--duration-s", "D", "each run's length in s (default 10)",
             [&](const std::string& a, const char* next) {
               fo.base.duration_s = cli::parse_double(kProgram, a, next);
               if (!(fo.base.duration_s > 0))
                 cli::usage_error(kProgram, "--duration-s must be > 0, got " + std::string(next));
             });
  cli::value(*app, "--kinds", "K,..",
             "some of kill_farm, kill_planner, kill_tracker, stop_farm, stop_planner, can_outage, "
             "dds_blackout (default all)",
             [&](const std::string&, const char* next) {
               fo.kinds.clear();
               std::string list = next;
               std::size_t from = 0;
               for (;;) {
                 const std::size_t c = list.find(',', from);
                 const std::string name = list.substr(from, c == std::string::npos ? c : c - from);
                 const auto k = parse_fault_kind(name);
                 if (!k || *k == FaultKind::kNone) {
                   cli::usage_error(kProgram, "--kinds: unknown fault kind '" + name + "'");
                 }
                 fo.kinds.push_back(*k);
                 if (c == std::string::npos) break;
                 from = c + 1;
               }
             });
  cli::value(
      *app, "--pairs", "EGO-OTHER,..",
      "strategy pairs (default mpogames-yield,mpogames-mpogames,ml-ml)",
      [&](const std::string& a, const char* next) { fo.pairs = parse_pairs_or_exit(a, next); });
  cli::value(*app, "--scenario", "NAME|PATH",
             "the scenario file (a NAME of deploy/scenarios or a PATH, docs/scenarios.md): lanes, "
             "the cars' starts and strategies, horizon, dt, beta, the stack's rates, the vehicle "
             "(default merge2)",
             [&](const std::string&, const char* next) { fo.base.scenario = next; });
  cli::flag(*app, "--json", "one JSON object instead of the table", [&] { json = true; });
  if (auto rc = cli::parse(*app, argc - 1, argv + 1)) return *rc;
  if (trials < 1) cli::usage_error(kProgram, "faults needs --trials N (N >= 1)");
  fo.trials = static_cast<int>(trials);
  fo.seed = static_cast<uint64_t>(seed);
  fo.jobs = static_cast<int>(jobs);
  const FaultCampaignResult res = run_faults(fo);
  int collisions = 0;  // the faults' (a pair's own collision before its fault is reported apart)
  for (const FaultKindSummary& k : res.kinds) collisions += k.collisions;
  if (json) {
    std::string kinds, hits;
    for (const FaultKindSummary& k : res.kinds) {
      char buf[512];
      std::snprintf(buf, sizeof buf,
                    "%s{\"kind\":\"%s\",\"trials\":%d,\"collisions\":%d,"
                    "\"collisions_before_fault\":%d,\"recovered\":%d,"
                    "\"safe_stops\":%d,\"stopped\":%d,\"time_to_stop_s\":{\"p50\":%.3f,"
                    "\"p99\":%.3f},\"time_to_recover_s\":{\"p50\":%.3f,\"p99\":%.3f},"
                    "\"samples_lost\":%lld}",
                    kinds.empty() ? "" : ",", to_string(k.kind), k.trials, k.collisions,
                    k.collisions_before, k.recovered, k.safe_stops, k.stopped, k.time_to_stop_p50_s,
                    k.time_to_stop_p99_s, k.time_to_recover_p50_s, k.time_to_recover_p99_s,
                    static_cast<long long>(k.samples_lost));
      kinds += buf;
    }
    // Every colliding trial, to reproduce with mpog-sim merge --fault.
    for (std::size_t i = 0; i < res.trials.size(); ++i) {
      const FaultTrial& t = res.trials[i];
      if (!t.result.collision) continue;
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "%s{\"trial\":%zu,\"kind\":\"%s\",\"ego\":\"%s\",\"other\":\"%s\","
                    "\"fault\":\"%s:%d:%.3f:%.3f\",\"seed\":%llu,\"min_dist_m\":%.3f,"
                    "\"collision_s\":%.2f}",
                    hits.empty() ? "" : ",", i, to_string(t.kind), to_string(t.pair[0]),
                    to_string(t.pair[1]), to_string(t.kind), t.fault.car, t.fault.at_s,
                    t.fault.duration_s, static_cast<unsigned long long>(fo.seed * 1000003ULL + i),
                    t.result.min_dist_m, t.result.first_collision_s);
      hits += buf;
    }
    std::printf(
        "{\"trials\":%zu,\"trials_per_cell\":%ld,\"seed\":%ld,\"duration_s\":%.3f,"
        "\"collisions\":%d,\"kinds\":[%s],\"collided\":[%s]}\n",
        res.trials.size(), trials, seed, fo.base.duration_s, collisions, kinds.c_str(),
        hits.c_str());
  } else {
    std::printf("%zu trials (%ld per kind, pair and car), seed %ld, %.1f s runs\n\n",
                res.trials.size(), trials, seed, fo.base.duration_s);
    std::printf("%-13s %6s %10s %7s %9s %10s %17s %17s %8s\n", "fault", "trials", "collisions",
                "before", "recovered", "safe stops", "stop p50/p99 s", "drive on p50/p99", "lost");
    for (const FaultKindSummary& k : res.kinds) {
      std::printf("%-13s %6d %10d %7d %9d %10d %8.2f/%-8.2f %8.2f/%-8.2f %8lld\n",
                  to_string(k.kind), k.trials, k.collisions, k.collisions_before, k.recovered,
                  k.safe_stops, k.time_to_stop_p50_s, k.time_to_stop_p99_s, k.time_to_recover_p50_s,
                  k.time_to_recover_p99_s, static_cast<long long>(k.samples_lost));
    }
  }
  return collisions == 0 ? 0 : 3;
}

// ---- mpog-sim study: the paper's findings over many seeds -----------------------------------

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<double> parse_list(const std::string& flag, const char* text, double min_value) {
  if (text == nullptr) cli::usage_error(kProgram, flag + " needs a comma-separated list");
  std::vector<double> out;
  std::string item;
  const std::string all = text;
  size_t start = 0;
  while (start <= all.size()) {
    const size_t comma = all.find(',', start);
    item = all.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const double v = cli::parse_double(kProgram, flag, item.c_str());
    if (v < min_value) {
      cli::usage_error(kProgram,
                       flag + ": values must be >= " + std::to_string(min_value) + ", got " + item);
    }
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// The first time a car passes the merge point in a trace (or the trace's end).
double first_pass_s(const SimResult& r, double merge_s_m) {
  for (const SimTick& k : r.trace) {
    for (int i = 0; i < 2; ++i) {
      if (k.x[MergeDims::state_offset(i) + car::kS] >= merge_s_m) return k.t_s;
    }
  }
  return r.trace.empty() ? 0.0 : r.trace.back().t_s;
}

// The ego's belief in mode `truth` (kEgoFirst / kOtherFirst) at tick k.
double p_true(const SimTick& k, int truth) {
  const double p0 = k.belief_car0_first[0];
  return truth == kEgoFirst ? p0 : 1.0 - p0;
}

struct StudyCommon {
  std::string scenario = kDefaultScenario;
  MergeSetup setup;   // loaded once after the options
  double beta = NAN;  // NaN: the scenario's
  int seeds = 10;
  long seed = 1;
  int jobs = 1;
  bool json = false;
  SimOptions base;  // what every run starts from: --planner-delay-ms, --actuation-delay-ms
};

// Runs `runs` (indices into options) on a pool; results in order.
std::vector<SimResult> run_all(const std::vector<SimOptions>& options, const MergeSetup& setup,
                               int jobs) {
  std::vector<SimResult> results(options.size());
  ThreadPool pool(jobs);
  pool.parallel_for(static_cast<int>(options.size()), [&](int i) {
    results[static_cast<size_t>(i)] = run_merge(options[static_cast<size_t>(i)], setup);
  });
  return results;
}

// Naive vs MaxEnt inference near the merge point: ego mpogames against a single-mode other car
// whose mode is known (yield: the ego goes first; noyield: the other goes first).
int run_study_inference(const StudyCommon& c) {
  const double merge_s = c.setup.params.scenario.merge_s_m;
  const Strategy others[2] = {Strategy::kYield, Strategy::kNoYield};
  const Inference infs[2] = {Inference::kMaxEnt, Inference::kNaive};
  std::vector<SimOptions> runs;
  for (const Inference inf : infs) {
    for (const Strategy other : others) {
      for (int n = 0; n < c.seeds; ++n) {
        SimOptions o = c.base;
        o.strategy[0] = Strategy::kMpogames;
        o.strategy[1] = other;
        o.inference = inf;
        o.beta = c.beta;
        o.seed = static_cast<uint64_t>(c.seed) * 1000003ULL + static_cast<uint64_t>(n);
        runs.push_back(o);
      }
    }
  }
  const std::vector<SimResult> res = run_all(runs, c.setup, c.jobs);
  if (!c.json) {
    std::printf(
        "ego mpogames vs a single-mode other car, %d seeds: the ego's belief in the true mode\n"
        "(medians over seeds; t_pass = when the first car passes the merge point)\n\n"
        "%-7s %-8s %7s %9s %9s %11s %9s %8s\n",
        c.seeds, "infer", "other", "success", "p_peak", "p_t_pass", "p_min_pass", "p_end",
        "t_pass");
  } else {
    std::printf("{\"seeds\":%d,\"seed\":%ld,\"rows\":[", c.seeds, c.seed);
  }
  size_t i = 0;
  bool first_row = true;
  for (const Inference inf : infs) {
    for (const Strategy other : others) {
      const int truth = other == Strategy::kYield ? kEgoFirst : kOtherFirst;
      std::vector<double> peak, at_pass, min_pass, end, tpass;
      double success = 0;
      for (int n = 0; n < c.seeds; ++n, ++i) {
        const SimResult& r = res[i];
        success += r.success ? 1.0 / c.seeds : 0.0;
        const double tp = first_pass_s(r, merge_s);
        double pk = 0, ap = NAN, mn = 1;
        for (const SimTick& k : r.trace) {
          const double p = p_true(k, truth);
          if (!std::isfinite(p)) continue;
          if (k.t_s <= tp) pk = std::max(pk, p);
          if (std::isnan(ap) && k.t_s >= tp) ap = p;
          if (std::abs(k.t_s - tp) <= 0.5) mn = std::min(mn, p);
        }
        peak.push_back(pk);
        at_pass.push_back(ap);
        min_pass.push_back(mn);
        end.push_back(p_true(r.trace.back(), truth));
        tpass.push_back(tp);
      }
      const char* inf_name = inf == Inference::kMaxEnt ? "maxent" : "naive";
      if (c.json) {
        std::printf(
            "%s{\"inference\":\"%s\",\"other\":\"%s\",\"success\":%.3g,\"p_peak\":%.6g,"
            "\"p_at_pass\":%.6g,\"p_min_near_pass\":%.6g,\"p_end\":%.6g,\"t_pass_s\":%.4g}",
            first_row ? "" : ",", inf_name, to_string(other), success, median(peak),
            median(at_pass), median(min_pass), median(end), median(tpass));
      } else {
        std::printf("%-7s %-8s %7.2f %9.4f %9.4f %11.4f %9.4f %8.2f\n", inf_name, to_string(other),
                    success, median(peak), median(at_pass), median(min_pass), median(end),
                    median(tpass));
      }
      first_row = false;
    }
  }
  if (c.json) std::printf("]}\n");
  if (!c.json) {
    std::printf(
        "\np_peak: the highest belief in the true mode before t_pass; p_t_pass: at t_pass;\n"
        "p_min_pass: the lowest within 0.5 s of t_pass; p_end: at the end of the run.\n");
  }
  return 0;
}

// The ego's figures of one run (study perturb, study ambiguous), from its per-tick trace.
//   tv_pass: the ego's acceleration total variation up to 0.5 s after t_pass (the first car at
//     the merge point); crossings: how often its belief crosses 0.5; ambiguous_s: seconds with
//     the belief in (0.25, 0.75), over the run and before t_pass.
struct RunFigures {
  double t_pass_s = 0;
  double tv_pass = 0;
  int crossings = 0;
  double ambiguous_s = 0;
  double ambiguous_before_pass_s = 0;
  // The ego's log-odds of its mode 0 (SimTick::ego_log_odds) at its first belief (the value
  // prior and one update), the smallest |log-odds| before t_pass, and the evidence: the mean
  // change of the log-odds per planner tick over the ticks before t_pass with both of the ego's
  // modes valid (a dropped mode's floor is no evidence) [nats] (NaN without two modes); when the
  // ego's planner first had fewer than two valid modes before t_pass (-1: never).
  double log_odds_first = NAN;
  double min_abs_log_odds_before_pass = NAN;
  double log_odds_per_tick = NAN;
  double mode_dropped_s = -1;
};

RunFigures run_figures(const SimResult& r, double merge_s) {
  RunFigures g;
  g.t_pass_s = first_pass_s(r, merge_s);
  double evidence = 0;
  int evidence_ticks = 0;
  bool had_two = false;
  for (size_t k = 0; k < r.trace.size(); ++k) {
    const SimTick& q = r.trace[k];
    if (!std::isfinite(q.ego_log_odds) || q.t_s > g.t_pass_s) continue;
    if (std::isnan(g.log_odds_first)) g.log_odds_first = q.ego_log_odds;
    had_two = had_two || q.ego_valid_modes >= 2;
    if (had_two && q.ego_valid_modes < 2 && g.mode_dropped_s < 0) g.mode_dropped_s = q.t_s;
    if (q.ego_valid_modes >= 2) {
      const double m = std::abs(q.ego_log_odds);
      g.min_abs_log_odds_before_pass = std::isnan(g.min_abs_log_odds_before_pass)
                                           ? m
                                           : std::min(g.min_abs_log_odds_before_pass, m);
    }
    if (k > 0 && q.ego_valid_modes >= 2 && r.trace[k - 1].ego_valid_modes >= 2 &&
        std::isfinite(r.trace[k - 1].ego_log_odds)) {
      evidence += q.ego_log_odds - r.trace[k - 1].ego_log_odds;
      ++evidence_ticks;
    }
  }
  if (evidence_ticks > 0) g.log_odds_per_tick = evidence / evidence_ticks;
  for (size_t k = 1; k < r.trace.size(); ++k) {
    const SimTick& p = r.trace[k - 1];
    const SimTick& q = r.trace[k];
    if (q.t_s <= g.t_pass_s + 0.5) g.tv_pass += std::abs(q.accel_mps2[0] - p.accel_mps2[0]);
    const double b0 = p.belief_car0_first[0], b1 = q.belief_car0_first[0];
    if ((b0 - 0.5) * (b1 - 0.5) < 0) ++g.crossings;
    if (b1 > 0.25 && b1 < 0.75) {
      g.ambiguous_s += q.t_s - p.t_s;
      if (q.t_s <= g.t_pass_s) g.ambiguous_before_pass_s += q.t_s - p.t_s;
    }
  }
  return g;
}

// ML vs MPOGames against a perturbed other car: the ego's acceleration total variation, how
// often its belief crosses 0.5 and how long it stays ambiguous, over amplitudes and frequencies.
int run_study_perturb(const StudyCommon& c, Strategy other, Perturbation kind,
                      const std::vector<double>& amplitudes, const std::vector<double>& freqs) {
  const double merge_s = c.setup.params.scenario.merge_s_m;
  const Strategy egos[2] = {Strategy::kMl, Strategy::kMpogames};
  std::vector<SimOptions> runs;
  for (const double a : amplitudes) {
    for (const double f : freqs) {
      for (const Strategy ego : egos) {
        for (int n = 0; n < c.seeds; ++n) {
          SimOptions o = c.base;
          o.strategy[0] = ego;
          o.strategy[1] = other;
          o.perturb = a > 0 ? kind : Perturbation::kNone;
          o.perturb_amplitude_mps2 = a;
          o.perturb_frequency_hz = f;
          o.beta = c.beta;
          o.seed = static_cast<uint64_t>(c.seed) * 1000003ULL + static_cast<uint64_t>(n);
          runs.push_back(o);
        }
      }
    }
  }
  const std::vector<SimResult> res = run_all(runs, c.setup, c.jobs);
  if (!c.json) {
    std::printf(
        "ego ml / mpogames vs %s with %s perturbation of its acceleration, beta %g, %d seeds "
        "(medians)\n\n"
        "%6s %6s %-9s %7s %8s %10s %9s %9s %8s\n",
        to_string(other), to_string(kind), c.beta, c.seeds, "A", "f_Hz", "ego", "success", "tv",
        "tv_pass", "crossings", "ambig_s", "jerk");
  } else {
    std::printf("{\"other\":\"%s\",\"perturb\":\"%s\",\"seeds\":%d,\"seed\":%ld,\"rows\":[",
                to_string(other), to_string(kind), c.seeds, c.seed);
  }
  size_t i = 0;
  bool first_row = true;
  for (const double a : amplitudes) {
    for (const double f : freqs) {
      for (const Strategy ego : egos) {
        std::vector<double> tv, tv_pass, crossings, ambiguous, jerk;
        double success = 0;
        for (int n = 0; n < c.seeds; ++n, ++i) {
          const SimResult& r = res[i];
          success += r.success ? 1.0 / c.seeds : 0.0;
          const RunFigures g = run_figures(r, merge_s);
          tv.push_back(r.accel_tv[0]);
          tv_pass.push_back(g.tv_pass);
          crossings.push_back(g.crossings);
          ambiguous.push_back(g.ambiguous_s);
          jerk.push_back(r.peak_jerk_mps3[0]);
        }
        if (c.json) {
          std::printf(
              "%s{\"amplitude_mps2\":%g,\"frequency_hz\":%g,\"ego\":\"%s\",\"success\":%.3g,"
              "\"ego_accel_tv\":%.6g,\"ego_accel_tv_to_pass\":%.6g,\"belief_crossings\":%.4g,"
              "\"ambiguous_s\":%.4g,\"ego_peak_jerk_mps3\":%.5g}",
              first_row ? "" : ",", a, f, to_string(ego), success, median(tv), median(tv_pass),
              median(crossings), median(ambiguous), median(jerk));
        } else {
          std::printf("%6.2f %6.2f %-9s %7.2f %8.3f %10.3f %9.1f %9.2f %8.1f\n", a, f,
                      to_string(ego), success, median(tv), median(tv_pass), median(crossings),
                      median(ambiguous), median(jerk));
        }
        first_row = false;
      }
    }
  }
  if (c.json) std::printf("]}\n");
  if (!c.json) {
    std::printf(
        "\ntv: total variation of the ego's acceleration (VehicleState, 100 Hz) over the run "
        "[m/s^2];\n"
        "tv_pass: up to 0.5 s after the first car passes the merge point; crossings: how often\n"
        "the ego's belief crosses 0.5; ambig_s: seconds with the belief in (0.25, 0.75);\n"
        "jerk: the peak |da|/dt between VehicleState samples [m/s^3].\n");
  }
  return 0;
}

// Finding 3 with the ambiguous other car (issue 13, docs/study.md): ego ml and mpogames against an
// other car whose planner applies the blend of its own two modes with weight w(t) = 0.5 +
// a sin(2 pi f t) (+ noise) on mode 0 (SimOptions::perturb kAmbiguous), and against the same car
// unperturbed (the baseline row), over the seeds. Per row the medians and the finding's checks:
// the ego's belief at least 1 s in (0.25, 0.75) before t_pass (median, both egos); ML's tv_pass
// and peak jerk at least 1.5x MPOGames' (medians); every run of both a success.
struct AmbiguousRow {
  bool perturbed = false;
  double a = 0, f = 0;
};

struct EgoSummary {
  double success = 0;
  int successes = 0;
  int runs_ambiguous_1s = 0;  // runs with >= 1 s in (0.25, 0.75) before t_pass
  double tv_pass = 0, jerk = 0, ambiguous_before_pass_s = 0, crossings = 0, t_pass_s = 0;
  // Medians of |log-odds| at the first belief, of the smallest |log-odds| before t_pass, and of
  // the log-odds' rate towards the mode it ends in before t_pass (nats/s; > 0: evidence for it).
  double abs_log_odds_first = NAN, min_abs_log_odds = NAN, log_odds_rate = NAN;
  int runs_mode_dropped = 0;    // runs whose ego planner lost a mode before t_pass
  double mode_dropped_s = NAN;  // median over those runs
};

EgoSummary summarise(const std::vector<SimResult>& res, std::size_t from, int seeds,
                     double merge_s) {
  EgoSummary e;
  std::vector<double> tv, jerk, amb, cross, tp, lo_first, lo_min, lo_rate, dropped;
  for (int n = 0; n < seeds; ++n) {
    const SimResult& r = res[from + static_cast<std::size_t>(n)];
    const RunFigures g = run_figures(r, merge_s);
    e.successes += r.success ? 1 : 0;
    if (std::isfinite(g.log_odds_first)) lo_first.push_back(std::abs(g.log_odds_first));
    if (std::isfinite(g.min_abs_log_odds_before_pass)) {
      lo_min.push_back(g.min_abs_log_odds_before_pass);
    }
    if (std::isfinite(g.log_odds_per_tick) && std::isfinite(g.log_odds_first)) {
      // Towards the side it started on: > 0 when the evidence drove it further from 0.5.
      lo_rate.push_back(g.log_odds_first >= 0 ? g.log_odds_per_tick : -g.log_odds_per_tick);
    }
    if (g.mode_dropped_s >= 0) {
      ++e.runs_mode_dropped;
      dropped.push_back(g.mode_dropped_s);
    }
    e.runs_ambiguous_1s += g.ambiguous_before_pass_s >= 1.0 ? 1 : 0;
    tv.push_back(g.tv_pass);
    jerk.push_back(r.peak_jerk_mps3[0]);
    amb.push_back(g.ambiguous_before_pass_s);
    cross.push_back(g.crossings);
    tp.push_back(g.t_pass_s);
  }
  e.tv_pass = median(tv);
  e.jerk = median(jerk);
  e.ambiguous_before_pass_s = median(amb);
  e.crossings = median(cross);
  e.t_pass_s = median(tp);
  e.success = static_cast<double>(e.successes) / seeds;
  e.abs_log_odds_first = median(lo_first);
  e.min_abs_log_odds = median(lo_min);
  e.log_odds_rate = median(lo_rate);
  e.mode_dropped_s = median(dropped);
  return e;
}

// The figure of one seed (like the paper's Fig. 5): the other car's control and the weight it was
// given, both egos' accelerations and beliefs, from the ML and the MPOGames run.
bool write_ambiguous_plot(const SimResult& ml, const SimResult& mp, const std::string& dir,
                          const std::string& title) {
  const std::string csv = dir + "/ambiguous.csv";
  std::FILE* f = std::fopen(csv.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "t_s,ml_run_other_weight,ml_run_other_accel_mps2,mpogames_run_other_accel_mps2,"
               "ml_ego_accel_mps2,mpogames_ego_accel_mps2,ml_ego_belief_ego_first,"
               "mpogames_ego_belief_ego_first\n");
  const std::size_t n = std::min(ml.trace.size(), mp.trace.size());
  for (std::size_t k = 0; k < n; ++k) {
    const SimTick& a = ml.trace[k];
    const SimTick& b = mp.trace[k];
    std::fprintf(f, "%.4f,%.6f,%.5f,%.5f,%.5f,%.5f,%.6f,%.6f\n", a.t_s, a.other_imposed_weight,
                 a.accel_mps2[1], b.accel_mps2[1], a.accel_mps2[0], b.accel_mps2[0],
                 a.belief_car0_first[0], b.belief_car0_first[0]);
  }
  std::fclose(f);
  const std::string script = dir + "/ambiguous.gp";
  f = std::fopen(script.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(
      f,
      "set datafile separator ','\nset terminal pngcairo size 1000,900\n"
      "set output '%s/ambiguous.png'\nset multiplot layout 3,1 title '%s'\nset key outside\n"
      "set xlabel 't [s]'\nset grid\nset xrange [0:4]\nset lmargin 10\nset rmargin 28\n"
      "set ylabel 'other: a [m/s^2]'\nset y2label 'w (mode 0)'\nset y2range [0:1]\n"
      "set y2tics\nplot '%s' every ::1 using 1:3 with lines lw 2 lc rgb '#f5494e' title "
      "'other (ML run)', '' every ::1 using 1:4 with lines lw 2 dt 2 lc rgb '#8b1a1d' title "
      "'other (MPOGames run)', '' every ::1 using 1:2 axes x1y2 with lines lw 1 lc rgb '#777777' "
      "title 'w(t)'\nunset y2tics\nunset y2label\n"
      "set ylabel 'ego: a [m/s^2]'\nplot '%s' every ::1 using 1:5 with lines lw 2 lc rgb "
      "'#1f77b4' title 'ML ego', '' every ::1 using 1:6 with lines lw 2 lc rgb '#a29120' title "
      "'MPOGames ego'\n"
      "set ylabel 'P(ego first)'\nset yrange [-0.05:1.05]\nplot '%s' every ::1 using 1:7 with "
      "lines lw 2 lc rgb '#1f77b4' title 'ML ego''s belief', '' every ::1 using 1:8 with lines "
      "lw 2 lc rgb '#a29120' title 'MPOGames ego''s belief', 0.25 with lines lc rgb '#aaaaaa' "
      "dt 3 notitle, 0.75 with lines lc rgb '#aaaaaa' dt 3 notitle\nunset multiplot\n",
      dir.c_str(), title.c_str(), csv.c_str(), csv.c_str(), csv.c_str());
  std::fclose(f);
  const std::string cmd = "gnuplot '" + script + "'";
  return std::system(cmd.c_str()) == 0;
}

int run_study_ambiguous(const StudyCommon& c, Strategy other, const std::vector<double>& amplitudes,
                        const std::vector<double>& freqs, double noise,
                        const std::string& plot_dir) {
  const double merge_s = c.setup.params.scenario.merge_s_m;
  const Strategy egos[2] = {Strategy::kMl, Strategy::kMpogames};
  std::vector<AmbiguousRow> rows = {AmbiguousRow{}};  // the unperturbed baseline first
  for (const double a : amplitudes) {
    for (const double f : freqs) {
      rows.push_back({true, a, f});
      if (a == 0) break;  // w = 0.5 whatever f: one row
    }
  }
  std::vector<SimOptions> runs;
  for (const AmbiguousRow& row : rows) {
    for (const Strategy ego : egos) {
      for (int n = 0; n < c.seeds; ++n) {
        SimOptions o = c.base;
        o.scenario = c.scenario;
        o.strategy[0] = ego;
        o.strategy[1] = other;
        o.perturb = row.perturbed ? Perturbation::kAmbiguous : Perturbation::kNone;
        o.perturb_weight_amplitude = row.a;
        o.perturb_frequency_hz = row.f;
        o.perturb_weight_noise = noise;
        o.beta = c.beta;
        o.seed = static_cast<uint64_t>(c.seed) * 1000003ULL + static_cast<uint64_t>(n);
        runs.push_back(o);
      }
    }
  }
  const std::vector<SimResult> res = run_all(runs, c.setup, c.jobs);
  if (c.json) {
    std::printf("{\"other\":\"%s\",\"weight_noise\":%g,\"seeds\":%d,\"seed\":%ld,\"rows\":[",
                to_string(other), noise, c.seeds, c.seed);
  } else {
    std::printf(
        "ego ml / mpogames vs %s blending its own two modes with w(t) = 0.5 + a sin(2 pi f t)"
        " (weight noise %g), beta %g, %d seeds (medians)\n\n"
        "%-9s %5s | %-30s | %-30s | %5s %5s %6s %s\n%-9s %5s | %7s %7s %7s %6s | %7s %7s %7s %6s "
        "| %5s %5s %6s\n",
        to_string(other), noise, c.beta, c.seeds, "a", "f_Hz", "ML", "MPOGames", "tv_x", "jrk_x",
        "amb>=1", "", "", "", "success", "tv_pass", "jerk", "amb_s", "success", "tv_pass", "jerk",
        "amb_s", "", "", "runs");
  }
  bool all_reproduced = !amplitudes.empty() && !freqs.empty();
  std::vector<std::string> evidence;  // the text table's second part, one line per row
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    const AmbiguousRow& row = rows[ri];
    const std::size_t base = ri * 2 * static_cast<std::size_t>(c.seeds);
    const EgoSummary ml = summarise(res, base, c.seeds, merge_s);
    const EgoSummary mp =
        summarise(res, base + static_cast<std::size_t>(c.seeds), c.seeds, merge_s);
    const double tv_ratio = mp.tv_pass > 0 ? ml.tv_pass / mp.tv_pass : NAN;
    const double jerk_ratio = mp.jerk > 0 ? ml.jerk / mp.jerk : NAN;
    const bool belief_ok = ml.ambiguous_before_pass_s >= 1.0 && mp.ambiguous_before_pass_s >= 1.0;
    const bool tv_ok = tv_ratio >= 1.5, jerk_ok = jerk_ratio >= 1.5;
    const bool merge_ok = ml.successes == c.seeds && mp.successes == c.seeds;
    const bool reproduced = belief_ok && tv_ok && jerk_ok && merge_ok;
    if (row.perturbed) all_reproduced = all_reproduced && reproduced;
    char a_text[32], f_text[32];
    std::snprintf(a_text, sizeof a_text, row.perturbed ? "%.2f" : "none", row.a);
    std::snprintf(f_text, sizeof f_text, row.perturbed ? "%.2f" : "-", row.f);
    char line[256];
    std::snprintf(line, sizeof line,
                  "%-9s %5s | %7.2f %7.2f %8.3f %3d %5.2f | %7.2f %7.2f %8.3f %3d %5.2f\n", a_text,
                  f_text, ml.abs_log_odds_first, ml.min_abs_log_odds, ml.log_odds_rate,
                  ml.runs_mode_dropped, ml.mode_dropped_s, mp.abs_log_odds_first,
                  mp.min_abs_log_odds, mp.log_odds_rate, mp.runs_mode_dropped, mp.mode_dropped_s);
    evidence.emplace_back(line);
    if (c.json) {
      auto ego_json = [](const EgoSummary& e) {
        char buf[512];
        std::snprintf(buf, sizeof buf,
                      "{\"success\":%.3g,\"tv_pass\":%.6g,\"peak_jerk_mps3\":%.5g,"
                      "\"ambiguous_before_pass_s\":%.4g,\"runs_ambiguous_1s\":%d,"
                      "\"belief_crossings\":%.4g,\"t_pass_s\":%.4g,\"abs_log_odds_first\":%.4g,"
                      "\"min_abs_log_odds_before_pass\":%.4g,\"log_odds_per_tick\":%.4g,"
                      "\"runs_mode_dropped\":%d,\"mode_dropped_s\":%.4g}",
                      e.success, e.tv_pass, e.jerk, e.ambiguous_before_pass_s, e.runs_ambiguous_1s,
                      e.crossings, e.t_pass_s, e.abs_log_odds_first, e.min_abs_log_odds,
                      e.log_odds_rate, e.runs_mode_dropped, e.mode_dropped_s);
        return std::string(buf);
      };
      std::printf(
          "%s{\"perturbed\":%s,\"weight_amplitude\":%g,\"frequency_hz\":%g,\"ml\":%s,"
          "\"mpogames\":%s,\"tv_pass_ratio\":%.4g,\"peak_jerk_ratio\":%.4g,\"belief_ok\":%s,"
          "\"tv_ok\":%s,\"jerk_ok\":%s,\"merge_ok\":%s,\"reproduced\":%s}",
          ri == 0 ? "" : ",", row.perturbed ? "true" : "false", row.a, row.f, ego_json(ml).c_str(),
          ego_json(mp).c_str(), tv_ratio, jerk_ratio, belief_ok ? "true" : "false",
          tv_ok ? "true" : "false", jerk_ok ? "true" : "false", merge_ok ? "true" : "false",
          reproduced ? "true" : "false");
    } else {
      std::printf(
          "%-9s %5s | %7.2f %7.3f %7.1f %6.2f | %7.2f %7.3f %7.1f %6.2f | %5.2f %5.2f %3d/%-2d "
          "%s\n",
          a_text, f_text, ml.success, ml.tv_pass, ml.jerk, ml.ambiguous_before_pass_s, mp.success,
          mp.tv_pass, mp.jerk, mp.ambiguous_before_pass_s, tv_ratio, jerk_ratio,
          ml.runs_ambiguous_1s + mp.runs_ambiguous_1s, 2 * c.seeds,
          !row.perturbed ? "(baseline)"
          : reproduced
              ? "reproduced"
              : (std::string("not: ") + (belief_ok ? "" : "belief ") + (tv_ok ? "" : "tv ") +
                 (jerk_ok ? "" : "jerk ") + (merge_ok ? "" : "merge"))
                    .c_str());
    }
  }
  if (c.json) {
    std::printf("],\"all_reproduced\":%s}\n", all_reproduced ? "true" : "false");
  } else {
    std::printf(
        "\ntv_pass: total variation of the ego's acceleration up to 0.5 s after the first car\n"
        "passes the merge point (t_pass) [m/s^2]; jerk: the peak |da|/dt of the ego's "
        "VehicleState\nacceleration over the run [m/s^3]; amb_s: seconds before t_pass with the "
        "ego's belief in\n(0.25, 0.75); tv_x, jrk_x: ML's median over MPOGames'; amb>=1: runs "
        "(both egos) with amb_s >= 1.\nreproduced: both egos' median amb_s >= 1, tv_x >= 1.5, "
        "jrk_x >= 1.5 and every run a success.\n");
    std::printf(
        "\nthe evidence: the ego's log-odds of ego first against other first, medians [nats]; "
        "|lo_0|:\nat its first belief (the value prior and one update); min|lo|: the smallest "
        "before t_pass with\nboth modes valid (in (0.25, 0.75) takes < %.2f); per_tick: its mean "
        "change per planner tick\nbefore t_pass with both modes valid, signed towards the side "
        "it started on (> 0: away from\n0.5); drp: runs in which the ego's planner lost a mode "
        "before t_pass, at_s: when (median)\n\n%-9s %5s | %-35s | %-35s\n%-9s %5s | %7s %7s "
        "%8s %3s %5s | %7s %7s %8s %3s %5s\n",
        std::log(3.0), "a", "f_Hz", "ML", "MPOGames", "", "", "|lo_0|", "min|lo|", "per_tick",
        "drp", "at_s", "|lo_0|", "min|lo|", "per_tick", "drp", "at_s");
    for (const std::string& l : evidence) std::printf("%s", l.c_str());
  }
  if (!plot_dir.empty()) {
    // The first seed of the first row with a > 0 (else the last row: a = 0 or the baseline).
    std::size_t ri = rows.size() - 1;
    for (std::size_t j = 0; j < rows.size(); ++j) {
      if (rows[j].perturbed && rows[j].a > 0) {
        ri = j;
        break;
      }
    }
    const std::size_t base = ri * 2 * static_cast<std::size_t>(c.seeds);
    char title[160];
    std::snprintf(title, sizeof title, "%s, a = %g, f = %g Hz, seed %llu", to_string(other),
                  rows[ri].a, rows[ri].f, static_cast<unsigned long long>(runs[base].seed));
    if (!write_ambiguous_plot(res[base], res[base + static_cast<std::size_t>(c.seeds)], plot_dir,
                              title)) {
      std::fprintf(stderr, "mpog-sim: gnuplot failed writing %s/ambiguous.png\n", plot_dir.c_str());
      return 1;
    }
  }
  return 0;
}

// The runs of a latency study made elsewhere (deploy/latency.sh over the stack): FILE has one JSON
// object a line, {"latency_ms": L, "pair": "EGO-OTHER", "n": n, "outcome": {...}} with the
// outcome of deploy/launch.sh (mpog-monitor's fields, those of mpog-sim merge --json) or null
// when the run gave none. Returns, for each (L, pair, n) of the study in its order, the run's
// result or nothing; a line that is not such an object is a usage error naming the file and line.
std::vector<std::optional<SimResult>> load_latency_runs(
    const std::string& path, const std::vector<double>& latencies_ms,
    const std::vector<std::array<Strategy, 2>>& pairs, int seeds) {
  std::ifstream in(path);
  if (!in) cli::usage_error(kProgram, "--runs: cannot read '" + path + "'");
  std::map<std::tuple<double, std::string, int>, SimResult> got;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = "--runs: " + path + ":" + std::to_string(number) + ": ";
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      const nlohmann::json& o = j.at("outcome");
      if (o.is_null()) continue;  // the run gave no outcome
      SimResult r;
      r.success = o.at("success").get<bool>();
      r.collision = o.at("collision").get<bool>();
      r.freeze = o.at("freeze").get<bool>();
      r.min_dist_m = o.at("min_dist_m").get<double>();
      r.accel_tv[0] = o.at("ego_accel_tv").get<double>();
      r.ego_dominant.amplitude = o.at("ego_dominant_amplitude_mps2").get<double>();
      r.ego_dominant.frequency_hz = o.at("ego_dominant_frequency_hz").get<double>();
      r.ego_oscillation.amplitude = o.at("ego_oscillation_amplitude_mps2").get<double>();
      r.ego_oscillation.frequency_hz = o.at("ego_oscillation_frequency_hz").get<double>();
      for (const nlohmann::json& car : o.at("cars")) {
        r.watchdog_stops += car.at("watchdog_stops").get<int64_t>();
        r.safety_overrides += car.at("safety_overrides").get<int64_t>();
      }
      got[{j.at("latency_ms").get<double>(), j.at("pair").get<std::string>(),
           j.at("n").get<int>()}] = r;
    } catch (const nlohmann::json::exception& e) {
      cli::usage_error(kProgram, where + e.what());
    }
  }
  std::vector<std::optional<SimResult>> res;
  for (const double l : latencies_ms) {
    for (const auto& pair : pairs) {
      const std::string name = std::string(to_string(pair[0])) + "-" + to_string(pair[1]);
      for (int n = 0; n < seeds; ++n) {
        const auto it = got.find({l, name, n});
        res.push_back(it == got.end() ? std::nullopt : std::optional<SimResult>(it->second));
      }
    }
  }
  return res;
}

// ML under latency (issue 13, docs/study.md "ML under latency"): ML-ML and MPOGames-MPOGames
// (or the --pairs given) with the nodes' processing and actuation latency L (the planners' plan
// delay and the trackers' command delay, each L; --split plan|command: only one of them) over the
// seeds. Per run the ego's (car 0's) acceleration total variation over the run (VehicleState,
// 100 Hz) and the dominant component of its acceleration at the planner ticks (50 Hz) over the
// first window_s of the run (the merge recorder's, as the monitor reports it over the stack:
// nodes::dominant_components, the mean removed, a rectangular window). With runs_file, the runs
// are those of the file (load_latency_runs) instead of simulated ones: the same table, JSON and
// plot of runs made over the stack; a row's rates are over its runs with an outcome.
int run_study_latency(const StudyCommon& c, const std::vector<double>& latencies_ms,
                      const std::vector<std::array<Strategy, 2>>& pairs, const std::string& split,
                      double window_s, double min_hz, const std::string& plot_dir,
                      const std::string& runs_file) {
  const double horizon_s = c.setup.scenario.horizon * c.setup.scenario.dt_s;
  for (const double l : latencies_ms) {
    const std::string bad = nodes::delay_error("--latencies", l * 1e-3, horizon_s);
    if (!bad.empty()) cli::usage_error(kProgram, bad);
  }
  std::vector<SimOptions> runs;
  for (const double l : latencies_ms) {
    for (const auto& pair : pairs) {
      for (int n = 0; n < c.seeds; ++n) {
        SimOptions o = c.base;
        o.scenario = c.scenario;
        o.strategy[0] = pair[0];
        o.strategy[1] = pair[1];
        o.plan_delay_s = split == "command" ? 0.0 : l * 1e-3;
        o.command_delay_s = split == "plan" ? 0.0 : l * 1e-3;
        o.oscillation_window_s = window_s;
        o.oscillation_min_hz = min_hz;
        o.beta = c.beta;
        o.seed = static_cast<uint64_t>(c.seed) * 1000003ULL + static_cast<uint64_t>(n);
        runs.push_back(o);
      }
    }
  }
  std::vector<std::optional<SimResult>> res;
  if (runs_file.empty()) {
    for (SimResult& r : run_all(runs, c.setup, c.jobs)) res.emplace_back(std::move(r));
  } else {
    res = load_latency_runs(runs_file, latencies_ms, pairs, c.seeds);
  }
  const double rate_hz = c.setup.scenario.rates.planner_hz;
  const std::string source = runs_file.empty() ? "" : ", over the stack";
  struct Row {
    double latency_ms = 0;
    std::string pair;
    double success = 0, collision = 0, freeze = 0;
    double tv = 0, amplitude = 0, frequency_hz = 0, min_d = 0;
    double osc_amplitude = 0, osc_frequency_hz = 0;  // the dominant one at or above min_hz
    int64_t watchdog_stops = 0, safety_overrides = 0;
    int runs = 0;  // with a result (every seed's, simulated)
  };
  int missing = 0;
  std::vector<Row> rows;
  std::size_t i = 0;
  for (const double l : latencies_ms) {
    for (const auto& pair : pairs) {
      Row row;
      row.latency_ms = l;
      row.pair = std::string(to_string(pair[0])) + "-" + to_string(pair[1]);
      std::vector<double> tv, amp, freq, dmin, osc_amp, osc_freq;
      for (int n = 0; n < c.seeds; ++n, ++i) {
        if (!res[i]) {
          ++missing;
          continue;
        }
        const SimResult& r = *res[i];
        ++row.runs;
        row.success += r.success ? 1.0 : 0.0;
        row.collision += r.collision ? 1.0 : 0.0;
        row.freeze += r.freeze ? 1.0 : 0.0;
        row.watchdog_stops += r.watchdog_stops;
        row.safety_overrides += r.safety_overrides;
        const nodes::DominantComponent& d = r.ego_dominant;  // the recorder's, as over the stack
        const nodes::DominantComponent& osc = r.ego_oscillation;
        osc_amp.push_back(osc.amplitude);
        osc_freq.push_back(osc.frequency_hz);
        tv.push_back(r.accel_tv[0]);
        amp.push_back(d.amplitude);
        freq.push_back(d.frequency_hz);
        dmin.push_back(r.min_dist_m);
      }
      if (row.runs == 0) {
        std::fprintf(stderr, "mpog-sim: --runs %s: no run of L = %g ms, %s has an outcome\n",
                     runs_file.c_str(), l, row.pair.c_str());
        return 1;
      }
      row.success /= row.runs;
      row.collision /= row.runs;
      row.freeze /= row.runs;
      row.tv = median(tv);
      row.amplitude = median(amp);
      row.frequency_hz = median(freq);
      row.min_d = median(dmin);
      row.osc_amplitude = median(osc_amp);
      row.osc_frequency_hz = median(osc_freq);
      rows.push_back(row);
    }
  }
  if (missing > 0) {
    std::fprintf(stderr, "mpog-sim: --runs %s: %d of %zu runs gave no outcome (not counted)\n",
                 runs_file.c_str(), missing, res.size());
  }
  if (c.json) {
    std::printf(
        "{\"seeds\":%d,\"seed\":%ld,\"split\":\"%s\",\"window_s\":%g,\"min_hz\":%g,"
        "\"source\":\"%s\",\"rows\":[",
        c.seeds, c.seed, split.c_str(), window_s, min_hz, runs_file.empty() ? "mpog-sim" : "stack");
    for (std::size_t j = 0; j < rows.size(); ++j) {
      const Row& r = rows[j];
      std::printf(
          "%s{\"latency_ms\":%g,\"pair\":\"%s\",\"success\":%.3g,\"collision\":%.3g,"
          "\"freeze\":%.3g,\"ego_accel_tv\":%.6g,\"dominant_amplitude_mps2\":%.6g,"
          "\"dominant_frequency_hz\":%.4g,\"oscillation_amplitude_mps2\":%.6g,"
          "\"oscillation_frequency_hz\":%.4g,\"min_dist_m\":%.4g,\"watchdog_stops\":%lld,"
          "\"safety_overrides\":%lld,\"runs\":%d}",
          j ? "," : "", r.latency_ms, r.pair.c_str(), r.success, r.collision, r.freeze, r.tv,
          r.amplitude, r.frequency_hz, r.osc_amplitude, r.osc_frequency_hz, r.min_d,
          static_cast<long long>(r.watchdog_stops), static_cast<long long>(r.safety_overrides),
          r.runs);
    }
    std::printf("]}\n");
  } else {
    std::printf(
        "processing and actuation latency L (%s), %d seeds%s, medians; the ego's acceleration\n\n"
        "%7s %-18s %7s %9s %6s %8s %7s %6s %7s %6s %7s %5s %6s\n",
        split == "both" ? "plan delay L and command delay L" : (split + " delay L").c_str(),
        c.seeds, source.c_str(), "L_ms", "pair", "success", "collision", "freeze", "tv", "amp",
        "f_Hz", "osc_amp", "osc_f", "min_d", "wd", "safety");
    for (const Row& r : rows) {
      std::printf("%7g %-18s %7.2f %9.2f %6.2f %8.3f %7.3f %6.2f %7.3f %6.2f %7.3f %5lld %6lld\n",
                  r.latency_ms, r.pair.c_str(), r.success, r.collision, r.freeze, r.tv, r.amplitude,
                  r.frequency_hz, r.osc_amplitude, r.osc_frequency_hz, r.min_d,
                  static_cast<long long>(r.watchdog_stops),
                  static_cast<long long>(r.safety_overrides));
    }
    std::printf(
        "\ntv: total variation of the ego's acceleration over the run (VehicleState, 100 Hz) "
        "[m/s^2];\namp, f_Hz: the dominant component of the ego's acceleration at %g Hz over "
        "the first %g s\n(mean removed, rectangular window; amplitude in m/s^2); osc_amp, osc_f: "
        "the same at or\nabove %g Hz (--min-hz: above the merge manoeuvre itself); min_d: closest "
        "approach [m];\nwd, safety: watchdog stops and safety-layer engagements over the seeds.\n",
        rate_hz, window_s, min_hz);
  }
  if (!plot_dir.empty()) {
    const std::string csv = plot_dir + "/latency.csv";
    std::FILE* f = std::fopen(csv.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "mpog-sim: cannot write %s\n", csv.c_str());
      return 1;
    }
    std::fprintf(f, "latency_ms");
    for (const auto& pair : pairs) {
      const std::string p = std::string(to_string(pair[0])) + "-" + to_string(pair[1]);
      std::fprintf(f, ",%s_tv,%s_osc_amplitude,%s_osc_frequency_hz,%s_success", p.c_str(),
                   p.c_str(), p.c_str(), p.c_str());
    }
    std::fprintf(f, "\n");
    for (std::size_t j = 0; j < rows.size(); j += pairs.size()) {
      std::fprintf(f, "%g", rows[j].latency_ms);
      for (std::size_t q = 0; q < pairs.size(); ++q) {
        const Row& r = rows[j + q];
        std::fprintf(f, ",%.6g,%.6g,%.4g,%.3g", r.tv, r.osc_amplitude, r.osc_frequency_hz,
                     r.success);
      }
      std::fprintf(f, "\n");
    }
    std::fclose(f);
    const std::string script = plot_dir + "/latency.gp";
    f = std::fopen(script.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "mpog-sim: cannot write %s\n", script.c_str());
      return 1;
    }
    const char* colours[] = {"#1f77b4", "#a29120", "#f5494e", "#2ca02c"};
    std::string tv_plot, amp_plot, ok_plot;
    for (std::size_t q = 0; q < pairs.size(); ++q) {
      const std::string p = std::string(to_string(pairs[q][0])) + "-" + to_string(pairs[q][1]);
      const std::string style = " with linespoints lw 2 pt 7 lc rgb '" +
                                std::string(colours[q % 4]) + "' title '" + p + "'";
      const std::string sep = q ? ", " : "";
      tv_plot += sep + "'" + csv + "' every ::1 using 1:" + std::to_string(2 + 4 * q) + style;
      amp_plot += sep + "'" + csv + "' every ::1 using 1:" + std::to_string(3 + 4 * q) + style;
      ok_plot += sep + "'" + csv + "' every ::1 using 1:" + std::to_string(5 + 4 * q) + style;
    }
    std::fprintf(f,
                 "set datafile separator ','\nset terminal pngcairo size 900,900\n"
                 "set output '%s/latency.png'\nset multiplot layout 3,1 title 'ego acceleration "
                 "under latency L (%s), medians over %d seeds%s'\nset grid\nset key top left\n"
                 "set xlabel 'L [ms]'\nset ylabel 'TV [m/s^2]'\nplot %s\n"
                 "set ylabel 'amplitude at >= %g Hz [m/s^2]'\nplot %s\n"
                 "set ylabel 'success rate'\nset yrange [-0.05:1.05]\nplot %s\n"
                 "unset multiplot\n",
                 plot_dir.c_str(), split.c_str(), c.seeds, source.c_str(), tv_plot.c_str(), min_hz,
                 amp_plot.c_str(), ok_plot.c_str());
    std::fclose(f);
    const std::string cmd = "gnuplot '" + script + "'";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "mpog-sim: gnuplot failed writing %s/latency.png\n", plot_dir.c_str());
      return 1;
    }
  }
  return 0;
}

// A game of N cars (issue "Games of N cars", docs/study.md): every car mpogames, then one car in
// turn ml, noinf, yield or noyield among mpogames cars, over the seeds' randomised starts.
int run_study_cars(const StudyCommon& c) {
  const int n_cars = c.setup.num_cars();
  struct Row {
    int car = -1;  // -1: every car mpogames
    Strategy strategy = Strategy::kMpogames;
  };
  std::vector<Row> rows = {Row{}};
  for (int k = 0; k < n_cars; ++k) {
    for (const Strategy s :
         {Strategy::kMl, Strategy::kNoInf, Strategy::kYield, Strategy::kNoYield}) {
      rows.push_back(Row{k, s});
    }
  }
  std::vector<SimOptions> runs;
  for (const Row& row : rows) {
    for (int n = 0; n < c.seeds; ++n) {
      SimOptions o = c.base;
      o.scenario = c.scenario;
      o.strategy.fill(Strategy::kMpogames);
      if (row.car >= 0) o.strategy[static_cast<std::size_t>(row.car)] = row.strategy;
      o.beta = c.beta;
      o.seed = static_cast<uint64_t>(c.seed) * 1000003ULL + static_cast<uint64_t>(n);
      o.record = false;
      runs.push_back(o);
    }
  }
  const std::vector<SimResult> res = run_all(runs, c.setup, c.jobs);
  if (c.json) {
    std::printf("{\"scenario\":\"%s\",\"cars\":%d,\"seeds\":%d,\"seed\":%ld,\"rows\":[",
                c.setup.scenario.name.c_str(), n_cars, c.seeds, c.seed);
  } else {
    std::printf(
        "%s: %d cars, every car mpogames but the one named, %d seeds (randomised starts)\n\n"
        "%-4s %-9s %7s %9s %6s %9s %10s  %s\n",
        c.setup.scenario.name.c_str(), n_cars, c.seeds, "car", "strategy", "success", "collision",
        "freeze", "min_d_m", "t_merge_s", "passing orders (count)");
  }
  std::size_t i = 0;
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    const Row& row = rows[ri];
    double success = 0, collision = 0, freeze = 0;
    std::vector<double> min_d, t_merge;
    std::vector<std::pair<std::string, int>> orders;  // in order of first appearance
    for (int n = 0; n < c.seeds; ++n, ++i) {
      const SimResult& r = res[i];
      success += r.success ? 1.0 / c.seeds : 0.0;
      collision += r.collision ? 1.0 / c.seeds : 0.0;
      freeze += r.freeze ? 1.0 / c.seeds : 0.0;
      min_d.push_back(r.min_dist_m);
      if (r.time_to_merge_s >= 0) t_merge.push_back(r.time_to_merge_s);
      std::string key;
      for (std::size_t j = 0; j < r.pass_order.size(); ++j) {
        key += (j == 0 ? "" : "<") + std::to_string(r.pass_order[j]);
      }
      if (key.empty()) key = "none";
      auto it =
          std::find_if(orders.begin(), orders.end(), [&](const auto& e) { return e.first == key; });
      if (it == orders.end()) {
        orders.emplace_back(key, 1);
      } else {
        ++it->second;
      }
    }
    std::string order_text;
    for (const auto& [key, count] : orders) {
      order_text += (order_text.empty() ? "" : ", ") + key + " (" + std::to_string(count) + ")";
    }
    const std::string car = row.car < 0 ? "all" : std::to_string(row.car);
    const char* name = to_string(row.strategy);
    if (c.json) {
      std::printf(
          "%s{\"car\":%d,\"strategy\":\"%s\",\"success\":%.4g,\"collision\":%.4g,"
          "\"freeze\":%.4g,\"min_dist_m_median\":%.4f,\"time_to_merge_s_median\":%.4g,"
          "\"passing_orders\":{",
          ri == 0 ? "" : ",", row.car, name, success, collision, freeze, median(min_d),
          t_merge.empty() ? -1.0 : median(t_merge));
      for (std::size_t j = 0; j < orders.size(); ++j) {
        std::printf("%s\"%s\":%d", j == 0 ? "" : ",", orders[j].first.c_str(), orders[j].second);
      }
      std::printf("}}");
    } else {
      std::printf("%-4s %-9s %7.2f %9.2f %6.2f %9.3f %10.2f  %s\n", car.c_str(), name, success,
                  collision, freeze, median(min_d), t_merge.empty() ? -1.0 : median(t_merge),
                  order_text.c_str());
    }
  }
  if (c.json) {
    std::printf("]}\n");
  } else {
    std::printf(
        "\nsuccess: every car past the merge point by the margin, no contact, no freeze;"
        "\nmin_d_m: the median over seeds of the closest approach of any two cars;"
        "\nt_merge_s: the median time at which the last car passed the merge point;\n"
        "passing orders: the cars in the order they passed it, and in how many runs.\n");
  }
  return 0;
}

std::string study_description(const std::string& what) {
  if (what == "latency") {
    return "ml-ml and mpogames-mpogames (--pairs) with plan and command delays L (default "
           "0,50,100,200 ms; --split plan|command: one of them only): the ego's acceleration total "
           "variation, the amplitude and frequency of its dominant component over the first "
           "--window-s (default 5) s, also at or above --min-hz (default 1), success, collision, "
           "freeze; --plot DIR: latency.png. --runs FILE: the same over the runs of "
           "deploy/latency.sh (the stack's) instead of simulated ones.";
  }
  if (what == "inference") {
    return "Ego mpogames vs yield / noyield with MaxEnt and naive inference: the ego's belief in "
           "the true mode before, at and near the merge point.";
  }
  if (what == "perturb") {
    return "Ego ml and mpogames vs a perturbed other car (default mpogames, sine, amplitudes "
           "0,0.5,1,2 m/s^2 at 1 Hz): acceleration total variation, belief crossings of 0.5, time "
           "ambiguous, peak jerk.";
  }
  if (what == "ambiguous") {
    return "Ego ml and mpogames vs an other car (default mpogames) that blends its own two modes "
           "with w(t) = 0.5 + a sin(2 pi f t) (default a 0, 0.25, 0.5; f 1 Hz; --noise: std on w), "
           "and unperturbed: time ambiguous before the merge, tv_pass and peak jerk ratios, "
           "success; --plot DIR: ambiguous.png.";
  }
  return "A merge of N cars (default merge3; merge4): every car mpogames, then each car in turn "
         "ml, noinf, yield, noyield among mpogames cars: success, collision and freeze rates, "
         "closest approach, passing orders.";
}

int main_study(int argc, char** argv) {
  // The experiment: a CLI11 subcommand of `mpog-sim study` (its options are parsed below).
  auto study = cli::make_app("mpog-sim study",
                             "The paper's findings over N seeds (medians; see docs/study.md).");
  study->require_subcommand(1);
  for (const char* name : {"inference", "perturb", "ambiguous", "cars", "latency"}) {
    study->add_subcommand(name, study_description(name))->prefix_command();
  }
  if (auto rc = cli::parse(*study, std::min(argc - 1, 2), argv + 1)) return *rc;
  const std::string what = argv[2];
  StudyCommon c;
  if (what == "cars") c.scenario = "merge3";
  Strategy other = Strategy::kMpogames;
  Perturbation kind = Perturbation::kSine;
  std::vector<double> amplitudes = {0.0, 0.5, 1.0, 2.0};
  std::vector<double> freqs = {1.0};
  if (what == "ambiguous") amplitudes = {0.0, 0.25, 0.5};  // weight amplitudes a
  double weight_noise = 0.0;
  std::string plot_dir;
  std::vector<double> latencies = {0.0, 50.0, 100.0, 200.0};  // study latency, ms
  std::vector<std::array<Strategy, 2>> pairs = {{Strategy::kMl, Strategy::kMl},
                                                {Strategy::kMpogames, Strategy::kMpogames}};
  std::string split = "both";
  std::string runs_file;  // study latency --runs
  double window_s = nodes::RecorderParams{}.oscillation_window_s;
  double min_hz = nodes::RecorderParams{}.oscillation_min_hz;
  auto app = cli::make_app("mpog-sim study " + what, study_description(what));
  cli::value(*app, "--seeds", "N", "the number of seeds (medians over them)",
             [&](const std::string&, const char* next) {
               const long n = cli::to_int(next);
               if (n < 1)
                 cli::usage_error(kProgram, "--seeds must be >= 1, got " + std::string(next));
               c.seeds = static_cast<int>(n);
             });
  cli::value(*app, "--seed", "S", "the first seed (default 1)",
             [&](const std::string&, const char* next) {
               c.seed = cli::to_int(next);
               if (c.seed < 0)
                 cli::usage_error(kProgram, "--seed must be >= 0, got " + std::string(next));
             });
  cli::value(*app, "--jobs", "J",
             "run the independent runs on J threads (default 1); the results do not depend on J",
             [&](const std::string&, const char* next) {
               c.jobs = static_cast<int>(cli::to_int(next, 1, 64));
             });
  cli::flag(*app, "--json", "one JSON object instead of the table", [&] { c.json = true; });
  cli::value(*app, "--scenario", "NAME|PATH",
             "the scenario file (a NAME of deploy/scenarios or a PATH, docs/scenarios.md): lanes, "
             "the cars' starts and strategies, horizon, dt, beta, the stack's rates, the vehicle "
             "(default merge2)",
             [&](const std::string&, const char* next) { c.scenario = next; });
  cli::value(*app, "--beta", "B", "rationality of the MaxEnt game (default: the scenario's)",
             [&](const std::string& a, const char* next) {
               c.beta = cli::parse_double(kProgram, a, next);
               if (!(c.beta > 0))
                 cli::usage_error(kProgram, "--beta must be > 0, got " + std::string(next));
             });
  if ((what == "perturb" || what == "ambiguous"))
    cli::value(
        *app, "--other", "S", "the other car's strategy (default mpogames)",
        [&](const std::string& a, const char* next) { other = parse_strategy_or_exit(a, next); });
  if (what == "perturb")
    cli::value(*app, "--perturb", "sine|noise", "the perturbation (default sine)",
               [&](const std::string&, const char* next) {
                 const std::string v = next;
                 if (v == "sine")
                   kind = Perturbation::kSine;
                 else if (v == "noise")
                   kind = Perturbation::kNoise;
                 else
                   cli::usage_error(kProgram, "--perturb: unknown value '" + v + "' (sine, noise)");
               });
  if (what == "perturb")
    cli::value(
        *app, "--amplitudes", "A,..", "the perturbation's amplitudes in m/s^2 (default 0,0.5,1,2)",
        [&](const std::string& a, const char* next) { amplitudes = parse_list(a, next, 0.0); });
  if (what == "ambiguous")
    cli::value(*app, "--amplitudes", "a,..",
               "the weight amplitudes a, in [0, 0.5] (default 0,0.25,0.5)",
               [&](const std::string& a, const char* next) {
                 amplitudes = parse_list(a, next, 0.0);
                 for (const double w : amplitudes) {
                   if (w > 0.5) {
                     char got[32];
                     std::snprintf(got, sizeof got, "%g", w);
                     cli::usage_error(kProgram,
                                      "--amplitudes: weight amplitudes must be in [0, 0.5], got " +
                                          std::string(got));
                   }
                 }
               });
  if (what == "ambiguous")
    cli::value(*app, "--noise", "S",
               "std of Gaussian noise on the weight w per planner tick (default 0)",
               [&](const std::string& a, const char* next) {
                 weight_noise = cli::parse_double(kProgram, a, next);
                 if (weight_noise < 0) {
                   cli::usage_error(kProgram, "--noise must be >= 0, got " + std::string(next));
                 }
               });
  if (what == "ambiguous" || what == "latency")
    cli::value(*app, "--plot", "DIR", "write " + what + ".png",
               [&](const std::string&, const char* next) { plot_dir = next; });
  if (what != "latency") add_delay_options(*app, &c.base);
  add_hold_option(*app, &c.base);
  if (what == "latency") {
    cli::value(*app, "--latencies", "L,..", "the latencies in ms (default 0,50,100,200)",
               [&](const std::string& a, const char* next) {
                 latencies = parse_list(a, next, -INFINITY);  // checked against the horizon
               });
    cli::value(
        *app, "--pairs", "EGO-OTHER,..", "strategy pairs (default ml-ml,mpogames-mpogames)",
        [&](const std::string& a, const char* next) { pairs = parse_pairs_or_exit(a, next); });
    cli::value(*app, "--split", "both|plan|command",
               "delay both the plans and the commands by L (default), or only one of them",
               [&](const std::string&, const char* next) {
                 split = next;
                 if (split != "both" && split != "plan" && split != "command") {
                   cli::usage_error(kProgram,
                                    "--split: expected both, plan or command, got '" + split + "'");
                 }
               });
    cli::value(*app, "--window-s", "W", "the dominant component's window, s (default 5)",
               [&](const std::string& a, const char* next) {
                 window_s = cli::parse_double(kProgram, a, next);
                 if (!(window_s > 0)) {
                   cli::usage_error(kProgram, "--window-s must be > 0, got " + std::string(next));
                 }
               });
    cli::value(*app, "--runs", "FILE",
               "the runs from FILE (deploy/latency.sh's runs.jsonl: one launcher outcome a line, "
               "with latency_ms, pair, n) instead of simulating them; --window-s and --min-hz "
               "then only label the table: the runs' own recorder chose them",
               [&](const std::string&, const char* next) { runs_file = next; });
    cli::value(*app, "--min-hz", "F", "the band of the oscillation figure, Hz (default 1)",
               [&](const std::string& a, const char* next) {
                 min_hz = cli::parse_double(kProgram, a, next);
                 if (!(min_hz >= 0)) {
                   cli::usage_error(kProgram, "--min-hz must be >= 0, got " + std::string(next));
                 }
               });
  }
  if ((what == "perturb" || what == "ambiguous"))
    cli::value(*app, "--frequencies", "F,..", "the frequencies in Hz (default 1)",
               [&](const std::string& a, const char* next) { freqs = parse_list(a, next, 0.0); });
  if (auto rc = cli::parse(*app, argc - 2, argv + 2)) return *rc;
  c.setup = load_merge_setup(c.scenario);
  if (std::isnan(c.beta)) c.beta = c.setup.beta;
  check_delays(c.setup, c.base);
  if (what == "cars") return run_study_cars(c);
  if (c.setup.num_cars() != 2) {
    cli::usage_error(kProgram, "study " + what + " takes a scenario of two cars, " + c.scenario +
                                   " has " + std::to_string(c.setup.num_cars()));
  }
  if (what == "latency") {
    return run_study_latency(c, latencies, pairs, split, window_s, min_hz, plot_dir, runs_file);
  }
  if (what == "ambiguous") {
    check_ambiguous_other(c.setup, other);
    return run_study_ambiguous(c, other, amplitudes, freqs, weight_noise, plot_dir);
  }
  return what == "inference" ? run_study_inference(c)
                             : run_study_perturb(c, other, kind, amplitudes, freqs);
}

// mpog-sim scenario [NAME|PATH]: loads a scenario as every entry point does and prints what it
// holds (exit 2 naming file, line, key and value when it does not load).
int main_scenario(int argc, char** argv) {
  std::string name = kDefaultScenario;
  auto app = cli::make_app("mpog-sim scenario",
                           "Loads a scenario as every entry point does and prints what it holds "
                           "(exit 2 naming file, line, key and value when it does not load).");
  app->add_option("scenario", name, "a NAME of deploy/scenarios or a PATH (default merge2)")
      ->type_name("NAME|PATH");
  if (auto rc = cli::parse(*app, argc - 1, argv + 1)) return *rc;
  const MergeSetup m = load_merge_setup(name);
  const Scenario& s = m.scenario;
  std::printf("scenario %s (%s)%s%s\n", s.name.c_str(), s.source.c_str(),
              s.description.empty() ? "" : ": ", s.description.c_str());
  for (const ScenarioLane& l : s.lanes) {
    std::printf("  lane %-8s %zu points, %.2f m long, %.2f m wide\n", l.name.c_str(),
                l.points.size(), l.lane.length_m(), l.width_m);
  }
  for (const ScenarioConflict& c : s.conflicts) {
    std::printf("  conflict %s at (%.3f, %.3f): s", c.name.c_str(), c.x_m, c.y_m);
    for (std::size_t k = 0; k < c.lanes.size(); ++k) {
      std::printf("%s %.3f m on %s", k == 0 ? "" : ",", c.s_m[k], c.lane_names[k].c_str());
    }
    std::printf("\n");
  }
  for (const ScenarioCar& c : s.cars) {
    std::printf(
        "  car %d on %s: s %.3f m (%.3f m before the conflict point), n %.3f m, %.2f m/s "
        "(target %.2f), VESC %d, %s\n",
        c.id, s.lanes[static_cast<std::size_t>(c.lane)].name.c_str(), c.start_s_m,
        m.road.conflict_s_m[static_cast<std::size_t>(c.lane)] - c.start_s_m, c.start_n_m,
        c.start_speed_mps, c.target_speed_mps, c.vesc_id, c.strategy.c_str());
  }
  std::printf(
      "  game: horizon %d x %.3f s, beta %g; rates: plant %g Hz, state %g Hz, planner %g Hz, "
      "farm %g Hz\n",
      s.horizon, s.dt_s, s.beta, s.rates.plant_hz, s.rates.state_hz, s.rates.planner_hz,
      s.rates.farm_hz);
  std::printf("  vehicle: wheelbase %.3f m, radius %.2f m, max steer %.2f rad, %.0f ERPM per m/s\n",
              s.vehicle.wheelbase_m, s.vehicle.radius_m, s.vehicle.max_steer_rad,
              s.vehicle.speed_to_erpm_gain);
  return 0;
}

int main_modes(int argc, char** argv) {
  ModesOptions o;
  auto app = cli::make_app("mpog-sim modes",
                           "Solves the merge's two local Nash equilibria (mode 0: ego first, mode "
                           "1: other first) from the symmetric start, with the MaxEnt LQ game "
                           "around each.");
  cli::flag(*app, "--json", "one JSON object instead of the table", [&] { o.json = true; });
  cli::value(*app, "--distance", "M", "both cars start M metres before the merge point (default 3)",
             [&](const std::string& a, const char* next) {
               o.distance_m = cli::parse_double(kProgram, a, next);
               if (!(o.distance_m > 0))
                 cli::usage_error(kProgram, "--distance must be > 0, got " + std::string(next));
             });
  cli::value(*app, "--speed", "V", "both cars start at V m/s (default 2)",
             [&](const std::string& a, const char* next) {
               o.speed_mps = cli::parse_double(kProgram, a, next);
               if (!(o.speed_mps >= 0))
                 cli::usage_error(kProgram, "--speed must be >= 0, got " + std::string(next));
             });
  cli::value(*app, "--beta", "B",
             "rationality (inverse temperature) of the MaxEnt game (default 1)",
             [&](const std::string& a, const char* next) {
               o.beta = cli::parse_double(kProgram, a, next);
               if (!(o.beta > 0))
                 cli::usage_error(kProgram, "--beta must be > 0, got " + std::string(next));
             });
  cli::value(*app, "--threads", "N", "thread-pool size for the modes (default 2)",
             [&](const std::string&, const char* next) {
               o.threads = static_cast<int>(cli::to_int(next, 1, 64));
             });
  if (auto rc = cli::parse(*app, argc - 1, argv + 1)) return *rc;
  return run_modes(o);
}

}  // namespace
}  // namespace mpog

int main(int argc, char** argv) {
  // The commands: CLI11 subcommands, each parsing its own options (main_merge, ...).
  struct Command {
    const char* name;
    const char* help;
    int (*run)(int argc, char** argv);  // argv[1] is the command
  };
  const Command commands[] = {
      {"modes", "the merge's two local Nash equilibria from the symmetric start", mpog::main_modes},
      {"merge", "one closed-loop merge on the stack's own nodes", mpog::main_merge},
      {"matrix", "every ego x other strategy pair over N randomised trials (Table I)",
       mpog::main_matrix},
      {"faults", "the fault campaign", mpog::main_faults},
      {"study", "the paper's findings over N seeds (inference, perturb, ambiguous, cars)",
       mpog::main_study},
      {"scenario", "load a scenario and print what it holds", mpog::main_scenario},
      {"orders", "the passing orders (modes) of a game of 2 to 4 cars", mpog::main_orders},
  };
  auto app = mpog::cli::make_app(mpog::kProgram, "In-process experiments with the game core.");
  app->require_subcommand(1);
  for (const Command& c : commands) app->add_subcommand(c.name, c.help)->prefix_command();
  // --help-all: this help and every command's (the man page, cmake/mpog_man_pages.cmake).
  app->add_flag_callback(
         "--help-all",
         [&] {
           std::fputs(app->help().c_str(), stdout);
           std::string help = "--help";
           for (const Command& c : commands) {
             std::string name = c.name;
             std::vector<std::string> whats = {""};
             if (name == "study") whats = {"inference", "perturb", "ambiguous", "cars", "latency"};
             for (std::string& what : whats) {
               std::printf("\n");
               std::vector<char*> sub_argv = {argv[0], name.data()};
               if (!what.empty()) sub_argv.push_back(what.data());
               sub_argv.push_back(help.data());
               c.run(static_cast<int>(sub_argv.size()), sub_argv.data());
             }
           }
           throw CLI::Success();
         },
         "print this help and every command's")
      ->group("");
  if (auto rc = mpog::cli::parse(*app, std::min(argc, 2), argv)) return *rc;
  const std::string command = argv[1];
  // The nodes log what the services log (watchdog stops, dropped samples): to stderr, so stdout
  // stays the results; warnings and worse only (a study runs thousands of merges).
  mpog::runtime::setup_logging("mpog-sim", "warn");
  try {
    for (const Command& c : commands) {
      if (command == c.name) return c.run(argc, argv);
    }
  } catch (const mpog::ScenarioError& e) {
    std::fprintf(stderr, "mpog-sim: %s\n", e.what());
    return mpog::kScenarioErrorExitCode;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-sim: %s\n", e.what());
    return mpog::cli::kExitFailure;
  }
  return mpog::cli::kExitUsage;  // not reached: CLI11 refused any other command
}
