// mpog-plant as the motion-capture stand-in: the real executable, two scripted cars (no bus), and
// a DDS subscriber in this process on the same loopback domain. Every car's VehicleState arrives,
// keyed by car id, with per-car sequence numbers, steady-clock stamps, the scripted speeds, the
// car's lane, and an arc length that grows at the car's speed; SIGTERM stops the plant with exit 0.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "tests/support/test_domain.h"

namespace {

using mpog::msg::VehicleState;
using mpog::test::TestDomain;

TEST(PlantDds, EveryCarsStateArrivesAtTheStateRate) {
  const std::string domain = std::to_string(TestDomain());
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::setenv("MPOG_DDS_DOMAIN", domain.c_str(), 1);
    ::execl(MPOG_PLANT, "mpog-plant", "--cars", "2", "--profile", "0:0,1.0,0", "--profile",
            "1:0,0.5,0", "--start-distance-m", "3", "--duration-s", "60", "--log-level", "warn",
            static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  mpog::dds::ParticipantConfig pc;
  pc.domain_id = TestDomain();
  pc.name = "plant_dds_test";
  std::vector<VehicleState> got[2];
  int exit_status = -1;
  {
    mpog::dds::Participant participant(pc);
    mpog::dds::Subscriber<VehicleState> sub(participant, mpog::dds::kVehicleStateTopic,
                                            mpog::dds::kStateProfile);
    ASSERT_TRUE(sub.wait_for_matched(1, std::chrono::seconds(20)));
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while ((got[0].size() < 100 || got[1].size() < 100) &&
           std::chrono::steady_clock::now() < deadline) {
      sub.wait(std::chrono::milliseconds(50));
      sub.take([&](const VehicleState& s) {
        ASSERT_LT(s.car_id(), 2);
        got[s.car_id()].push_back(s);
      });
    }
    ::kill(child, SIGTERM);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  EXPECT_EQ(exit_status, 0);
  const double speed[2] = {1.0, 0.5};
  for (int car = 0; car < 2; ++car) {
    const auto& v = got[car];
    ASSERT_GE(v.size(), 100u) << "car " << car;
    for (std::size_t k = 1; k < v.size(); ++k) {
      EXPECT_GT(v[k].seq(), v[k - 1].seq());
      EXPECT_GT(v[k].stamp_ns(), v[k - 1].stamp_ns());
    }
    const VehicleState& a = v.front();
    const VehicleState& b = v.back();
    EXPECT_EQ(a.lane_id(), car);
    EXPECT_DOUBLE_EQ(b.speed_mps(), speed[car]);
    // Lane keeping through the turn: the steering of the lane's curvature (at most
    // atan(0.33 m x 0.3 /m) = 0.1 rad here), and the car stays on the centreline.
    EXPECT_LT(std::fabs(b.steer_rad()), 0.15);
    EXPECT_TRUE(std::isfinite(b.px_m()) && std::isfinite(b.py_m()));
    EXPECT_NEAR(b.n_m(), 0.0, 0.05);  // on its lane
    // Arc length grows at the car's speed (s' = v cos(xi) / (1 - n kappa) ~ v on the lane).
    const double dt_s = static_cast<double>(b.stamp_ns() - a.stamp_ns()) * 1e-9;
    ASSERT_GT(dt_s, 0.5);
    EXPECT_NEAR((b.s_m() - a.s_m()) / dt_s, speed[car], 0.05 * speed[car]);
    // The state rate is a measurement, not asserted here: the sequence numbers count samples.
    EXPECT_GE(b.seq() - a.seq() + 1, v.size());
  }
}

}  // namespace
