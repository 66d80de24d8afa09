// The closed-loop merge: the paper's qualitative findings as properties of whole runs.
#include "sim/merge_sim.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "nodes/setup.h"

namespace mpog {
namespace {

SimOptions options(Strategy ego, Strategy other, uint64_t seed = 3) {
  SimOptions o;
  o.strategy[0] = ego;
  o.strategy[1] = other;
  o.seed = seed;
  o.duration_s = 6.0;
  return o;
}

TEST(MergeSim, MpogamesMergesWithYieldAndNoYield) {
  for (const Strategy other : {Strategy::kYield, Strategy::kNoYield}) {
    const SimResult r = run_merge(options(Strategy::kMpogames, other));
    EXPECT_TRUE(r.success) << to_string(other) << " min dist " << r.min_dist_m;
    EXPECT_FALSE(r.collision);
    // It lets the yielder go second and the non-yielder first.
    EXPECT_EQ(r.merge_order, other == Strategy::kYield ? 1 : -1) << to_string(other);
    // And its belief ends on the mode the other car plays.
    EXPECT_GT(r.belief_final[other == Strategy::kYield ? 0 : 1], 0.9);
  }
}

TEST(MergeSim, NoYieldAgainstNoYieldFromTheSymmetricStartCollidesOrFreezes) {
  SimOptions o = options(Strategy::kNoYield, Strategy::kNoYield);
  o.randomize = false;
  const SimResult r = run_merge(o);
  EXPECT_FALSE(r.success);
  EXPECT_TRUE(r.collision || r.freeze);
}

TEST(MergeSim, DeterministicForASeed) {
  const SimResult a = run_merge(options(Strategy::kMpogames, Strategy::kMl, 11));
  const SimResult b = run_merge(options(Strategy::kMpogames, Strategy::kMl, 11));
  ASSERT_EQ(a.trace.size(), b.trace.size());
  for (size_t k = 0; k < a.trace.size(); ++k) {
    ASSERT_EQ(a.trace[k].x, b.trace[k].x) << "tick " << k;
    ASSERT_EQ(a.trace[k].accel_mps2[0], b.trace[k].accel_mps2[0]);
  }
  EXPECT_EQ(a.min_dist_m, b.min_dist_m);
}

TEST(MergeSim, BitIdenticalWhateverTheFarmsThreadCount) {
  SimOptions one = options(Strategy::kMpogames, Strategy::kMpogames, 5);
  SimOptions two = one;
  two.threads = 2;  // both modes of a farm solved concurrently
  const SimResult a = run_merge(one);
  const SimResult b = run_merge(two);
  ASSERT_EQ(a.trace.size(), b.trace.size());
  for (size_t k = 0; k < a.trace.size(); ++k) {
    ASSERT_EQ(a.trace[k].x, b.trace[k].x) << "tick " << k;
    // (NaN before the first modes: a belief over no modes yet)
    const double pa = a.trace[k].belief_car0_first[0], pb = b.trace[k].belief_car0_first[0];
    ASSERT_TRUE(pa == pb || (std::isnan(pa) && std::isnan(pb))) << "tick " << k;
  }
  EXPECT_EQ(a.ne_iterations, b.ne_iterations);
  EXPECT_EQ(a.accel_tv[0], b.accel_tv[0]);
}

// ML under latency: the nodes' plan and command delays change the run (the cars act on older
// decisions), and it stays deterministic whatever the farms' thread count. (Zero delays bypass the
// delay lines: the default run. That it is the run of the code before them, bit for bit, was
// checked against that build: docs/study.md, "ML under latency".)
TEST(MergeSim, DelayedRunsDifferAndAreBitIdenticalWhateverTheThreadCount) {
  SimOptions base = options(Strategy::kMl, Strategy::kMl, 4);
  base.duration_s = 2.0;
  SimOptions one = base;
  one.plan_delay_s = 0.1;
  one.command_delay_s = 0.1;
  SimOptions two = one;
  two.threads = 2;
  const SimResult u = run_merge(base);
  const SimResult a = run_merge(one);
  const SimResult b = run_merge(two);
  ASSERT_EQ(a.trace.size(), b.trace.size());
  ASSERT_EQ(u.trace.size(), a.trace.size());
  bool differs = false;
  for (size_t k = 0; k < a.trace.size(); ++k) {
    ASSERT_EQ(a.trace[k].x, b.trace[k].x) << "tick " << k;
    ASSERT_EQ(a.trace[k].accel_mps2[0], b.trace[k].accel_mps2[0]) << "tick " << k;
    differs = differs || a.trace[k].x != u.trace[k].x;
  }
  EXPECT_TRUE(differs);
  EXPECT_EQ(a.accel_tv[0], b.accel_tv[0]);
  EXPECT_NE(a.accel_tv[0], u.accel_tv[0]);
  // The plans still arrive fresh (restamped at publication): no watchdog stop.
  EXPECT_EQ(a.watchdog_stops, 0);
  SimOptions bad = base;
  bad.command_delay_s = 3.5;  // merge2's horizon: 60 x 0.05 s
  EXPECT_THROW(run_merge(bad), std::invalid_argument);
}

// The dominant component (study latency): a sine on a bin is found with its amplitude; the mean
// is removed.
TEST(MergeSim, DominantComponentFindsASinesFrequencyAndAmplitude) {
  std::vector<double> x;
  for (int j = 0; j < 250; ++j) {
    const double t = j / 50.0;  // 5 s at 50 Hz: bins of 0.2 Hz
    x.push_back(3.0 + 0.8 * std::sin(2 * M_PI * 1.4 * t) + 0.1 * std::sin(2 * M_PI * 6.0 * t));
  }
  auto dominant_component = [](const std::vector<double>& v, double rate, double min_hz = 0.0) {
    return nodes::dominant_components(v.data(), v.size(), rate, min_hz).band;
  };
  const nodes::DominantComponent d = dominant_component(x, 50.0);
  EXPECT_NEAR(d.frequency_hz, 1.4, 1e-9);
  EXPECT_NEAR(d.amplitude, 0.8, 1e-9);
  // Above 2 Hz: the smaller 6 Hz sine; the largest bin of all is still the 1.4 Hz one.
  const nodes::DominantComponents both = nodes::dominant_components(x.data(), x.size(), 50.0, 2.0);
  EXPECT_NEAR(both.every.frequency_hz, 1.4, 1e-9);
  const nodes::DominantComponent high = dominant_component(x, 50.0, 2.0);
  EXPECT_NEAR(high.frequency_hz, 6.0, 1e-9);
  EXPECT_NEAR(high.amplitude, 0.1, 1e-9);
  EXPECT_EQ(dominant_component({1.0, 2.0}, 50.0).amplitude, 0.0);
  const nodes::DominantComponent flat = dominant_component(std::vector<double>(100, 2.5), 50.0);
  EXPECT_NEAR(flat.amplitude, 0.0, 1e-12);
}

// The simulator runs the stack's tracker: plans that arrive older than its plan timeout (0.2 s)
// trip its watchdog and the car stops, as over DDS; with the plans on time nothing stops.
TEST(MergeSim, LatePlansTripTheTrackersWatchdog) {
  SimOptions o = options(Strategy::kMpogames, Strategy::kYield, 3);
  o.duration_s = 3.0;
  const SimResult on_time = run_merge(o);
  EXPECT_EQ(on_time.watchdog_stops, 0);
  o.actuation_latency_s = 0.3;
  const SimResult late = run_merge(o);
  EXPECT_GT(late.watchdog_stops, 0);
  ASSERT_FALSE(late.trace.empty());
  EXPECT_LT(late.trace.back().x[MergeDims::state_offset(0) + car::kV], 0.05);
}

// Issue "No collision under faults", the safety layer: the car going first (mpogames against
// yield) loses its planner in or near the shared lane; its tracker's watchdog stops it there. With
// the layer off the yielding car drives into it (the control run: this test can fail); with the
// layer on it brakes behind it, and nominal merges never engage the layer. (Two kill times, one
// before the merge point and one on the shared lane: each run costs seconds under the sanitizers.
// `mpog-sim merge --kill-planner 0:T --safety on|off` covers the others: docs/stack.md.)
TEST(MergeSim, TheSafetyLayerKeepsAFollowerOffACarStoppedInTheSharedLane) {
  for (const double kill_s : {0.8, 2.0}) {
    SimOptions o = options(Strategy::kMpogames, Strategy::kYield, 3);
    o.duration_s = 5.0;
    o.fault = {FaultKind::kKillPlanner, 0, kill_s, 0.0};  // dies for good
    o.restart_s = -1.0;
    o.safety = 0;
    o.fix_stopped_cars = false;  // neither the layer nor the game's fixed obstacle
    const SimResult off = run_merge(o);
    EXPECT_TRUE(off.collision) << "kill at " << kill_s << " s, layer off: min " << off.min_dist_m;
    EXPECT_GE(off.watchdog_stops, 1);
    o.safety = 1;
    const SimResult on = run_merge(o);
    EXPECT_FALSE(on.collision) << "kill at " << kill_s << " s, layer on: min " << on.min_dist_m;
    EXPECT_GE(on.safety_overrides, 1) << "kill at " << kill_s;
  }
  SimOptions nominal = options(Strategy::kMpogames, Strategy::kMpogames, 4);
  nominal.duration_s = 4.0;
  nominal.safety = 1;
  const SimResult n = run_merge(nominal);
  EXPECT_TRUE(n.success);
  EXPECT_EQ(n.safety_overrides, 0);
}

// The game alone (issue 14 §2): car 0, 1.5 m ahead, loses its planner in the shared lane and its
// watchdog stops it there; the follower's farm solves it as a fixed obstacle with the barrier, and
// the follower stops behind it whatever its strategy, with the trackers' safety layer off. The
// control run (the stopped car a player, as in the paper) collides: this test can fail.
TEST(MergeSim, TheGameAloneStopsEveryStrategyBehindACarStoppedInTheSharedLane) {
  MergeSetup setup = load_merge_setup(kDefaultScenario);
  setup.scenario.cars[0].start_s_m += 1.5;
  SimOptions o = options(Strategy::kMpogames, Strategy::kYield, 3);
  o.duration_s = 4.0;
  o.fault = {FaultKind::kKillPlanner, 0, 1.4, 0.0};  // dies for good
  o.restart_s = -1.0;
  o.safety = 0;
  o.fix_stopped_cars = false;
  const SimResult control = run_merge(o, setup);
  EXPECT_TRUE(control.collision) << "min " << control.min_dist_m;
  o.fix_stopped_cars = true;
  for (const Strategy s : {Strategy::kYield, Strategy::kMpogames, Strategy::kMl, Strategy::kNoInf,
                           Strategy::kNoYield}) {
    o.strategy[1] = s;
    const SimResult r = run_merge(o, setup);
    EXPECT_FALSE(r.collision) << to_string(s) << ": min " << r.min_dist_m;
    EXPECT_GE(r.min_dist_m, 0.9) << to_string(s);
    EXPECT_GE(r.watchdog_stops, 1) << to_string(s);
    EXPECT_EQ(r.safety_overrides, 0) << to_string(s);
  }
}

// Three cars (merge3: cars 0 and 2 on the left lane, car 1 on the right), each car's nodes
// playing the game of three: every car passes the merge point with no contact, car 2 after car
// 0 (its lane's order), and every farm solves the scenario's three passing orders.
TEST(MergeSim, ThreeMpogamesCarsMergeWithoutContactInTheirLanesOrder) {
  for (const uint64_t seed : {1, 2, 3}) {
    SimOptions o = options(Strategy::kMpogames, Strategy::kMpogames, seed);
    o.scenario = "merge3";
    o.strategy[2] = Strategy::kMpogames;
    o.duration_s = 5.0;  // every car has passed by 2.5 s
    const SimResult r = run_merge(o);
    EXPECT_EQ(r.num_cars, 3);
    EXPECT_TRUE(r.success) << "seed " << seed << " min " << r.min_dist_m;
    EXPECT_FALSE(r.collision) << "seed " << seed;
    ASSERT_EQ(r.pass_order.size(), 3u) << "seed " << seed;
    const auto at = [&](int car) {
      return std::find(r.pass_order.begin(), r.pass_order.end(), car) - r.pass_order.begin();
    };
    EXPECT_LT(at(0), at(2)) << "seed " << seed;  // car 2 never passes car 0 in their lane
    EXPECT_EQ(r.belief_modes, 3) << "seed " << seed;
    double sum = 0;
    for (int z = 0; z < r.belief_modes; ++z) sum += r.belief_final[static_cast<std::size_t>(z)];
    EXPECT_NEAR(sum, 1.0, 1e-9);
    EXPECT_GT(r.ne_solves, 0);
  }
}

// The yielding third car: it lets both others pass first.
TEST(MergeSim, AYieldingThirdCarGoesLast) {
  SimOptions o = options(Strategy::kMpogames, Strategy::kMpogames, 4);
  o.scenario = "merge3";
  o.strategy[2] = Strategy::kYield;
  o.duration_s = 5.0;
  const SimResult r = run_merge(o);
  EXPECT_FALSE(r.collision) << "min " << r.min_dist_m;
  ASSERT_EQ(r.pass_order.size(), 3u);
  EXPECT_EQ(r.pass_order.back(), 2);
}

TEST(MergeSim, ThreeCarsAreBitIdenticalWhateverTheFarmsThreadCount) {
  SimOptions one = options(Strategy::kMpogames, Strategy::kMl, 6);
  one.scenario = "merge3";
  one.duration_s = 3.0;
  SimOptions two = one;
  two.threads = 2;
  const SimResult a = run_merge(one);
  const SimResult b = run_merge(two);
  ASSERT_EQ(a.trace.size(), b.trace.size());
  for (size_t k = 0; k < a.trace.size(); ++k) {
    ASSERT_EQ(a.trace[k].x, b.trace[k].x) << "tick " << k;
    ASSERT_EQ(a.trace[k].ego_belief, b.trace[k].ego_belief) << "tick " << k;
  }
  EXPECT_EQ(a.ne_iterations, b.ne_iterations);
}

// The road's zones, as the trackers' safety layer gets them: merge2's lanes meet before the
// merge point and stay together after it (no end); intersection3's straight lanes at 120 degrees
// come within two radii (0.6 m) of each other only within 0.6 / (2 sin 60°) = 0.346 m of the box
// centre, at equal progress.
TEST(MergeSim, LaneZonesOfAMergeAndOfAnIntersection) {
  const MergeSetup merge = load_merge_setup("merge2");
  const nodes::LaneZone m = nodes::lane_zone(merge.road, 0, 1, 0.3);
  EXPECT_LT(m.start_m, -0.5);
  EXPECT_TRUE(std::isinf(m.end_m));
  const MergeSetup box = load_merge_setup("intersection3");
  ASSERT_EQ(box.road.lanes.size(), 3u);
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      if (a == b) continue;
      const nodes::LaneZone z = nodes::lane_zone(box.road, a, b, 0.3);
      EXPECT_NEAR(z.start_m, -0.346, 0.015) << a << " " << b;
      EXPECT_NEAR(z.end_m, 0.346, 0.015) << a << " " << b;
    }
  }
  const nodes::TrackerParams tp = nodes::tracker_params(box, 0);
  EXPECT_EQ(tp.safety.num_lanes, 3);
  EXPECT_NEAR(tp.safety.zone_end_m[2], 0.346, 0.015);
  // The crossing boxes: where a car on lane a could touch a car anywhere on lane b. At 120
  // degrees a car at progress p is |p| sin 60° from the other lane: within 0.6 m for
  // |p| < 0.6 / sin 60° = 0.693 m. A merge's lanes stay joined: no box (the rule is off).
  const nodes::LaneZone mb = nodes::lane_box(merge.road, 0, 1, 0.3);
  EXPECT_GE(mb.start_m, mb.end_m);
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      if (a == b) continue;
      const nodes::LaneZone z = nodes::lane_box(box.road, a, b, 0.3);
      EXPECT_NEAR(z.start_m, -0.693, 0.015) << a << " " << b;
      EXPECT_NEAR(z.end_m, 0.693, 0.015) << a << " " << b;
      EXPECT_NEAR(tp.safety.box_start_m[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)],
                  z.start_m, 1e-12);
    }
  }
}

