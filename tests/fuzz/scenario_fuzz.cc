// Scenario files (common/scenario.h, TOML: deploy/scenarios/*.toml, docs/scenarios.md) from
// hostile text, through what every entry point does with one: parse_scenario with the merge's
// and the N-car game's limits, merge_setup and cars_setup (common/merge_scenario.h,
// common/car_setup.h), then the nodes' parameters from it (nodes/setup.h) and their validate().
// The seeds are the shipped scenarios. Properties: nothing but ScenarioError escapes the loader;
// a scenario that loads has 2..kMaxPlayers cars on known lanes, a horizon within the game's
// bound and finite positive steps; the farm's, the planner's, the tracker's and the VESC
// client's parameters built from it pass their validate() (a service never starts on a loaded
// scenario with parameters its node refuses).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <vector>

#include "common/car_setup.h"
#include "common/limits.h"
#include "common/merge_scenario.h"
#include "common/scenario.h"
#include "hw/vesc_client.h"
#include "nodes/setup.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

using namespace mpog;
using mpog::fuzz::require;

void check_loaded(const Scenario& s) {
  require(s.cars.size() >= 2 && s.cars.size() <= static_cast<std::size_t>(kMaxPlayers),
          "a loaded scenario has 2..kMaxPlayers cars");
  require(!s.lanes.empty() && s.lanes.size() <= static_cast<std::size_t>(kMaxLanes),
          "a loaded scenario has 1..kMaxLanes lanes");
  require(s.horizon >= 1 && s.horizon <= kMaxHorizonSteps, "a loaded horizon within the bound");
  require(std::isfinite(s.dt_s) && s.dt_s > 0.0, "a loaded dt is finite and positive");
  require(std::isfinite(s.beta) && s.beta > 0.0, "a loaded beta is finite and positive");
}

}  // namespace

std::vector<mpog::fuzz::Input> mpog::fuzz::seeds() {
  std::vector<Input> out;
  for (const auto& e : std::filesystem::directory_iterator(MPOG_FUZZ_SCENARIO_DIR)) {
    if (e.path().extension() != ".toml") continue;
    std::ifstream in(e.path());
    out.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  require(!out.empty(), "deploy/scenarios has .toml files");
  return out;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  mpog::fuzz::quiet_logging();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const MergeSetup m = merge_setup(parse_scenario(text, "fuzz.toml", merge_scenario_limits()));
    check_loaded(m.scenario);
    for (int car = 0; car < m.num_cars(); ++car) {
      nodes::validate(nodes::tracker_params(m, car));
      hw::validate(nodes::vesc_client_config(m, car));
    }
  } catch (const ScenarioError&) {
  }
  try {
    const CarsSetup c = cars_setup(parse_scenario(text, "fuzz.toml", cars_scenario_limits()));
    check_loaded(c.scenario);
    const int n = static_cast<int>(c.scenario.cars.size());
    for (int car = 0; car < n; ++car) {
      nodes::validate(nodes::farm_params(c, car), n);
      nodes::validate(nodes::planner_params(c, car), n);
    }
  } catch (const ScenarioError&) {
  }
  return 0;
}
