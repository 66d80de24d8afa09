#include "services/monitor/foxglove_server.h"

#include <arpa/inet.h>
#include <libwebsockets.h>
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>
#include <vector>

namespace mpog::services::foxglove {
namespace {

using nlohmann::json;

// The frame with LWS_PRE bytes of room in front, as lws_write wants it.
std::vector<uint8_t> data_frame(std::size_t pre, uint32_t subscription_id, uint64_t receive_ns,
                                const uint8_t* data, std::size_t size) {
  std::vector<uint8_t> out(pre + 1 + 4 + 8 + size);
  uint8_t* p = out.data() + pre;
  *p++ = kMessageDataOpcode;
  for (int i = 0; i < 4; ++i) *p++ = static_cast<uint8_t>(subscription_id >> (8 * i));
  for (int i = 0; i < 8; ++i) *p++ = static_cast<uint8_t>(receive_ns >> (8 * i));
  if (size > 0) std::memcpy(p, data, size);
  return out;
}

// Checks that `bind:port` can be listened on, for a message naming the reason (libwebsockets logs
// its own bind failure without errno). Throws ServerError.
void probe_listen(const sockaddr_in& addr, const std::string& where) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw ServerError(where + ": socket: " + std::strerror(errno));
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));  // as libwebsockets does
  const int rc = ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr));
  const int err = errno;
  ::close(fd);
  if (rc != 0) {
    throw ServerError(
        where + ": " + std::strerror(err) +
        (err == EADDRINUSE ? " (another server listens there: choose another --port)" : ""));
  }
}

void lws_to_spdlog(int level, const char* line) {
  std::string text(line);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  if (level & LLL_ERR) {
    spdlog::error("libwebsockets: {}", text);
  } else {
    spdlog::warn("libwebsockets: {}", text);
  }
}

}  // namespace

std::vector<uint8_t> message_data(uint32_t subscription_id, uint64_t receive_time_ns,
                                  const uint8_t* data, std::size_t size) {
  return data_frame(0, subscription_id, receive_time_ns, data, size);
}

std::string server_info_json(const std::string& name, const std::string& session_id) {
  return json{{"op", "serverInfo"},
              {"name", name},
              {"capabilities", json::array()},
              {"metadata", json::object()},
              {"sessionId", session_id}}
      .dump();
}

std::string advertise_json(const std::vector<Channel>& channels) {
  json list = json::array();
  for (const Channel& c : channels) {
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", c.encoding},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", c.schema_encoding}});
  }
  return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string status_json(int level, const std::string& message) {
  return json{{"op", "status"}, {"level", level}, {"message", message}}.dump();
}

