#include "common/scenario.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "common/car_game.h"
#include "common/lane.h"
#include "sim/vesc_emulator.h"

namespace mpog {
namespace {

const std::string kScenarioDir = MPOG_SCENARIO_DIR;

ScenarioLimits MergeLimits() {
  ScenarioLimits limits;
  limits.max_cars = 2;
  limits.strategies = {"mpogames", "ml", "noinf", "yield", "noyield"};
  return limits;
}

// Today's merge with the long shared lane of deploy/scenarios/merge2.toml.
MergeGeometry Merge2Geometry() {
  MergeGeometry g;
  g.merged_length_m = 40.0;
  return g;
}

// ---------------------------------------------------------------------------------------------
// deploy/scenarios/merge2.toml

TEST(ScenarioMerge2Test, MatchesTodaysMerge) {
  const Scenario scenario = load_scenario("merge2", kScenarioDir, MergeLimits());
  const MergeScenario reference = MergeScenario::make(Merge2Geometry());
  EXPECT_EQ(scenario.name, "merge2");
  EXPECT_NE(scenario.description.find("mpogames"), std::string::npos);
  EXPECT_EQ(scenario.source, kScenarioDir + "/merge2.toml");
  ASSERT_EQ(scenario.lanes.size(), 2u);
  EXPECT_EQ(scenario.lanes[0].name, "left");
  EXPECT_EQ(scenario.lanes[1].name, "right");
  // Positions within 2 mm (measured 1.5e-6 m) on the approach and the turn, and on the rest of the
  // lane too; heading and curvature as Lane::from_points' oracle (points every 0.1 m on the turn).
  for (int k = 0; k < 2; ++k) {
    const Lane& lane = scenario.lanes[k].lane;
    const Lane& want = reference.lanes[k];
    EXPECT_EQ(scenario.lanes[k].width_m, Merge2Geometry().lane_width_m);
    EXPECT_NEAR(lane.length_m(), want.length_m(), 1e-5);
    double position = 0.0, heading = 0.0, curvature = 0.0;
    for (double s = 0.0; s <= want.length_m(); s += 0.0037) {
      const LanePoint a = lane.at(s);
      const LanePoint b = want.at(s);
      const double e = std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
      if (s <= reference.merge_s_m) {
        EXPECT_LT(e, 2e-3) << "lane " << k << " s=" << s;
      }
      position = std::max(position, e);
      heading = std::max(heading, std::abs(a.heading_rad - b.heading_rad));
      curvature = std::max(curvature, std::abs(a.curvature_per_m - b.curvature_per_m));
    }
    std::printf("merge2 lane %d: position %.2e m, heading %.2e rad, curvature %.2e /m\n", k,
                position, heading, curvature);
    EXPECT_LT(position, 1e-5);
    EXPECT_LT(heading, 1e-4);
    EXPECT_LT(curvature, 1.5e-3);
  }
  // The merge point: (0, 0) on both lanes, at today's merge_s_m; the shared lane runs 40 m past it.
  ASSERT_EQ(scenario.conflicts.size(), 1u);
  const ScenarioConflict& merge = scenario.conflicts[0];
  EXPECT_EQ(merge.name, "merge");
  ASSERT_EQ(merge.lanes.size(), 2u);
  ASSERT_EQ(merge.lane_names.size(), 2u);
  ASSERT_EQ(merge.s_m.size(), 2u);
  EXPECT_EQ(merge.lane_names[0], "left");
  EXPECT_EQ(merge.lane_names[1], "right");
  EXPECT_EQ(merge.lanes[0], 0);
  EXPECT_EQ(merge.lanes[1], 1);
  EXPECT_EQ(merge.x_m, 0.0);
  EXPECT_EQ(merge.y_m, 0.0);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(merge.s_m[k], reference.merge_s_m, 0.01);
    EXPECT_GE(scenario.lanes[k].lane.length_m() - merge.s_m[k], 40.0 - 1e-5);
    // A 10 s run at up to 3.5 m/s from the start never reaches the end.
    EXPECT_LT(scenario.cars[k].start_s_m + scenario.jitter.start_s_m + 10.0 * 3.5,
              scenario.lanes[k].lane.length_m());
  }
  // The cars: both 3.5 m before the merge point at 2 m/s (the stack needs 0.1-0.3 s, discovery and
  // the first solves, to take control while the cars coast; the simulator starts the same).
  ASSERT_EQ(scenario.cars.size(), 2u);
  const char* strategies[2] = {"mpogames", "yield"};
  for (int k = 0; k < 2; ++k) {
    const ScenarioCar& car = scenario.cars[k];
    EXPECT_EQ(car.id, k);
    EXPECT_EQ(car.lane, k);
    EXPECT_NEAR(car.start_s_m, reference.merge_s_m - 3.5, 1e-12);
    EXPECT_EQ(car.start_n_m, 0.0);
    EXPECT_EQ(car.start_speed_mps, 2.0);
    EXPECT_EQ(car.target_speed_mps, 2.0);
    EXPECT_EQ(car.vesc_id, k);
    EXPECT_EQ(car.strategy, strategies[k]);
  }
  EXPECT_EQ(scenario.horizon, 60);
  EXPECT_EQ(scenario.dt_s, 0.05);
  EXPECT_EQ(scenario.beta, 1.0);
}

TEST(ScenarioMerge2Test, LoadsByPathToo) {
  const Scenario by_name = load_scenario("merge2", kScenarioDir, MergeLimits());
  const Scenario by_path =
      load_scenario(kScenarioDir + "/merge2.toml", "/nonexistent", MergeLimits());
  EXPECT_EQ(by_path.source, kScenarioDir + "/merge2.toml");
  EXPECT_EQ(by_path.lanes[0].lane.length_m(), by_name.lanes[0].lane.length_m());
}

TEST(ScenarioMerge2Test, DefaultsAreTodaysValues) {
  // The defaults of the scenario structs are today's compiled-in values.
  const Scenario s;
  const CarCostParams cost;
  const CarGameParams game;
  const sim::VescEmulatorConfig vesc;
  EXPECT_EQ(s.horizon, game.horizon);
  EXPECT_EQ(s.dt_s, game.bicycle.dt_s);
  EXPECT_EQ(s.vehicle.wheelbase_m, game.bicycle.wheelbase_m);
  EXPECT_EQ(s.vehicle.max_steer_rad, cost.max_steer_rad);
  EXPECT_EQ(s.vehicle.accel_min_bound_mps2, cost.accel_min_bound_mps2);
  EXPECT_EQ(s.vehicle.accel_max_bound_mps2, cost.accel_max_bound_mps2);
  EXPECT_EQ(s.vehicle.steer_rate_bound_radps, cost.steer_rate_bound_radps);
  EXPECT_EQ(s.vehicle.speed_to_erpm_gain, vesc.speed_to_erpm_gain);
  EXPECT_EQ(s.vehicle.speed_to_erpm_offset, vesc.speed_to_erpm_offset);
  EXPECT_EQ(s.vehicle.steering_angle_to_servo_gain, vesc.steering_angle_to_servo_gain);
  EXPECT_EQ(s.vehicle.steering_angle_to_servo_offset, vesc.steering_angle_to_servo_offset);
  EXPECT_EQ(ScenarioCar{}.target_speed_mps, cost.target_speed_mps);
  EXPECT_EQ(ScenarioLane{}.width_m, MergeGeometry{}.lane_width_m);
  EXPECT_EQ(ScenarioLane{}.ds_m, MergeGeometry{}.ds_m);
  EXPECT_EQ(s.vehicle.radius_m, 0.3);
  EXPECT_EQ(s.rates.plant_hz, 200.0);
  EXPECT_EQ(s.rates.state_hz, 100.0);
  EXPECT_EQ(s.rates.planner_hz, 50.0);
  EXPECT_EQ(s.rates.farm_hz, 10.0);
  EXPECT_EQ(s.jitter.start_s_m, 0.15);
  EXPECT_EQ(s.jitter.start_speed_mps, 0.1);
  EXPECT_EQ(kScenarioErrorExitCode, 2);
}

// The generator of deploy/scenarios/merge2.toml (a one-off, kept to regenerate it):
//   MPOG_SCENARIO_OUT=deploy/scenarios/merge2.toml build/tests/scenario_test
//     --gtest_also_run_disabled_tests --gtest_filter='*GenerateMerge2*'
// (one command line)
// Points along today's lanes (MergeScenario::make with merged_length_m = 40): every 0.25 m on the
// straight approach, 0.1 m on the turn, 0.25 m for the first metre past the merge point, then every
// metre (a straight line needs no more), rounded to the micrometre.
std::string Coordinate(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6f", v);
  std::string s = buffer;
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s += '0';
  if (s == "-0.0") s = "0.0";
  return s;
}

std::string Merge2Toml() {
  const MergeGeometry g = Merge2Geometry();
  const MergeScenario merge = MergeScenario::make(g);
  std::vector<double> knots;
  auto add = [&knots](double from, double to, double step) {
    const int n = static_cast<int>(std::lround((to - from) / step));
    for (int k = knots.empty() ? 0 : 1; k <= n; ++k) knots.push_back(from + (to - from) * k / n);
  };
  const double turn_begin = g.straight_before_m;
  const double merge_s = merge.merge_s_m;
  add(0.0, turn_begin, 0.25);
  add(turn_begin, merge_s, 0.1);
  add(merge_s, merge_s + 1.0, 0.25);
  add(merge_s + 1.0, merge_s + g.merged_length_m, 1.0);

  std::string out =
      "# The two-car merge of the paper's Fig. 4 (docs/scenarios.md): today's compiled-in merge\n"
      "# (common/lane.h, MergeScenario::make(MergeGeometry{})) with a 40 m shared lane, so that a\n"
      "# 10 s run at up to 3.5 m/s never reaches its end. Lane \"left\" arrives from y > 0, "
      "\"right\"\n"
      "# mirrored from y < 0; each is 1.5 m of straight approach at -/+0.45 rad, a 3 m turn\n"
      "# (raised-cosine curvature) ending tangent to +x at the merge point (0, 0), then the "
      "shared\n"
      "# straight lane along +x (both lanes include it). Generated by tests/unit/scenario_test.cc\n"
      "# (GenerateMerge2). Rates, jitter and vehicle: the defaults.\n"
      "name = \"merge2\"\n"
      "description = \"two lanes merging into one; mpogames (left) against yield (right)\"\n"
      "horizon = 60\n"
      "dt_s = 0.05\n"
      "beta = 1.0\n";
  const char* names[2] = {"left", "right"};
  for (int k = 0; k < 2; ++k) {
    out += "\n[[lanes]]\nname = \"" + std::string(names[k]) +
           "\"\nwidth_m = " + Coordinate(g.lane_width_m) + "\nds_m = " + Coordinate(g.ds_m) +
           "\npoints = [\n";
    for (const double s : knots) {
      const LanePoint p = merge.lanes[k].at(s);
      out += "  [" + Coordinate(p.x_m) + ", " + Coordinate(p.y_m) + "],\n";
    }
    out += "]\n";
  }
  out +=
      "\n[[conflicts]]\n"
      "name = \"merge\"\n"
      "lanes = [\"left\", \"right\"]\n"
      "x_m = 0.0\n"
      "y_m = 0.0\n";
  const char* strategies[2] = {"mpogames", "yield"};
  for (int k = 0; k < 2; ++k) {
    out += "\n[[cars]]\nid = " + std::to_string(k) + "\nlane = \"" + names[k] +
           "\"\nstart_s_m = " + Coordinate(merge_s - 3.5) +
           "  # 3.5 m before the merge point\nstart_n_m = 0.0\nstart_speed_mps = 2.0\n"
           "target_speed_mps = 2.0\nvesc_id = " +
           std::to_string(k) + "\nstrategy = \"" + strategies[k] + "\"\n";
  }
  return out;
}

TEST(ScenarioMerge2Test, DISABLED_GenerateMerge2) {
  const char* path = std::getenv("MPOG_SCENARIO_OUT");
  ASSERT_NE(path, nullptr) << "set MPOG_SCENARIO_OUT to the file to write";
  std::ofstream(path) << Merge2Toml();
}

TEST(ScenarioMerge2Test, CommittedFileIsTheGeneratorsOutput) {
  std::ifstream in(kScenarioDir + "/merge2.toml");
  ASSERT_TRUE(in.good());
  const std::string committed((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
  EXPECT_EQ(committed, Merge2Toml()) << "regenerate it (GenerateMerge2 above)";
}

// ---------------------------------------------------------------------------------------------
// deploy/scenarios/merge3.toml, merge4.toml, intersection3.toml: scenarios of the N-car games
// (issue 12). They load with max_cars = 4; the two-car build's loader rejects them.
//
// Their generator (a one-off, kept to regenerate them):
//   MPOG_SCENARIO_OUT_DIR=deploy/scenarios build/tests/scenario_test
//     --gtest_also_run_disabled_tests --gtest_filter='*GenerateNCarScenarios*'
// (one command line)

ScenarioLimits NCarLimits() {
  ScenarioLimits limits = MergeLimits();
  limits.max_cars = 4;
  return limits;
}

// A coordinate as written (Coordinate, to the micrometre) and read back.
double Written(double v) {
  return std::strtod(Coordinate(v).c_str(), nullptr);
}

// An arclength rounded to the millimetre.
std::string Millimetre(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3f", v);
  return buffer;
}

struct GeneratedLane {
  std::string name;
  double width_m = 0.8;
  double ds_m = 0.05;
  std::vector<Lane::Point> points;  // as written
};

struct GeneratedCar {
  int id = 0;
  int lane = 0;           // index into the lanes
  double before_m = 0.0;  // distance before the conflict point
};

// A scenario's text: the header comment, then name, description, horizon 60, dt 0.05, beta 1, the
// lanes, one conflict at (0, 0) of every lane, and the cars (all mpogames at 2 m/s, VESC id = id),
// each start_s the conflict point's arclength on its (fitted) lane less before_m, rounded to 1 mm.
std::string NCarToml(const std::string& header, const std::string& name,
                     const std::string& description, const std::vector<GeneratedLane>& lanes,
                     const std::string& conflict, const std::vector<GeneratedCar>& cars) {
  std::string out = header + "name = \"" + name + "\"\ndescription = \"" + description +
                    "\"\nhorizon = 60\ndt_s = 0.05\nbeta = 1.0\n";
  std::vector<double> conflict_s;
  std::string conflict_lanes;
  for (const GeneratedLane& l : lanes) {
    out += "\n[[lanes]]\nname = \"" + l.name + "\"\nwidth_m = " + Coordinate(l.width_m) +
           "\nds_m = " + Coordinate(l.ds_m) + "\npoints = [\n";
    for (const Lane::Point& p : l.points) {
      out += "  [" + Coordinate(p.x_m) + ", " + Coordinate(p.y_m) + "],\n";
    }
    out += "]\n";
    conflict_s.push_back(Lane::from_points(l.points, l.width_m, l.ds_m).project(0.0, 0.0, 0.0).s_m);
    conflict_lanes += (conflict_lanes.empty() ? "\"" : ", \"") + l.name + "\"";
  }
  out += "\n[[conflicts]]\nname = \"" + conflict + "\"\nlanes = [" + conflict_lanes +
         "]\nx_m = 0.0\ny_m = 0.0\n";
  for (const GeneratedCar& car : cars) {
    const GeneratedLane& l = lanes[static_cast<std::size_t>(car.lane)];
    out += "\n[[cars]]\nid = " + std::to_string(car.id) + "\nlane = \"" + l.name +
           "\"\nstart_s_m = " +
           Millimetre(conflict_s[static_cast<std::size_t>(car.lane)] - car.before_m) + "  # " +
           Coordinate(car.before_m) + " m before the " + conflict +
           " point\nstart_n_m = 0.0\nstart_speed_mps = 2.0\ntarget_speed_mps = 2.0\nvesc_id = " +
           std::to_string(car.id) + "\nstrategy = \"mpogames\"\n";
  }
  return out;
}

// merge2's lanes (its generator's points, as written), each extended 2.5 m backwards, straight,
// along its first segment's direction: ten points 0.25 m apart put before the first.
std::vector<GeneratedLane> ExtendedMergeLanes() {
  const Scenario merge2 = parse_scenario(Merge2Toml(), "merge2", MergeLimits());
  std::vector<GeneratedLane> lanes;
  for (const ScenarioLane& l : merge2.lanes) {
    GeneratedLane g;
    g.name = l.name;
    g.width_m = l.width_m;
    g.ds_m = l.ds_m;
    const Lane::Point p0 = l.points[0];
    const Lane::Point p1 = l.points[1];
    const double length = std::hypot(p0.x_m - p1.x_m, p0.y_m - p1.y_m);
    const double ux = (p0.x_m - p1.x_m) / length;
    const double uy = (p0.y_m - p1.y_m) / length;
    for (int k = 10; k >= 1; --k) {
      const double d = 0.25 * k;
      g.points.push_back({Written(p0.x_m + d * ux), Written(p0.y_m + d * uy)});
    }
    g.points.insert(g.points.end(), l.points.begin(), l.points.end());
    lanes.push_back(std::move(g));
  }
  return lanes;
}

// The merge point's arclength on each extended lane (for the header).
std::string ExtendedMergeS() {
  std::string out;
  for (const GeneratedLane& l : ExtendedMergeLanes()) {
    const double s = Lane::from_points(l.points, l.width_m, l.ds_m).project(0.0, 0.0, 0.0).s_m;
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%s%.4f m on \"%s\"", out.empty() ? "" : ", ", s,
                  l.name.c_str());
    out += buffer;
  }
  return out;
}

std::string MergeNToml(int cars) {
  const std::string n = std::to_string(cars);
  const std::string header =
      "# " + n +
      " cars at the merge, for the N-car games of issue 12 (docs/scenarios.md): merge2's\n"
      "# two lanes \"left\" and \"right\" (the same points), each extended 2.5 m backwards, "
      "straight,\n"
      "# along its first segment's direction (ten points 0.25 m apart put before its first), so\n"
      "# that the merge point (0, 0) is at s = 7.0 m on both; the fitted lanes:\n"
      "# " +
      ExtendedMergeS() +
      ".\n"
      "# Cars 0 and 2 on \"left\" 3.0 and 4.5 m before the merge point, car 1 on \"right\" 3.5 m "
      "before\n"
      "# it" +
      (cars == 4 ? std::string(", car 3 on \"right\" 5.0 m before it") : std::string()) +
      "; all mpogames at 2 m/s.\n"
      "# start_s is the merge point's s on the car's lane less that distance, rounded to 1 mm.\n"
      "# Generated by tests/unit/scenario_test.cc (GenerateNCarScenarios) from merge2's points.\n"
      "# Rates, jitter and vehicle: the defaults. The two-car merge game (load_merge_setup) does\n"
      "# not take it:\n"
      "# \"" +
      n + " cars, but this build runs at most 2\".\n";
  std::vector<GeneratedCar> list = {{0, 0, 3.0}, {1, 1, 3.5}, {2, 0, 4.5}};
  if (cars == 4) list.push_back({3, 1, 5.0});
  return NCarToml(header, "merge" + n, n + " cars merging into one lane, all mpogames",
                  ExtendedMergeLanes(), "merge", list);
}

std::string Intersection3Toml() {
  const double pi = 3.14159265358979323846;
  const char* names[3] = {"a", "b", "c"};
  std::vector<GeneratedLane> lanes;
  for (int k = 0; k < 3; ++k) {
    GeneratedLane l;
    l.name = names[k];
    const double heading = 2.0 * pi * k / 3.0;
    for (int i = 0; i <= 54; ++i) {
      const double t = -7.0 + 0.5 * i;
      l.points.push_back({Written(t * std::cos(heading)), Written(t * std::sin(heading))});
    }
    lanes.push_back(std::move(l));
  }
  const std::string header =
      "# Three cars at an intersection box, for the N-car games of issue 12 (docs/scenarios.md):\n"
      "# three straight lanes \"a\", \"b\", \"c\" through the origin with driving headings 0, "
      "2pi/3 and\n"
      "# 4pi/3; lane k runs from 7.0 m before the origin to 20.0 m past it along its heading,\n"
      "# points t * (cos, sin)(heading) for t = -7.0, -6.5, ..., 20.0 rounded to the "
      "micrometre, so\n"
      "# the box (0, 0) is at s = 7.0 m on each lane. One car per lane (car k on lane k), 3.5 m "
      "before\n"
      "# the box, all mpogames at 2 m/s. Generated by tests/unit/scenario_test.cc\n"
      "# (GenerateNCarScenarios). Rates, jitter and vehicle: the defaults. The two-car merge "
      "game\n"
      "# (load_merge_setup) does not take it: \"3 cars, but this build runs at most 2\".\n";
  return NCarToml(header, "intersection3", "three lanes crossing one point, all mpogames", lanes,
                  "box", {{0, 0, 3.5}, {1, 1, 3.5}, {2, 2, 3.5}});
}

struct GeneratedFile {
  std::string name;
  std::string text;
};

std::vector<GeneratedFile> NCarScenarios() {
  return {
      {"merge3", MergeNToml(3)}, {"merge4", MergeNToml(4)}, {"intersection3", Intersection3Toml()}};
}

TEST(ScenarioNCarTest, DISABLED_GenerateNCarScenarios) {
  const char* dir = std::getenv("MPOG_SCENARIO_OUT_DIR");
  ASSERT_NE(dir, nullptr) << "set MPOG_SCENARIO_OUT_DIR to the directory to write to";
  for (const GeneratedFile& f : NCarScenarios()) {
    std::ofstream(std::string(dir) + "/" + f.name + ".toml") << f.text;
  }
}

TEST(ScenarioNCarTest, CommittedFilesAreTheGeneratorsOutput) {
  for (const GeneratedFile& f : NCarScenarios()) {
    std::ifstream in(kScenarioDir + "/" + f.name + ".toml");
    ASSERT_TRUE(in.good()) << f.name;
    const std::string committed((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
    EXPECT_EQ(committed, f.text) << f.name << ": regenerate it (GenerateNCarScenarios above)";
  }
}

// Each car's distance before the scenario's one conflict point, on its own lane.
double BeforeConflict(const Scenario& s, const ScenarioCar& car) {
  const ScenarioConflict& c = s.conflicts[0];
  for (std::size_t k = 0; k < c.lanes.size(); ++k) {
    if (c.lanes[k] == car.lane) return c.s_m[k] - car.start_s_m;
  }
  ADD_FAILURE() << "car " << car.id << "'s lane is not in the conflict";
  return 0.0;
}

TEST(ScenarioNCarTest, MergeThreeAndFourLoad) {
  const double before[4] = {3.0, 3.5, 4.5, 5.0};
  const int lane[4] = {0, 1, 0, 1};
  const Scenario merge2 = load_scenario("merge2", kScenarioDir, MergeLimits());
  for (const int n : {3, 4}) {
    const std::string name = "merge" + std::to_string(n);
    SCOPED_TRACE(name);
    const Scenario s = load_scenario(name, kScenarioDir, NCarLimits());
    EXPECT_EQ(s.name, name);
    ASSERT_EQ(s.lanes.size(), 2u);
    EXPECT_EQ(s.lanes[0].name, "left");
    EXPECT_EQ(s.lanes[1].name, "right");
    ASSERT_EQ(s.conflicts.size(), 1u);
    const ScenarioConflict& c = s.conflicts[0];
    EXPECT_EQ(c.name, "merge");
    ASSERT_EQ(c.lanes.size(), 2u);
    ASSERT_EQ(c.lane_names.size(), 2u);
    ASSERT_EQ(c.s_m.size(), 2u);
    EXPECT_EQ(c.lanes[0], 0);
    EXPECT_EQ(c.lanes[1], 1);
    EXPECT_EQ(c.lane_names[0], "left");
    EXPECT_EQ(c.lane_names[1], "right");
    EXPECT_EQ(c.x_m, 0.0);
    EXPECT_EQ(c.y_m, 0.0);
    // The merge point at s ~ 7.0 on both lanes, the same within 1 cm (what the merge game needs).
    EXPECT_NEAR(c.s_m[0], 7.0, 0.01);
    EXPECT_NEAR(c.s_m[1], 7.0, 0.01);
    EXPECT_NEAR(c.s_m[0], c.s_m[1], 0.01);
    std::printf("%s: merge point at s %.6f m on left, %.6f m on right\n", name.c_str(), c.s_m[0],
                c.s_m[1]);
    for (int k = 0; k < 2; ++k) {
      // merge2's points, unchanged, after ten new ones 0.25 m apart on the straight approach.
      const ScenarioLane& l = s.lanes[k];
      const ScenarioLane& m = merge2.lanes[k];
      ASSERT_EQ(l.points.size(), m.points.size() + 10);
      for (std::size_t i = 0; i < m.points.size(); ++i) {
        EXPECT_EQ(l.points[i + 10].x_m, m.points[i].x_m);
        EXPECT_EQ(l.points[i + 10].y_m, m.points[i].y_m);
      }
      EXPECT_NEAR(l.lane.length_m(), m.lane.length_m() + 2.5, 1e-4);
      EXPECT_NEAR(c.s_m[k], merge2.conflicts[0].s_m[k] + 2.5, 1e-4);
      EXPECT_NEAR(l.lane.at(0.0).heading_rad, m.lane.at(0.0).heading_rad, 1e-4);
    }
    ASSERT_EQ(s.cars.size(), static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      const ScenarioCar& car = s.cars[k];
      EXPECT_EQ(car.id, k);
      EXPECT_EQ(car.lane, lane[k]);
      EXPECT_NEAR(BeforeConflict(s, car), before[k], 0.01) << "car " << k;
      EXPECT_EQ(car.start_n_m, 0.0);
      EXPECT_EQ(car.start_speed_mps, 2.0);
      EXPECT_EQ(car.target_speed_mps, 2.0);
      EXPECT_EQ(car.vesc_id, k);
      EXPECT_EQ(car.strategy, "mpogames");
    }
    EXPECT_EQ(s.horizon, 60);
    EXPECT_EQ(s.dt_s, 0.05);
    EXPECT_EQ(s.beta, 1.0);
  }
}

TEST(ScenarioNCarTest, IntersectionThreeLoads) {
  const Scenario s = load_scenario("intersection3", kScenarioDir, NCarLimits());
  EXPECT_EQ(s.name, "intersection3");
  ASSERT_EQ(s.lanes.size(), 3u);
  const double pi = 3.14159265358979323846;
  const char* names[3] = {"a", "b", "c"};
  for (int k = 0; k < 3; ++k) {
    const ScenarioLane& l = s.lanes[k];
    EXPECT_EQ(l.name, names[k]);
    EXPECT_EQ(l.width_m, 0.8);
    EXPECT_EQ(l.ds_m, 0.05);
    EXPECT_NEAR(l.lane.length_m(), 27.0, 1e-4);
    EXPECT_NEAR(std::remainder(l.lane.at(10.0).heading_rad - 2.0 * pi * k / 3.0, 2.0 * pi), 0.0,
                1e-5);
  }
  ASSERT_EQ(s.conflicts.size(), 1u);
  const ScenarioConflict& box = s.conflicts[0];
  EXPECT_EQ(box.name, "box");
  ASSERT_EQ(box.lanes.size(), 3u);
  ASSERT_EQ(box.lane_names.size(), 3u);
  ASSERT_EQ(box.s_m.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(box.lanes[k], k);
    EXPECT_EQ(box.lane_names[k], names[k]);
    EXPECT_NEAR(box.s_m[k], 7.0, 1e-3);
  }
  ASSERT_EQ(s.cars.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    const ScenarioCar& car = s.cars[k];
    EXPECT_EQ(car.id, k);
    EXPECT_EQ(car.lane, k);
    EXPECT_NEAR(BeforeConflict(s, car), 3.5, 0.01) << "car " << k;
    EXPECT_EQ(car.start_speed_mps, 2.0);
    EXPECT_EQ(car.target_speed_mps, 2.0);
    EXPECT_EQ(car.vesc_id, k);
    EXPECT_EQ(car.strategy, "mpogames");
  }
  EXPECT_EQ(s.horizon, 60);
  EXPECT_EQ(s.dt_s, 0.05);
  EXPECT_EQ(s.beta, 1.0);
}

TEST(ScenarioNCarTest, TheTwoCarBuildRejectsThem) {
  // What a loader limited to two cars (a two-car build's limits) gives.
  const std::string counts[3][2] = {{"merge3", "3"}, {"merge4", "4"}, {"intersection3", "3"}};
  for (const auto& [name, n] : counts) {
    try {
      load_scenario(name, kScenarioDir, MergeLimits());
      ADD_FAILURE() << name << ": no error";
    } catch (const ScenarioError& e) {
      EXPECT_EQ(e.key(), "cars") << e.what();
      EXPECT_EQ(e.reason(), n + " cars, but this build runs at most 2") << e.what();
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Parsing and errors

// A small valid scenario; each error case edits one spot of it.
const std::string kBase = R"(name = "t"
horizon = 60
dt_s = 0.05
beta = 1.0

[[lanes]]
name = "a"
width_m = 0.8
points = [[-5.0, 1.0], [-2.5, 0.5], [0.0, 0.0], [5.0, 0.0]]

[[lanes]]
name = "b"
width_m = 0.8
points = [[-5.0, -1.0], [-2.5, -0.5], [0.0, 0.0], [5.0, 0.0]]

[[conflicts]]
name = "m"
lanes = ["a", "b"]
x_m = 0.0
y_m = 0.0

[[cars]]
id = 0
lane = "a"
start_s_m = 1.0
start_speed_mps = 2.0
vesc_id = 0
strategy = "mpogames"

[[cars]]
id = 1
lane = "b"
start_s_m = 1.25
start_speed_mps = 2.5
vesc_id = 1
strategy = "yield"
)";

// `text` with the first `from` replaced by `to`.
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos) {
    ADD_FAILURE() << "'" << from << "' is not in the text";
    return text;
  }
  return text.replace(at, from.size(), to);
}

// kBase with the first `from` replaced by `to`.
std::string Edit(const std::string& from, const std::string& to) {
  return Replace(kBase, from, to);
}

// 1-based line of the first occurrence of `marker` in `text`.
int LineOf(const std::string& text, const std::string& marker) {
  const std::size_t at = text.find(marker);
  if (at == std::string::npos) {
    ADD_FAILURE() << "'" << marker << "' is not in the text";
    return 0;
  }
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
}

struct ErrorCase {
  std::string from, to;            // the edit of kBase (from empty: `to` is the whole text)
  std::string line_marker;         // the error's line is the first line containing this
  std::string key, value, reason;  // reason: a substring
  int max_cars = 2;
};

void ExpectError(const ErrorCase& c) {
  const std::string text = c.from.empty() ? c.to : Edit(c.from, c.to);
  const int line = LineOf(text, c.line_marker);
  ScenarioLimits limits = MergeLimits();
  limits.max_cars = c.max_cars;
  limits.strategies = {"mpogames", "yield"};
  try {
    parse_scenario(text, "scenarios/t.toml", limits);
    ADD_FAILURE() << "no error for '" << c.to << "'";
  } catch (const ScenarioError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.file(), "scenarios/t.toml") << what;
    EXPECT_EQ(e.line(), line) << what;
    EXPECT_EQ(e.key(), c.key) << what;
    EXPECT_EQ(e.value(), c.value) << what;
    EXPECT_NE(e.reason().find(c.reason), std::string::npos) << what;
    std::string head = "scenarios/t.toml:" + std::to_string(line) + ": ";
    if (!c.key.empty()) head += c.key + (c.value.empty() ? "" : " = " + c.value) + ": ";
    EXPECT_EQ(what.rfind(head, 0), 0u) << what << "\nexpected to start with " << head;
    EXPECT_NE(what.find(c.reason), std::string::npos) << what;
    std::printf("  %s\n", what.c_str());
  }
}

TEST(ScenarioParseTest, BaseScenarioLoads) {
  const Scenario s = parse_scenario(kBase, "t.toml", MergeLimits());
  EXPECT_EQ(s.name, "t");
  EXPECT_EQ(s.source, "t.toml");
  ASSERT_EQ(s.lanes.size(), 2u);
  ASSERT_EQ(s.conflicts.size(), 1u);
  ASSERT_EQ(s.conflicts[0].lanes.size(), 2u);
  ASSERT_EQ(s.conflicts[0].s_m.size(), 2u);
  EXPECT_EQ(s.conflicts[0].lanes[0], 0);
  EXPECT_EQ(s.conflicts[0].lanes[1], 1);
  EXPECT_EQ(s.conflicts[0].lane_names[1], "b");
  EXPECT_NEAR(s.conflicts[0].s_m[0], s.lanes[0].lane.project(0.0, 0.0, 0.0).s_m, 1e-12);
  EXPECT_NEAR(s.lanes[0].lane.at(s.conflicts[0].s_m[0]).x_m, 0.0, 1e-9);
  ASSERT_EQ(s.cars.size(), 2u);
  EXPECT_EQ(s.cars[1].start_s_m, 1.25);
  EXPECT_EQ(s.cars[1].start_speed_mps, 2.5);
  EXPECT_EQ(s.cars[1].target_speed_mps, 2.0);  // default
  EXPECT_EQ(s.cars[1].start_n_m, 0.0);         // default
  EXPECT_EQ(s.cars[1].strategy, "yield");
  EXPECT_EQ(s.rates.planner_hz, 50.0);
}

TEST(ScenarioParseTest, OptionalTablesOverrideTheDefaults) {
  const Scenario s = parse_scenario(Edit("beta = 1.0\n", R"(beta = 2.5
[rates]
plant_hz = 400
farm_hz = 5.5
[jitter]
start_s_m = 0.0
[vehicle]
radius_m = 0.25
speed_to_erpm_gain = -4000
)"),
                                    "t.toml", MergeLimits());
  EXPECT_EQ(s.beta, 2.5);
  EXPECT_EQ(s.rates.plant_hz, 400.0);
  EXPECT_EQ(s.rates.farm_hz, 5.5);
  EXPECT_EQ(s.rates.state_hz, 100.0);
  EXPECT_EQ(s.jitter.start_s_m, 0.0);
  EXPECT_EQ(s.jitter.start_speed_mps, 0.1);
  EXPECT_EQ(s.vehicle.radius_m, 0.25);
  EXPECT_EQ(s.vehicle.speed_to_erpm_gain, -4000.0);
  EXPECT_EQ(s.vehicle.wheelbase_m, 0.33);
}

TEST(ScenarioParseTest, CarsAreSortedById) {
  const std::string swapped = Replace(Edit("id = 0\nlane = \"a\"", "id = 9\nlane = \"a\""),
                                      "id = 1\nlane = \"b\"", "id = 0\nlane = \"b\"");
  const Scenario s = parse_scenario(Replace(swapped, "id = 9", "id = 1"), "t.toml", MergeLimits());
  ASSERT_EQ(s.cars.size(), 2u);
  EXPECT_EQ(s.cars[0].id, 0);
  EXPECT_EQ(s.cars[0].lane, 1);
  EXPECT_EQ(s.cars[1].id, 1);
  EXPECT_EQ(s.cars[1].lane, 0);
}

TEST(ScenarioErrorTest, SyntaxError) {
  ExpectError({"beta = 1.0", "beta = = 1.0", "beta", "", "", "TOML syntax error"});
  ExpectError({"x_m = 0.0", "x_m = 0.0\nx_m = 1.0", "x_m = 1.0", "", "", "TOML syntax error"});
}

TEST(ScenarioErrorTest, UnknownKeys) {
  ExpectError({"horizon = 60", "horizon = 60\ncolour = \"red\"", "colour", "colour", "\"red\"",
               "unknown key (allowed here: name, description, horizon, dt_s, beta, rates, jitter, "
               "vehicle, safety, lanes, conflicts, cars)"});
  ExpectError({"strategy = \"yield\"", "strategy = \"yield\"\nspead = 2.0", "spead",
               "cars[1].spead", "2.0", "unknown key (allowed here: id, lane, start_s_m"});
  ExpectError({"width_m = 0.8", "width_m = 0.8\nwidht_m = 0.8", "widht_m", "lanes[0].widht_m",
               "0.8", "allowed here: name, width_m, ds_m, points"});
  ExpectError({"y_m = 0.0", "y_m = 0.0\nz_m = 0.0", "z_m", "conflicts[0].z_m", "0.0",
               "allowed here: name, lanes, x_m, y_m"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[vehicle]\nwheelbase = 0.33", "wheelbase =",
               "vehicle.wheelbase", "0.33", "allowed here: wheelbase_m, max_steer_rad"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[rates]\ntracker_hz = 100", "tracker_hz",
               "rates.tracker_hz", "100", "allowed here: plant_hz, state_hz, planner_hz, farm_hz"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[jitter]\nstart_v = 1", "start_v", "jitter.start_v", "1",
               "allowed here: start_s_m, start_speed_mps"});
}

TEST(ScenarioErrorTest, WrongTypes) {
  ExpectError({"horizon = 60", "horizon = \"60\"", "horizon", "horizon", "\"60\"",
               "wrong type: expected an integer, got a string"});
  ExpectError({"horizon = 60", "horizon = 60.0", "horizon", "horizon", "60.0",
               "wrong type: expected an integer, got a float"});
  ExpectError({"start_s_m = 1.25", "start_s_m = \"1.25\"", "start_s_m = \"", "cars[1].start_s_m",
               "\"1.25\"", "wrong type: expected a number, got a string"});
  ExpectError({"strategy = \"yield\"", "strategy = 3", "strategy = 3", "cars[1].strategy", "3",
               "wrong type: expected a string, got an integer"});
  ExpectError({"name = \"t\"", "name = [\"t\"]", "name", "name", "[\"t\"]",
               "wrong type: expected a string, got an array"});
  ExpectError({"beta = 1.0", "beta = 1.0\nrates = 5", "rates", "rates", "5",
               "wrong type: expected a table ([rates]), got an integer"});
  ExpectError(
      {"",
       Replace(Edit("beta = 1.0\n", "beta = 1.0\nconflicts = \"m\"\n"),
               "[[conflicts]]\nname = \"m\"\nlanes = [\"a\", \"b\"]\nx_m = 0.0\ny_m = 0.0\n", ""),
       "conflicts", "conflicts", "\"m\"",
       "wrong type: expected an array of tables ([[conflicts]]), got a string"});
  ExpectError({"[-2.5, 0.5]", "[-2.5, \"x\"]", "\"x\"", "lanes[0].points[1][1]", "\"x\"",
               "wrong type: expected a number, got a string"});
  ExpectError({"[-2.5, 0.5]", "[-2.5, 0.5, 1.0]", "0.5, 1.0", "lanes[0].points[1]",
               "[-2.5, 0.5, 1.0]", "expected a point [x, y]"});
  ExpectError({"lanes = [\"a\", \"b\"]", "lanes = [\"a\"]", "lanes = [\"a\"]", "conflicts[0].lanes",
               "[\"a\"]", "expected 2..8 lane names"});
}

TEST(ScenarioErrorTest, NonFiniteNumbers) {
  ExpectError({"start_speed_mps = 2.5", "start_speed_mps = nan", "start_speed_mps = nan",
               "cars[1].start_speed_mps", "nan", "not a finite number"});
  ExpectError({"dt_s = 0.05", "dt_s = inf", "dt_s", "dt_s", "inf", "not a finite number"});
  ExpectError(
      {"x_m = 0.0", "x_m = -inf", "x_m", "conflicts[0].x_m", "-inf", "not a finite number"});
  ExpectError(
      {"[-2.5, 0.5]", "[-2.5, nan]", "nan", "lanes[0].points[1][1]", "nan", "not a finite number"});
}

TEST(ScenarioErrorTest, OutOfRange) {
  ExpectError({"width_m = 0.8", "width_m = -0.8", "width_m", "lanes[0].width_m", "-0.8",
               "out of range: must be in (0, 100]"});
  ExpectError({"horizon = 60", "horizon = 1", "horizon", "horizon", "1",
               "out of range: must be in [2, 10000]"});
  ExpectError({"dt_s = 0.05", "dt_s = 0", "dt_s", "dt_s", "0", "out of range: must be in (0, 1]"});
  ExpectError(
      {"beta = 1.0", "beta = -1.0", "beta", "beta", "-1.0", "out of range: must be in (0, "});
  ExpectError({"start_speed_mps = 2.5", "start_speed_mps = -1", "start_speed_mps = -1",
               "cars[1].start_speed_mps", "-1", "out of range: must be in [0, 10]"});
  ExpectError({"vesc_id = 1", "vesc_id = 300", "vesc_id = 300", "cars[1].vesc_id", "300",
               "out of range: must be in [0, 254]"});
  ExpectError({"id = 1", "id = 5", "id = 5", "cars[1].id", "5", "out of range: must be in [0, 1]"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[rates]\nplanner_hz = 0", "planner_hz",
               "rates.planner_hz", "0", "out of range: must be in (0, 20000]"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[jitter]\nstart_speed_mps = -0.1", "start_speed_mps = -",
               "jitter.start_speed_mps", "-0.1", "out of range: must be in [0, 10]"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[vehicle]\nradius_m = 0", "radius_m", "vehicle.radius_m",
               "0", "out of range: must be in (0, 100]"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[vehicle]\nmax_steer_rad = 2", "max_steer_rad",
               "vehicle.max_steer_rad", "2", "out of range: must be in (0, 1.57"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[vehicle]\nspeed_to_erpm_gain = 0", "speed_to_erpm_gain",
               "vehicle.speed_to_erpm_gain", "0", "must not be 0"});
  ExpectError({"name = \"t\"", "name = \"\"", "name", "name", "\"\"", "must not be empty"});
  // The safety layer's parameters (issue "No collision under faults").
  ExpectError({"beta = 1.0", "beta = 1.0\n[safety]\nmax_decel_mps2 = -2.5", "max_decel_mps2",
               "safety.max_decel_mps2", "-2.5", "out of range: must be in (0, 20]"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[safety]\nreaction_time_s = 5", "reaction_time_s",
               "safety.reaction_time_s", "5", "out of range: must be in [0, 2]"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[safety]\nmargin_m = 50", "margin_m", "safety.margin_m",
               "50", "larger than lane"});
  ExpectError({"beta = 1.0", "beta = 1.0\n[safety]\nenabled = 1", "enabled", "safety.enabled", "1",
               "wrong type: expected true or false"});
}

TEST(ScenarioErrorTest, MissingKeys) {
  ExpectError(
      {"vesc_id = 1\n", "", "[[cars]]\nid = 1", "cars[1].vesc_id", "", "missing (required)"});
  // A missing key of the root table: its line is 1.
  ExpectError({"name = \"t\"\n", "", "horizon", "name", "", "missing (required)"});
  ExpectError({"points = [[-5.0, 1.0], [-2.5, 0.5], [0.0, 0.0], [5.0, 0.0]]\n", "",
               "[[lanes]]\nname = \"a\"", "lanes[0].points", "", "missing (required)"});
}

TEST(ScenarioErrorTest, BadLaneGeometry) {
  ExpectError({"[-2.5, 0.5]", "[-5.0, 1.0]", "points = [[-5.0, 1.0], [-5.0", "lanes[0].points",
               "[[-5.0, 1.0], [-5.0, 1.0], [0.0, 0.0], [5.0, 0.0]]",
               "lane point[1] (-5, 1) is within 1e-06 m of point[0]: consecutive points must be "
               "distinct"});
  ExpectError({"[-2.5, 0.5], [0.0, 0.0], [5.0, 0.0]]", "[-2.5, 0.5], [-6.0, 1.0]]",
               "points = [[-5.0, 1.0], [-2.5, 0.5], [-6", "lanes[0].points",
               "[[-5.0, 1.0], [-2.5, 0.5], [-6.0, 1.0]]", "a sharp reversal"});
  ExpectError({"[[-5.0, 1.0], [-2.5, 0.5], [0.0, 0.0], [5.0, 0.0]]", "[[-5.0, 1.0], [-2.5, 0.5]]",
               "points = [[-5.0, 1.0], [-2.5, 0.5]]", "lanes[0].points",
               "[[-5.0, 1.0], [-2.5, 0.5]]", "at least 3 centreline points, got 2"});
  ExpectError({"name = \"b\"", "name = \"a\"", "name = \"a\"\nwidth_m = 0.8\npoints = [[-5.0, -1",
               "lanes[1].name", "\"a\"", "duplicate lane name"});
}

TEST(ScenarioErrorTest, ConflictOffTheLanes) {
  // Lane "a" comes down from y > 0 through the origin: it passes well beyond 0.05 m of (0, 0.2).
  ExpectError({"y_m = 0.0", "y_m = 0.2", "lanes = [", "conflicts[0].lanes[0]", "\"a\"",
               "lane \"a\" passes 0.1973 m"});
  ExpectError({"y_m = 0.0", "y_m = 0.2", "lanes = [", "conflicts[0].lanes[0]", "\"a\"",
               " m from the conflict point (0, 0.2); tolerance 0.05 m"});
  // Beyond the end of the lanes (they end at (5, 0)).
  ExpectError({"x_m = 0.0", "x_m = 6.0", "lanes = [", "conflicts[0].lanes[0]", "\"a\"",
               " m from the conflict point (6, 0)"});
  // Within the tolerance: fine (both lanes pass through the origin).
  parse_scenario(Edit("y_m = 0.0", "y_m = 0.04"), "t.toml", MergeLimits());
  ExpectError({"lanes = [\"a\", \"b\"]", "lanes = [\"a\", \"c\"]", "lanes = [",
               "conflicts[0].lanes[1]", "\"c\"", "unknown lane (lanes: a, b)"});
  ExpectError({"lanes = [\"a\", \"b\"]", "lanes = [\"a\", \"a\"]", "lanes = [",
               "conflicts[0].lanes[1]", "\"a\"",
               "lane named twice in one conflict (also conflicts[0].lanes[0])"});
}

// kBase with a third lane "c" crossing the other two at the origin (northwards) and the conflict
// of all three lanes, listed as `lanes` (e.g. "[\"a\", \"b\", \"c\"]").
std::string ThreeLanes(const std::string& lanes, const std::string& c_points =
                                                     "[[0.0, -5.0], [0.0, -2.5], [0.0, 0.0], [0.0, "
                                                     "5.0]]") {
  const std::string lane_c =
      "[[lanes]]\nname = \"c\"\nwidth_m = 0.8\npoints = " + c_points + "\n\n[[conflicts]]";
  return Replace(Edit("[[conflicts]]", lane_c), "lanes = [\"a\", \"b\"]", "lanes = " + lanes);
}

TEST(ScenarioParseTest, ThreeLaneConflict) {
  // An intersection box: three lanes through one point, in the order written.
  const Scenario s = parse_scenario(ThreeLanes("[\"a\", \"b\", \"c\"]"), "t.toml", MergeLimits());
  ASSERT_EQ(s.lanes.size(), 3u);
  ASSERT_EQ(s.conflicts.size(), 1u);
  const ScenarioConflict& c = s.conflicts[0];
  ASSERT_EQ(c.lanes.size(), 3u);
  ASSERT_EQ(c.lane_names.size(), 3u);
  ASSERT_EQ(c.s_m.size(), 3u);
  const Scenario two = parse_scenario(kBase, "t.toml", MergeLimits());
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(c.lanes[k], k);
    EXPECT_EQ(c.lane_names[k], std::string(1, static_cast<char>('a' + k)));
    if (k < 2) {
      EXPECT_EQ(c.s_m[k], two.conflicts[0].s_m[k]);  // as in the two-lane conflict
    }
  }
  EXPECT_NEAR(c.s_m[2], 5.0, 1e-9);
  // Any order; the vectors follow it.
  const Scenario r = parse_scenario(ThreeLanes("[\"c\", \"a\", \"b\"]"), "t.toml", MergeLimits());
  const ScenarioConflict& rc = r.conflicts[0];
  ASSERT_EQ(rc.lanes.size(), 3u);
  EXPECT_EQ(rc.lanes, (std::vector<int>{2, 0, 1}));
  EXPECT_EQ(rc.lane_names, (std::vector<std::string>{"c", "a", "b"}));
  EXPECT_EQ(rc.s_m, (std::vector<double>{c.s_m[2], c.s_m[0], c.s_m[1]}));
  // Two lanes crossing (not joining) are a conflict too.
  const Scenario x = parse_scenario(ThreeLanes("[\"a\", \"c\"]"), "t.toml", MergeLimits());
  ASSERT_EQ(x.conflicts[0].lanes.size(), 2u);
  EXPECT_EQ(x.conflicts[0].lanes[1], 2);
}

// A scenario of `n` straight lanes l0..l(n-1) through the origin (headings k pi / n) and one
// conflict of them all; two cars.
std::string RadialLanes(int n) {
  const double pi = 3.14159265358979323846;
  std::string out = "name = \"t\"\n";
  std::string names;
  for (int k = 0; k < n; ++k) {
    const double c = std::cos(pi * k / n), s = std::sin(pi * k / n);
    out += "\n[[lanes]]\nname = \"l" + std::to_string(k) + "\"\npoints = [[" +
           Coordinate(-5.0 * c) + ", " + Coordinate(-5.0 * s) + "], [0.0, 0.0], [" +
           Coordinate(5.0 * c) + ", " + Coordinate(5.0 * s) + "]]\n";
    names += (k == 0 ? "\"l" : ", \"l") + std::to_string(k) + "\"";
  }
  out += "\n[[conflicts]]\nname = \"box\"\nlanes = [" + names + "]\nx_m = 0.0\ny_m = 0.0\n";
  for (int k = 0; k < 2; ++k) {
    out += "\n[[cars]]\nid = " + std::to_string(k) + "\nlane = \"l" + std::to_string(k) +
           "\"\nstart_s_m = 1.0\nstart_speed_mps = 2.0\nvesc_id = " + std::to_string(k) +
           "\nstrategy = \"mpogames\"\n";
  }
  return out;
}

TEST(ScenarioErrorTest, ConflictLaneCount) {
  // 2..kMaxLanes (8) lanes.
  const Scenario eight = parse_scenario(RadialLanes(8), "t.toml", MergeLimits());
  ASSERT_EQ(eight.conflicts[0].lanes.size(), 8u);
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(eight.conflicts[0].s_m[k], 5.0, 1e-6);
  // Nine lanes are one more than a scenario may have (so a conflict never names more than 8).
  ExpectError({"", RadialLanes(9), "[[lanes]]", "lanes",
               "[{...}, {...}, {...}, {...}, {...}, {...}, {...}, {...}, {.....",
               "9 lanes, but a scenario has at most 8"});
  ExpectError({"lanes = [\"a\", \"b\"]", "lanes = []", "lanes = []", "conflicts[0].lanes", "[]",
               "expected 2..8 lane names"});
  ExpectError({"lanes = [\"a\", \"b\"]", "lanes = \"a\"", "lanes = \"a\"", "conflicts[0].lanes",
               "\"a\"", "expected 2..8 lane names"});
  // Each element a lane name.
  ExpectError({"lanes = [\"a\", \"b\"]", "lanes = [\"a\", 2]", "lanes = [", "conflicts[0].lanes[1]",
               "2", "wrong type: expected a lane name, got an integer"});
}

TEST(ScenarioErrorTest, ThreeLaneConflictErrors) {
  ExpectError({"", ThreeLanes("[\"a\", \"b\", \"a\"]"), "lanes = [", "conflicts[0].lanes[2]",
               "\"a\"", "lane named twice in one conflict (also conflicts[0].lanes[0])"});
  ExpectError({"", ThreeLanes("[\"a\", \"c\", \"c\"]"), "lanes = [", "conflicts[0].lanes[2]",
               "\"c\"", "lane named twice in one conflict (also conflicts[0].lanes[1])"});
  ExpectError({"", ThreeLanes("[\"a\", \"b\", \"d\"]"), "lanes = [", "conflicts[0].lanes[2]",
               "\"d\"", "unknown lane (lanes: a, b, c)"});
  // Lane "c" 1 m east of the point: the same per-lane check as two lanes have.
  ExpectError({"", ThreeLanes("[\"a\", \"b\", \"c\"]", "[[1.0, -5.0], [1.0, 0.0], [1.0, 5.0]]"),
               "lanes = [", "conflicts[0].lanes[2]", "\"c\"",
               "lane \"c\" passes 1 m from the conflict point (0, 0); tolerance 0.05 m"});
}

TEST(ScenarioErrorTest, CarsOffTheirLanes) {
  ExpectError({"start_s_m = 1.25", "start_s_m = 100", "start_s_m = 100", "cars[1].start_s_m", "100",
               "off its lane: must be in [0, "});
  ExpectError({"start_s_m = 1.25", "start_s_m = 100", "start_s_m = 100", "cars[1].start_s_m", "100",
               "] (the length of lane \"b\")"});
  ExpectError({"start_s_m = 1.25", "start_s_m = -0.1", "start_s_m = -0.1", "cars[1].start_s_m",
               "-0.1", "off its lane"});
  ExpectError({"start_s_m = 1.25", "start_s_m = 1.25\nstart_n_m = -0.5", "start_n_m",
               "cars[1].start_n_m", "-0.5", "off its lane: |n| must be <= width_m / 2 = 0.4"});
  ExpectError({"lane = \"b\"", "lane = \"c\"", "lane = \"c\"", "cars[1].lane", "\"c\"",
               "unknown lane (lanes: a, b)"});
}

TEST(ScenarioErrorTest, CarsOverlapping) {
  ExpectError({"lane = \"b\"", "lane = \"a\"", "start_s_m = 1.25", "cars[1].start_s_m", "1.25",
               "overlaps cars[0] at the start: centre distance 0.25 m"});
  ExpectError({"lane = \"b\"", "lane = \"a\"", "start_s_m = 1.25", "cars[1].start_s_m", "1.25",
               " m < 2 * vehicle.radius_m = 0.6 m"});
}

TEST(ScenarioErrorTest, DuplicateIds) {
  ExpectError({"id = 1", "id = 0", "id = 0\nlane = \"b\"", "cars[1].id", "0",
               "duplicate car id (cars[0])"});
  ExpectError({"vesc_id = 1", "vesc_id = 0", "vesc_id = 0\nstrategy = \"yield\"", "cars[1].vesc_id",
               "0", "duplicate VESC id (cars[0])"});
}

TEST(ScenarioErrorTest, UnknownStrategy) {
  ExpectError({"strategy = \"yield\"", "strategy = \"bogus\"", "bogus", "cars[1].strategy",
               "\"bogus\"", "unknown strategy (known: mpogames, yield)"});
}

TEST(ScenarioErrorTest, TooManyCars) {
  ErrorCase c{"beta", "beta",           "[[cars]]",
              "cars", "[{...}, {...}]", "2 cars, but this build runs at most 1"};
  c.max_cars = 1;
  ExpectError(c);
}

TEST(ScenarioErrorTest, TooManyLanes) {
  // kBase's two lanes and seven more: one more than kMaxLanes.
  std::string extra;
  for (int k = 0; k < 7; ++k) {
    extra += "[[lanes]]\nname = \"x" + std::to_string(k) +
             "\"\nwidth_m = 0.8\npoints = [[-5.0, 3.0], [0.0, 3.0], [5.0, 3.0]]\n\n";
  }
  ErrorCase c{"[[conflicts]]",
              extra + "[[conflicts]]",
              "[[lanes]]",
              "lanes",
              "[{...}, {...}, {...}, {...}, {...}, {...}, {...}, {...}, {.....",
              "9 lanes, but a scenario has at most 8"};
  ExpectError(c);
}

TEST(ScenarioErrorTest, FilesThatDoNotLoad) {
  try {
    load_scenario("merge9", kScenarioDir, MergeLimits());
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), kScenarioDir + "/merge9.toml");
    EXPECT_EQ(e.line(), 0);
    EXPECT_EQ(std::string(e.what()).rfind(kScenarioDir + "/merge9.toml: cannot read", 0), 0u)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory (scenarios in " + kScenarioDir +
                                         ": intersection3, merge2, merge3, merge4)"),
              std::string::npos)
        << e.what();
  }
  // A name with ".toml" is a path (relative to the working directory), not a name.
  try {
    load_scenario("merge2.toml", kScenarioDir, MergeLimits());
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "merge2.toml");
  }
  // A file's errors name the file.
  const std::string path = testing::TempDir() + "mpog_scenario_bad.toml";
  std::ofstream(path) << Edit("start_speed_mps = 2.5", "start_speed_mps = nan");
  try {
    load_scenario(path, "", MergeLimits());
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":" +
                                         std::to_string(LineOf(kBase, "start_speed_mps = 2.5")) +
                                         ": cars[1].start_speed_mps = nan: not a finite number");
  }
  std::remove(path.c_str());
}

