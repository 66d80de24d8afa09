// iLQR / box-DDP (common/ilqr.h) and its box QP (common/box_qp.h) against oracles: a
// finite-horizon Riccati recursion computed here for linear-quadratic problems, the KKT
// conditions of the box-constrained problem by finite differences of the total cost, brute-force
// enumeration of active sets for the box QP; plus input validation, the time budget and option
// checks.
#include "common/ilqr.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "common/box_qp.h"
#include "common/clock.h"
#include "common/game.h"
#include "common/potential_game.h"

namespace mpog {
namespace {

constexpr double kRiccatiTol = 1e-8;  // iLQR controls vs the Riccati solution
constexpr double kFdStep = 1e-6;      // central differences of the total cost
constexpr double kKktTol = 1e-6;      // |dJ/du| at free controls; sign slack at active ones
constexpr double kBoxQpTol = 1e-8;    // box QP minimiser vs enumeration
constexpr double kBoundTol = 1e-12;   // "at the bound"
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

template <typename Fn>
void ExpectInvalidArgument(Fn&& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' does not contain '" << needle << "'";
  }
}

// A linear-quadratic Ocp: x' = A x + B u, l = 1/2 x'Qx + q'x + 1/2 u'Ru + r'u,
// Phi = 1/2 x'Qf x + qf'x, box bounds. A and B are block-diagonal over the players (the iLQR
// backward pass multiplies by the diagonal blocks only); Q and R may couple the players.
// Optionally advances a ManualClock by one nanosecond per dynamics step (a solve "costs time").
template <class D>
class LqOcp final : public Ocp<D> {
 public:
  using State = typename D::State;
  using Control = typename D::Control;

  int horizon() const override { return T; }
  void step(int /*t*/, const State& x, const Control& u, State* x_next,
            Linearization<D>* lin) const override {
    *x_next = A * x + B * u;
    if (lin != nullptr) {
      lin->A = A;
      lin->B = B;
    }
    if (tick != nullptr) tick->advance_ns(1);
  }
  double running_cost(int /*t*/, const State& x, const Control& u,
                      CostExpansion<D>* e) const override {
    const double value = 0.5 * x.dot(Q * x) + q.dot(x) + 0.5 * u.dot(R * u) + r.dot(u);
    if (e != nullptr) {
      e->value = value;
      e->q = Q * x + q;
      e->Q = Q;
      e->r = R * u + r;
      e->R = R;
    }
    return value;
  }
  double terminal_cost(const State& x, CostExpansion<D>* e) const override {
    const double value = 0.5 * x.dot(Qf * x) + qf.dot(x);
    if (e != nullptr) {
      e->set_zero();
      e->value = value;
      e->q = Qf * x + qf;
      e->Q = Qf;
    }
    return value;
  }
  const Control& control_lower() const override { return lower; }
  const Control& control_upper() const override { return upper; }