// The same crossing with the farms spreading their first solves (mpog-ne-farm spread_first_solves):
// the modes come farm ticks later, and the plant holds the cars at their starts until then (as
// mpog-plant --wait-commands), so the spread lengthens the hold by whole farm periods and the
// crossing from the release is the one-shot solve's: no contact, the same time to cross within a
// planner tick or two. (Before the simulator had the hold, the cars started without plans, their
// VESCs braked them, and they crossed later.)
TEST(MergeSim, ThreeCarsStillCrossWithTheStacksSpreadFirstSolves) {
  for (const uint64_t seed : {1}) {  // one seed: four merges of three cars are too slow under ASan
    SimOptions o = options(Strategy::kMpogames, Strategy::kMpogames, seed);
    o.scenario = "intersection3";
    o.strategy[2] = Strategy::kMpogames;
    o.spread_first_solves = true;
    o.duration_s = 5.0;
    const SimResult r = run_merge(o);
    EXPECT_TRUE(r.success) << "seed " << seed << " min " << r.min_dist_m;
    EXPECT_FALSE(r.collision) << "seed " << seed;
    EXPECT_EQ(r.pass_order.size(), 3u) << "seed " << seed;
    SimOptions at_once = o;
    at_once.spread_first_solves = false;
    const SimResult a = run_merge(at_once);
    EXPECT_GE(r.hold_s, a.hold_s + 0.1 - 1e-9) << "seed " << seed;  // at least a farm period more
    EXPECT_NEAR(std::fmod(r.hold_s - a.hold_s + 1e-9, 0.1), 0.0, 1e-6) << "seed " << seed;
    EXPECT_NEAR(r.time_to_merge_s, a.time_to_merge_s, 0.05) << "seed " << seed;
  }
}

