// mpog-can end to end on the udp bus, as separate processes: `dump --decode-vesc` prints a
// candump-style line for a frame this test sends; `send` with cansend syntax reaches this test.
// Bounded: the dump has --timeout-ms, every receive a timeout.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <regex>
#include <string>
#include <thread>

#include "hw/can_bus.h"
#include "hw/vesc.h"

#ifndef MPOG_CAN_TOOL
#error "MPOG_CAN_TOOL must be the path of the mpog-can binary"
#endif

namespace mpog::hw {
namespace {

using std::chrono::milliseconds;

std::string unique_uri(int test_index) {
  const auto pid = static_cast<unsigned>(::getpid());
  return "udp://239." + std::to_string(100 + (pid >> 16) % 100) + "." +
         std::to_string((pid >> 8) & 0xFF) + "." + std::to_string(pid & 0xFF) + ":" +
         std::to_string(22000 + test_index);
}

// Runs a shell command; returns its exit code and stdout (+ stderr when asked).
int run(const std::string& command, std::string* output) {
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  char buf[512];
  while (std::fgets(buf, sizeof(buf), pipe) != nullptr) *output += buf;
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(CanToolTest, DumpPrintsCandumpLineWithVescDecoding) {
  const std::string uri = unique_uri(1);
  auto bus = open_can_bus(uri);
  CanFrame f;
  ASSERT_TRUE(vesc::encode_set_current(23, 51.0, &f));
  // The dump joins the group at some point after it starts: resend until it has printed a line.
  std::atomic<bool> stop{false};
  std::thread sender([&] {
    while (!stop) {
      bus->send(f, milliseconds(10));
      std::this_thread::sleep_for(milliseconds(20));
    }
  });
  std::string out;
  const int code = run(
      std::string(MPOG_CAN_TOOL) + " dump " + uri + " --decode-vesc --count 1 --timeout-ms 5000",
      &out);
  stop = true;
  sender.join();
  EXPECT_EQ(code, 0) << out;
  // " (1700000000.123456)  udp://...  00000117   [4]  00 00 C7 38  SET_CURRENT id=23 ..."
  const std::regex line(R"( \(\d{10}\.\d{6}\)  udp://\S+  00000117   \[4\]  00 00 C7 38  )"
                        R"(SET_CURRENT id=23 current=51\.000 A\n)");
  EXPECT_TRUE(std::regex_match(out, line)) << "'" << out << "'";
}

TEST(CanToolTest, SendWithCansendSyntaxReachesTheBus) {
  const std::string uri = unique_uri(2);
  auto bus = open_can_bus(uri);
  std::string out;
  ASSERT_EQ(run(std::string(MPOG_CAN_TOOL) + " send " + uri + " 00000317#0000.1206 2>&1", &out), 0)
      << out;
  ASSERT_EQ(run(std::string(MPOG_CAN_TOOL) + " send " + uri + " 7FF#R 2>&1", &out), 0) << out;
  CanFrame f;
  ASSERT_EQ(bus->receive(&f, milliseconds(2000)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x317U | kCanEffFlag);
  ASSERT_EQ(f.dlc, 4);
  EXPECT_EQ(f.data[2], 0x12);
  EXPECT_EQ(f.data[3], 0x06);
  const auto cmd = vesc::decode_command(f, 23);
  ASSERT_TRUE(cmd.ok());
  EXPECT_DOUBLE_EQ(cmd.value.value, 4614.0);  // SET_RPM
  ASSERT_EQ(bus->receive(&f, milliseconds(2000)), CanStatus::kOk);
  EXPECT_EQ(f.id, 0x7FFU | kCanRtrFlag);
  EXPECT_EQ(f.dlc, 0);
}

TEST(CanToolTest, DumpTimesOutWhenTheCountIsNotReached) {
  std::string out;
  const int code = run(
      std::string(MPOG_CAN_TOOL) + " dump " + unique_uri(3) + " --count 1 --timeout-ms 100 2>&1",
      &out);
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("timed out after 100 ms with 0 of 1 frames"), std::string::npos) << out;
}

TEST(CanToolTest, UsageErrorsExitWithTwo) {
  const std::string tool = MPOG_CAN_TOOL;
  std::string out;
  EXPECT_EQ(run(tool + " send mem:x 12#11 2>&1", &out), 2);
  EXPECT_NE(out.find("malformed frame '12#11'"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run(tool + " send mem:x 123#112 2>&1", &out), 2);
  EXPECT_NE(out.find("malformed frame '123#112'"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run(tool + " send mem:x 123#001122334455667788 2>&1", &out), 2);
  EXPECT_NE(out.find("more than 8 data bytes"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run(tool + " send mem:x 800#11 2>&1", &out), 2);
  out.clear();
  EXPECT_EQ(run(tool + " send mem:x 123##011 2>&1", &out), 2);
  EXPECT_NE(out.find("CAN FD"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run(tool + " dump tcp://1.2.3.4:5 2>&1", &out), 2);
  EXPECT_NE(out.find("unknown CAN bus URI scheme in 'tcp://1.2.3.4:5'"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run(tool + " dump mem:x --count abc 2>&1", &out), 2);
  out.clear();
  EXPECT_EQ(run(tool + " frobnicate 2>&1", &out), 2);
}

TEST(CanToolTest, MissingInterfaceIsAFailureNamingIt) {
  std::string out;
  EXPECT_EQ(run(std::string(MPOG_CAN_TOOL) + " dump socketcan:mpognosuch0 --count 1 2>&1", &out),
            1);
  EXPECT_NE(out.find("mpognosuch0"), std::string::npos) << out;
}

}  // namespace
}  // namespace mpog::hw