  int T = 30;
  typename D::StateMatrix A, Q, Qf;
  typename D::InputMatrix B;
  typename D::ControlMatrix R;
  State q, qf;
  Control r;
  Control lower = Control::Constant(-1e6);
  Control upper = Control::Constant(1e6);
  ManualClock* tick = nullptr;
};

// Double integrators (one per player, with different steps), coupled quadratic costs drawn from a
// seeded RNG, and linear terms so the solution is affine, not just linear, in x0.
template <class D>
LqOcp<D> MakeProblem(unsigned seed) {
  static_assert(D::NXA == 2 && D::NUA == 1, "double integrators");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  LqOcp<D> p;
  p.A.setZero();
  p.B.setZero();
  for (int i = 0; i < D::N; ++i) {
    const double dt = 0.1 + 0.05 * i;
    const int o = D::state_offset(i), c = D::control_offset(i);
    p.A(o, o) = 1.0;
    p.A(o, o + 1) = dt;
    p.A(o + 1, o + 1) = 1.0;
    p.B(o, c) = 0.5 * dt * dt;
    p.B(o + 1, c) = dt;
  }
  using SM = typename D::StateMatrix;
  using CM = typename D::ControlMatrix;
  SM M;
  for (int a = 0; a < D::NX; ++a)
    for (int b = 0; b < D::NX; ++b) M(a, b) = unit(rng);
  p.Q = 0.3 * M * M.transpose() + 0.2 * SM::Identity();
  for (int a = 0; a < D::NX; ++a)
    for (int b = 0; b < D::NX; ++b) M(a, b) = unit(rng);
  p.Qf = 2.0 * M * M.transpose() + SM::Identity();
  CM N;
  for (int a = 0; a < D::NU; ++a)
    for (int b = 0; b < D::NU; ++b) N(a, b) = unit(rng);
  p.R = 0.2 * N * N.transpose() + 0.3 * CM::Identity();
  for (int a = 0; a < D::NX; ++a) {
    p.q[a] = 0.2 * unit(rng);
    p.qf[a] = unit(rng);
  }
  for (int a = 0; a < D::NU; ++a) p.r[a] = 0.1 * unit(rng);
  return p;
}

// The finite-horizon Riccati recursion with affine terms, computed independently of the solver:
// V_t(x) = 1/2 x'P_t x + p_t'x, u_t = K_t x + k_t.
template <class D>
Trajectory<D> RiccatiSolution(const LqOcp<D>& p, const typename D::State& x0) {
  using SM = typename D::StateMatrix;
  using CM = typename D::ControlMatrix;
  using GM = typename D::GainMatrix;
  AlignedVector<GM> K(p.T);
  AlignedVector<typename D::Control> k(p.T);
  SM P = p.Qf;
  typename D::State pv = p.qf;
  for (int t = p.T - 1; t >= 0; --t) {
    const CM Quu = p.R + p.B.transpose() * P * p.B;
    const GM Qux = p.B.transpose() * P * p.A;
    const typename D::Control Qu = p.r + p.B.transpose() * pv;
    const Eigen::FullPivLU<CM> lu(Quu);
    K[t] = -lu.solve(Qux);
    k[t] = -lu.solve(Qu);
    const SM Pn = p.Q + p.A.transpose() * P * p.A + Qux.transpose() * K[t];
    pv = p.q + p.A.transpose() * pv + Qux.transpose() * k[t];
    P = 0.5 * (Pn + Pn.transpose());
  }
  Trajectory<D> traj(p.T);
  traj.x[0] = x0;
  for (int t = 0; t < p.T; ++t) {
    traj.u[t] = K[t] * traj.x[t] + k[t];
    traj.x[t + 1] = p.A * traj.x[t] + p.B * traj.u[t];
  }
  return traj;
}

// Total cost of controls U from x0 (the function whose KKT conditions are checked).
template <class D>
double TotalCost(const Ocp<D>& ocp, const typename D::State& x0,
                 const AlignedVector<typename D::Control>& u) {
  Trajectory<D> traj(ocp.horizon());
  traj.x[0] = x0;
  traj.u = u;
  rollout(ocp, &traj);
  return ocp_cost(ocp, traj);
}

template <class D>
class IlqrLqTest : public ::testing::Test {};

using Dims = ::testing::Types<GameDims<1, 2, 1>, GameDims<2, 2, 1>>;
TYPED_TEST_SUITE(IlqrLqTest, Dims);

template <class D>
typename D::State StartState(double scale) {
  typename D::State x0;
  for (int i = 0; i < D::N; ++i) {
    x0[D::state_offset(i)] = scale * (1.0 + 0.5 * i);
    x0[D::state_offset(i) + 1] = -0.5 * scale;
  }
  return x0;
}

TYPED_TEST(IlqrLqTest, MatchesRiccatiWithinTwoIterations) {
  using D = TypeParam;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const LqOcp<D> ocp = MakeProblem<D>(seed);
    const typename D::State x0 = StartState<D>(1.0 + 0.3 * seed);
    const Trajectory<D> oracle = RiccatiSolution(ocp, x0);
    IlqrSolver<D> solver(&ocp, IlqrOptions{});
    const SolveReport report = solver.solve(x0);
    EXPECT_EQ(report.status, SolveStatus::kConverged) << to_string(report.status);
    EXPECT_LE(report.iterations, 2) << "seed " << seed;
    ASSERT_TRUE(solver.has_solution());
    const Trajectory<D>& sol = solver.solution();
    double worst = 0.0;
    for (int t = 0; t < ocp.T; ++t) {
      for (int j = 0; j < D::NU; ++j) {
        EXPECT_NEAR(sol.u[t][j], oracle.u[t][j], kRiccatiTol) << "seed " << seed << " t " << t;
        worst = std::max(worst, std::abs(sol.u[t][j] - oracle.u[t][j]));
      }
    }
    for (int t = 0; t <= ocp.T; ++t) {
      EXPECT_LE((sol.x[t] - oracle.x[t]).template lpNorm<Eigen::Infinity>(), 10 * kRiccatiTol);
    }
    EXPECT_NEAR(report.cost, ocp_cost(ocp, oracle), 1e-10 * (1.0 + std::abs(report.cost)));
    EXPECT_LT(report.cost, report.initial_cost);
    // The solution's own cost is the reported cost.
    EXPECT_DOUBLE_EQ(ocp_cost(ocp, sol), report.cost);
    this->RecordProperty("worst_riccati_error_seed" + std::to_string(seed), std::to_string(worst));
  }
}

