// Shared by the dds_* tests: a domain id per test process, deterministic VehicleState samples, and
// bounded waits.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>

#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "tests/support/test_domain.h"

namespace mpog::dds::test {

// Discovery and matching take well under a second on loopback; this bounds every wait.
inline constexpr std::chrono::seconds kMatchTimeout{10};

// A domain per test process (ctest runs each test case in its own process, several at a time), so
// that parallel runs neither see nor disturb each other: claimed (tests/support/test_domain.h).
using mpog::test::TestDomain;

inline ParticipantConfig TestConfig(const std::string& name) {
  ParticipantConfig config;
  config.domain_id = TestDomain();
  config.name = name;
  return config;
}

// A sample whose every field is a function of (car, seq), so a receiver can check it bit for bit.
inline mpog::msg::VehicleState MakeState(uint8_t car, uint32_t seq) {
  mpog::msg::VehicleState s;
  const double k = static_cast<double>(seq);
  s.car_id(car);
  s.stamp_ns(1'000'000'000LL + 10'000'000LL * seq + car);
  s.seq(seq);
  s.px_m(0.01 * k + car);
  s.py_m(-0.02 * k);
  s.heading_rad(std::sin(0.1 * k));
  s.speed_mps(1.5 + 0.001 * k);
  s.steer_rad(0.3 * std::cos(0.2 * k));
  s.yaw_rate_radps(0.05 * car - 0.01);
  s.accel_mps2(-0.25 * car);
  s.lane_id(car);
  s.s_m(2.0 * k);
  s.n_m(0.1 * car);
  s.xi_rad(-0.001 * k);
  return s;
}

}  // namespace mpog::dds::test
