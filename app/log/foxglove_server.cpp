// See foxglove_server.h. The protocol: https://github.com/foxglove/ws-protocol (docs/spec.md, v1).
#include "app/log/foxglove_server.h"
#include "app/log/json_text.h"

#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>
#include <vector>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

namespace aumer::app {

using Server = websocketpp::server<websocketpp::config::asio>;
using Handle = websocketpp::connection_hdl;

struct FoxgloveServer::Impl {
  Server server;
  std::thread thread;
  std::mutex mutex;  // channels, clients, subscriptions
  nlohmann::json channels = nlohmann::json::array();
  struct Client {
    std::map<std::uint16_t, std::uint32_t> subscriptions;  // channel id → the client's subscription id
    std::shared_ptr<std::atomic<std::size_t>> pending = std::make_shared<std::atomic<std::size_t>>(0);
  };
  std::map<Handle, Client, std::owner_less<Handle>> clients;
  std::atomic<std::uint64_t> dropped{0};
  bool running = false;

  void on_open(Handle handle) {
    std::lock_guard<std::mutex> lock(mutex);
    clients[handle];
    std::error_code ec;
    server.send(handle,
                json_text(nlohmann::json{
                    {"op", "serverInfo"},
                    {"name", "aumer"},
                    {"capabilities", nlohmann::json::array()},  // no clientPublish: clients watch
                    {"supportedEncodings", nlohmann::json::array()},
                    {"metadata", nlohmann::json::object()}}),
                websocketpp::frame::opcode::text, ec);
    server.send(handle, json_text(nlohmann::json{{"op", "advertise"}, {"channels", channels}}),
                websocketpp::frame::opcode::text, ec);
  }
  void on_message(Handle handle, Server::message_ptr message) {
    if (message->get_opcode() != websocketpp::frame::opcode::text) return;
    const auto request = nlohmann::json::parse(message->get_payload(), nullptr, false);
    if (!request.is_object() || !request.contains("op")) return;
    std::lock_guard<std::mutex> lock(mutex);
    auto client = clients.find(handle);
    if (client == clients.end()) return;
    const std::string op = request.value("op", "");
    if (op == "subscribe" && request.contains("subscriptions") && request["subscriptions"].is_array()) {
      for (const auto& s : request["subscriptions"])
        if (s.is_object() && s.contains("id") && s.contains("channelId") &&
            s["channelId"].is_number_unsigned() && s["id"].is_number_unsigned() &&
            s["channelId"].get<std::uint64_t>() < channels.size())
          client->second.subscriptions[s["channelId"].get<std::uint16_t>()] = s["id"].get<std::uint32_t>();
    } else if (op == "unsubscribe" && request.contains("subscriptionIds") &&
               request["subscriptionIds"].is_array()) {
      for (const auto& id : request["subscriptionIds"])
        for (auto it = client->second.subscriptions.begin(); it != client->second.subscriptions.end();)
          it = id.is_number_unsigned() && it->second == id.get<std::uint32_t>()
                   ? client->second.subscriptions.erase(it)
                   : std::next(it);
    }
    // Anything else (publish, parameters, services) is ignored: the live view does not command the robot.
  }
};

FoxgloveServer::FoxgloveServer() : impl_(std::make_unique<Impl>()) {}

FoxgloveServer::~FoxgloveServer() {
  stop();
}

bool FoxgloveServer::start(int port, bool open, std::string& error) {
  const std::string address = open ? "0.0.0.0" : "127.0.0.1";
  Server& server = impl_->server;
  server.clear_access_channels(websocketpp::log::alevel::all);
  server.clear_error_channels(websocketpp::log::elevel::all);
  std::error_code ec;
  server.init_asio(ec);
  if (!ec) {
    server.set_reuse_addr(true);
    // The protocol is named as a WebSocket subprotocol; a client that does not ask for it is refused.
    server.set_validate_handler([&server](Handle handle) {
      auto connection = server.get_con_from_hdl(handle);
      for (const std::string& protocol : connection->get_requested_subprotocols())
        if (protocol == "foxglove.websocket.v1") {
          connection->select_subprotocol(protocol);
          return true;
        }
      return false;
    });
    server.set_open_handler([this](Handle h) { impl_->on_open(h); });
    server.set_close_handler([this](Handle h) {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->clients.erase(h);
    });
    server.set_message_handler([this](Handle h, Server::message_ptr m) { impl_->on_message(h, m); });
    const asio::ip::tcp::endpoint endpoint(asio::ip::make_address(address),
                                           static_cast<unsigned short>(port));
    server.listen(endpoint, ec);
  }
  if (!ec) server.start_accept(ec);
  if (ec) {
    error = "--foxglove " + std::to_string(port) + ": cannot listen on " + address + ":" +
            std::to_string(port) + " (" + ec.message() + ")";
    return false;
  }
  impl_->running = true;
  impl_->thread = std::thread([&server] { server.run(); });
  return true;
}

void FoxgloveServer::stop() {
  if (!impl_->running) return;
  impl_->running = false;
  Server& server = impl_->server;
  asio::post(server.get_io_service(), [this, &server] {
    std::error_code ec;
    server.stop_listening(ec);
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (const auto& [handle, client] : impl_->clients)
      server.close(handle, websocketpp::close::status::going_away, "aumer stopped", ec);
  });
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::uint16_t FoxgloveServer::add_channel(const std::string& topic, const std::string& schema_name,
                                          const std::string& json_schema) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const auto id = static_cast<std::uint16_t>(impl_->channels.size());
  impl_->channels.push_back({{"id", id},
                             {"topic", topic},
                             {"encoding", "json"},
                             {"schemaName", schema_name},
                             {"schema", json_schema},
                             {"schemaEncoding", "jsonschema"}});
  return id;
}

void FoxgloveServer::write(std::uint16_t channel, std::uint64_t log_time_ns, const std::string& json) {
  if (!impl_->running) return;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (auto& [handle, client] : impl_->clients) {
    const auto subscription = client.subscriptions.find(channel);
    if (subscription == client.subscriptions.end()) continue;
    // Message Data: opcode 0x01, subscription id (uint32 LE), log time (uint64 LE ns), payload.
    auto frame = std::make_shared<std::string>(1, '\x01');
    for (int i = 0; i < 4; ++i)
      frame->push_back(static_cast<char>(subscription->second >> (8 * i)));
    for (int i = 0; i < 8; ++i)
      frame->push_back(static_cast<char>(log_time_ns >> (8 * i)));
    *frame += json;
    if (client.pending->load() + frame->size() > kMaxPendingBytes) {
      ++impl_->dropped;  // this client is behind: it misses the message, nobody waits
      continue;
    }
    *client.pending += frame->size();
    // Sent from the server's own thread; the pending count covers what is queued there and in websocketpp.
    asio::post(impl_->server.get_io_service(), [this, handle = handle, frame, pending = client.pending] {
      std::error_code ec;
      auto connection = impl_->server.get_con_from_hdl(handle, ec);
      if (!ec && connection->get_buffered_amount() > kMaxPendingBytes)
        ++impl_->dropped;  // the socket is not draining: websocketpp's own queue is full
      else if (!ec)
        connection->send(*frame, websocketpp::frame::opcode::binary);
      *pending -= frame->size();
    });
  }
}

std::uint64_t FoxgloveServer::dropped() const {
  return impl_->dropped.load();
}

std::uint64_t FoxgloveServer::clients() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->clients.size();
}

}  // namespace aumer::app