// Three cars crossing one box (intersection3: approaches at 0, 120 and 240 degrees, each car
// 3.5 m before the centre): all mpogames, every car crosses with no contact.
TEST(MergeSim, ThreeMpogamesCarsCrossAnIntersectionWithoutContact) {
  for (const uint64_t seed : {1, 2}) {
    SimOptions o = options(Strategy::kMpogames, Strategy::kMpogames, seed);
    o.scenario = "intersection3";
    o.strategy[2] = Strategy::kMpogames;
    o.duration_s = 4.0;  // every car is past the box by 2.5 s
    const SimResult r = run_merge(o);
    EXPECT_TRUE(r.success) << "seed " << seed << " min " << r.min_dist_m;
    EXPECT_FALSE(r.collision) << "seed " << seed;
    EXPECT_EQ(r.pass_order.size(), 3u) << "seed " << seed;
    EXPECT_EQ(r.belief_modes, 6) << "seed " << seed;
  }
}

// The crossing rule of the safety layer (nodes/tracker_node.h): on seeds whose game alone brings
// two cars into contact at the box (the layer off: seed 3 at 0.46 m; seed 5 at 0.57 m), the later
// car yields and every car crosses with room; no car comes to a stop doing so (no freeze).
TEST(MergeSim, AtACrossingTheLaterCarYieldsAndNoneTouches) {
  // 3 s: the contact without the layer comes at 1.8-2.3 s; with it the last car has entered
  // the box by then. 13 s in Release; the sanitizer build runs the three games' cold solves ~20x
  // slower, past the test timeout: there the rule's arithmetic is covered by SafetyTest and
  // lane_box by LaneZonesOfAMergeAndOfAnIntersection.
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "closed loop of three intersection games: Release only (see above)";
#endif
  for (const uint64_t seed : {3, 5}) {
    SimOptions o = options(Strategy::kMpogames, Strategy::kMpogames, seed);
    o.scenario = "intersection3";
    o.strategy[2] = Strategy::kMpogames;
    o.duration_s = 3.0;
    if (seed == 3) {  // the oracle: the same start without the layer touches
      o.safety = 0;
      const SimResult off = run_merge(o);
      EXPECT_TRUE(off.collision) << "the game alone keeps " << off.min_dist_m;
    }
    o.safety = 1;
    const SimResult on = run_merge(o);
    EXPECT_FALSE(on.collision) << "seed " << seed << " min " << on.min_dist_m;
    EXPECT_GT(on.min_dist_m, 0.7) << "seed " << seed;
    EXPECT_FALSE(on.freeze) << "seed " << seed;
    EXPECT_GE(on.pass_order.size(), 2u) << "seed " << seed;
    EXPECT_GT(on.safety_overrides, 0) << "seed " << seed;
  }
}

