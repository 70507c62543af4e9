#pragma once
// A front end on the network (an FPGA box, a microcontroller, daq/frontends/ni_frontend.py)
// that listens and streams docs/protocol.md: `radar serve --network HOST:PORT` reads it.
#include <atomic>
#include <memory>
#include <mutex>
#include <string>

#include "daq/client.h"

namespace radar::daq {

class NetworkSource : public Source {
 public:
  // Connects at once (DataError naming HOST:PORT when the front end is not there). A token
  // is shown to the front end on every connection (ni_frontend.py streams to no one without).
  NetworkSource(const std::string& host, unsigned short port, double stall_timeout_s = 5.0, const std::string& token = "");
  const StreamInfo& info() const override { return info_; }
  // Passes the front end's blocks through, sequence and first_index counted on from where
  // they were, so samples lost on the link show downstream as a gap. A lost or stalled link
  // is reconnected every 0.5 s; a front end that comes back with another stream description
  // is a DataError. A front end that restarts its counting (sequence or first_index going
  // back, or first_index leaping more than kMaxGap_s ahead) never takes the stream's indices
  // back: they go on after a gap estimated from its timestamps, and the block says so
  // (Block::restart_gap).
  bool next(Block& out) override;
  void stop() override { stopped_ = true; }
  std::string status() const override;

  static constexpr double kMaxGap_s = 60;  // the largest gap believed, and the largest estimated

 private:
  void reconnect();
  void renumber(Block& b);
  std::string host_, token_;
  unsigned short port_;
  double stall_timeout_s_;
  std::unique_ptr<StreamClient> client_;
  StreamInfo info_;
  std::atomic<bool> stopped_{false};
  std::atomic<std::uint64_t> blocks_{0}, reconnects_{0}, restarts_{0};
  mutable std::mutex end_mutex_;  // status() comes from the server's network thread
  std::string end_reason_;        // the front end's, when it ended the stream
  // The front end's next sequence and index, the next ones downstream, and the end time [ns]
  // of its last block.
  bool have_last_ = false;
  std::uint64_t in_seq_ = 0, in_index_ = 0, out_seq_ = 0, out_index_ = 0;
  std::int64_t last_end_ns_ = 0;
};

}  // namespace radar::daq
