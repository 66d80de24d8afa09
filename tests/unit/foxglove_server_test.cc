// The Foxglove WebSocket server of mpog-monitor serve (services/monitor/foxglove_server.h): the
// client messages it takes and refuses, the frames it sends, and, against a real Server on
// loopback, a port in use, a client that stops reading (its queue bounded, the rest dropped and
// counted) and a client that goes away (its connection and subscriptions released).
#include "services/monitor/foxglove_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

namespace mpog::services::foxglove {
namespace {

using Subscriptions = std::vector<std::pair<uint32_t, uint32_t>>;

std::vector<Channel> two_channels() {
  return {{1, "mpog/vehicle_state", "cdr", "mpog::msg::VehicleState", "struct X {};", "omgidl"},
          {7, "mpog/scene", "json", "mpog.Scene", "{}", "jsonschema"}};
}

TEST(FoxgloveMessages, SubscribeAndUnsubscribe) {
  const auto channels = two_channels();
  Subscriptions subs;
  auto c = apply_client_message(
      R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":1},{"id":4,"channelId":7}]})",
      channels, &subs);
  EXPECT_EQ(c.refused, "");
  EXPECT_EQ(c.added, (std::vector<uint32_t>{3, 4}));
  EXPECT_EQ(subs, (Subscriptions{{3, 1}, {4, 7}}));
  c = apply_client_message(R"({"op":"unsubscribe","subscriptionIds":[3]})", channels, &subs);
  EXPECT_EQ(c.refused, "");
  EXPECT_EQ(subs, (Subscriptions{{4, 7}}));
}

TEST(FoxgloveMessages, RefusesWhatItCannotTakeNamingIt) {
  const auto channels = two_channels();
  Subscriptions subs{{4, 7}};
  auto c = apply_client_message(
      R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":99},{"id":4,"channelId":1},{"id":6,"channelId":1}]})",
      channels, &subs);
  EXPECT_NE(c.refused.find("unknown channel 99"), std::string::npos) << c.refused;
  EXPECT_NE(c.refused.find("subscription id 4 is already in use"), std::string::npos) << c.refused;
  EXPECT_EQ(c.added, (std::vector<uint32_t>{6}));  // the good one still applies
  EXPECT_EQ(subs, (Subscriptions{{4, 7}, {6, 1}}));
  c = apply_client_message(R"({"op":"unsubscribe","subscriptionIds":[42]})", channels, &subs);
  EXPECT_NE(c.refused.find("no subscription 42"), std::string::npos) << c.refused;
  c = apply_client_message("{not json", channels, &subs);
  EXPECT_NE(c.refused.find("not a JSON object: '{not json'"), std::string::npos) << c.refused;
  c = apply_client_message(R"({"op":"advertise","channels":[]})", channels, &subs);
  EXPECT_NE(c.refused.find("unsupported op 'advertise'"), std::string::npos) << c.refused;
  c = apply_client_message(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
                           channels, &subs);
  EXPECT_NE(c.refused.find("unsigned integers"), std::string::npos) << c.refused;
  EXPECT_EQ(subs, (Subscriptions{{4, 7}, {6, 1}}));  // nothing refused changed them
}

TEST(FoxgloveMessages, ServerMessagesFollowTheSpec) {
  const auto info = nlohmann::json::parse(server_info_json("mpog", "s1"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "mpog");
  EXPECT_TRUE(info["capabilities"].is_array());
  const auto adv = nlohmann::json::parse(advertise_json(two_channels()));
  EXPECT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 2u);
  EXPECT_EQ(adv["channels"][0]["id"], 1);
  EXPECT_EQ(adv["channels"][0]["topic"], "mpog/vehicle_state");
  EXPECT_EQ(adv["channels"][0]["encoding"], "cdr");
  EXPECT_EQ(adv["channels"][0]["schemaName"], "mpog::msg::VehicleState");
  EXPECT_EQ(adv["channels"][0]["schema"], "struct X {};");
  EXPECT_EQ(adv["channels"][0]["schemaEncoding"], "omgidl");
  const auto st = nlohmann::json::parse(status_json(2, "bad \"thing\""));
  EXPECT_EQ(st["level"], 2);
  EXPECT_EQ(st["message"], "bad \"thing\"");
  const uint8_t payload[] = {0xaa, 0xbb};
  const auto f = message_data(0x01020304u, 0x1122334455667788ull, payload, 2);
  const std::vector<uint8_t> expected = {0x01, 0x04, 0x03, 0x02, 0x01, 0x88, 0x77, 0x66,
                                         0x55, 0x44, 0x33, 0x22, 0x11, 0xaa, 0xbb};
  EXPECT_EQ(f, expected);
}

// A WebSocket client as far as the test needs one: the opening handshake and one masked text
// frame, then nothing read (a client that stopped reading).
class StalledClient {
 public:
  explicit StalledClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const int small = 4096;  // a small receive window, so that the server's queue fills
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
    timeval tv{5, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  }
  ~StalledClient() { close(); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  // Sends the upgrade request; true when the server answers 101 with the subprotocol.
  bool handshake() {
    const std::string req =
        "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
    if (!connected_ || ::send(fd_, req.data(), req.size(), 0) != static_cast<ssize_t>(req.size()))
      return false;
    std::string head;
    char ch = 0;
    while (head.find("\r\n\r\n") == std::string::npos && ::recv(fd_, &ch, 1, 0) == 1) head += ch;
    return head.rfind("HTTP/1.1 101", 0) == 0 &&
           head.find("foxglove.websocket.v1") != std::string::npos;
  }
  bool send_text(const std::string& text) {
    std::vector<uint8_t> f = {0x81};  // FIN, text
    const uint8_t mask[4] = {0x12, 0x34, 0x56, 0x78};
    if (text.size() < 126) {
      f.push_back(static_cast<uint8_t>(0x80 | text.size()));
    } else {
      f.push_back(0x80 | 126);
      f.push_back(static_cast<uint8_t>(text.size() >> 8));
      f.push_back(static_cast<uint8_t>(text.size()));
    }
    f.insert(f.end(), mask, mask + 4);
    for (std::size_t i = 0; i < text.size(); ++i)
      f.push_back(static_cast<uint8_t>(text[i]) ^ mask[i % 4]);
    return ::send(fd_, f.data(), f.size(), 0) == static_cast<ssize_t>(f.size());
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
};

template <class Pred>
bool eventually(Pred pred) {
  for (int i = 0; i < 500; ++i) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

TEST(FoxgloveServer, PortInUseAndBadAddress) {
  ServerOptions o;
  o.port = 0;
  Server first(o, two_channels());
  ASSERT_GT(first.port(), 0);
  ServerOptions same = o;
  same.port = first.port();
  try {
    Server second(same, two_channels());
    FAIL() << "a second server on port " << same.port << " started";
  } catch (const ServerError& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(same.port) +
                                         ": Address already in use"),
              std::string::npos)
        << e.what();
  }
  ServerOptions bad = o;
  bad.bind = "not-an-address";
  EXPECT_THROW(Server(bad, two_channels()), std::invalid_argument);
  EXPECT_THROW(Server(o, {{0, "t", "cdr", "T", "", "omgidl"}}), std::invalid_argument);
}

TEST(FoxgloveServer, SlowClientIsBoundedAndAGoneClientIsReleased) {
  ServerOptions o;
  o.port = 0;
  o.max_client_queue_bytes = 1u << 20;
  Server server(o, two_channels());
  StalledClient client(server.port());
  ASSERT_TRUE(client.handshake());
  ASSERT_TRUE(eventually([&] { return server.stats().clients == 1; }));
  ASSERT_TRUE(client.send_text(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})"));
  ASSERT_TRUE(eventually([&] { return server.stats().subscriptions == 1; }));
  // 400 x 64 KiB = 25 MiB to a client that reads nothing: far more than its 1 MiB queue and the
  // sockets' buffers. publish() never waits: what does not fit is dropped and counted.
  const std::vector<uint8_t> payload(64 * 1024, 0x5a);
  for (int i = 0; i < 400; ++i) {
    server.publish(1, static_cast<uint64_t>(i), payload.data(), payload.size());
  }
  const ServerStats s = server.stats();
  EXPECT_EQ(s.messages_sent + s.messages_dropped, 400u);
  EXPECT_GT(s.messages_dropped, 0u);
  EXPECT_GT(s.messages_sent, 0u);
  // Nothing for a channel nobody subscribed to.
  server.publish(7, 0, payload.data(), 10);
  EXPECT_EQ(server.stats().messages_sent + server.stats().messages_dropped, 400u);
  // The client goes: its connection, queue and subscriptions with it; the server goes on.
  client.close();
  EXPECT_TRUE(eventually([&] { return server.stats().clients == 0; }));
  EXPECT_EQ(server.stats().subscriptions, 0);
  StalledClient next(server.port());
  EXPECT_TRUE(next.handshake());
  EXPECT_TRUE(eventually([&] { return server.stats().clients == 1; }));
  EXPECT_EQ(server.stats().connections, 2u);
}

}  // namespace
}  // namespace mpog::services::foxglove
