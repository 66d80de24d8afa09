// Dumps the game core's solutions on the benchmarks' problems with full precision ("%.17g"), so
// that two builds of the solvers can be compared number by number (issue 17: "equilibria,
// policies and values equal to today's"): bench/solution_delta.sh OLD NEW builds this one source
// against each tree and compares the two dumps (docs/core.md, "Old against new").
//
// It uses only what the baseline a3e09c4 has too: MergeProblem, CarGame<N>, IlqrSolver,
// MaxEntLqGame and LqGameSolution, with every option at its default. Per problem:
//   solve: the iLQR's report (status, iterations, costs, passes), the solution x_t, u_t, the last
//          backward pass's gains K_t, then the MaxEnt LQ game pass (beta = 1) around the solution;
//   pass:  the game pass alone around a fixed nominal (--nominal FILE: the nominals another build
//          wrote with --write-nominal, so both builds take the same nominal to the last bit).
// A pass writes P_t, alpha_t, H_t, the covariances, and per player Z_t, zeta_t and c_t.
//
//   mpog-solution-dump [--write-nominal FILE] [--nominal FILE] > dump.json
// (build/bin/mpog-solution-dump in this tree; solution-delta-dump where the script builds it).
// Exit 0; 2 on a usage error or an unreadable nominal file. The options on CLI11 itself, not on
// cli/app.h: the baseline tree has no cli/ (bench/solution_dump.cmake links CLI11 there too).
#include <CLI/CLI.hpp>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "common/car_game.h"
#include "common/ilqr.h"
#include "common/lq_game.h"
#include "common/merge.h"

namespace mpog {
namespace {

constexpr double kBeta = 1.0;
constexpr double kStartDistance_m = 3.0;  // bench/solver_bench.cc's start
constexpr double kStartSpeed_mps = 2.0;

// A nominal as text: its state and control coordinates, in order.
struct Nominal {
  std::vector<double> x;
  std::vector<double> u;
};
using Nominals = std::map<std::string, Nominal>;

void number(double v) {
  if (std::isfinite(v)) {
    std::printf("%.17g", v);
  } else {
    std::printf("null");
  }
}

// A matrix or vector as one flat list, row by row.
template <class M>
void matrix(const M& m) {
  std::printf("[");
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) {
      if (r + c > 0) std::printf(",");
      number(m(r, c));
    }
  }
  std::printf("]");
}

template <class V>
void sequence(const char* key, const V& v) {
  std::printf(",\n  \"%s\": [", key);
  for (size_t t = 0; t < v.size(); ++t) {
    if (t > 0) std::printf(",");
    matrix(v[t]);
  }
  std::printf("]");
}

template <class D>
void pass(const LqStatus status, const LqGameSolution<D>& s) {
  std::printf(",\n  \"lq_status\": \"%s\"", to_string(status));
  sequence("P", s.P);
  sequence("alpha", s.alpha);
  sequence("H", s.H);
  sequence("covariance", s.covariance);
  std::printf(",\n  \"Z\": [");
  for (int i = 0; i < D::N; ++i) {
    std::printf(i > 0 ? ",[" : "[");
    for (size_t t = 0; t < s.Z[i].size(); ++t) {
      if (t > 0) std::printf(",");
      matrix(s.Z[i][t]);
    }
    std::printf("]");
  }
  std::printf("],\n  \"zeta\": [");
  for (int i = 0; i < D::N; ++i) {
    std::printf(i > 0 ? ",[" : "[");
    for (size_t t = 0; t < s.zeta[i].size(); ++t) {
      if (t > 0) std::printf(",");
      matrix(s.zeta[i][t]);
    }
    std::printf("]");
  }
  std::printf("],\n  \"c\": [");
  for (int i = 0; i < D::N; ++i) {
    std::printf(i > 0 ? ",[" : "[");
    for (size_t t = 0; t < s.c[i].size(); ++t) {
      if (t > 0) std::printf(",");
      number(s.c[i][t]);
    }
    std::printf("]");
  }
  std::printf("]");
}

bool first_problem = true;

void begin(const std::string& name, const char* kind, int n, int horizon) {
  std::printf("%s{\"name\": \"%s\", \"kind\": \"%s\", \"N\": %d, \"T\": %d",
              first_problem ? "" : ",\n", name.c_str(), kind, n, horizon);
  first_problem = false;
}