TYPED_TEST(IlqrLqTest, FeedbackGainsAreTheRiccatiGains) {
  // At the optimum of an LQ problem with wide bounds, the last backward pass's gains are the
  // Riccati K_t (up to the regularisation, which is at most ~1e-7 relative by then).
  using D = TypeParam;
  const LqOcp<D> ocp = MakeProblem<D>(9);
  IlqrSolver<D> solver(&ocp, IlqrOptions{});
  const typename D::State x0 = StartState<D>(1.0);
  solver.solve(x0);
  // Riccati gains: K_t = -Quu^-1 Qux with the value of t + 1; u_t(x) - u_t(x') = K_t (x - x').
  typename D::State x1 = x0;
  x1[0] += 1.0;
  const Trajectory<D> a = RiccatiSolution(ocp, x0);
  const Trajectory<D> b = RiccatiSolution(ocp, x1);
  // Along the first step the Riccati feedback maps the state difference to the control
  // difference; compare with the solver's K_0.
  const typename D::Control du = b.u[0] - a.u[0];
  const typename D::Control pred = solver.feedback_gains()[0] * (x1 - x0);
  EXPECT_LE((du - pred).template lpNorm<Eigen::Infinity>(), 1e-5);
}

TYPED_TEST(IlqrLqTest, TightBoundsSatisfyKkt) {
  using D = TypeParam;
  for (unsigned seed = 11; seed <= 14; ++seed) {
    LqOcp<D> ocp = MakeProblem<D>(seed);
    const typename D::State x0 = StartState<D>(3.0);
    // Bounds at a fraction of the unbounded optimum's extreme controls, so that some bind and
    // some stay free.
    const Trajectory<D> unbounded = RiccatiSolution(ocp, x0);
    for (int j = 0; j < D::NU; ++j) {
      double lo = 0.0, hi = 0.0;
      for (int t = 0; t < ocp.T; ++t) {
        lo = std::min(lo, unbounded.u[t][j]);
        hi = std::max(hi, unbounded.u[t][j]);
      }
      ocp.lower[j] = 0.8 * lo - 0.01;
      ocp.upper[j] = 0.7 * hi + 0.01;
    }
    IlqrOptions options;
    options.cost_tolerance = 1e-14;
    options.step_tolerance = 1e-10;
    IlqrSolver<D> solver(&ocp, options);
    const SolveReport report = solver.solve(x0);
    EXPECT_EQ(report.status, SolveStatus::kConverged) << to_string(report.status);
    const Trajectory<D>& sol = solver.solution();
    int active = 0, free = 0;
    double worst_free = 0.0;
    for (int t = 0; t < ocp.T; ++t) {
      for (int j = 0; j < D::NU; ++j) {
        const double u = sol.u[t][j];
        ASSERT_GE(u, ocp.lower[j]) << "t " << t;
        ASSERT_LE(u, ocp.upper[j]) << "t " << t;
        AlignedVector<typename D::Control> up = sol.u, um = sol.u;
        up[t][j] += kFdStep;
        um[t][j] -= kFdStep;
        const double g = (TotalCost(ocp, x0, up) - TotalCost(ocp, x0, um)) / (2.0 * kFdStep);
        const std::string where =
            "seed " + std::to_string(seed) + " t " + std::to_string(t) + " j " + std::to_string(j);
        if (u <= ocp.lower[j] + kBoundTol) {
          // Held at the lower bound: lowering u further would not help, dJ/du >= 0 (the descent
          // direction -dJ/du points out of the box).
          ++active;
          EXPECT_GE(g, -kKktTol) << where;
        } else if (u >= ocp.upper[j] - kBoundTol) {
          ++active;
          EXPECT_LE(g, kKktTol) << where;
        } else {
          ++free;
          EXPECT_NEAR(g, 0.0, kKktTol) << where;
          worst_free = std::max(worst_free, std::abs(g));
        }
      }
    }
    EXPECT_GT(active, 0) << "the bounds must bind somewhere";
    EXPECT_GT(free, 0) << "and leave some controls free";
    // The bounded optimum costs more than the unbounded one.
    EXPECT_GT(report.cost, ocp_cost(ocp, RiccatiSolution(ocp, x0)));
    this->RecordProperty("worst_free_gradient_seed" + std::to_string(seed),
                         std::to_string(worst_free));
  }
}

