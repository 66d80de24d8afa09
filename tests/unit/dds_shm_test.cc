// Clean shutdown leaves nothing in /dev/shm. The default "loopback" profile never uses shared
// memory; the "shm_loopback" profile does, and Participant's destructor (delete_contained_entities,
// delete_participant) must remove its segment, port and lock files. Only this process's files are
// judged, so parallel DDS tests cannot make it fail.
#include <dirent.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <set>
#include <string>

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
using test::TestConfig;

// Which /dev/shm files are this test's, when other DDS tests may run at the same time:
//  - the ones this process maps or holds open (Fast DDS maps its segments and ports and keeps
//    their "_el" lock files open), and
//  - the port files of this process's domain: SHM ports are numbered like UDP ports,
//    7400 + 250 * domain + offset (offset < 250), and test domains are unique per process.
bool IsFastDdsName(const std::string& name) {
  return name.rfind("fastrtps_", 0) == 0 || name.rfind("sem.fastrtps_", 0) == 0 ||
         name.rfind("fast_datasharing", 0) == 0;
}

std::set<std::string> ShmFiles() {
  std::set<std::string> names;
  DIR* dir = opendir("/dev/shm");
  if (dir == nullptr) return names;
  while (const dirent* entry = readdir(dir)) {
    if (IsFastDdsName(entry->d_name)) names.insert(entry->d_name);
  }
  closedir(dir);
  return names;
}

// Fast DDS files in /dev/shm that this process maps or has open.
std::set<std::string> HeldBySelf() {
  const std::string prefix = "/dev/shm/";
  std::set<std::string> names;
  auto add = [&](const std::string& path) {
    const size_t at = path.find(prefix);
    if (at == std::string::npos) return;
    std::string name = path.substr(at + prefix.size());
    const size_t end = name.find(' ');  // "(deleted)" suffix
    if (end != std::string::npos) name.resize(end);
    if (IsFastDdsName(name)) names.insert(name);
  };
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);) add(line);
  if (DIR* fds = opendir("/proc/self/fd")) {
    while (const dirent* entry = readdir(fds)) {
      char target[512];
      const std::string link = std::string("/proc/self/fd/") + entry->d_name;
      const ssize_t n = readlink(link.c_str(), target, sizeof(target) - 1);
      if (n > 0) add(std::string(target, static_cast<size_t>(n)));
    }
    closedir(fds);
  }
  return names;
}

// Port files (fastrtps_port<N>, fastrtps_port<N>_el, sem.fastrtps_port<N>_mutex) of `domain`.
std::set<std::string> DomainPortFiles(int domain) {
  std::set<std::string> names;
  for (const std::string& name : ShmFiles()) {
    const size_t at = name.find("fastrtps_port");
    if (at == std::string::npos) continue;
    const long port = std::strtol(name.c_str() + at + 13, nullptr, 10);
    if (port >= 7400 && (port - 7400) / 250 == domain) names.insert(name);
  }
  return names;
}

std::string Join(const std::set<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += n + " ";
  return out;
}

// Two participants with `profile` exchange one sample; returns this process's Fast DDS files in
// /dev/shm while they are alive.
std::set<std::string> ExchangeOneSample(const std::string& profile) {
  ParticipantConfig config_a = TestConfig("dds_shm_a");
  ParticipantConfig config_b = TestConfig("dds_shm_b");
  config_a.participant_profile = profile;
  config_b.participant_profile = profile;
  Participant a(config_a);
  Participant b(config_b);
  Publisher<VehicleState> pub(a, kVehicleStateTopic, kStateProfile);
  Subscriber<VehicleState> sub(b, kVehicleStateTopic, kStateProfile);
  EXPECT_TRUE(pub.wait_for_matched(1, kMatchTimeout));
  EXPECT_TRUE(sub.wait_for_matched(1, kMatchTimeout));
  EXPECT_TRUE(pub.publish(MakeState(1, 2)));
  EXPECT_TRUE(sub.wait(kMatchTimeout));
  VehicleState got;
  EXPECT_TRUE(sub.take_latest(&got));
  EXPECT_TRUE(got == MakeState(1, 2));
  std::set<std::string> ours = HeldBySelf();
  for (const std::string& name : DomainPortFiles(test::TestDomain())) ours.insert(name);
  return ours;
}

// Of `names`, those still in /dev/shm.
std::set<std::string> StillThere(const std::set<std::string>& names) {
  std::set<std::string> left;
  const std::set<std::string> now = ShmFiles();
  for (const std::string& name : names) {
    if (now.count(name) != 0) left.insert(name);
  }
  return left;
}

TEST(DdsShm, LoopbackProfileNeverTouchesSharedMemory) {
  const std::set<std::string> during = ExchangeOneSample("loopback");
  EXPECT_TRUE(during.empty()) << "the loopback profile used " << Join(during);
  EXPECT_TRUE(HeldBySelf().empty());
  EXPECT_TRUE(DomainPortFiles(test::TestDomain()).empty());
}

TEST(DdsShm, ShmProfileRemovesItsFilesOnShutdown) {
  const std::set<std::string> during = ExchangeOneSample("shm_loopback");
  // Segments, ports and their lock files.
  EXPECT_GE(during.size(), 4u) << "the shm_loopback profile did not use shared memory: "
                               << Join(during);
  // The participants are gone: nothing of theirs is left.
  const std::set<std::string> left = StillThere(during);
  EXPECT_TRUE(left.empty()) << "left in /dev/shm after shutdown: " << Join(left);
  // (This process may still map unlinked segments: Fast DDS caches them until exit; they take no
  // space in /dev/shm.)
  const std::set<std::string> ports = DomainPortFiles(test::TestDomain());
  EXPECT_TRUE(ports.empty()) << "port files left: " << Join(ports);
}

}  // namespace
}  // namespace mpog::dds
