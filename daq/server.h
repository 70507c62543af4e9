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

struct ServerOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal; beyond loopback needs a token
  unsigned short port = 0;                 // [0, 65535]; 0 = any free port (see Server::port())
  std::string token;                       // required by start, stop and trigger when not empty
  std::size_t client_queue_blocks = 256;   // per client, [1, 100000] blocks (2.5 s of 10 ms blocks)
  std::size_t max_clients = 32;            // [1, 1000]; more are told so (an end frame) and closed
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
};

struct ServerStatus {
  std::string source, source_state;
  bool streaming = true;
  std::uint64_t blocks = 0, samples = 0;     // produced by the source
  std::uint64_t discarded_blocks = 0;        // produced while stopped
  std::uint64_t overload_blocks = 0;         // dropped before fan-out: the network thread lagged
  std::uint64_t malformed_frames = 0;        // from all clients, ever
  std::uint64_t closed_clients = 0;          // closed for an oversized frame or too many malformed ones
  std::uint64_t refused_clients = 0;         // beyond max_clients: told so and closed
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
