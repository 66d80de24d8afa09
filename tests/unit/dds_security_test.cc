// DDS Security (common/dds/security.h, deploy/security/make-pki.sh): each test makes a PKI of two
// cars with the deployment's script in a directory of its own. Properties: the credentials'
// checks name the file and fault (missing, tampered, expired, another's key or altered
// permissions); the permissions give car K's plans to car K's planner and tracker alone, the
// state to the plant alone and the monitor nothing to publish; a participant without credentials
// discovers no mpog topic of the others and delivers nothing to a secure reader, while the same
// participants without security do deliver (the check can fail).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <thread>

#include "EgoPlanTopic.h"
#include "VehicleStateTopic.h"
#include "common/dds/handshakes.h"
#include "common/dds/participant.h"
#include "common/dds/publisher.h"
#include "common/dds/security.h"
#include "common/dds/subscriber.h"
#include "common/dds/topics.h"
#include "dds_test_util.h"

#ifndef MPOG_MAKE_PKI
#error "MPOG_MAKE_PKI: deploy/security/make-pki.sh (set in tests/CMakeLists.txt)"
#endif

namespace mpog::dds {
namespace {

namespace fs = std::filesystem;
using test::TestConfig;

int run(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/mpog-dds-security-test.XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    ASSERT_EQ(run(std::string(MPOG_MAKE_PKI) + " " + dir_.string() + " --cars 2 2>/dev/null"), 0);
  }
  void TearDown() override { fs::remove_all(dir_); }

