#pragma once
// `radar watch`: a stream client (client.h) feeding the online tracker (libradar/
// online_tracker.h), and a live terminal view of both, redrawn in place with plain ANSI
// escapes, or one status line per refresh (--plain, for logs and tests).
#include <atomic>
#include <cstdint>
#include <ostream>
#include <string>

#include "libradar/process/online_tracker.h"

namespace radar::daq {

struct WatchOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 5500;   // [1, 65535]
  std::string token;            // the server's, shown on connecting (beyond loopback it sends nothing without)
  double seconds = 0;           // stop after this long, [0, 1e6] s; 0 = until the stream ends or stop is set
  double refresh_s = 0.1;       // the view's period, [0.01, 10] s
  double connect_timeout_s = 5; // (0, 600] s
  bool plain = false;           // one status line per refresh instead of the in-place view
  OnlineTrackerOptions tracker;
  void validate() const;        // ConfigError naming the bad field
};

struct WatchSummary {
  std::uint64_t blocks = 0, samples = 0;
  std::uint64_t gaps = 0;               // discontinuities in the stream (the tracker restarts after each)
  std::uint64_t server_dropped = 0;     // blocks the server reported it could not send us
  std::uint64_t drops = 0, tracked = 0; // drops seen, drops tracked to their end
  double max_latency_ms = 0;            // sample to screen, over the draws
  double max_tracking_delay_ms = 0;     // the tracker's, positions not buffered
  std::string end;                      // why it stopped: "seconds", "stopped", "end: <reason>", "connection lost"
};

// Connects (DataError naming host:port if it cannot), then watches until `seconds`, the end
// of the stream, or `stop` (set from a signal handler's thread).
WatchSummary watch(const WatchOptions& opt, std::ostream& out, const std::atomic<bool>& stop);

}  // namespace radar::daq
