#include "daq/network_source.h"

#include <fmt/format.h>

#include <chrono>
#include <thread>

#include "daq/protocol.h"
#include "libradar/errors.h"

namespace radar::daq {
namespace {
constexpr double kPoll_s = 0.2;  // how often a waiting next() looks at stop()

}  // namespace

NetworkSource::NetworkSource(const std::string& host, unsigned short port, double stall_timeout_s)
    : host_(host), port_(port), stall_timeout_s_(stall_timeout_s),
      client_(std::make_unique<StreamClient>(host, port)), info_(client_->info()) {
  info_.source = fmt::format("network:{}:{} ({})", host, port, info_.source);
}

void NetworkSource::reconnect() {
  client_.reset();
  while (!stopped_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    try {
      auto c = std::make_unique<StreamClient>(host_, port_);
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
        return true;
      case StreamClient::Event::End: return false;  // the front end stopped on purpose
      case StreamClient::Event::Closed: client_.reset(); break;
      case StreamClient::Event::Timeout:
        if (std::chrono::steady_clock::now() - last_data > std::chrono::duration<double>(stall_timeout_s_)) client_.reset();
        break;
      default: break;  // notices and replies are the front end's business
    }
  }
  return false;
}

std::string NetworkSource::status() const {
  return fmt::format("{} blocks from {}:{}, {} reconnections", blocks_.load(), host_, port_, reconnects_.load());
}

}  // namespace radar::daq