SubscriptionChange apply_client_message(const std::string& text,
                                        const std::vector<Channel>& channels,
                                        std::vector<std::pair<uint32_t, uint32_t>>* subscriptions) {
  SubscriptionChange change;
  const json msg = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (msg.is_discarded() || !msg.is_object()) {
    change.refused = "not a JSON object: '" + text.substr(0, 80) + "'";
    return change;
  }
  const auto op = msg.find("op");
  if (op == msg.end() || !op->is_string()) {
    change.refused = "a client message without \"op\"";
    return change;
  }
  auto has_id = [&](uint32_t id) {
    return std::any_of(subscriptions->begin(), subscriptions->end(),
                       [&](const auto& s) { return s.first == id; });
  };
  std::string refused;
  auto refuse = [&](const std::string& why) { refused += (refused.empty() ? "" : "; ") + why; };
  if (*op == "subscribe") {
    const auto subs = msg.find("subscriptions");
    if (subs == msg.end() || !subs->is_array()) {
      change.refused = "subscribe without a \"subscriptions\" array";
      return change;
    }
    for (const json& s : *subs) {
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
          !s["id"].is_number_unsigned() || !s["channelId"].is_number_unsigned()) {
        refuse("subscribe: not {id, channelId} with unsigned integers: " + s.dump());
        continue;
      }
      const auto id = s["id"].get<uint64_t>();
      const auto channel = s["channelId"].get<uint64_t>();
      if (id > UINT32_MAX) {
        refuse("subscribe: subscription id " + std::to_string(id) + " is not a uint32");
        continue;
      }
      const bool known = std::any_of(channels.begin(), channels.end(),
                                     [&](const Channel& c) { return c.id == channel; });
      if (!known) {
        refuse("subscribe: unknown channel " + std::to_string(channel));
        continue;
      }
      if (has_id(static_cast<uint32_t>(id))) {
        refuse("subscribe: subscription id " + std::to_string(id) + " is already in use");
        continue;
      }
      subscriptions->emplace_back(static_cast<uint32_t>(id), static_cast<uint32_t>(channel));
      change.added.push_back(static_cast<uint32_t>(id));
    }
  } else if (*op == "unsubscribe") {
    const auto ids = msg.find("subscriptionIds");
    if (ids == msg.end() || !ids->is_array()) {
      change.refused = "unsubscribe without a \"subscriptionIds\" array";
      return change;
    }
    for (const json& v : *ids) {
      if (!v.is_number_unsigned() || v.get<uint64_t>() > UINT32_MAX ||
          !has_id(static_cast<uint32_t>(v.get<uint64_t>()))) {
        refuse("unsubscribe: no subscription " + v.dump());
        continue;
      }
      const auto id = static_cast<uint32_t>(v.get<uint64_t>());
      subscriptions->erase(std::remove_if(subscriptions->begin(), subscriptions->end(),
                                          [&](const auto& s) { return s.first == id; }),
                           subscriptions->end());
    }
  } else {
    refuse("unsupported op '" + op->get<std::string>() +
           "' (this server takes subscribe and unsubscribe)");
  }
  change.refused = refused;
  return change;
}

struct Server::Impl {
  struct Out {
    std::vector<uint8_t> frame;  // LWS_PRE bytes, then the message
    bool binary = false;
  };
  struct Client {
    std::string peer;
    std::deque<Out> queue;
    std::size_t queued_bytes = 0;
    uint64_t dropped = 0;
    std::vector<std::pair<uint32_t, uint32_t>> subscriptions;  // id -> channel
    std::string rx;                                            // a fragmented message so far
  };
  struct Latched {
    uint64_t receive_ns = 0;
    std::vector<uint8_t> payload;
  };

  ServerOptions options;
  std::vector<Channel> channels;
  std::string session_id;
  lws_context* context = nullptr;
  int port = 0;
  std::thread loop;
  std::atomic<bool> stop{false};
  mutable std::mutex mutex;  // guards clients, latched and stats
  std::map<lws*, Client> clients;
  std::map<uint32_t, Latched> latched;
  ServerStats stats;
  lws_protocols protocols[3]{};
  lws_http_mount mount{};

  // Under mutex. False (and counted) when the client's queue has no room.
  bool enqueue(Client* c, Out out) {
    const std::size_t n = out.frame.size() - LWS_PRE;
    if (c->queued_bytes + n > options.max_client_queue_bytes) {
      ++c->dropped;
      return false;
    }
    c->queued_bytes += n;
    c->queue.push_back(std::move(out));
    return true;
  }
  static Out text(const std::string& s) {
    Out o;
    o.frame.resize(LWS_PRE + s.size());
    std::memcpy(o.frame.data() + LWS_PRE, s.data(), s.size());
    return o;
  }
  // Under mutex: messageData for each subscription of `c` to `channel`.
  void queue_data(Client* c, uint32_t channel, uint64_t receive_ns, const uint8_t* data,
                  std::size_t size) {
    for (const auto& [id, ch] : c->subscriptions) {
      if (ch != channel) continue;
      Out o{data_frame(LWS_PRE, id, receive_ns, data, size), true};
      if (enqueue(c, std::move(o))) {
        ++stats.messages_sent;
      } else {
        ++stats.messages_dropped;
      }
    }
  }

