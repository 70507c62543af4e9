// The server's options and status (server.h): validation naming the bad field, the status JSON.
#include <boost/asio/ip/address.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "daq/server.h"
#include "libradar/base/errors.h"

namespace radar::daq {

void validate_bind(const std::string& prefix, const std::string& bind_address, const std::string& token) {
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(bind_address, ec);
  if (ec) throw ConfigError(fmt::format("{}.bind_address = '{}': must be an IPv4 or IPv6 address", prefix, bind_address));
  if (!address.is_loopback() && token.empty())
    throw ConfigError(fmt::format("{}.token: required when binding beyond loopback ({}); give --token-file, RADAR_TOKEN or --token",
                                  prefix, bind_address));
}

void ServerOptions::validate() const {
  validate_bind("serve", bind_address, token);
  if (!trust_loopback && token.empty())
    throw ConfigError("serve.token: required when loopback is not trusted (trust_loopback = false)");
  require(reserved_clients <= 100, "serve.reserved_clients", double(reserved_clients), "in [0, 100]");
  require(max_per_address >= 1 && max_per_address <= 1000, "serve.max_per_address", double(max_per_address), "in [1, 1000]");
  require(handshake_s >= 0.05 && handshake_s <= 60, "serve.handshake_s", handshake_s, "in [0.05, 60] s");
  require(idle_timeout_s >= 0.1 && idle_timeout_s <= 3600, "serve.idle_timeout_s", idle_timeout_s, "in [0.1, 3600] s");
  require(network_queue_bytes >= (std::size_t(1) << 20) && network_queue_bytes <= (std::size_t(64) << 30),
          "serve.network_queue_bytes", double(network_queue_bytes), "in [1 MiB, 64 GiB]");
  require(client_queue_blocks >= 1 && client_queue_blocks <= 100000, "serve.client_queue_blocks",
          double(client_queue_blocks), "in [1, 100000]");
  require(max_clients >= 1 && max_clients <= 1000, "serve.max_clients", double(max_clients), "in [1, 1000]");
  require(wait_for_clients <= max_clients, "serve.wait_for_clients", double(wait_for_clients), "in [0, max_clients]");
}

std::string ServerStatus::json() const {
  nlohmann::json clients_json = nlohmann::json::array();
  for (const ClientStats& c : clients)
    clients_json.push_back({{"peer", c.peer}, {"sent_blocks", c.sent_blocks}, {"dropped_blocks", c.dropped_blocks},
                            {"malformed_frames", c.malformed_frames}, {"queued_blocks", c.queued_blocks},
                            {"lossless", c.lossless}, {"token", c.token}});
  return nlohmann::json{{"ok", true},           {"source", source},
                        {"state", source_state}, {"streaming", streaming},
                        {"blocks", blocks},       {"samples", samples},
                        {"discarded_blocks", discarded_blocks}, {"overload_blocks", overload_blocks},
                        {"malformed_frames", malformed_frames}, {"closed_clients", closed_clients},
                        {"refused_clients", refused_clients}, {"idle_clients", idle_clients},
                        {"pending_clients", pending_clients}, {"network_queue_bytes", network_queue_bytes},
                        {"accept_errors", accept_errors},
                        {"source_error", source_error}, {"clients", clients_json}}
      .dump();
}

}  // namespace radar::daq
