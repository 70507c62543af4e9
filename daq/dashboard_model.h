#pragma once
// What the browser dashboard (dashboard.h) shows, computed from the stream: the online tracker
// (libradar/process/online_tracker.h) fed block by block as `radar watch` does, plus per receiver the
// latest raw I/Q points (the live circle), the ellipse of the last IQ fit, and a history of
// positions and paths for the plots. Snapshots are JSON (docs/dashboard.md). Not thread-safe:
// the dashboard serialises the calls.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "daq/stream.h"
#include "libradar/process/online_tracker.h"

namespace radar::daq {

struct DashboardModelOptions {
  double trail_s = 0.1;             // raw I/Q shown per receiver, the latest [s], [1e-3, 10]
  std::size_t trail_points = 256;   // points it is decimated to, [16, 4096]
  std::size_t ellipse_points = 96;  // points drawn of the fitted ellipse, [8, 1024]
  double history_rate_hz = 1000;    // positions and paths kept for the plots, [1, 1e5] Hz (at most the sample rate)
  double history_s = 4;             // how far back the plots go, [0.1, 60] s
  OnlineTrackerOptions tracker;
  void validate() const;            // ConfigError naming the bad field
};

class DashboardModel {
 public:
  // ConfigError for bad options or a stream the tracker cannot locate (fewer than 3 receivers).
  DashboardModel(const DashboardModelOptions& opt, const StreamInfo& info, std::string peer);
  void on_block(const Block& block);
  void on_server_dropped(std::uint64_t blocks) { server_dropped_ += blocks; }
  void on_end(const std::string& reason);  // the stream ended: a drop in progress is finished
  // {"type": "tick", ...}: the state now, with the history points added since the previous tick.
  nlohmann::json tick(std::int64_t now_unix_ns);
  // {"type": "history", ...}: the state now, with every history point kept (a new viewer).
  nlohmann::json full(std::int64_t now_unix_ns) const;
  std::uint64_t drops_finished() const { return drops_finished_; }

 private:
  nlohmann::json state(std::int64_t now_unix_ns) const;
  nlohmann::json history(std::size_t from) const;  // points [from, end) of the history ring
  void take(const OnlineOutput& out);

  DashboardModelOptions opt_;
  StreamInfo info_;
  std::string peer_;
  std::size_t R_;
  double fs_;
  OnlineTracker tracker_;
  OnlineOutput out_;
  std::vector<double> volts_;
  // The raw I/Q trail: a ring of trail_points, one point every trail_stride_ samples.
  std::size_t trail_stride_, trail_next_ = 0, trail_count_ = 0;
  std::uint64_t trail_phase_ = 0;
  std::vector<double> trail_;  // [trail_points][R][2] [V]
  // The history: a ring of history_len_ rows (t, x, y, z, R paths), one every history_stride_ samples.
  std::size_t history_stride_, history_len_, history_cols_;
  std::vector<double> history_;
  std::uint64_t history_total_ = 0, history_ticked_ = 0;
  std::vector<double> path_ref_;  // [R] each path's first value in the current drop
  std::uint64_t path_ref_drop_ = 0;
  std::vector<ReceiverCorrection> last_iq_;  // the last finished drop's
  nlohmann::json last_drop_;
  std::uint64_t blocks_ = 0, samples_ = 0, gaps_ = 0, server_dropped_ = 0, tracked_ = 0, drops_finished_ = 0;
  std::uint64_t prev_sequence_ = 0, next_first_ = 0;
  bool have_block_ = false, ended_ = false;
  std::string end_reason_;
  std::int64_t newest_end_ns_ = 0;
};

}  // namespace radar::daq