TYPED_TEST(IlqrLqTest, InvalidInitialStateKeepsThePreviousSolution) {
  using D = TypeParam;
  const LqOcp<D> ocp = MakeProblem<D>(21);
  IlqrSolver<D> solver(&ocp, IlqrOptions{});
  typename D::State bad = StartState<D>(1.0);
  bad[1] = kNaN;
  // Before any good solve: nothing to keep.
  SolveReport report = solver.solve(bad);
  EXPECT_EQ(report.status, SolveStatus::kInvalidInput);
  EXPECT_EQ(report.bad_index, 1);
  EXPECT_FALSE(solver.has_solution());
  EXPECT_FALSE(usable(report.status));

  const typename D::State x0 = StartState<D>(1.0);
  ASSERT_EQ(solver.solve(x0).status, SolveStatus::kConverged);
  const Trajectory<D> good = solver.solution();
  for (const int index : {1, 0, D::NX - 1}) {
    for (const double value : {kNaN, kInf, -kInf}) {
      typename D::State x = x0;
      x[index] = value;
      report = solver.solve(x);
      EXPECT_EQ(report.status, SolveStatus::kInvalidInput);
      EXPECT_EQ(report.bad_index, index);
      EXPECT_EQ(report.iterations, 0);
      ASSERT_TRUE(solver.has_solution());
      for (int t = 0; t <= ocp.T; ++t) EXPECT_EQ(solver.solution().x[t], good.x[t]) << t;
      for (int t = 0; t < ocp.T; ++t) EXPECT_EQ(solver.solution().u[t], good.u[t]) << t;
    }
  }
  // Non-finite start controls are invalid input too (no state index to blame).
  AlignedVector<typename D::Control> u(ocp.T, D::Control::Zero());
  u[3][0] = kNaN;
  solver.set_initial_controls(u);
  report = solver.solve(x0);
  EXPECT_EQ(report.status, SolveStatus::kInvalidInput);
  EXPECT_EQ(report.bad_index, -1);
  for (int t = 0; t < ocp.T; ++t) EXPECT_EQ(solver.solution().u[t], good.u[t]) << t;
  // And the solver recovers: the next good solve restarts from the kept solution.
  report = solver.solve(x0);
  EXPECT_EQ(report.status, SolveStatus::kConverged);
  EXPECT_LE(report.iterations, 2);
  for (int t = 0; t < ocp.T; ++t) {
    EXPECT_LE((solver.solution().u[t] - good.u[t]).template lpNorm<Eigen::Infinity>(), kRiccatiTol);
  }
}

