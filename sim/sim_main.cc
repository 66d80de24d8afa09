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
#include <string>

#include "common/merge.h"
#include "common/qmdp.h"
#include "sim/cli.h"

namespace mpog {
namespace {

constexpr const char* kProgram = "mpog-sim";

void print_help() {
  std::printf(
      "usage: mpog-sim modes [--distance M] [--speed V] [--beta B] [--threads N] [--json]\n"
      "\n"
      "modes    solve the merge's two local Nash equilibria (mode 0: ego first, mode 1: other\n"
      "         first) from the symmetric start, with the MaxEnt LQ game around each.\n"
      "  --distance M   both cars start M metres before the merge point (default 3)\n"
      "  --speed V      both cars start at V m/s (default 2)\n"
      "  --beta B       rationality (inverse temperature) of the MaxEnt game (default 1)\n"
      "  --threads N    thread-pool size for the modes (default 2)\n"
      "  --json         one JSON object instead of the table\n");
}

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

int main_modes(int argc, char** argv) {
  ModesOptions o;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    const char* next = i + 1 < argc ? argv[i + 1] : nullptr;
    if (a == "--json") {
      o.json = true;
    } else if (a == "--distance") {
      o.distance_m = cli::parse_double(kProgram, a, next);
      ++i;
      if (!(o.distance_m > 0))
        cli::usage_error(kProgram, "--distance must be > 0, got " + std::string(next));
    } else if (a == "--speed") {
      o.speed_mps = cli::parse_double(kProgram, a, next);
      ++i;
      if (!(o.speed_mps >= 0))
        cli::usage_error(kProgram, "--speed must be >= 0, got " + std::string(next));
    } else if (a == "--beta") {
      o.beta = cli::parse_double(kProgram, a, next);
      ++i;
      if (!(o.beta > 0)) cli::usage_error(kProgram, "--beta must be > 0, got " + std::string(next));
    } else if (a == "--threads") {
      const long t = cli::parse_int(kProgram, a, next);
      ++i;
      if (t < 1 || t > 64)
        cli::usage_error(kProgram, "--threads must be in 1..64, got " + std::string(next));
      o.threads = static_cast<int>(t);
    } else if (a == "--help" || a == "-h") {
      print_help();
      return 0;
    } else {
      cli::usage_error(kProgram, "unknown option for 'modes': '" + a + "'");
    }
  }
  return run_modes(o);
}

}  // namespace
}  // namespace mpog

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    mpog::print_help();
    return argc < 2 ? mpog::cli::kUsageError : 0;
  }
  const std::string command = argv[1];
  try {
    if (command == "modes") return mpog::main_modes(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-sim: %s\n", e.what());
    return 1;
  }
  mpog::cli::usage_error(mpog::kProgram, "unknown command '" + command + "'");
}
