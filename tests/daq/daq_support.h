#pragma once
// Shared by the daq tests: a server on its own thread, a source that ends, a client that
// reads everything and checks continuity.
#include <boost/asio.hpp>
#include <boost/crc.hpp>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "daq/client.h"
#include "daq/server.h"
#include "daq/sources.h"
#include "tests/support.h"

namespace radar::test {

// Ends the wrapped source after `blocks` blocks.
class LimitedSource : public daq::Source {
 public:
  LimitedSource(std::unique_ptr<daq::Source> inner, std::uint64_t blocks) : inner_(std::move(inner)), left_(blocks) {}
  const daq::StreamInfo& info() const override { return inner_->info(); }
  bool next(daq::Block& out) override { return left_ > 0 && (--left_, inner_->next(out)); }
  void stop() override { inner_->stop(); }
  bool trigger() override { return inner_->trigger(); }
  std::string status() const override { return inner_->status(); }
  bool has_clock() const override { return inner_->has_clock(); }

 private:
  std::unique_ptr<daq::Source> inner_;
  std::uint64_t left_;
};

// A card that overruns after `blocks` blocks, as the Comedi source reports it.
class FailingSource : public LimitedSource {
 public:
  using LimitedSource::LimitedSource;
  bool next(daq::Block& out) override {
    if (!LimitedSource::next(out)) throw DataError("/dev/comedi0", "buffer overrun: samples were lost");
    return true;
  }
};

// The wrapped source as a live device: it has a clock, so the server never waits for a client
// and a slow one loses blocks (docs/daq.md).
class DeviceSource : public LimitedSource {
 public:
  explicit DeviceSource(std::unique_ptr<daq::Source> inner) : LimitedSource(std::move(inner), ~std::uint64_t(0)) {}
  bool has_clock() const override { return true; }
};

// At most `blocks` blocks, one per `period`: a rate a reader keeps up with on any machine
// (under ASan, beside other tests), where an unpaced source would outrun it.
class PacedSource : public LimitedSource {
 public:
  PacedSource(std::unique_ptr<daq::Source> inner, std::uint64_t blocks, std::chrono::microseconds period)
      : LimitedSource(std::move(inner), blocks), period_(period) {}
  bool next(daq::Block& out) override {
    if (!started_) next_ = std::chrono::steady_clock::now(), started_ = true;
    std::this_thread::sleep_until(next_ += period_);
    return LimitedSource::next(out);
  }

 private:
  std::chrono::microseconds period_;
  std::chrono::steady_clock::time_point next_;
  bool started_ = false;
};

// Paced (real time) at 20 kHz, 10 ms blocks: 100 blocks a second, light enough that hundreds
// of readers on two loaded cores keep up. A device: the server never waits for a client that
// does not read, which is what the fault and access tests try.
inline std::unique_ptr<daq::Source> paced_device(std::uint64_t seed) {
  SimOptions scene = sample_scene(0.05, seed);
  scene.sample_rate_hz = 20000;
  daq::SimSourceOptions so;
  so.block_samples = 200;
  return std::make_unique<DeviceSource>(std::make_unique<daq::SimSource>(scene, so, "sim"));
}

// This machine's first IPv4 address beyond loopback, if it has one.
inline std::optional<std::string> own_address() {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return std::nullopt;
  std::optional<std::string> found;
  for (const ifaddrs* i = list; i && !found; i = i->ifa_next)
    if (i->ifa_addr && i->ifa_addr->sa_family == AF_INET) {
      const auto* in = reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
      const auto a = boost::asio::ip::address_v4(ntohl(in->sin_addr.s_addr));
      if (!a.is_loopback()) found = a.to_string();
    }
  ::freeifaddrs(list);
  return found;
}

class RunningServer {
 public:
  RunningServer(std::unique_ptr<daq::Source> source, const daq::ServerOptions& opt)
      : server_(std::move(source), opt), thread_([this] { server_.run(); }) {}
  ~RunningServer() {
    server_.stop();
    thread_.join();
  }
  unsigned short port() const { return server_.port(); }
  daq::Server& server() { return server_; }