TEST(MergeSim, AFaultOnACarTheScenarioDoesNotHaveIsRefused) {
  SimOptions o = options(Strategy::kMpogames, Strategy::kMpogames);
  o.fault = {FaultKind::kKillPlanner, 2, 1.0, 0.0};
  try {
    run_merge(o);  // merge2: cars 0 and 1
    FAIL() << "a fault on car 2 of two accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("got 2"), std::string::npos) << e.what();
  }
}

// The plant's hold (SimOptions::hold, the same PlantRunner code as mpog-plant --wait-commands):
// nothing moves before every car's first plan has reached its tracker, and the run counts from the
// release. With 200 ms of plan delay the first plans are 200 ms late: held, the cars are at their
// starts when the run begins; without the hold they drive 200 ms at speed on no plan first.
TEST(MergeSim, ThePlantHoldsTheCarsUntilEveryStackCommands) {
  SimOptions o = options(Strategy::kMpogames, Strategy::kYield, 3);
  o.duration_s = 2.0;
  o.plan_delay_s = 0.2;
  const SimResult held = run_merge(o);
  EXPECT_GE(held.hold_s, 0.2);
  EXPECT_LT(held.hold_s, 0.3);
  EXPECT_FALSE(held.hold_timed_out);
  ASSERT_FALSE(held.trace.empty());
  EXPECT_GE(held.trace.front().t_s, 0.0);
  EXPECT_LT(held.trace.front().t_s, 0.02 + 1e-9);  // the first planner tick after the release
  // The run is duration_s long from the release.
  EXPECT_NEAR(held.trace.back().t_s, o.duration_s, 0.02 + 1e-9);
  o.hold = false;
  const SimResult at_once = run_merge(o);
  EXPECT_EQ(at_once.hold_s, 0.0);
  ASSERT_GT(at_once.trace.size(), 11u);
  const std::vector<CarStart> starts = merge_starts(load_merge_setup(o.scenario), o.seed);
  for (int k = 0; k < 2; ++k) {
    const int off = MergeDims::state_offset(k);
    const CarStart& start = starts[static_cast<std::size_t>(k)];
    // Held: at the first tick after the release the car is at most a tick's drive (< 20 ms at
    // ~2 m/s) from its start.
    EXPECT_NEAR(held.trace.front().x[off + car::kS], start.s_m, 0.05) << "car " << k;
    // At once: 0.2 s in, the car has coasted ~0.4 m at its start speed before its first plan.
    EXPECT_NEAR(at_once.trace[10].t_s, 0.2, 1e-9);
    EXPECT_GT(at_once.trace[10].x[off + car::kS] - start.s_m, 0.3) << "car " << k;
  }
}

