#pragma once
// The browser dashboard of `radar serve --dashboard` (docs/dashboard.md): an HTTP and
// WebSocket server (Boost.Beast) beside the stream server. It is a client of the stream like
// `radar watch` (its own connection, so a slow browser never touches acquisition): a thread
// feeds the stream to the dashboard model, the network thread pushes the model's snapshots
// to every browser and takes their commands (trigger a drop, start and stop a recording).
#include <functional>
#include <memory>
#include <string>

#include "daq/dashboard_model.h"

namespace radar::daq {

struct DashboardOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal; beyond loopback needs a token
  unsigned short port = 5580;              // [0, 65535]; 0 = any free port (see Dashboard::port())
  std::string token;                       // required by the page's commands when not empty
  std::string stream_host = "127.0.0.1";   // the stream it shows (and records)
  unsigned short stream_port = 5500;       // [1, 65535]
  double refresh_s = 0.05;                 // snapshot period, [0.01, 10] s
  std::string record_dir = ".";            // where the page's recordings go (an existing directory)
  std::size_t max_viewers = 16;            // HTTP and WebSocket connections at once, [1, 256]
  DashboardModelOptions model;
  void validate() const;                   // ConfigError naming the bad field
};

class Dashboard {
 public:
  // Binds at once (ConfigError for bad options, DataError naming the address if it cannot).
  // server_status: the stream server's status as JSON (ServerStatus::json), from any thread.
  Dashboard(const DashboardOptions& opt, std::function<std::string()> server_status);
  ~Dashboard();  // stop()
  unsigned short port() const;
  void start();  // the stream thread (connects to the stream) and the network thread
  void stop();   // a recording in progress is stopped and closed; joins every thread

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The page (daq/dashboard/index.html), compiled in.
extern const char* const kDashboardPage;

}  // namespace radar::daq
