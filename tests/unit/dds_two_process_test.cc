// Two processes over loopback UDP, as the plant and a planner run: a child publishes two cars'
// VehicleState at 100 Hz; the parent receives them and checks order per car and every field.
//
// The child is this executable again (fork, then exec of /proc/self/exe running only this test
// with MPOG_DDS_TEST_ROLE=publisher): a plain fork of a process that may already hold Fast DDS
// threads and locks would be unsafe. The parent passes its domain through MPOG_DDS_DOMAIN and a
// "go" pipe through MPOG_DDS_TEST_GO_FD. Every wait is bounded; a stuck child is killed.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "VehicleStateTopic.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "tests/unit/dds_test_util.h"

namespace mpog::dds {
namespace {

using mpog::msg::VehicleState;
using test::kMatchTimeout;
using test::MakeState;

constexpr int kCars = 2;
constexpr uint32_t kSteps = 100;  // per car, at 100 Hz: one second
constexpr std::chrono::milliseconds kPeriod{10};
// Best effort on loopback loses nothing on an idle machine. The state profile keeps the last 4
// samples per car, so a reader descheduled for more than 40 ms (seen at load average 6 on two
// cores: p99 wake-up 38 ms) loses samples by design; order and content are checked for every
// sample received, and half of them arriving still rules out a broken transport.
constexpr double kMinDeliveredFraction = 0.5;

int64_t MonotonicNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

// The child: publish kSteps samples per car at 100 Hz once the parent says go. Exit codes name
// the step that failed.
int RunPublisher() {
  const char* go_fd_text = std::getenv("MPOG_DDS_TEST_GO_FD");
  if (go_fd_text == nullptr) return 10;
  const int go_fd = std::atoi(go_fd_text);
  try {
    ParticipantConfig config;  // domain from MPOG_DDS_DOMAIN, set by the parent
    config.name = "dds_two_process_child";
    Participant participant(config);
    Publisher<VehicleState> pub(participant, kVehicleStateTopic, kStateProfile);
    if (!pub.wait_for_matched(1, kMatchTimeout)) return 11;
    pollfd pfd{go_fd, POLLIN, 0};
    if (poll(&pfd, 1, static_cast<int>(kMatchTimeout.count() * 1000)) != 1) return 12;
    auto next = std::chrono::steady_clock::now();
    for (uint32_t seq = 0; seq < kSteps; ++seq) {
      for (int car = 0; car < kCars; ++car) {
        VehicleState s = MakeState(static_cast<uint8_t>(car), seq);
        s.stamp_ns(MonotonicNs());
        if (!pub.publish(s)) return 13;
      }
      next += kPeriod;
      std::this_thread::sleep_until(next);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_two_process_test child: %s\n", e.what());
    return 14;
  }
}

// Waits up to `timeout` for the child; kills it if it is still running. Returns its exit code, or
// -1 if it was killed or died from a signal.
int ReapChild(pid_t child, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (true) {
    const pid_t r = waitpid(child, &status, WNOHANG);
    if (r == child) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (r < 0) return -1;
    if (std::chrono::steady_clock::now() >= deadline) {
      kill(child, SIGKILL);
      waitpid(child, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

TEST(DdsTwoProcess, ChildPublishesParentReceivesInOrderUncorrupted) {
  const char* role = std::getenv("MPOG_DDS_TEST_ROLE");
  if (role != nullptr && std::string(role) == "publisher") {
    std::fflush(stdout);
    _exit(RunPublisher());
  }

  const int domain = test::TestDomain();
  int go[2];
  ASSERT_EQ(pipe(go), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(go[1]);
    const std::string fd = std::to_string(go[0]);
    const std::string domain_text = std::to_string(domain);
    setenv("MPOG_DDS_TEST_ROLE", "publisher", 1);
    setenv("MPOG_DDS_TEST_GO_FD", fd.c_str(), 1);
    setenv("MPOG_DDS_DOMAIN", domain_text.c_str(), 1);
    const int devnull = open("/dev/null", O_WRONLY);
    if (devnull >= 0) dup2(devnull, STDOUT_FILENO);  // the child's gtest banner
    execl("/proc/self/exe", "dds_two_process_test",
          "--gtest_filter=DdsTwoProcess.ChildPublishesParentReceivesInOrderUncorrupted",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(go[0]);

  std::array<std::vector<VehicleState>, kCars> received;
  std::vector<int64_t> latency_ns;
  latency_ns.reserve(kCars * kSteps);
  {
    ParticipantConfig config;
    config.domain_id = domain;
    config.name = "dds_two_process_parent";
    Participant participant(config);
    Subscriber<VehicleState> sub(participant, kVehicleStateTopic, kStateProfile);
    const bool matched = sub.wait_for_matched(1, kMatchTimeout);
    if (!matched) {
      close(go[1]);
      ReapChild(child, std::chrono::milliseconds(100));
      FAIL() << "the child's publisher was not matched within " << kMatchTimeout.count() << " s";
    }
    // Both sides are matched now (the child waited for its own match): start.
    ASSERT_EQ(write(go[1], "g", 1), 1);

    const auto deadline = std::chrono::steady_clock::now() + kMatchTimeout;
    auto done = [&] {
      for (const auto& per_car : received) {
        if (per_car.empty() || per_car.back().seq() != kSteps - 1) return false;
      }
      return true;
    };
    int status = 0;
    bool child_exited = false;
    while (!done() && std::chrono::steady_clock::now() < deadline) {
      sub.wait(std::chrono::milliseconds(50));
      sub.take([&](const VehicleState& s) {
        latency_ns.push_back(MonotonicNs() - s.stamp_ns());
        if (s.car_id() < kCars) received[s.car_id()].push_back(s);
      });
      if (child_exited) break;  // one more drain after the child has gone
      child_exited = waitpid(child, &status, WNOHANG) == child;
      if (child_exited) {
        ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
            << "child failed with status " << status;
      }
    }
    if (!child_exited) {
      EXPECT_EQ(ReapChild(child, kMatchTimeout), 0) << "child failed or timed out";
    }
  }
  close(go[1]);

  for (int car = 0; car < kCars; ++car) {
    SCOPED_TRACE("car " + std::to_string(car));
    const auto& got = received[car];
    EXPECT_GE(static_cast<double>(got.size()), kMinDeliveredFraction * kSteps)
        << "received " << got.size() << " of " << kSteps;
    for (size_t i = 0; i < got.size(); ++i) {
      const VehicleState& s = got[i];
      if (i > 0) {
        EXPECT_GT(s.seq(), got[i - 1].seq()) << "out of order at " << i;
        EXPECT_GT(s.stamp_ns(), got[i - 1].stamp_ns());
      }
      VehicleState expected = MakeState(static_cast<uint8_t>(car), s.seq());
      expected.stamp_ns(s.stamp_ns());
      EXPECT_TRUE(s == expected) << "corrupted sample seq " << s.seq();
      EXPECT_LT(s.seq(), kSteps);
    }
  }
  if (!latency_ns.empty()) {
    std::sort(latency_ns.begin(), latency_ns.end());
    const double median_us = 1e-3 * latency_ns[latency_ns.size() / 2];
    const double p99_us = 1e-3 * latency_ns[latency_ns.size() * 99 / 100];
    std::printf(
        "[ latency  ] publish -> take (incl. wake-up): median %.0f us, p99 %.0f us, n %zu\n",
        median_us, p99_us, latency_ns.size());
    // Generous: a sample must not sit for tens of periods.
    EXPECT_LT(median_us, 20'000.0);
  }
}

}  // namespace
}  // namespace mpog::dds
