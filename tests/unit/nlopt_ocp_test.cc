#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/ilqr.h"
#include "common/merge.h"
#include "common/merge_nlopt.h"

namespace mpog {
namespace {

// Gradient check: central differences with a step balancing truncation (h^2 f''') against
// round-off (eps |J| / h); the merge potential is C1 with piecewise-smooth hinges, so a component
// straddling a kink carries an O(h) error. Measured relative errors: <= 4e-9.
constexpr double kFiniteDiffStep = 1e-6;
constexpr double kGradientRelTol = 1e-5;
constexpr double kInitNoise = 0.05;  // std of the noise on the initial controls
constexpr unsigned kSeed = 20240611u;

// LQ problem: the objective is a strictly convex quadratic (condition number ~1e3 here), so the
// optimiser lands on the Riccati solution to within its stopping tolerances (measured: 3e-8 in
// the controls, 6e-16 relative in the cost; the projected gradient at the bounded optimum 6e-10).
constexpr double kLqControlTol = 1e-6;
constexpr double kLqCostRelTol = 1e-10;
constexpr double kKktTol = 1e-6;  // projected gradient at the bounded optimum

// Cross-check against iLQR on the merge (both from the same initialisation; measured over several
// starts): the NLopt default (LD_TNEWTON_PRECOND_RESTART) matched a fully converged iLQR to ~1e-8
// in the controls, and the iLQR below (stopping at a 1e-12 relative decrease) to <= 4e-6 in the
// controls, <= 1e-6 in the states and <= 3e-13 relative in the cost (here: 6.6e-7, 1.1e-7,
// 3e-14): what is left is iLQR's own stopping error. The tolerances leave a >= 10x margin for
// other platforms' round-off and are still four orders of magnitude below the distance between
// the two equilibria (4.3 in the controls). The costs of the two modes are *equal* from the
// symmetric start (the lanes are mirror images), so the cost alone cannot tell the modes apart:
// the controls and the classifier do.
constexpr double kCrossCostRelTol = 1e-9;
constexpr double kCrossControlTol = 1e-4;
constexpr double kCrossStateTol = 1e-5;
constexpr double kModeSeparation = 0.5;  // the two modes' controls differ by more than this

// Expects `fn` to throw std::invalid_argument whose message contains `needle`.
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

template <class D>
std::vector<double> flatten(const AlignedVector<typename D::Control>& u) {
  std::vector<double> flat;
  for (const auto& ut : u) {
    for (int i = 0; i < D::NU; ++i) flat.push_back(ut[i]);
  }
  return flat;
}

template <class D>
double max_control_difference(const Trajectory<D>& a, const Trajectory<D>& b) {
  double m = 0.0;
  for (int t = 0; t < a.horizon(); ++t) {
    m = std::max(m, (a.u[t] - b.u[t]).template lpNorm<Eigen::Infinity>());
  }
  return m;
}

template <class D>
double max_state_difference(const Trajectory<D>& a, const Trajectory<D>& b) {
  double m = 0.0;
  for (int t = 0; t <= a.horizon(); ++t) {
    m = std::max(m, (a.x[t] - b.x[t]).template lpNorm<Eigen::Infinity>());
  }
  return m;
}

template <class D>
void ExpectWithinBounds(const Ocp<D>& ocp, const Trajectory<D>& traj) {
  for (int t = 0; t < traj.horizon(); ++t) {
    for (int i = 0; i < D::NU; ++i) {
      EXPECT_GE(traj.u[t][i], ocp.control_lower()[i]) << "t=" << t << " i=" << i;
      EXPECT_LE(traj.u[t][i], ocp.control_upper()[i]) << "t=" << t << " i=" << i;
    }
  }
}

// ---- a linear-quadratic OCP: two double integrators, x^i = [p, v], u^i = a -------------------
// Two players whose state cost couples their positions (a small LQ potential), so the joint
// Riccati solution is not two independent ones.
using LqDims = GameDims<2, 2, 1>;

class DoubleIntegratorOcp final : public Ocp<LqDims> {
 public:
  using State = LqDims::State;
  using Control = LqDims::Control;