  ParticipantConfig secure(const std::string& identity) const {
    ParticipantConfig c = TestConfig(identity);
    c.security_dir = dir_.string();
    c.security_identity = identity;
    return c;
  }
  // The message check_security_files() throws for `identity`'s files ("" when none).
  std::string check_error(const std::string& identity) const {
    try {
      check_security_files(security_files(dir_.string(), identity));
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(Security, TheScriptsCredentialsVerify) {
  for (const char* name : {"plant", "monitor", "car0-ne-farm", "car0-planner", "car0-tracker",
                           "car1-ne-farm", "car1-planner", "car1-tracker"}) {
    EXPECT_EQ(check_error(name), "") << name;
  }
  EXPECT_EQ(car_identity(1, kPlannerRole), "car1-planner");
}

TEST_F(Security, AMissingCertificateIsNamed) {
  const fs::path cert = dir_ / "car0-tracker" / "cert.pem";
  fs::remove(cert);
  const std::string e = check_error("car0-tracker");
  EXPECT_NE(e.find("'" + cert.string() + "'"), std::string::npos) << e;
  EXPECT_NE(e.find("cannot be read"), std::string::npos) << e;
  EXPECT_NE(check_error("nobody").find("nobody/cert.pem"), std::string::npos);
}

TEST_F(Security, ATamperedCertificateDoesNotVerify) {
  // car0-planner's certificate edited to claim car0-tracker's name: its signature no longer holds.
  const fs::path cert = dir_ / "car0-planner" / "cert.pem";
  ASSERT_EQ(run("openssl x509 -in " + cert.string() +
                " -outform DER | python3 -c \"import sys; "
                "sys.stdout.buffer.write(sys.stdin.buffer.read().replace(b'car0-planner', "
                "b'car0-tracker'))\" | openssl x509 -inform DER -out " +
                cert.string() + ".t"),
            0);
  fs::rename(cert.string() + ".t", cert);
  const std::string e = check_error("car0-planner");
  EXPECT_NE(e.find("'" + cert.string() + "' does not verify against the CA"), std::string::npos)
      << e;
  EXPECT_NE(e.find("signature"), std::string::npos) << e;
}

TEST_F(Security, AnExpiredCertificateSaysSo) {
  ASSERT_EQ(run(std::string(MPOG_MAKE_PKI) + " " + dir_.string() +
                " --reissue car1-tracker --not-before 20200101000000Z --not-after "
                "20200102000000Z 2>/dev/null"),
            0);
  const std::string e = check_error("car1-tracker");
  EXPECT_NE(e.find("car1-tracker/cert.pem' does not verify against the CA"), std::string::npos)
      << e;
  EXPECT_NE(e.find("certificate has expired"), std::string::npos) << e;
  EXPECT_NE(e.find("2020"), std::string::npos) << e;
  // and Participant refuses to start with it, with that message
  try {
    Participant p(secure("car1-tracker"));
    FAIL() << "a participant started with an expired certificate";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("certificate has expired"), std::string::npos);
  }
}

TEST_F(Security, AnotherIdentitysKeyOrAlteredPermissionsAreRefused) {
  fs::copy_file(dir_ / "car1-planner" / "key.pem", dir_ / "car0-planner" / "key.pem",
                fs::copy_options::overwrite_existing);
  EXPECT_NE(check_error("car0-planner").find("is not the key of the certificate"),
            std::string::npos);
  // car 1's tracker's permissions in car 0's tracker's place: signed, but not for its subject.
  fs::copy_file(dir_ / "car1-tracker" / "permissions.p7s",
                dir_ / "car0-tracker" / "permissions.p7s", fs::copy_options::overwrite_existing);
  const std::string other = check_error("car0-tracker");
  EXPECT_NE(other.find("car0-tracker/permissions.p7s' grant nothing to 'O=mpog,CN=car0-tracker'"),
            std::string::npos)
      << other;
  // car 1's planner granting itself car 0's plans: the CA's signature no longer holds.
  const fs::path perms = dir_ / "car1-planner" / "permissions.p7s";
  std::string text = read_text(perms);
  const std::string own = "<topic>mpog/ego_plan/car1</topic>";
  ASSERT_NE(text.find(own), std::string::npos);
  text.replace(text.find(own), own.size(), "<topic>mpog/ego_plan/car0</topic>");
  write_text(perms, text);
  const std::string e = check_error("car1-planner");
  EXPECT_NE(e.find("permissions '" + perms.string() + "' is not signed by the CA, or was altered"),
            std::string::npos)
      << e;
}

TEST_F(Security, PermissionsGiveEachCarsPlanToItsPlannerAndTrackerAlone) {
  Participant car0_planner(secure("car0-planner"));
  Participant car1_planner(secure("car1-planner"));
  Participant car1_tracker(secure("car1-tracker"));
  Participant monitor(secure("monitor"));
  EXPECT_TRUE(car0_planner.secure());
  EXPECT_EQ(car1_planner.security_identity(), "car1-planner");
  { Publisher<msg::EgoPlan> own(car0_planner, ego_plan_topic(0), kPlanProfile); }
  try {
    Publisher<msg::EgoPlan> stolen(car1_planner, ego_plan_topic(0), kPlanProfile);
    FAIL() << "car 1's planner may publish car 0's plans";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("car1-planner/permissions.p7s"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("mpog/ego_plan/car0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Subscriber<msg::EgoPlan>(car1_tracker, ego_plan_topic(0), kPlanProfile),
               std::invalid_argument);
  { Subscriber<msg::EgoPlan> own(car1_tracker, ego_plan_topic(1), kPlanProfile); }
  // The plant alone publishes the state; the monitor reads everything and publishes nothing.
  EXPECT_THROW(Publisher<msg::VehicleState>(car0_planner, kVehicleStateTopic, kStateProfile),
               std::invalid_argument);
  EXPECT_THROW(Publisher<msg::VehicleState>(monitor, kVehicleStateTopic, kStateProfile),
               std::invalid_argument);
  EXPECT_THROW(Publisher<msg::EgoPlan>(monitor, ego_plan_topic(0), kPlanProfile),
               std::invalid_argument);
  { Subscriber<msg::EgoPlan> reads(monitor, ego_plan_topic(0), kPlanProfile); }
  Participant plant(secure("plant"));
  { Publisher<msg::VehicleState> state(plant, kVehicleStateTopic, kStateProfile); }
}

msg::EgoPlan plan_of(uint8_t car, uint32_t seq) {
  msg::EgoPlan p;
  p.car_id(car);
  p.seq(seq);
  p.dt_s(0.05);
  return p;
}

// Publishes car 0's plans from `writer` for up to `window` and returns how many `reader` took.
int delivered(Publisher<msg::EgoPlan>& writer, Subscriber<msg::EgoPlan>& reader,
              std::chrono::milliseconds window) {
  int got = 0;
  const auto end = std::chrono::steady_clock::now() + window;
  for (uint32_t seq = 1; std::chrono::steady_clock::now() < end; ++seq) {
    writer.publish(plan_of(0, seq));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    got += reader.take([](const msg::EgoPlan&) {});
  }
  return got;
}

// An mpog topic's endpoint of another participant in what discovery announced (a participant's
// own endpoints come without a participant name: it does not discover itself).
bool any_mpog_topic(const DiscoverySnapshot& s) {
  for (const DiscoveredEndpoint& e : s.endpoints) {
    if (e.topic.rfind("mpog/", 0) == 0 && !e.participant.empty()) return true;
  }
  return false;
}

TEST_F(Security, AParticipantWithoutCredentialsSeesNoTopicAndDeliversNothing) {
  Participant planner(secure("car0-planner"));
  Participant tracker(secure("car0-tracker"));
  ParticipantConfig rogue_config = TestConfig("rogue");
  rogue_config.discovery = true;  // what the rogue learns
  Participant rogue(rogue_config);
  EXPECT_FALSE(rogue.secure());
  Publisher<msg::EgoPlan> plans(planner, ego_plan_topic(0), kPlanProfile);
  Subscriber<msg::EgoPlan> tracker_plans(tracker, ego_plan_topic(0), kPlanProfile);
  Publisher<msg::EgoPlan> rogue_plans(rogue, ego_plan_topic(0), kPlanProfile);
  Subscriber<msg::EgoPlan> rogue_reads(rogue, ego_plan_topic(0), kPlanProfile);
  // The authenticated pair matches and delivers (the handshake takes a moment).
  ASSERT_TRUE(tracker_plans.wait_for_matched(1, test::kMatchTimeout));
  EXPECT_GT(delivered(plans, tracker_plans, std::chrono::milliseconds(500)), 0);
  EXPECT_EQ(rogue_reads.take([](const msg::EgoPlan&) {}), 0);
  // The rogue writes for 1.5 s: nothing reaches the tracker, nothing of the stack is discovered.
  EXPECT_EQ(delivered(rogue_plans, tracker_plans, std::chrono::milliseconds(1500)), 0);
  EXPECT_EQ(tracker_plans.matched_count(), 1);  // car 0's planner only
  EXPECT_EQ(rogue_plans.matched_count(), 1);    // the rogue's own reader only
  // The participants' announcements are in clear (DDS Security authenticates from them), their
  // endpoints are not: the rogue learns no topic of the stack.
  const DiscoverySnapshot seen = rogue.discovered();
  EXPECT_FALSE(any_mpog_topic(seen))
      << seen.endpoints.size() << " endpoints, first on " << seen.endpoints.front().topic << " of "
      << seen.endpoints.front().participant;
}

// The bookkeeping behind Participant::handshakes(): a peer discovered and then neither authorized
// nor refused is stalled once it has waited the threshold; an outcome that comes before the
// discovery counts; rediscovery keeps the first time; a removed peer is forgotten.
TEST(Handshakes, APeerWithNeitherOutcomeStallsAfterTheThreshold) {
  constexpr int64_t kS = 1'000'000'000;
  HandshakeTracker t;
  t.discovered("a", "mpog-planner-0", 0);
  t.discovered("b", "mpog-tracker-0", 1 * kS);
  t.discovered("c", "rogue", 1 * kS);
  t.authorized("d");  // before its discovery
  t.discovered("d", "mpog-plant", 2 * kS);
  EXPECT_TRUE(t.stalled(9 * kS, 10.0).empty());
  t.refused("c");
  t.discovered("a", "mpog-planner-0", 5 * kS);  // announced again: still waiting since 0
  auto s = t.stalled(11 * kS, 10.0);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].name, "mpog-planner-0");  // the oldest first
  EXPECT_DOUBLE_EQ(s[0].waiting_s, 11.0);
  EXPECT_EQ(s[1].name, "mpog-tracker-0");
  t.authorized("b");
  t.removed("a");
  EXPECT_TRUE(t.stalled(30 * kS, 10.0).empty());
  EXPECT_EQ(t.authorized_count(), 2);  // b and d
  EXPECT_EQ(t.refused_count(), 1);     // c
  t.removed("d");
  EXPECT_EQ(t.authorized_count(), 1);
}

// A secure participant counts its peers' outcomes: car 0's tracker authenticates its planner and
// refuses a participant without credentials; no handshake stalls here.
TEST_F(Security, ASecureParticipantCountsItsPeersHandshakes) {
  Participant planner(secure("car0-planner"));
  Participant tracker(secure("car0-tracker"));
  Participant rogue(TestConfig("rogue"));
  EXPECT_EQ(rogue.handshakes().authorized, 0);  // not secure: nothing tracked
  Publisher<msg::EgoPlan> plans(planner, ego_plan_topic(0), kPlanProfile);
  Subscriber<msg::EgoPlan> tracker_plans(tracker, ego_plan_topic(0), kPlanProfile);
  ASSERT_TRUE(tracker_plans.wait_for_matched(1, test::kMatchTimeout));
  const auto deadline = std::chrono::steady_clock::now() + test::kMatchTimeout;
  while (tracker.handshakes().refused < 1 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const Participant::Handshakes h = tracker.handshakes();
  EXPECT_EQ(h.authorized, 1);  // the planner
  EXPECT_EQ(h.refused, 1);     // the rogue
  EXPECT_EQ(h.stalled, 0);
}

TEST(SecurityOff, TheSameRogueDeliversWithoutSecurity) {
  // The control of the test above: without DDS Security the rogue's plans reach car 0's tracker
  // and the rogue discovers its topic.
  Participant tracker(TestConfig("car0-tracker"));
  ParticipantConfig rogue_config = TestConfig("rogue");
  rogue_config.discovery = true;
  Participant rogue(rogue_config);
  Subscriber<msg::EgoPlan> tracker_plans(tracker, ego_plan_topic(0), kPlanProfile);
  Publisher<msg::EgoPlan> rogue_plans(rogue, ego_plan_topic(0), kPlanProfile);
  ASSERT_TRUE(rogue_plans.wait_for_matched(1, test::kMatchTimeout));
  EXPECT_GT(delivered(rogue_plans, tracker_plans, std::chrono::milliseconds(500)), 0);
  EXPECT_TRUE(any_mpog_topic(rogue.discovered()));
}

}  // namespace
}  // namespace mpog::dds