TYPED_TEST(IlqrLqTest, TimeBudget) {
  using D = TypeParam;
  LqOcp<D> ocp = MakeProblem<D>(31);
  const typename D::State x0 = StartState<D>(1.0);
  ManualClock clock;
  clock.set_ns(1'000'000);
  ocp.tick = &clock;  // every dynamics step advances the clock by 1 ns
  IlqrOptions options;
  // The initial rollout alone (T steps) already exhausts a 1 ns budget.
  options.time_budget_ns = 1;
  {
    IlqrSolver<D> solver(&ocp, options);
    const SolveReport report = solver.solve(x0, &clock);
    EXPECT_EQ(report.status, SolveStatus::kTimeBudget) << to_string(report.status);
    EXPECT_EQ(report.iterations, 0);
    EXPECT_EQ(report.cost, report.initial_cost);
    EXPECT_TRUE(solver.has_solution());
  }
  // A budget of a bit more than the rollout: exactly one iteration, which improves the cost.
  options.time_budget_ns = ocp.T + 1;
  {
    IlqrSolver<D> solver(&ocp, options);
    const SolveReport report = solver.solve(x0, &clock);
    EXPECT_EQ(report.status, SolveStatus::kTimeBudget) << to_string(report.status);
    EXPECT_EQ(report.iterations, 1);
    EXPECT_LT(report.cost, report.initial_cost);
  }
  // A clock that does not move never exhausts the budget.
  ocp.tick = nullptr;
  {
    IlqrSolver<D> solver(&ocp, options);
    const SolveReport report = solver.solve(x0, &clock);
    EXPECT_EQ(report.status, SolveStatus::kConverged) << to_string(report.status);
  }
  // Without a clock the budget is ignored.
  ocp.tick = &clock;
  {
    IlqrSolver<D> solver(&ocp, options);
    const SolveReport report = solver.solve(x0, nullptr);
    EXPECT_EQ(report.status, SolveStatus::kConverged) << to_string(report.status);
  }
}

TEST(IlqrOptionsTest, RejectsBadOptions) {
  using D = GameDims<1, 2, 1>;
  const LqOcp<D> ocp = MakeProblem<D>(1);
  auto with = [&](auto edit) {
    IlqrOptions o;
    edit(&o);
    return [&ocp, o] { IlqrSolver<D> s(&ocp, o); };
  };
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->max_iterations = 0; }),
                        "max_iterations must be > 0, got 0");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->max_iterations = -3; }),
                        "max_iterations must be > 0, got -3");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_min = 0.0; }), "min=0");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_min = kNaN; }), "min=nan");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_init = 1e-12; }), "init=1e-12");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_max = 1e-7; }), "max=1e-07");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_factor = 1.0; }),
                        "regularization_factor must be > 1, got 1");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->line_search_shrink = 1.0; }),
                        "line_search_shrink must be in (0, 1), got 1");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->line_search_shrink = 0.0; }),
                        "line_search_shrink must be in (0, 1), got 0");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->line_search_shrink = kNaN; }), "got nan");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->time_budget_ns = -5; }),
                        "time_budget_ns must be >= 0, got -5");
  ExpectInvalidArgument([] { IlqrSolver<D> s(nullptr, IlqrOptions{}); }, "problem");
  LqOcp<D> crossed = ocp;
  crossed.lower[0] = 1.0;
  crossed.upper[0] = -1.0;
  ExpectInvalidArgument([&] { IlqrSolver<D> s(&crossed, IlqrOptions{}); },
                        "control bound 0: lower 1 exceeds upper -1");
  LqOcp<D> empty = ocp;
  empty.T = 0;
  ExpectInvalidArgument([&] { IlqrSolver<D> s(&empty, IlqrOptions{}); },
                        "horizon must be > 0, got 0");
  EXPECT_NO_THROW(with([](IlqrOptions*) {})());
}