  int on_event(lws* wsi, lws_callback_reasons reason, void* in, std::size_t len) {
    switch (reason) {
      case LWS_CALLBACK_ESTABLISHED: {
        char peer[128] = "?";
        lws_get_peer_simple(wsi, peer, sizeof(peer));
        std::lock_guard<std::mutex> lock(mutex);
        Client& c = clients[wsi];
        c.peer = peer;
        ++stats.connections;
        stats.clients = static_cast<int>(clients.size());
        enqueue(&c, text(server_info_json(options.name, session_id)));
        enqueue(&c, text(advertise_json(channels)));
        spdlog::info("client {} connected ({} connected)", c.peer, clients.size());
        lws_callback_on_writable(wsi);
        return 0;
      }
      case LWS_CALLBACK_CLOSED: {
        std::lock_guard<std::mutex> lock(mutex);
        auto it = clients.find(wsi);
        if (it != clients.end()) {
          spdlog::info(
              "client {} disconnected ({} connected; {} messages dropped while it was slow)",
              it->second.peer, clients.size() - 1, it->second.dropped);
          clients.erase(it);
        }
        stats.clients = static_cast<int>(clients.size());
        return 0;
      }
      case LWS_CALLBACK_RECEIVE: {
        std::lock_guard<std::mutex> lock(mutex);
        auto it = clients.find(wsi);
        if (it == clients.end()) return 0;
        Client& c = it->second;
        if (lws_frame_is_binary(wsi)) {
          ++stats.bad_client_messages;
          c.rx.clear();
          if (lws_is_final_fragment(wsi)) {
            enqueue(&c, text(status_json(2, "this server takes no binary client messages")));
            lws_callback_on_writable(wsi);
          }
          return 0;
        }
        c.rx.append(static_cast<const char*>(in), len);
        if (c.rx.size() > (1u << 20)) {  // a text message of a MiB is not a subscription
          ++stats.bad_client_messages;
          spdlog::warn("client {}: a text message over 1 MiB; closing", c.peer);
          return -1;
        }
        if (!lws_is_final_fragment(wsi)) return 0;
        const std::string message = std::move(c.rx);
        c.rx.clear();
        const SubscriptionChange change = apply_client_message(message, channels, &c.subscriptions);
        if (!change.refused.empty()) {
          ++stats.bad_client_messages;
          spdlog::warn("client {}: {}", c.peer, change.refused);
          enqueue(&c, text(status_json(2, change.refused)));
        }
        for (uint32_t id : change.added) {
          for (const auto& [sid, ch] : c.subscriptions) {
            auto l = latched.find(ch);
            if (sid != id || l == latched.end()) continue;
            Out o{data_frame(LWS_PRE, sid, l->second.receive_ns, l->second.payload.data(),
                             l->second.payload.size()),
                  true};
            if (enqueue(&c, std::move(o))) ++stats.messages_sent;
          }
        }
        if (!c.queue.empty()) lws_callback_on_writable(wsi);
        return 0;
      }
      case LWS_CALLBACK_SERVER_WRITEABLE: {
        Out out;
        bool more = false;
        {
          std::lock_guard<std::mutex> lock(mutex);
          auto it = clients.find(wsi);
          if (it == clients.end() || it->second.queue.empty()) return 0;
          out = std::move(it->second.queue.front());
          it->second.queue.pop_front();
          it->second.queued_bytes -= out.frame.size() - LWS_PRE;
          more = !it->second.queue.empty();
        }
        const std::size_t n = out.frame.size() - LWS_PRE;
        // lws_write takes the whole message: what the socket does not take now it buffers and
        // sends before the next WRITEABLE.
        const int written = lws_write(wsi, out.frame.data() + LWS_PRE, n,
                                      out.binary ? LWS_WRITE_BINARY : LWS_WRITE_TEXT);
        if (written < static_cast<int>(n)) return -1;  // the connection failed: close it
        if (more) lws_callback_on_writable(wsi);
        return 0;
      }
      case LWS_CALLBACK_EVENT_WAIT_CANCELLED: {
        // publish() woke the loop: ask to write to every client with something queued.
        std::lock_guard<std::mutex> lock(mutex);
        for (auto& [w, c] : clients) {
          if (!c.queue.empty()) lws_callback_on_writable(w);
        }
        return 0;
      }
      default:
        return 0;
    }
  }

  static int callback(lws* wsi, lws_callback_reasons reason, void* /*user*/, void* in,
                      std::size_t len) {
    auto* self = static_cast<Impl*>(lws_context_user(lws_get_context(wsi)));
    if (self == nullptr) return 0;
    return self->on_event(wsi, reason, in, len);
  }
};

