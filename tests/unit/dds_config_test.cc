// Configuration of the DDS layer: the profiles in deploy/dds/mpog_qos.xml are applied as the
// README's table says, and every configuration mistake is an exception that names the bad value.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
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
using test::TestConfig;

// Runs `make` and returns the message of the std::invalid_argument it throws ("" if none).
template <class F>
std::string InvalidArgumentMessage(F&& make) {
  try {
    make();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Sets an environment variable for the scope of one test.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) { setenv(name, value, 1); }
  ~ScopedEnv() { unsetenv(name_); }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
};

TEST(DdsConfig, ProfilesAreAppliedAsDocumented) {
  Participant p(TestConfig("dds_config"));
  struct Expected {
    const char* profile;
    bool reliable;
    bool transient_local;
    int writer_depth;
    int reader_depth;
    int64_t deadline_ns;
  };
  const Expected table[] = {
      {kStateProfile, false, false, 1, 4, 50'000'000},
      {kModesProfile, true, false, 1, 1, 500'000'000},
      {kPlanProfile, true, false, 1, 1, 100'000'000},
      {kLatchedProfile, true, true, 1, 1, -1},
  };
  for (const Expected& e : table) {
    SCOPED_TRACE(e.profile);
    const std::string topic = std::string("test/") + e.profile;
    Publisher<VehicleState> pub(p, topic, e.profile);
    Subscriber<VehicleState> sub(p, topic, e.profile);
    for (const QosSummary& q : {pub.qos(), sub.qos()}) {
      EXPECT_EQ(q.reliable, e.reliable);
      EXPECT_EQ(q.transient_local, e.transient_local);
      EXPECT_FALSE(q.keep_all);
      EXPECT_EQ(q.deadline_ns, e.deadline_ns);
    }
    EXPECT_EQ(pub.qos().history_depth, e.writer_depth);
    EXPECT_EQ(sub.qos().history_depth, e.reader_depth);
    EXPECT_EQ(pub.topic(), topic);
  }
}

TEST(DdsConfig, DomainComesFromTheConfigThenTheEnvironmentThenTheDefault) {
  {
    const std::string domain = std::to_string(test::TestDomain());
    ScopedEnv env("MPOG_DDS_DOMAIN", domain.c_str());
    Participant from_env(ParticipantConfig{});
    EXPECT_EQ(from_env.domain_id(), test::TestDomain());
    ParticipantConfig config;
    config.domain_id = 0;
    Participant explicit_id(config);
    EXPECT_EQ(explicit_id.domain_id(), 0);
  }
  // Unset: the project's default, not ROS 2's 0 (this participant has no endpoints and lives for
  // a moment).
  unsetenv("MPOG_DDS_DOMAIN");
  Participant fallback(ParticipantConfig{});
  EXPECT_EQ(fallback.domain_id(), kDefaultDomainId);
  EXPECT_NE(fallback.domain_id(), 0);
  EXPECT_EQ(kDefaultDomainId, 220);
  EXPECT_EQ(with_default_domain("a @DOMAIN@ b @DOMAIN@"), "a 220 b 220");
}

TEST(DdsConfig, BadDomainIdIsNamed) {
  ParticipantConfig config;
  config.domain_id = 233;
  EXPECT_TRUE(Contains(InvalidArgumentMessage([&] { Participant p(config); }), "got 233"));
  config.domain_id = -5;
  EXPECT_TRUE(Contains(InvalidArgumentMessage([&] { Participant p(config); }), "got -5"));
  config.domain_id = -1;
  for (const char* bad : {"abc", "12x", "-3", "999"}) {
    ScopedEnv env("MPOG_DDS_DOMAIN", bad);
    const std::string message = InvalidArgumentMessage([&] { Participant p(config); });
    EXPECT_TRUE(Contains(message, std::string("MPOG_DDS_DOMAIN")) &&
                Contains(message, std::string("'") + bad + "'"))
        << message;
  }
}

TEST(DdsConfig, MissingProfilesFileIsNamed) {
  ParticipantConfig config = TestConfig("dds_config");
  config.profiles_file = "/nonexistent/dir/mpog_qos.xml";
  const std::string message = InvalidArgumentMessage([&] { Participant p(config); });
  EXPECT_TRUE(Contains(message,
                       "cannot read the DDS QoS profiles file "
                       "'/nonexistent/dir/mpog_qos.xml'"))
      << message;

  // The same through the environment.
  ScopedEnv env("MPOG_DDS_PROFILES_FILE", "/nonexistent/other.xml");
  const std::string from_env =
      InvalidArgumentMessage([&] { Participant p(TestConfig("dds_config")); });
  EXPECT_TRUE(Contains(from_env, "'/nonexistent/other.xml'")) << from_env;
}

TEST(DdsConfig, MalformedProfilesFileIsNamed) {
  const std::string path =
      testing::TempDir() + "dds_config_malformed_" + std::to_string(getpid()) + ".xml";
  {
    std::ofstream out(path);
    out << "<dds><profiles><participant profile_name=\"broken\"><rtps>\n";  // never closed
  }
  ParticipantConfig config = TestConfig("dds_config");
  config.profiles_file = path;
  const std::string message = InvalidArgumentMessage([&] { Participant p(config); });
  std::remove(path.c_str());
  EXPECT_TRUE(Contains(message, "'" + path + "' did not load")) << message;
}

TEST(DdsConfig, UnknownParticipantProfileIsNamed) {
  ParticipantConfig config = TestConfig("dds_config");
  config.participant_profile = "no_such_participant";
  const std::string message = InvalidArgumentMessage([&] { Participant p(config); });
  EXPECT_TRUE(Contains(message, "unknown DDS participant profile 'no_such_participant'"))
      << message;
  EXPECT_TRUE(Contains(message, "mpog_qos.xml")) << message;

  ScopedEnv env("MPOG_DDS_PARTICIPANT_PROFILE", "also_missing");
  const std::string from_env =
      InvalidArgumentMessage([&] { Participant p(TestConfig("dds_config")); });
  EXPECT_TRUE(Contains(from_env, "'also_missing'")) << from_env;
}

TEST(DdsConfig, UnknownEndpointProfileIsNamedWithItsTopic) {
  Participant p(TestConfig("dds_config"));
  const std::string writer = InvalidArgumentMessage(
      [&] { Publisher<VehicleState> pub(p, kVehicleStateTopic, "no_such_profile"); });
  EXPECT_TRUE(Contains(writer, "unknown DDS data writer profile 'no_such_profile' for topic '" +
                                   std::string(kVehicleStateTopic) + "'"))
      << writer;
  const std::string reader =
      InvalidArgumentMessage([&] { Subscriber<VehicleState> sub(p, kVehicleStateTopic, "stat"); });
  EXPECT_TRUE(Contains(reader, "unknown DDS data reader profile 'stat'")) << reader;
  // The participant is still usable afterwards, and nothing was left registered.
  Publisher<VehicleState> pub(p, kVehicleStateTopic, kStateProfile);
  EXPECT_EQ(pub.matched_count(), 0);
}

TEST(DdsConfig, EmptyTopicNameIsRejected) {
  Participant p(TestConfig("dds_config"));
  const std::string message =
      InvalidArgumentMessage([&] { Publisher<VehicleState> pub(p, "", kStateProfile); });
  EXPECT_TRUE(Contains(message, "topic name must not be empty")) << message;
}

}  // namespace
}  // namespace mpog::dds
