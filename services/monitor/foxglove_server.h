// A Foxglove WebSocket server (protocol "foxglove.websocket.v1", the spec of the npm package
// @foxglove/ws-protocol) that also serves a directory over HTTP, on libwebsockets. What it speaks:
//   server -> client, text:   serverInfo on connect, then advertise (every channel); status
//                             (level 0 info, 1 warning, 2 error) for a client message it refuses;
//   client -> server, text:   subscribe {subscriptions: [{id, channelId}]}, unsubscribe
//                             {subscriptionIds: [id]};
//   server -> client, binary: messageData: opcode 0x01, uint32 subscription id, uint64 receive
//                             time (ns), the payload (all little-endian).
// A latched channel's last payload is sent to each new subscription at once (the scene).
//
// Threads: libwebsockets' event loop runs on a thread of the server's own; publish() may be called
// from any thread and never waits on a client: each client has a bounded queue (in bytes) and a
// message that does not fit is dropped and counted for that client. A client that disconnects
// takes its queue and subscriptions with it.
//
//   foxglove::Server server(options, channels);   // throws ServerError (port in use, ...)
//   server.publish(channel_id, receive_ns, data, size);
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace mpog::services::foxglove {

// The subprotocol a client must ask for.
inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";
// The binary server message opcode of messageData.
inline constexpr uint8_t kMessageDataOpcode = 0x01;

struct Channel {
  uint32_t id = 0;  // unique, > 0
  std::string topic;
  std::string encoding;         // "cdr", "json"
  std::string schema_name;      // e.g. "mpog::msg::VehicleState"
  std::string schema;           // the schema text
  std::string schema_encoding;  // "omgidl", "jsonschema"
};

struct ServerOptions {
  std::string bind = "127.0.0.1";  // an IPv4 address
  int port = 8765;                 // 0: any free port (port() says which)
  std::string web_dir;             // served at "/" (index.html); empty: no HTTP files
  std::string name = "mpog";       // serverInfo's name
  std::size_t max_client_queue_bytes = 8u << 20;
};

struct ServerStats {
  int clients = 0;                   // connected now
  int subscriptions = 0;             // of the clients connected now
  uint64_t connections = 0;          // since start
  uint64_t messages_sent = 0;        // messageData queued for a client
  uint64_t messages_dropped = 0;     // messageData dropped: the client's queue was full
  uint64_t bad_client_messages = 0;  // client messages refused (status sent back)
};

struct ServerError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Server {
 public:
  // Listens on bind:port and starts the event loop. Throws ServerError naming the address and port
  // and the reason (e.g. "127.0.0.1:8765: Address already in use"), std::invalid_argument for a
  // bind address that is not an IPv4 address or channels without unique ids > 0.
  Server(const ServerOptions& options, std::vector<Channel> channels);
  ~Server();  // stops the loop, closes every connection
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // The port it listens on (the one chosen when options.port was 0).
  int port() const;
  // Queues messageData for every subscription to `channel` (no-op for an unknown channel).
  void publish(uint32_t channel, uint64_t receive_time_ns, const uint8_t* data, std::size_t size);
  // Makes `channel` latched with this payload: sent now to its subscriptions and to each later one.
  void set_latched(uint32_t channel, uint64_t receive_time_ns, std::vector<uint8_t> payload);
  ServerStats stats() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// What the server does with a client's text message, apart from libwebsockets (unit-tested):
// applies subscribe / unsubscribe to `subscriptions` (subscription id -> channel id), checking the
// channel ids against `channels`. Returns the status text for the client when some of it is
// refused (unknown op, bad JSON, unknown channel, duplicate id), empty when all of it applied;
// `added` receives the subscription ids it added.
struct SubscriptionChange {
  std::vector<uint32_t> added;
  std::string refused;  // empty: all applied
};
SubscriptionChange apply_client_message(const std::string& text,
                                        const std::vector<Channel>& channels,
                                        std::vector<std::pair<uint32_t, uint32_t>>* subscriptions);

// The JSON texts the server sends (unit-tested).
std::string server_info_json(const std::string& name, const std::string& session_id);
std::string advertise_json(const std::vector<Channel>& channels);
std::string status_json(int level, const std::string& message);
// The binary messageData frame.
std::vector<uint8_t> message_data(uint32_t subscription_id, uint64_t receive_time_ns,
                                  const uint8_t* data, std::size_t size);

}  // namespace mpog::services::foxglove