  DoubleIntegratorOcp(int horizon, double u_max) : horizon_(horizon) {
    A_.setZero();
    B_.setZero();
    for (int i = 0; i < LqDims::N; ++i) {
      const int o = LqDims::state_offset(i);
      A_.block<2, 2>(o, o) << 1.0, kDt, 0.0, 1.0;
      B_.block<2, 1>(o, LqDims::control_offset(i)) << 0.5 * kDt * kDt, kDt;
    }
    Q_ = Eigen::Vector4d(1.0, 0.1, 2.0, 0.2).asDiagonal();
    Q_(0, 2) = Q_(2, 0) = 0.3;
    Qf_ = Eigen::Vector4d(10.0, 1.0, 5.0, 2.0).asDiagonal();
    R_ = Eigen::Vector2d(0.01, 0.02).asDiagonal();
    lower_.setConstant(-u_max);
    upper_.setConstant(u_max);
  }
  int horizon() const override { return horizon_; }
  void step(int /*t*/, const State& x, const Control& u, State* x_next,
            Linearization<LqDims>* lin) const override {
    *x_next = A_ * x + B_ * u;
    if (lin != nullptr) {
      lin->A = A_;
      lin->B = B_;
    }
  }
  double running_cost(int /*t*/, const State& x, const Control& u,
                      CostExpansion<LqDims>* e) const override {
    const double value = 0.5 * x.dot(Q_ * x) + 0.5 * u.dot(R_ * u);
    if (e != nullptr) {
      e->value = value;
      e->q = Q_ * x;
      e->Q = Q_;
      e->r = R_ * u;
      e->R = R_;
    }
    return value;
  }
  double terminal_cost(const State& x, CostExpansion<LqDims>* e) const override {
    const double value = 0.5 * x.dot(Qf_ * x);
    if (e != nullptr) {
      e->set_zero();
      e->value = value;
      e->q = Qf_ * x;
      e->Q = Qf_;
    }
    return value;
  }
  const Control& control_lower() const override { return lower_; }
  const Control& control_upper() const override { return upper_; }

  // The unconstrained optimum from x0 by the discrete Riccati recursion.
  Trajectory<LqDims> riccati_solution(const State& x0) const {
    AlignedVector<LqDims::GainMatrix> K(static_cast<size_t>(horizon_));
    LqDims::StateMatrix P = Qf_;
    for (int t = horizon_ - 1; t >= 0; --t) {
      const LqDims::ControlMatrix H = R_ + B_.transpose() * P * B_;
      K[t] = H.llt().solve(B_.transpose() * P * A_);
      const LqDims::StateMatrix F = A_ - B_ * K[t];
      P = Q_ + A_.transpose() * P * F;
      P = 0.5 * (P + P.transpose()).eval();
    }
    Trajectory<LqDims> traj(horizon_);
    traj.x[0] = x0;
    for (int t = 0; t < horizon_; ++t) {
      traj.u[t] = -K[t] * traj.x[t];
      step(t, traj.x[t], traj.u[t], &traj.x[t + 1], nullptr);
    }
    return traj;
  }