// ---------------------------------------------------------------------------------------------
// jittered_starts

TEST(ScenarioJitterTest, SeedZeroIsTheNominalStart) {
  const Scenario s = parse_scenario(kBase, "t.toml", MergeLimits());
  const std::vector<CarStart> starts = jittered_starts(s, 0);
  ASSERT_EQ(starts.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(starts[k].car, s.cars[k].id);
    EXPECT_EQ(starts[k].lane, s.cars[k].lane);
    EXPECT_EQ(starts[k].s_m, s.cars[k].start_s_m);
    EXPECT_EQ(starts[k].n_m, s.cars[k].start_n_m);
    EXPECT_EQ(starts[k].speed_mps, s.cars[k].start_speed_mps);
  }
}

TEST(ScenarioJitterTest, DeterministicAndBounded) {
  const Scenario s = parse_scenario(kBase, "t.toml", MergeLimits());
  double max_ds = 0.0, max_dv = 0.0;
  for (uint64_t seed = 1; seed <= 2000; ++seed) {
    const std::vector<CarStart> a = jittered_starts(s, seed);
    const std::vector<CarStart> b = jittered_starts(s, seed);
    ASSERT_EQ(a.size(), 2u);
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(a[k].s_m, b[k].s_m);
      EXPECT_EQ(a[k].speed_mps, b[k].speed_mps);
      EXPECT_EQ(a[k].n_m, s.cars[k].start_n_m);
      const double ds = a[k].s_m - s.cars[k].start_s_m;
      const double dv = a[k].speed_mps - s.cars[k].start_speed_mps;
      EXPECT_LE(std::abs(ds), s.jitter.start_s_m);
      EXPECT_LE(std::abs(dv), s.jitter.start_speed_mps);
      max_ds = std::max(max_ds, std::abs(ds));
      max_dv = std::max(max_dv, std::abs(dv));
    }
  }
  // The offsets fill their ranges.
  EXPECT_GT(max_ds, 0.99 * s.jitter.start_s_m);
  EXPECT_GT(max_dv, 0.99 * s.jitter.start_speed_mps);
  // Different seeds, different starts; the cars' offsets are independent.
  EXPECT_NE(jittered_starts(s, 1)[0].s_m, jittered_starts(s, 2)[0].s_m);
  EXPECT_NE(jittered_starts(s, 1)[0].s_m - s.cars[0].start_s_m,
            jittered_starts(s, 1)[1].s_m - s.cars[1].start_s_m);
  // Pinned values: the same on every platform (mt19937_64 and the documented mapping).
  std::mt19937_64 rng(7);
  const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  EXPECT_EQ(jittered_starts(s, 7)[0].s_m, s.cars[0].start_s_m + (2.0 * u - 1.0) * 0.15);
}

TEST(ScenarioJitterTest, ClampsToTheLaneAndNonNegativeSpeeds) {
  Scenario s = parse_scenario(kBase, "t.toml", MergeLimits());
  s.cars[0].start_s_m = 0.0;
  s.cars[0].start_speed_mps = 0.0;
  for (uint64_t seed = 1; seed <= 200; ++seed) {
    const CarStart start = jittered_starts(s, seed)[0];
    EXPECT_GE(start.s_m, 0.0);
    EXPECT_GE(start.speed_mps, 0.0);
  }
}

}  // namespace
}  // namespace mpog