// A hold that times out (a car's stack that never plans) starts the run anyway, as mpog-plant does.
TEST(MergeSim, AHoldThatTimesOutStartsTheRunAnyway) {
  SimOptions o = options(Strategy::kMpogames, Strategy::kYield, 3);
  o.duration_s = 1.0;
  o.plan_delay_s = 0.5;
  o.hold_timeout_s = 0.1;
  const SimResult r = run_merge(o);
  EXPECT_TRUE(r.hold_timed_out);
  EXPECT_NEAR(r.hold_s, 0.1, 1e-9);
  ASSERT_FALSE(r.trace.empty());
  EXPECT_NEAR(r.trace.back().t_s, o.duration_s, 0.02 + 1e-9);
}

TEST(MergeSim, BadOptionsNameTheValue) {
  SimOptions o;
  o.observation_latency_s = -0.01;
  try {
    validate(o);
    FAIL() << "negative latency accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("-0.01"), std::string::npos) << e.what();
  }
}

TEST(MergeSim, AnAmbiguousWeightOutsideItsRangeIsRefused) {
  for (const double a : {-0.1, 0.6}) {
    SimOptions o;
    o.perturb = Perturbation::kAmbiguous;
    o.perturb_weight_amplitude = a;
    try {
      validate(o);
      FAIL() << "weight amplitude " << a << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(a < 0 ? "-0.1" : "0.6"), std::string::npos) << e.what();
    }
  }
  SimOptions o;
  o.perturb_frequency_hz = -1;
  EXPECT_THROW(validate(o), std::invalid_argument);
  // A single-mode other car has no two modes to blend.
  o = options(Strategy::kMpogames, Strategy::kYield);
  o.perturb = Perturbation::kAmbiguous;
  try {
    run_merge(o);
    FAIL() << "ambiguous yield accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("yield solves 1"), std::string::npos) << e.what();
  }
}