 private:
  static constexpr double kDt = 0.1;
  int horizon_;
  LqDims::StateMatrix A_, Q_, Qf_;
  LqDims::InputMatrix B_;
  LqDims::ControlMatrix R_;
  Control lower_, upper_;
};

constexpr int kLqHorizon = 30;
const LqDims::State kLqStart(2.0, -1.0, -1.5, 0.5);

// ---- the merge --------------------------------------------------------------------------------
IlqrOptions TightIlqrOptions() {
  IlqrOptions o;
  o.cost_tolerance = 1e-12;
  o.step_tolerance = 1e-9;
  o.max_iterations = 500;
  return o;
}

// The adjoint gradient against central differences of the objective, on the merge potential at
// noisy mode initialisations and at a trajectory on which the cars collide (the coupling active).
TEST(NloptOcpTest, AdjointGradientMatchesFiniteDifferencesOnMerge) {
  MergeProblem problem;
  const auto& ocp = problem.game().potential();
  const MergeState x0 = problem.symmetric_start(3.0, 2.0);
  const int T = ocp.horizon();
  NloptOcpSolver<MergeDims> solver(&ocp, NloptOptions());
  std::mt19937 rng(kSeed);
  std::normal_distribution<double> noise(0.0, kInitNoise);
  struct Case {
    int z;
    bool hold_speed;  // zero accelerations: both cars reach the merge point together
  };
  for (const Case c : {Case{kEgoFirst, false}, Case{kOtherFirst, false}, Case{kEgoFirst, true}}) {
    SCOPED_TRACE("z=" + std::to_string(c.z) + (c.hold_speed ? " hold speed" : ""));
    AlignedVector<MergeControl> u(static_cast<size_t>(T));
    problem.initializer().initialize(c.z, x0, &u);
    for (auto& ut : u) {
      if (c.hold_speed) {
        ut[MergeDims::control_offset(kEgo) + car::kAccel] = 0.0;
        ut[MergeDims::control_offset(kOther) + car::kAccel] = 0.0;
      }
      for (int i = 0; i < MergeDims::NU; ++i) ut[i] += noise(rng);
    }
    std::vector<double> flat = flatten<MergeDims>(u);
    std::vector<double> grad(flat.size());
    const double J = solver.cost_and_gradient(x0, flat.data(), grad.data());
    EXPECT_DOUBLE_EQ(J, solver.cost_and_gradient(x0, flat.data(), nullptr));

    if (c.hold_speed) {
      // Make sure this case exercises the collision cost.
      Trajectory<MergeDims> traj(T);
      traj.x[0] = x0;
      traj.u = u;
      rollout(problem.game(), &traj);
      double coupling = 0.0;
      for (const auto& x : traj.x)
        coupling += problem.game().coupling(kEgo, kOther, x, false, nullptr);
      EXPECT_GT(coupling, 0.0);
    }

    double err2 = 0.0, ref2 = 0.0, err_inf = 0.0, ref_inf = 0.0;
    for (size_t k = 0; k < flat.size(); ++k) {
      const double saved = flat[k];
      flat[k] = saved + kFiniteDiffStep;
      const double Jp = solver.cost_and_gradient(x0, flat.data(), nullptr);
      flat[k] = saved - kFiniteDiffStep;
      const double Jm = solver.cost_and_gradient(x0, flat.data(), nullptr);
      flat[k] = saved;
      const double fd = (Jp - Jm) / (2.0 * kFiniteDiffStep);
      err2 += (grad[k] - fd) * (grad[k] - fd);
      ref2 += fd * fd;
      err_inf = std::max(err_inf, std::abs(grad[k] - fd));
      ref_inf = std::max(ref_inf, std::abs(fd));
    }
    ASSERT_GT(ref_inf, 0.0);
    EXPECT_LT(std::sqrt(err2 / ref2), kGradientRelTol);
    EXPECT_LT(err_inf / ref_inf, kGradientRelTol);
  }
}

// Unconstrained LQ: NLopt lands on the Riccati optimum, and so does iLQR (in one iteration).
TEST(NloptOcpTest, ReachesRiccatiOptimumOnLinearQuadratic) {
  const DoubleIntegratorOcp ocp(kLqHorizon, 1e3);
  const Trajectory<LqDims> riccati = ocp.riccati_solution(kLqStart);
  const double J_opt = ocp_cost(ocp, riccati);

  NloptOcpSolver<LqDims> solver(&ocp, NloptOptions());
  const AlignedVector<LqDims::Control> zeros(kLqHorizon, LqDims::Control::Zero());
  const NloptReport report = solver.solve(kLqStart, zeros);
  EXPECT_TRUE(report.ok) << to_string(report);
  EXPECT_GT(report.evaluations, 0);
  Trajectory<LqDims> start(kLqHorizon);
  start.x[0] = kLqStart;
  rollout(ocp, &start);
  EXPECT_DOUBLE_EQ(report.initial_cost, ocp_cost(ocp, start));
  EXPECT_NEAR(report.cost, J_opt, kLqCostRelTol * J_opt);
  EXPECT_NEAR(report.cost, ocp_cost(ocp, solver.solution()), kLqCostRelTol * J_opt);
  EXPECT_LT(max_control_difference(solver.solution(), riccati), kLqControlTol);
  EXPECT_EQ(solver.solution().x[0], kLqStart);

  IlqrSolver<LqDims> ilqr(&ocp, TightIlqrOptions());
  ilqr.set_initial_controls(zeros);
  const SolveReport ilqr_report = ilqr.solve(kLqStart);
  EXPECT_EQ(ilqr_report.status, SolveStatus::kConverged);
  EXPECT_LT(max_control_difference(ilqr.solution(), riccati), kLqControlTol);
}

// Bounds: a start that saturates the controls; the initial controls (far outside) are clamped, the
// solution stays inside, meets the KKT conditions of the box, and equals box-DDP's.
TEST(NloptOcpTest, RespectsBoundsOnLinearQuadratic) {
  constexpr double kUMax = 2.0;
  const DoubleIntegratorOcp ocp(kLqHorizon, kUMax);
  ASSERT_GT(ocp.riccati_solution(kLqStart).u[0].cwiseAbs().maxCoeff(), kUMax);  // bounds matter

  NloptOcpSolver<LqDims> solver(&ocp, NloptOptions());
  const AlignedVector<LqDims::Control> outside(kLqHorizon, LqDims::Control::Constant(100.0));
  const NloptReport report = solver.solve(kLqStart, outside);
  EXPECT_TRUE(report.ok) << to_string(report);
  Trajectory<LqDims> clamped(kLqHorizon);
  clamped.x[0] = kLqStart;
  for (auto& u : clamped.u) u.setConstant(kUMax);
  rollout(ocp, &clamped);
  EXPECT_DOUBLE_EQ(report.initial_cost, ocp_cost(ocp, clamped));

  const Trajectory<LqDims>& sol = solver.solution();
  ExpectWithinBounds(ocp, sol);
  int active = 0;
  std::vector<double> flat = flatten<LqDims>(sol.u);
  std::vector<double> grad(flat.size());
  solver.cost_and_gradient(kLqStart, flat.data(), grad.data());
  for (size_t k = 0; k < flat.size(); ++k) {
    if (flat[k] <= -kUMax) {
      ++active;
      EXPECT_GT(grad[k], -kKktTol) << "k=" << k;
    } else if (flat[k] >= kUMax) {
      ++active;
      EXPECT_LT(grad[k], kKktTol) << "k=" << k;
    } else {
      EXPECT_NEAR(grad[k], 0.0, kKktTol) << "k=" << k;
    }
  }
  EXPECT_GT(active, 0);

  IlqrSolver<LqDims> ilqr(&ocp, TightIlqrOptions());
  ilqr.set_initial_controls(outside);
  ASSERT_TRUE(usable(ilqr.solve(kLqStart).status));
  EXPECT_LT(max_control_difference(sol, ilqr.solution()), kLqControlTol);
}

// THE CROSS-CHECK: from the same initialisation of each merge mode, iLQR and NLopt reach the same
// local Nash equilibrium (cost, controls, states, mode label), and the two modes differ.
TEST(NloptOcpTest, SameLocalNashEquilibriumAsIlqrInBothMergeModes) {
  MergeProblem problem;
  const auto& ocp = problem.game().potential();
  const MergeState x0 = problem.symmetric_start(3.0, 2.0);
  const int T = ocp.horizon();
  IlqrSolver<MergeDims> ilqr(&ocp, TightIlqrOptions());
  NloptOcpSolver<MergeDims> nlopt_solver(&ocp, NloptOptions());
  std::vector<Trajectory<MergeDims>> solutions;
  for (const int z : {kEgoFirst, kOtherFirst}) {
    SCOPED_TRACE("z=" + std::to_string(z));
    AlignedVector<MergeControl> u0(static_cast<size_t>(T));
    problem.initializer().initialize(z, x0, &u0);
    ilqr.set_initial_controls(u0);
    const SolveReport ir = ilqr.solve(x0);
    ASSERT_EQ(ir.status, SolveStatus::kConverged) << to_string(ir.status);
    const NloptReport nr = nlopt_solver.solve(x0, u0);
    ASSERT_TRUE(nr.ok) << to_string(nr);
    EXPECT_DOUBLE_EQ(nr.initial_cost, ir.initial_cost);
    EXPECT_LT(nr.cost, nr.initial_cost);

    EXPECT_NEAR(nr.cost, ir.cost, kCrossCostRelTol * std::abs(ir.cost));
    EXPECT_LT(max_control_difference(nlopt_solver.solution(), ilqr.solution()), kCrossControlTol);
    EXPECT_LT(max_state_difference(nlopt_solver.solution(), ilqr.solution()), kCrossStateTol);
    const int label_ilqr = problem.initializer().classify(ilqr.solution());
    const int label_nlopt = problem.initializer().classify(nlopt_solver.solution());
    EXPECT_EQ(label_ilqr, z);
    EXPECT_EQ(label_nlopt, label_ilqr);
    ExpectWithinBounds(ocp, nlopt_solver.solution());
    solutions.push_back(nlopt_solver.solution());
  }
  EXPECT_GT(max_control_difference(solutions[0], solutions[1]), kModeSeparation);
}

TEST(NloptOcpTest, EvaluationBudgetStopsWithTheBestPoint) {
  MergeProblem problem;
  const auto& ocp = problem.game().potential();
  const MergeState x0 = problem.symmetric_start(3.0, 2.0);
  AlignedVector<MergeControl> u0(static_cast<size_t>(ocp.horizon()));
  problem.initializer().initialize(kEgoFirst, x0, &u0);
  NloptOptions options;
  options.max_evaluations = 5;
  NloptOcpSolver<MergeDims> solver(&ocp, options);
  const NloptReport report = solver.solve(x0, u0);
  EXPECT_EQ(report.result, static_cast<int>(nlopt::MAXEVAL_REACHED)) << to_string(report);
  EXPECT_TRUE(report.ok);
  // Luksan's codes (L-BFGS, truncated Newton) check the budget once per iteration, so the last
  // iteration may run a few evaluations past it.
  EXPECT_GT(report.evaluations, 0);
  EXPECT_LE(report.cost, report.initial_cost);
  EXPECT_DOUBLE_EQ(report.cost, ocp_cost(ocp, solver.solution()));
}

TEST(NloptOcpTest, BadInputsAreReportedNotThrown) {
  const DoubleIntegratorOcp ocp(kLqHorizon, 1.0);
  NloptOcpSolver<LqDims> solver(&ocp, NloptOptions());
  const AlignedVector<LqDims::Control> short_u(kLqHorizon - 1, LqDims::Control::Zero());
  NloptReport report = solver.solve(kLqStart, short_u);
  EXPECT_EQ(report.result, static_cast<int>(nlopt::INVALID_ARGS));
  EXPECT_FALSE(report.ok);
  EXPECT_NE(report.message.find(std::to_string(kLqHorizon - 1)), std::string::npos)
      << report.message;

  AlignedVector<LqDims::Control> nan_u(kLqHorizon, LqDims::Control::Zero());
  nan_u[3][1] = std::numeric_limits<double>::quiet_NaN();
  report = solver.solve(kLqStart, nan_u);
  EXPECT_EQ(report.result, static_cast<int>(nlopt::INVALID_ARGS));
  EXPECT_FALSE(report.ok);
}

TEST(NloptOcpTest, BadOptionsThrowNamingTheValue) {
  const DoubleIntegratorOcp ocp(kLqHorizon, 1.0);
  ExpectInvalidArgument([] { NloptOcpSolver<LqDims> s(nullptr, NloptOptions()); }, "problem");
  NloptOptions o;
  o.max_evaluations = 0;
  ExpectInvalidArgument([&] { NloptOcpSolver<LqDims> s(&ocp, o); },
                        "max_evaluations must be > 0, got 0");
  o = NloptOptions();
  o.max_evaluations = -3;
  ExpectInvalidArgument([&] { NloptOcpSolver<LqDims> s(&ocp, o); }, "got -3");
  o = NloptOptions();
  o.ftol_rel = -1e-3;
  ExpectInvalidArgument([&] { NloptOcpSolver<LqDims> s(&ocp, o); }, "ftol_rel");
  ExpectInvalidArgument([&] { NloptOcpSolver<LqDims> s(&ocp, o); }, "-0.001");
  o = NloptOptions();
  o.xtol_rel = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalidArgument([&] { NloptOcpSolver<LqDims> s(&ocp, o); }, "xtol_rel");
  o = NloptOptions();
  o.max_time_s = -1.0;
  ExpectInvalidArgument([&] { NloptOcpSolver<LqDims> s(&ocp, o); }, "max_time_s");
  const DoubleIntegratorOcp inverted(kLqHorizon, -1.0);  // lower 1 > upper -1
  ExpectInvalidArgument([&] { NloptOcpSolver<LqDims> s(&inverted, NloptOptions()); },
                        "exceeds upper");
}

TEST(NloptOcpTest, ResultNames) {
  EXPECT_STREQ(nlopt_result_name(nlopt::SUCCESS), "SUCCESS");
  EXPECT_STREQ(nlopt_result_name(nlopt::FTOL_REACHED), "FTOL_REACHED");
  EXPECT_STREQ(nlopt_result_name(nlopt::ROUNDOFF_LIMITED), "ROUNDOFF_LIMITED");
  EXPECT_STREQ(nlopt_result_name(1000), "UNKNOWN");
}

}  // namespace
}  // namespace mpog