// iLQR from `initial` at x0 (warm: then the bench's warm re-solve, from the solution's x_1 and
// the solution shifted one step), and the game pass around the solution.
template <int N>
void solve(const std::string& name, const CarGame<N>& game, const typename CarDims<N>::State& x0,
           const AlignedVector<typename CarDims<N>::Control>& initial, bool warm,
           Nominals* written) {
  using D = CarDims<N>;
  IlqrSolver<D> ilqr(&game.potential(), IlqrOptions());
  ilqr.set_initial_controls(initial);
  SolveReport r = ilqr.solve(x0);
  if (warm) {
    const typename D::State x1 = ilqr.solution().x[1];
    ilqr.warm_start_from_solution(1);
    r = ilqr.solve(x1);
  }
  const Trajectory<D>& sol = ilqr.solution();
  begin(name, "solve", N, game.horizon());
  std::printf(
      ",\n  \"status\": \"%s\", \"iterations\": %d, \"backward_passes\": %d, "
      "\"forward_passes\": %d, \"initial_cost\": ",
      to_string(r.status), r.iterations, r.backward_passes, r.forward_passes);
  number(r.initial_cost);
  std::printf(", \"cost\": ");
  number(r.cost);
  sequence("x", sol.x);
  sequence("u", sol.u);
  sequence("K", ilqr.feedback_gains());
  MaxEntLqGame<D> lq(&game, kBeta);
  LqGameSolution<D> out(game.horizon());
  pass(lq.solve(sol, &out), out);
  std::printf("}");
  Nominal& w = (*written)[name];
  for (const auto& x : sol.x) w.x.insert(w.x.end(), x.data(), x.data() + x.size());
  for (const auto& u : sol.u) w.u.insert(w.u.end(), u.data(), u.data() + u.size());
}

// The game pass alone around `name`'s nominal from the file (skipped when the file has none).
template <int N>
void fixed_pass(const std::string& name, const CarGame<N>& game, const Nominals& nominals) {
  using D = CarDims<N>;
  const auto it = nominals.find(name);
  if (it == nominals.end()) return;
  const int T = game.horizon();
  Trajectory<D> nominal(T);
  if (it->second.x.size() != static_cast<size_t>((T + 1) * D::NX) ||
      it->second.u.size() != static_cast<size_t>(T * D::NU)) {
    std::fprintf(stderr, "solution dump: the nominal of %s has the wrong size\n", name.c_str());
    std::exit(2);
  }
  for (int t = 0; t <= T; ++t) {
    for (int k = 0; k < D::NX; ++k) nominal.x[t][k] = it->second.x[t * D::NX + k];
  }
  for (int t = 0; t < T; ++t) {
    for (int k = 0; k < D::NU; ++k) nominal.u[t][k] = it->second.u[t * D::NU + k];
  }
  begin("pass_" + name, "pass", N, T);
  sequence("x", nominal.x);
  sequence("u", nominal.u);
  MaxEntLqGame<D> lq(&game, kBeta);
  LqGameSolution<D> out(T);
  pass(lq.solve(nominal, &out), out);
  std::printf("}");
}

// N cars on the merge's two lanes (hand-built, the same in every tree: the baseline has no
// scenario files): cars 0, 1 on lane 0 and 2, 3 on lane 1, `distance` metres before the merge
// point, on their centrelines at the bench's speed, every car with the merge's car 0 cost.
template <int N>
struct Cars {
  std::array<const Lane*, N> lanes;
  std::array<CarCostParams, N> costs;
  CarGame<N> game;
  typename CarDims<N>::State x0;
  AlignedVector<typename CarDims<N>::Control> zero;

  static std::array<const Lane*, N> lanes_of(const MergeProblem& merge) {
    std::array<const Lane*, N> l;
    for (int i = 0; i < N; ++i) l[i] = &merge.scenario().lanes[i < 2 ? 0 : 1];
    return l;
  }
  static std::array<CarCostParams, N> costs_of(const MergeProblem& merge) {
    std::array<CarCostParams, N> c;
    c.fill(merge.params().costs[0]);
    return c;
  }
  explicit Cars(const MergeProblem& merge)
      : lanes(lanes_of(merge)),
        costs(costs_of(merge)),
        game(merge.params().game, lanes, costs),
        zero(merge.params().game.horizon, CarDims<N>::Control::Zero()) {
    const double distance_m[4] = {3.0, 4.5, 3.6, 5.1};
    for (int i = 0; i < N; ++i) {
      x0.template segment<car::kStateDim>(CarDims<N>::state_offset(i)) = car_state_on_lane(
          *lanes[i], merge.scenario().merge_s_m - distance_m[i], 0.0, kStartSpeed_mps);
    }
  }
};