TEST(IlqrOptionsTest, RejectsNonsensicalStoppingAndSearchOptions) {
  // Options that silently break the solver on the merge: regularization_decrease = 0.5 reports
  // kConverged at 4.5x the optimal cost, regularization_max = inf with decrease 0 reports
  // kConverged after 2 iterations at 30x; no line-search steps or an Armijo constant >= 1 stall,
  // NaN tolerances never stop early.
  using D = GameDims<1, 2, 1>;
  const LqOcp<D> ocp = MakeProblem<D>(1);
  auto with = [&](auto edit) {
    IlqrOptions o;
    edit(&o);
    return [&ocp, o] { IlqrSolver<D> s(&ocp, o); };
  };
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->cost_tolerance = kNaN; }),
                        "cost_tolerance must be >= 0, got nan");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->cost_tolerance = -1.0; }),
                        "cost_tolerance must be >= 0, got -1");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->step_tolerance = kNaN; }),
                        "step_tolerance must be >= 0, got nan");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_decrease = 0.0; }),
                        "regularization_decrease must be > 1, got 0");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_decrease = 0.5; }),
                        "regularization_decrease must be > 1, got 0.5");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->regularization_max = kInf; }),
                        "regularization_max must be finite, got inf");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->max_line_search_steps = 0; }),
                        "max_line_search_steps must be >= 1, got 0");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->armijo = kNaN; }),
                        "armijo must be in [0, 1), got nan");
  ExpectInvalidArgument(with([](IlqrOptions* o) { o->armijo = 1.5; }),
                        "armijo must be in [0, 1), got 1.5");
  EXPECT_NO_THROW(with([](IlqrOptions* o) { o->armijo = 0.0; })());
  EXPECT_NO_THROW(with([](IlqrOptions* o) { o->cost_tolerance = 0.0; })());
}

// ---------------------------------------------------------------------------------------------
// Box QP

constexpr int kN = 4;
using Vec4 = Eigen::Matrix<double, kN, 1>;
using Mat4 = Eigen::Matrix<double, kN, kN>;

struct Enumerated {
  Vec4 x;
  double value = std::numeric_limits<double>::infinity();
};

// Brute force over the 3^n active sets (free / at lower / at upper): the feasible stationary
// points of the reduced problems include the global minimiser of the strictly convex QP.
Enumerated EnumerateBoxQp(const Mat4& H, const Vec4& q, const Vec4& lo, const Vec4& hi) {
  Enumerated best;
  int code_max = 1;
  for (int i = 0; i < kN; ++i) code_max *= 3;
  for (int code = 0; code < code_max; ++code) {
    int state[kN];
    int c = code;
    for (int i = 0; i < kN; ++i) {
      state[i] = c % 3;  // 0 free, 1 lower, 2 upper
      c /= 3;
    }
    Vec4 x = Vec4::Zero();
    int free_idx[kN];
    int nf = 0;
    for (int i = 0; i < kN; ++i) {
      if (state[i] == 0) {
        free_idx[nf++] = i;
      } else {
        x[i] = state[i] == 1 ? lo[i] : hi[i];
      }
    }
    if (nf > 0) {
      Eigen::MatrixXd Hff(nf, nf);
      Eigen::VectorXd rhs(nf);
      const Vec4 g_fixed = q + H * x;  // x is zero on the free coordinates here
      for (int a = 0; a < nf; ++a) {
        rhs[a] = -g_fixed[free_idx[a]];
        for (int b = 0; b < nf; ++b) Hff(a, b) = H(free_idx[a], free_idx[b]);
      }
      const Eigen::VectorXd xf = Hff.llt().solve(rhs);
      for (int a = 0; a < nf; ++a) x[free_idx[a]] = xf[a];
    }
    if (((x - lo).array() < -1e-12).any() || ((hi - x).array() < -1e-12).any()) continue;
    const double v = 0.5 * x.dot(H * x) + q.dot(x);
    if (v < best.value) {
      best.value = v;
      best.x = x;
    }
  }
  return best;
}

