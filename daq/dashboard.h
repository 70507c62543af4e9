#pragma once
// The browser dashboard of `radar serve --dashboard` (docs/dashboard.md): an HTTP and
// WebSocket server (Boost.Beast) beside the stream server. It is a client of the stream like
// `radar watch` (its own connection, so a slow browser never touches acquisition): a thread
// feeds the stream to the dashboard model, the network thread pushes the model's snapshots
// to every browser and takes their commands (trigger a drop, start and stop a recording).
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "daq/dashboard_model.h"

namespace radar::daq {

// Who may connect (docs/dashboard.md): with a token, a browser beyond loopback gets nothing,
// not the page, /api/state or the WebSocket, without it (?token= once: the page then keeps a
// cookie and drops it from its address). Every request's Host must be one of the server's
// own names (DNS rebinding), a request's Origin that Host. A connection that has sent no
// request within handshake_s is closed, and when every slot is taken the oldest such one
// makes room; one address beyond loopback holds at most max_per_address connections, and
// reserved_viewers slots beyond max_viewers are for token holders alone.
struct DashboardOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal; beyond loopback needs a token
  unsigned short port = 5580;              // [0, 65535]; 0 = any free port (see Dashboard::port())
  std::string token;                       // required by the page's commands when not empty
  bool trust_loopback = true;              // loopback browsers need no token to watch, nor obey max_per_address (false: as any)
  std::vector<std::string> allowed_hosts;  // more names a Host header may give (--allowed-host)
  std::string stream_host = "127.0.0.1";   // the stream it shows (and records)
  unsigned short stream_port = 5500;       // [1, 65535]
  double refresh_s = 0.05;                 // snapshot period, [0.01, 10] s
  std::string record_dir = ".";            // where the page's recordings go (an existing directory)
  std::size_t max_viewers = 16;            // HTTP and WebSocket connections at once, [1, 256]
  std::size_t reserved_viewers = 4;        // [0, 64] more, for connections that showed the token
  std::size_t max_per_address = 8;         // [1, 256] connections from one address beyond loopback
  double handshake_s = 5;                  // [0.05, 60] s for a connection's request (and between requests)
  double idle_timeout_s = 30;              // [0.1, 3600] s a WebSocket may stay silent (pings answered count)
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