// The ambiguous other car (issue 13, docs/study.md finding 3): its planner is given w(t) = 0.5 +
// a sin(2 pi f t) on its mode 0 at every tick, and both egos still merge. What the study found is
// asserted as it stands: the ego's belief does not stay ambiguous. On a randomised start the value
// prior is already committed (|log-odds| ~9 nats at the first belief); from the symmetric start
// (prior 1/2) even the constant blend w = 0.5 is evidence for one mode, and the belief leaves
// (0.25, 0.75) within 1 s. Should the evidence or the prior change so that the belief does stay
// ambiguous, this test fails and finding 3 is to be measured again.
TEST(MergeSim, AgainstTheAmbiguousOtherCarThePriorAndTheEvidenceCommitTheBelief) {
  const double merge_s = load_merge_setup(kDefaultScenario).params.scenario.merge_s_m;
  auto before_pass = [&](const SimResult& r, double* ambiguous_s, double* first_log_odds) {
    double t_pass = INFINITY;
    for (const SimTick& k : r.trace) {
      if (k.x[car::kS] >= merge_s || k.x[car::kStateDim + car::kS] >= merge_s) {
        t_pass = k.t_s;
        break;
      }
    }
    *ambiguous_s = 0;
    *first_log_odds = NAN;
    for (std::size_t k = 1; k < r.trace.size() && r.trace[k].t_s <= t_pass; ++k) {
      const double b = r.trace[k].belief_car0_first[0];
      if (b > 0.25 && b < 0.75) *ambiguous_s += r.trace[k].t_s - r.trace[k - 1].t_s;
      if (std::isnan(*first_log_odds)) *first_log_odds = r.trace[k].ego_log_odds;
    }
  };
  for (const Strategy ego : {Strategy::kMl, Strategy::kMpogames}) {
    SimOptions o = options(ego, Strategy::kMpogames, 1000003);
    o.duration_s = 4.0;
    o.perturb = Perturbation::kAmbiguous;
    o.perturb_weight_amplitude = 0.25;
    o.perturb_frequency_hz = 1.0;
    const SimResult r = run_merge(o);
    for (const SimTick& k : r.trace) {
      ASSERT_NEAR(k.other_imposed_weight, 0.5 + 0.25 * std::sin(2.0 * M_PI * k.t_s), 1e-9)
          << "t " << k.t_s;
    }
    EXPECT_TRUE(r.success) << to_string(ego) << " min " << r.min_dist_m;
    double ambiguous_s = 0, first = 0;
    before_pass(r, &ambiguous_s, &first);
    EXPECT_GT(std::abs(first), 5.0) << to_string(ego);  // the value prior: committed
    EXPECT_LT(ambiguous_s, 1.0) << to_string(ego);
    // From the symmetric start: the prior is 1/2, and the constant blend commits it all the same.
    o.randomize = false;
    o.perturb_weight_amplitude = 0.0;
    const SimResult s = run_merge(o);
    before_pass(s, &ambiguous_s, &first);
    EXPECT_LT(std::abs(first), 1.0) << to_string(ego);
    EXPECT_LT(ambiguous_s, 1.0) << to_string(ego);
    EXPECT_TRUE(s.success) << to_string(ego) << " min " << s.min_dist_m;
  }
}