 private:
  daq::Server server_;
  std::thread thread_;
};

struct Received {
  std::uint64_t blocks = 0, gaps = 0, dropped_reported = 0, last_sequence = 0;
  bool ended = false;
  std::map<std::uint64_t, std::uint32_t> crc_by_sequence;
  // The blocks both clients received are the same bytes.
  bool checksum_of_tail(const Received& other) const {
    std::size_t common = 0;
    for (const auto& [seq, crc] : crc_by_sequence) {
      const auto it = other.crc_by_sequence.find(seq);
      if (it == other.crc_by_sequence.end()) continue;
      if (it->second != crc) return false;
      ++common;
    }
    return common > 0;
  }
};

// delay_s after each block: a deliberately slow reader.
inline Received receive_all(daq::StreamClient& client, double delay_s = 0, double timeout_s = 10) {
  Received r;
  daq::Block b;
  std::string text;
  bool first = true;
  std::uint64_t next_first = 0;
  for (;;) {
    const auto ev = client.next(b, text, timeout_s);
    if (ev == daq::StreamClient::Event::Data) {
      if (!first && (b.sequence != r.last_sequence + 1 || b.first_index != next_first)) ++r.gaps;
      first = false;
      r.last_sequence = b.sequence;
      next_first = b.first_index + b.num_samples;
      ++r.blocks;
      boost::crc_32_type crc;
      crc.process_bytes(b.samples.data(), b.samples.size());
      r.crc_by_sequence[b.sequence] = crc.checksum();
      if (delay_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
    } else if (ev == daq::StreamClient::Event::Notice) {
      const auto j = nlohmann::json::parse(text);
      if (j["event"] == "dropped") r.dropped_reported += j["blocks"].get<std::uint64_t>();
    } else if (ev == daq::StreamClient::Event::End) {
      r.ended = true;
      return r;
    } else if (ev != daq::StreamClient::Event::Reply) {
      return r;  // timeout or closed without an end frame
    }
  }
}

// Opens a connection, writes `bytes`, and keeps it open long enough for the server to read.
inline void send_raw(const std::string& host, unsigned short port, const std::string& bytes) {
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  s.connect({boost::asio::ip::make_address(host), port});
  boost::asio::write(s, boost::asio::buffer(bytes));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
}

}  // namespace radar::test

namespace radar::test {

// A TCP relay in front of a server that misbehaves once: on its first connection it flips
// one bit of the downstream bytes at `flip_at` and/or cuts the connection after `cut_after`
// bytes (0 = never); later connections are relayed faithfully.
class FaultyProxy {
 public:
  FaultyProxy(unsigned short upstream_port, std::uint64_t flip_at, std::uint64_t cut_after)
      : upstream_(upstream_port), flip_at_(flip_at), cut_after_(cut_after),
        acceptor_(io_, {boost::asio::ip::make_address("127.0.0.1"), 0}), thread_([this] { serve(); }) {}
  ~FaultyProxy() {
    stopping_ = true;
    // shutdown() wakes a thread blocked in accept() or read_some(); close() alone may not.
    ::shutdown(acceptor_.native_handle(), SHUT_RDWR);
    boost::system::error_code ec;
    if (down_) down_->shutdown(boost::asio::socket_base::shutdown_both, ec);
    if (up_) up_->shutdown(boost::asio::socket_base::shutdown_both, ec);
    thread_.join();
  }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }
  int connections() const { return connections_; }

 private:
  void serve() {
    using boost::asio::ip::tcp;
    for (bool first = true; !stopping_; first = false) {
      boost::system::error_code ec;
      auto down = std::make_shared<tcp::socket>(io_);
      acceptor_.accept(*down, ec);
      if (ec) return;
      auto up = std::make_shared<tcp::socket>(io_);
      up->connect({boost::asio::ip::make_address("127.0.0.1"), upstream_}, ec);
      if (ec) return;
      down_ = down;
      up_ = up;
      ++connections_;
      // Upstream -> downstream on this thread; downstream -> upstream (control frames) on another.
      std::thread back([down, up] {
        std::array<char, 4096> buf;
        boost::system::error_code e;
        for (;;) {
          const std::size_t n = down->read_some(boost::asio::buffer(buf), e);
          if (e || !boost::asio::write(*up, boost::asio::buffer(buf.data(), n), e) || e) return;
        }
      });
      std::array<char, 65536> buf;
      std::uint64_t relayed = 0;
      for (;;) {
        std::size_t n = up->read_some(boost::asio::buffer(buf), ec);
        if (ec) break;
        if (first && flip_at_ && relayed <= flip_at_ && flip_at_ < relayed + n) buf[flip_at_ - relayed] ^= 0x10;
        if (first && cut_after_ && relayed + n >= cut_after_) n = cut_after_ - relayed;
        boost::asio::write(*down, boost::asio::buffer(buf.data(), n), ec);
        relayed += n;
        if (ec || (first && cut_after_ && relayed >= cut_after_)) break;
      }
      down->shutdown(boost::asio::socket_base::shutdown_both, ec);
      up->shutdown(boost::asio::socket_base::shutdown_both, ec);
      back.join();
    }
  }
  unsigned short upstream_;
  std::uint64_t flip_at_, cut_after_;
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::shared_ptr<boost::asio::ip::tcp::socket> down_, up_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> connections_{0};
  std::thread thread_;
};

}  // namespace radar::test