bool read_nominals(const char* path, Nominals* out) {
  std::ifstream in(path);
  if (!in) return false;
  std::string name;
  size_t nx = 0, nu = 0;
  while (in >> name >> nx >> nu) {
    Nominal& n = (*out)[name];
    n.x.resize(nx);
    n.u.resize(nu);
    for (double& v : n.x) in >> v;
    for (double& v : n.u) in >> v;
    if (!in) return false;
  }
  return in.eof();
}

bool write_nominals(const char* path, const Nominals& nominals) {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return false;
  for (const auto& [name, n] : nominals) {
    std::fprintf(f, "%s %zu %zu\n", name.c_str(), n.x.size(), n.u.size());
    for (double v : n.x) std::fprintf(f, "%.17g\n", v);
    for (double v : n.u) std::fprintf(f, "%.17g\n", v);
  }
  return std::fclose(f) == 0;
}

int run(int argc, char** argv) {
  std::string write_path;
  std::string nominal_path;
  CLI::App app(
      "Dumps the game core's solutions on the benchmarks' problems in full precision, as JSON on "
      "stdout (bench/solution_delta.sh compares two builds' dumps).",
      "mpog-solution-dump");
  app.add_option("--write-nominal", write_path,
                 "also write each solve's nominal to FILE (for another build's --nominal)")
      ->type_name("FILE");
  app.add_option("--nominal", nominal_path,
                 "run the game pass alone around the nominals in FILE (--write-nominal's)")
      ->type_name("FILE")
      ->check(CLI::ExistingFile);
#ifndef MPOG_DUMP_VERSION
#define MPOG_DUMP_VERSION "unknown"
#endif
  app.set_version_flag("--version", std::string("mpog-solution-dump ") + MPOG_DUMP_VERSION);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::printf("%s", app.help().c_str());
    return 0;
  } catch (const CLI::CallForVersion&) {
    std::printf("%s\n", app.version().c_str());
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "mpog-solution-dump: %s (--help: the options)\n", e.what());
    return 2;
  }
  Nominals fixed;
  if (!nominal_path.empty() && !read_nominals(nominal_path.c_str(), &fixed)) {
    std::fprintf(stderr, "solution dump: cannot read the nominals in %s\n", nominal_path.c_str());
    return 2;
  }

  const MergeProblem merge{MergeParams()};
  const MergeState x0 = merge.symmetric_start(kStartDistance_m, kStartSpeed_mps);
  const Cars<3> cars3(merge);
  const Cars<4> cars4(merge);
  Nominals written;
  std::printf("{\"problems\": [\n");
  const char* const mode_name[2] = {"ego_first", "other_first"};
  for (int z = 0; z < 2; ++z) {
    AlignedVector<MergeControl> cold(static_cast<size_t>(merge.game().horizon()));
    merge.initializer().initialize(z, x0, &cold);
    solve<2>(std::string("merge2_cold_") + mode_name[z], merge.game(), x0, cold, false, &written);
    solve<2>(std::string("merge2_warm_") + mode_name[z], merge.game(), x0, cold, true, &written);
  }
  solve<3>("cars3_cold", cars3.game, cars3.x0, cars3.zero, false, &written);
  solve<3>("cars3_warm", cars3.game, cars3.x0, cars3.zero, true, &written);
  solve<4>("cars4_cold", cars4.game, cars4.x0, cars4.zero, false, &written);
  solve<4>("cars4_warm", cars4.game, cars4.x0, cars4.zero, true, &written);
  for (int z = 0; z < 2; ++z) {
    fixed_pass<2>(std::string("merge2_cold_") + mode_name[z], merge.game(), fixed);
  }
  fixed_pass<3>("cars3_cold", cars3.game, fixed);
  fixed_pass<4>("cars4_cold", cars4.game, fixed);
  std::printf("\n]}\n");
  if (!write_path.empty() && !write_nominals(write_path.c_str(), written)) {
    std::fprintf(stderr, "solution dump: cannot write %s\n", write_path.c_str());
    return 2;
  }
  return 0;
}

}  // namespace
}  // namespace mpog

int main(int argc, char** argv) {
  return mpog::run(argc, argv);
}