TEST(BoxQpTest, MatchesEnumerationOfActiveSets) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> log_cond(0.0, 4.0);
  int constrained = 0;
  double worst = 0.0;
  for (int trial = 0; trial < 2000; ++trial) {
    // Random SPD H with condition number up to 1e4: Q diag(lambda) Q'.
    Mat4 M;
    for (int a = 0; a < kN; ++a)
      for (int b = 0; b < kN; ++b) M(a, b) = unit(rng);
    const Eigen::HouseholderQR<Mat4> qr(M);
    const Mat4 U = qr.householderQ();
    Vec4 lambda;
    const double cond = std::pow(10.0, log_cond(rng));
    for (int a = 0; a < kN; ++a) lambda[a] = std::pow(cond, (unit(rng) + 1.0) / 2.0);
    Mat4 H = U * lambda.asDiagonal() * U.transpose();
    H = 0.5 * (H + H.transpose()).eval();
    Vec4 q, lo, hi, x0;
    for (int a = 0; a < kN; ++a) {
      q[a] = 3.0 * unit(rng);
      lo[a] = -std::abs(unit(rng));
      hi[a] = std::abs(unit(rng));
      x0[a] = 2.0 * unit(rng);  // sometimes outside the box
    }
    if (trial % 10 == 0) lo[trial % kN] = hi[trial % kN];  // a fixed coordinate
    const BoxQpResult<kN> res = solve_box_qp<kN>(H, q, lo, hi, x0);
    const Enumerated ref = EnumerateBoxQp(H, q, lo, hi);
    ASSERT_TRUE(res.ok) << "trial " << trial;
    ASSERT_TRUE(std::isfinite(ref.value));
    EXPECT_LE((res.x - ref.x).lpNorm<Eigen::Infinity>(), kBoxQpTol * (1.0 + ref.x.norm()))
        << "trial " << trial << "\n got " << res.x.transpose() << "\nwant " << ref.x.transpose();
    const double value = 0.5 * res.x.dot(H * res.x) + q.dot(res.x);
    EXPECT_LE(value - ref.value, 1e-10 * (1.0 + std::abs(ref.value))) << "trial " << trial;
    worst = std::max(worst, (res.x - ref.x).lpNorm<Eigen::Infinity>());
    // Feasible, and the free flags are the KKT classification.
    const Vec4 g = q + H * res.x;
    bool any_clamped = false;
    for (int a = 0; a < kN; ++a) {
      EXPECT_GE(res.x[a], lo[a]);
      EXPECT_LE(res.x[a], hi[a]);
      if (!res.free[a]) {
        any_clamped = true;
        const bool at_lo = res.x[a] <= lo[a] && g[a] > 0;
        const bool at_hi = res.x[a] >= hi[a] && g[a] < 0;
        EXPECT_TRUE(at_lo || at_hi) << "trial " << trial << " a " << a;
      } else {
        EXPECT_LE(std::abs(g[a]), 1e-8 * (1.0 + H.norm())) << "trial " << trial << " a " << a;
      }
    }
    constrained += any_clamped ? 1 : 0;
  }
  EXPECT_GT(constrained, 500) << "most problems must have active bounds";
  RecordProperty("worst_box_qp_error", std::to_string(worst));
}

TEST(BoxQpTest, UnconstrainedMinimiserInsideTheBoxIsReturnedExactly) {
  Mat4 H = Mat4::Identity() * 2.0;
  H(0, 1) = H(1, 0) = 0.5;
  const Vec4 q(0.1, -0.2, 0.3, -0.4);
  const Vec4 lo = Vec4::Constant(-10), hi = Vec4::Constant(10);
  const BoxQpResult<kN> res = solve_box_qp<kN>(H, q, lo, hi, Vec4::Zero());
  ASSERT_TRUE(res.ok);
  EXPECT_TRUE(res.free.all());
  EXPECT_LE((H * res.x + q).lpNorm<Eigen::Infinity>(), 1e-14);
}

TEST(BoxQpTest, RejectsIndefiniteHessian) {
  Mat4 H = Mat4::Identity();
  H(2, 2) = -1.0;
  const BoxQpResult<kN> res =
      solve_box_qp<kN>(H, Vec4::Ones(), -Vec4::Ones(), Vec4::Ones(), Vec4::Zero());
  EXPECT_FALSE(res.ok);
}

}  // namespace
}  // namespace mpog
