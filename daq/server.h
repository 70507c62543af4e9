#pragma once
// `radar serve`: owns one source and streams its blocks to any number of TCP clients
// (docs/protocol.md). Acquisition runs on its own thread, and each client has a bounded queue.
// A device (a source with a clock) never waits for a client: what does not fit a queue is
// dropped for that client alone, counted, and reported to it. A source without a clock (a
// replay, the simulator) waits for its slowest lossless client instead, and loses nothing.
#include <memory>
#include <string>
#include <vector>

#include "daq/stream.h"

namespace radar::daq {

// ConfigError naming `<prefix>.bind_address` if it is no IPv4 or IPv6 literal, or
// `<prefix>.token` if it is empty while the address is beyond loopback.
void validate_bind(const std::string& prefix, const std::string& bind_address, const std::string& token);

// Who may connect (docs/protocol.md, "Who may connect"): with a token, a client beyond
// loopback gets nothing, not the hello, the stream or `status`, before its `auth` frame
// shows the token within handshake_s. Idle clients cannot lock others out: a client whose
// writes stall for idle_timeout_s is closed, one address beyond loopback holds at most
// max_per_address connections, and reserved_clients slots beyond max_clients are for token
// holders alone.
struct ServerOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal; beyond loopback needs a token
  unsigned short port = 0;                 // [0, 65535]; 0 = any free port (see Server::port())
  std::string token;                       // required by start, stop and trigger when not empty
  // Loopback peers read the stream and `status` without the token (as before tokens were
  // checked on every connection); false: every peer shows it, and loopback is one address
  // among others for max_per_address (a machine shared with others).
  bool trust_loopback = true;
  std::size_t client_queue_blocks = 256;   // per client, [1, 100000] blocks (2.5 s of 10 ms blocks)
  std::size_t max_clients = 32;            // [1, 1000]; more are told so (an end frame) and closed
  std::size_t reserved_clients = 4;        // [0, 100] more slots, for clients that showed the token
  std::size_t max_per_address = 8;         // [1, 1000] connections from one address beyond loopback
  double handshake_s = 2.0;                // [0.05, 60] s for a client's `auth` when it needs one
  double idle_timeout_s = 30;              // [0.1, 3600] s a write may stall before its client is closed
  // What the acquisition has posted to the network thread and it has not fanned out yet,
  // [1 MiB, 64 GiB] bytes: beyond, blocks are dropped before fan-out (overload_blocks).
  std::size_t network_queue_bytes = std::size_t(256) << 20;
  bool start_stopped = false;              // begin with distribution stopped (`start` resumes)
  // Acquisition starts once this many clients are connected, [0, max_clients]: a replay as fast
  // as possible is over before anyone connects otherwise.
  std::size_t wait_for_clients = 0;
  void validate() const;                   // ConfigError naming the bad field
};

struct ClientStats {
  std::string peer;
  std::uint64_t sent_blocks = 0, dropped_blocks = 0, malformed_frames = 0;
  std::size_t queued_blocks = 0;
  bool lossless = false;  // the source waits for it
  bool token = false;     // it showed the token (`auth`)
};

struct ServerStatus {
  std::string source, source_state;
  bool streaming = true;
  std::uint64_t blocks = 0, samples = 0;     // produced by the source
  std::uint64_t discarded_blocks = 0;        // produced while stopped
  std::uint64_t overload_blocks = 0;         // dropped before fan-out: the network thread lagged
  std::uint64_t malformed_frames = 0;        // from all clients, ever
  std::uint64_t closed_clients = 0;          // closed for an oversized frame or too many malformed ones
  std::uint64_t refused_clients = 0;         // beyond max_clients or max_per_address, or without the token: told so and closed
  std::uint64_t idle_clients = 0;            // closed after idle_timeout_s without taking a byte
  std::size_t pending_clients = 0;           // connected, waiting for their `auth`
  std::size_t network_queue_bytes = 0;       // posted to the network thread, not yet fanned out
  std::uint64_t accept_errors = 0;           // accept() failed (e.g. no file descriptor left), retried
  std::string source_error;                  // why the source failed; empty while it runs, ends or is stopped
  std::vector<ClientStats> clients;
  std::string json() const;
};

class Server {
 public:
  // Binds at once (ConfigError for bad options, DataError naming the address if it cannot).
  Server(std::unique_ptr<Source> source, const ServerOptions& opt);
  ~Server();
  unsigned short port() const;
  const StreamInfo& info() const;  // the source's
  // Streams until stop() or the end of the source, then sends every client an end frame
  // (after what it has queued, as long as it keeps reading: one idle 2 s is closed) and returns.
  void run();
  void stop();  // from any thread
  ServerStatus status() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace radar::daq
