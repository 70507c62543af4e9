#include "daq/network_source.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "daq/protocol.h"
#include "libradar/base/errors.h"

namespace radar::daq {
namespace {
constexpr double kPoll_s = 0.2;  // how often a waiting next() looks at stop()

}  // namespace

NetworkSource::NetworkSource(const std::string& host, unsigned short port, double stall_timeout_s, const std::string& token)
    : host_(host), token_(token), port_(port), stall_timeout_s_(stall_timeout_s),
      client_(std::make_unique<StreamClient>(host, port, 5.0, Reading::Default, token)), info_(client_->info()) {
  info_.source = fmt::format("network:{}:{} ({})", host, port, info_.source);
}

void NetworkSource::reconnect() {
  client_.reset();
  while (!stopped_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    try {
      auto c = std::make_unique<StreamClient>(host_, port_, 5.0, Reading::Default, token_);
      if (!same_stream(c->info(), info_))
        throw DataError(c->peer(), "came back with another stream (rate, receivers, sample type or scale changed)");
      client_ = std::move(c);
      ++reconnects_;
      return;
    } catch (const DataError& e) {
      if (std::string(e.what()).find("came back") != std::string::npos) throw;
    }
  }
}

bool NetworkSource::next(Block& out) {
  std::string text;
  auto last_data = std::chrono::steady_clock::now();
  while (!stopped_) {
    if (!client_) {
      reconnect();
      last_data = std::chrono::steady_clock::now();
      continue;
    }
    switch (client_->next(out, text, kPoll_s)) {
      case StreamClient::Event::Data:
        ++blocks_;
        renumber(out);
        return true;
      case StreamClient::Event::End: {
        const protocol::EndInfo end = protocol::parse_end(text);
        // Its device failed (an overrun, a lost card): the stream fails with it, not ends.
        if (end.failed) throw DataError(client_->peer(), "the front end failed: " + end.reason);
        std::lock_guard<std::mutex> lock(end_mutex_);
        end_reason_ = end.reason;  // it stopped on purpose
        return false;
      }
      case StreamClient::Event::Closed: client_.reset(); break;
      case StreamClient::Event::Timeout:
        if (std::chrono::steady_clock::now() - last_data > std::chrono::duration<double>(stall_timeout_s_)) client_.reset();
        break;
      default: break;  // notices and replies are the front end's business
    }
  }
  return false;
}

void NetworkSource::renumber(Block& b) {
  const double fs = info_.recording.sample_rate_hz;
  const auto max_gap = static_cast<std::uint64_t>(kMaxGap_s * fs);
  b.restart_gap = 0;
  if (!have_last_) {
    out_seq_ = b.sequence;  // the stream starts where the front end's count stands
    out_index_ = b.first_index;
  } else if (b.sequence < in_seq_ || b.first_index < in_index_ || b.first_index - in_index_ > max_gap) {
    // Its clock is the only witness of how long it was away; a clock that went back, or
    // leapt, still leaves one missing sample so that the restart has a place in /gaps.
    const double dt_s = double(b.timestamp_ns - last_end_ns_) * 1e-9;
    const double gap = std::clamp(std::round(dt_s * fs), 1.0, double(max_gap));
    b.restart_gap = static_cast<std::uint64_t>(gap);
    out_seq_ += 1;  // a skipped sequence number: the sequence shows the break too
    out_index_ += b.restart_gap;
    ++restarts_;
  } else {
    out_seq_ += b.sequence - in_seq_;  // losses on the link keep their size
    out_index_ += b.first_index - in_index_;
  }
  have_last_ = true;
  in_seq_ = b.sequence + 1;
  in_index_ = b.first_index + b.num_samples;
  last_end_ns_ = b.timestamp_ns + static_cast<std::int64_t>(std::llround(b.num_samples / fs * 1e9));
  b.sequence = out_seq_;
  b.first_index = out_index_;
  out_seq_ += 1;
  out_index_ += b.num_samples;
}

std::string NetworkSource::status() const {
  std::lock_guard<std::mutex> lock(end_mutex_);
  return fmt::format("{} blocks from {}:{}, {} reconnections, {} restarts of its counting{}", blocks_.load(), host_, port_,
                     reconnects_.load(), restarts_.load(), end_reason_.empty() ? "" : "; its end: " + end_reason_);
}

}  // namespace radar::daq