TEST(MergeSim, MatrixIsTheSameWhateverTheThreadCount) {
  MatrixOptions mo;
  mo.strategies = {Strategy::kYield, Strategy::kMpogames};
  mo.trials = 2;
  mo.seed = 5;
  mo.base.duration_s = 4.0;
  mo.jobs = 1;
  const MatrixResult serial = run_matrix(mo);
  mo.jobs = 3;
  const MatrixResult parallel = run_matrix(mo);
  ASSERT_EQ(serial.cells.size(), 4u);
  ASSERT_EQ(parallel.cells.size(), serial.cells.size());
  for (size_t c = 0; c < serial.cells.size(); ++c) {
    EXPECT_EQ(serial.cells[c].success, parallel.cells[c].success) << "cell " << c;
    ASSERT_EQ(serial.cells[c].runs.size(), 2u);
    for (size_t n = 0; n < serial.cells[c].runs.size(); ++n) {
      const SimResult& a = serial.cells[c].runs[n];
      const SimResult& b = parallel.cells[c].runs[n];
      EXPECT_EQ(a.success, b.success);
      EXPECT_EQ(a.min_dist_m, b.min_dist_m) << "cell " << c << " trial " << n;
      EXPECT_EQ(a.accel_tv[0], b.accel_tv[0]);
      EXPECT_EQ(a.accel_tv[1], b.accel_tv[1]);
      EXPECT_EQ(a.ne_iterations, b.ne_iterations);
      EXPECT_EQ(a.time_to_merge_s, b.time_to_merge_s);
    }
  }
  // Trial n of a pair is run_merge with seed * 1000003 + n.
  SimOptions o = mo.base;
  o.strategy[0] = Strategy::kMpogames;
  o.strategy[1] = Strategy::kYield;
  o.seed = 5 * 1000003ULL + 1;
  o.record = false;
  EXPECT_EQ(run_merge(o).min_dist_m, serial.cell(1, 0).runs[1].min_dist_m);
  // Yield against yield is the mismatched pair: it never succeeds.
  EXPECT_EQ(serial.cell(0, 0).success, 0.0);
}

TEST(MergeSim, BadMatrixOptionsNameTheValue) {
  MatrixOptions mo;
  mo.trials = 0;
  try {
    run_matrix(mo);
    FAIL() << "trials 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("trials must be >= 1, got 0"), std::string::npos);
  }
  mo.trials = 1;
  mo.jobs = 0;
  EXPECT_THROW(run_matrix(mo), std::invalid_argument);
}

}  // namespace
}  // namespace mpog
