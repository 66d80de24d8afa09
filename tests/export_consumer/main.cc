// A small program outside mpog, built against the installed package (tests/ops/export.sh: once
// through find_package(mpog), once through pkg-config). It solves the paper's two-car merge with
// the game core and drives the hardware layer's VESC codec over an in-process CAN bus, and checks
// what it gets against properties that hold for a correct solve:
//  - both local Nash equilibria ("modes") are valid and end in their own merge order (mode 0: the
//    ego ahead at the horizon's end, mode 1: the other car);
//  - the prior exp(-beta sum V) over them is a distribution;
//  - the other car's controls of mode 0's nominal are more likely under mode 0 than under mode 1:
//    one Bayesian update moves the belief towards mode 0;
//  - QMDP with a one-hot belief is exactly that mode's MaxEnt policy for the ego;
//  - a SET_RPM frame sent on mem: arrives unchanged on another member and decodes to the command,
//    a STATUS frame decodes to the status it encodes.
// Prints one line per check and exits 1 on the first failure.
#include <mpog/common/belief.h>
#include <mpog/common/merge.h>
#include <mpog/common/modes.h>
#include <mpog/common/qmdp.h>
#include <mpog/common/thread_pool.h>
#include <mpog/hw/can_bus.h>
#include <mpog/hw/vesc.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

int failures = 0;

void check(bool ok, const char* what, double value) {
  std::printf("%s %s (%.6g)\n", ok ? "ok  " : "FAIL", what, value);
  if (!ok) ++failures;
}

void game_core() {
  using namespace mpog;
  const MergeProblem problem{MergeParams()};
  const MergeState x0 = problem.symmetric_start(3.0, 2.0);
  ThreadPool pool(1);
  ModeOptions options;
  MultiModeSolver<MergeDims> modes(&problem.game(), &problem.initializer(), options, &pool);
  modes.solve(x0, 0);
  check(modes.num_modes() == 2, "two modes", modes.num_modes());
  if (modes.num_modes() != 2) return;
  for (int z = 0; z < 2; ++z) {
    const ModeResult<MergeDims>& m = modes.mode(z);
    check(m.valid, z == 0 ? "mode 0 valid" : "mode 1 valid", m.report.iterations);
    const double lead = merge_lead_m(problem.scenario(), m.lq.nominal.x.back());
    check(z == kEgoFirst ? lead > 0 : lead < 0,
          z == 0 ? "mode 0: ego ahead at the end (lead_m)" : "mode 1: other ahead (lead_m)", lead);
  }
  if (!modes.mode(0).valid || !modes.mode(1).valid) return;

  double sums[2], prior[2];
  for (int z = 0; z < 2; ++z) sums[z] = value_sum(modes.mode(z).lq, 0, x0);
  prior_from_values(sums, 2, options.beta, prior);
  check(prior[0] > 0 && prior[1] > 0 && std::abs(prior[0] + prior[1] - 1) < 1e-12,
        "prior over the modes sums to 1", prior[0]);

  // The observation: the joint controls of mode 0's nominal at its first step.
  const LqGameSolution<MergeDims>& m0 = modes.mode(0).lq;
  const MergeControl u = m0.nominal.u[0];
  double ll[2];
  for (int z = 0; z < 2; ++z) ll[z] = others_log_likelihood(modes.mode(z).lq, kEgo, 0, x0, u);
  ModeBelief<2> belief;
  belief.reset(prior, 2);
  const bool updated = belief.update(ll);
  check(updated && belief.probability(0) > prior[0],
        "belief moves towards mode 0 after its own controls", belief.probability(0));

  // QMDP, one-hot on mode 0: the ego's mode-0 policy mean (u_bar - alpha at the nominal's start).
  const LqGameSolution<MergeDims>* sols[2] = {&modes.mode(0).lq, &modes.mode(1).lq};
  const double one_hot[2] = {1.0, 0.0};
  const int tau[2] = {0, 0};
  const EgoPolicy<MergeDims> policy = qmdp_policy(sols, one_hot, tau, 2, x0, kEgo, options.beta);
  const int o = MergeDims::control_offset(kEgo);
  const MergeDims::PlayerControl mean =
      m0.nominal.u[0].segment<MergeDims::NUA>(o) - m0.alpha[0].segment<MergeDims::NUA>(o);
  const double err = policy.ok ? (policy.mean - mean).norm() : INFINITY;
  check(err < 1e-9, "QMDP one-hot = the mode's ego policy", err);
}

void hardware() {
  using namespace mpog::hw;
  using namespace mpog::hw::vesc;
  constexpr uint8_t kId = 23;
  CanFrame cmd;
  check(encode_set_rpm(kId, 12345.0, &cmd), "encode SET_RPM", 12345.0);
  const std::string uri = "mem:export-consumer-" + std::to_string(::getpid());
  auto tx = open_can_bus(uri);
  auto rx = open_can_bus(uri);
  check(tx->send(cmd, CanBus::kNoWait) == CanStatus::kOk, "send on mem:", 0);
  CanFrame got;
  const CanStatus st = rx->receive(&got, std::chrono::seconds(5));
  check(st == CanStatus::kOk && got == cmd, "the frame arrives unchanged", got.dlc);
  const Decoded<Command> c = decode_command(got, kId);
  check(c.ok() && c.value.kind == CommandKind::kRpm && c.value.value == 12345.0,
        "decodes to SET_RPM 12345", c.value.value);

  Status status;
  status.erpm = -4000.0;
  status.current_a = 1.5;
  status.duty = 0.25;
  CanFrame sf;
  const bool enc = encode_status(kId, status, &sf);
  const Decoded<Feedback> f = decode_feedback(sf, kId);
  check(enc && f.ok() && f.value.packet == PacketId::kStatus && f.value.status.erpm == -4000.0 &&
            std::abs(f.value.status.current_a - 1.5) < 1e-9 &&
            std::abs(f.value.status.duty - 0.25) < 1e-9,
        "STATUS round trip", f.value.status.erpm);
  check(decode_feedback(sf, kId + 1).status == DecodeStatus::kOtherController,
        "another controller's STATUS is not decoded", 0);
}

}  // namespace

int main() {
  game_core();
  hardware();
  std::printf("%s\n", failures == 0 ? "consumer: ok" : "consumer: FAILED");
  return failures == 0 ? 0 : 1;
}