Server::Server(const ServerOptions& options, std::vector<Channel> channels)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = options;
  std::set<uint32_t> ids;
  for (const Channel& c : channels) {
    if (c.id == 0 || !ids.insert(c.id).second) {
      throw std::invalid_argument("foxglove::Server: channel ids must be unique and > 0 (topic '" +
                                  c.topic + "', id " + std::to_string(c.id) + ")");
    }
  }
  m.channels = std::move(channels);
  m.session_id = std::to_string(::getpid()) + "-" +
                 std::to_string(std::chrono::steady_clock::now().time_since_epoch().count());
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(options.port));
  if (::inet_pton(AF_INET, options.bind.c_str(), &addr.sin_addr) != 1) {
    throw std::invalid_argument("--bind: expected an IPv4 address, got '" + options.bind + "'");
  }
  if (options.port < 0 || options.port > 65535) {
    throw std::invalid_argument("--port: expected 0..65535, got " + std::to_string(options.port));
  }
  const std::string where = options.bind + ":" + std::to_string(options.port);
  probe_listen(addr, "cannot listen on " + where);

  lws_set_log_level(LLL_ERR | LLL_WARN, lws_to_spdlog);
  m.protocols[0] = {"http", lws_callback_http_dummy, 0, 0, 0, nullptr, 0};
  m.protocols[1] = {kSubprotocol, &Impl::callback, 0, 64 * 1024, 0, nullptr, 0};
  m.protocols[2] = {nullptr, nullptr, 0, 0, 0, nullptr, 0};
  lws_context_creation_info info{};
  info.port = options.port;
  info.iface = options.bind.c_str();
  info.protocols = m.protocols;
  info.options = LWS_SERVER_OPTION_DISABLE_IPV6;
  info.user = &m;
  if (!options.web_dir.empty()) {
    m.mount.mountpoint = "/";
    m.mount.mountpoint_len = 1;
    m.mount.origin = m.options.web_dir.c_str();
    m.mount.def = "index.html";
    m.mount.origin_protocol = LWSMPRO_FILE;
    info.mounts = &m.mount;
  }
  m.context = lws_create_context(&info);
  if (m.context == nullptr) throw ServerError("cannot listen on " + where + " (libwebsockets)");
  lws_vhost* vhost = lws_get_vhost_by_name(m.context, "default");
  m.port = vhost != nullptr ? lws_get_vhost_listen_port(vhost) : options.port;
  m.loop = std::thread([&m] {
    while (!m.stop.load()) {
      if (lws_service(m.context, 0) < 0) break;
    }
  });
}

Server::~Server() {
  impl_->stop.store(true);
  lws_cancel_service(impl_->context);
  if (impl_->loop.joinable()) impl_->loop.join();
  lws_context_destroy(impl_->context);  // closes the connections (CLOSED for each)
}

int Server::port() const {
  return impl_->port;
}

void Server::publish(uint32_t channel, uint64_t receive_time_ns, const uint8_t* data,
                     std::size_t size) {
  bool queued = false;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (auto& [wsi, c] : impl_->clients) {
      const std::size_t before = c.queue.size();
      impl_->queue_data(&c, channel, receive_time_ns, data, size);
      queued = queued || c.queue.size() != before;
    }
  }
  if (queued) lws_cancel_service(impl_->context);
}

void Server::set_latched(uint32_t channel, uint64_t receive_time_ns, std::vector<uint8_t> payload) {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    Impl::Latched& l = impl_->latched[channel];
    l.receive_ns = receive_time_ns;
    l.payload = std::move(payload);
    for (auto& [wsi, c] : impl_->clients) {
      impl_->queue_data(&c, channel, l.receive_ns, l.payload.data(), l.payload.size());
    }
  }
  lws_cancel_service(impl_->context);
}

ServerStats Server::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  ServerStats s = impl_->stats;
  s.subscriptions = 0;
  for (const auto& [wsi, c] : impl_->clients)
    s.subscriptions += static_cast<int>(c.subscriptions.size());
  return s;
}

}  // namespace mpog::services::foxglove
