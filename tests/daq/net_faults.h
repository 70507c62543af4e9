#pragma once
// Misbehaving peers for the fault tests: raw sockets that send what a proper client never
// would, and a crowd of connections driven by one event loop.
#include <boost/asio.hpp>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "daq/protocol.h"

namespace radar::test {

namespace asio = boost::asio;
using asio::ip::tcp;

inline tcp::socket connect_raw(asio::io_context& io, unsigned short port) {
  tcp::socket s(io);
  s.connect({asio::ip::make_address("127.0.0.1"), port});
  return s;
}

// Closes with an RST instead of a FIN (SO_LINGER of 0): what a crashed peer or a cut cable
// behind a router looks like.
inline void reset(tcp::socket& s) {
  s.set_option(asio::socket_base::linger(true, 0));
  s.close();
}

// Reads whatever comes until the peer closes or timeout_s passes: true if it closed.
inline bool closed_within(tcp::socket& s, double timeout_s, std::vector<std::uint8_t>* bytes = nullptr) {
  asio::io_context& io = static_cast<asio::io_context&>(s.get_executor().context());
  std::array<std::uint8_t, 65536> buf;
  bool closed = false;
  std::function<void()> next = [&] {
    s.async_read_some(asio::buffer(buf), [&](boost::system::error_code ec, std::size_t n) {
      if (bytes) bytes->insert(bytes->end(), buf.begin(), buf.begin() + n);
      if (ec) closed = true;
      else next();
    });
  };
  next();
  io.restart();
  io.run_for(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(timeout_s)));
  if (!closed) {
    s.cancel();
    io.restart();
    io.run();
  }
  return closed;
}

// A frame whose CRC is wrong: exactly one malformed frame to the receiver.
inline std::vector<std::uint8_t> corrupt_frame() {
  auto f = daq::protocol::encode_json(daq::protocol::FrameType::Control, R"({"command":"status"})");
  f.back() ^= 0xff;
  return f;
}

// `n` connections made at once from one event loop; every `read_every`-th reads all it gets,
// the others read their first frame and then nothing. Counts the first frames by type.
class Crowd {
 public:
  Crowd(unsigned short port, std::size_t n, std::size_t read_every) {
    for (std::size_t i = 0; i < n; ++i) {
      auto p = std::make_shared<Peer>(io_, i % read_every == 0);
      peers_.push_back(p);
      p->socket.async_connect({asio::ip::make_address("127.0.0.1"), port}, [this, p](boost::system::error_code ec) {
        if (ec) ++failed;
        else read(p);
      });
    }
    thread_ = std::thread([this] {
      auto guard = asio::make_work_guard(io_);
      io_.run();
    });
  }
  ~Crowd() {
    io_.stop();
    thread_.join();
  }
  std::atomic<std::size_t> hellos{0}, ends{0}, failed{0}, closed{0};
  std::atomic<std::uint64_t> data_frames{0};

 private:
  struct Peer {
    Peer(asio::io_context& io, bool r) : socket(io), reader(r) {}
    tcp::socket socket;
    bool reader, first = true, refused = false;
    daq::protocol::FrameDecoder decoder;
    std::array<std::uint8_t, 16384> buf{};
  };
  void read(const std::shared_ptr<Peer>& p) {
    p->socket.async_read_some(asio::buffer(p->buf), [this, p](boost::system::error_code ec, std::size_t n) {
      if (ec) {
        ++closed;
        return;
      }
      p->decoder.feed(p->buf.data(), n);
      daq::protocol::Frame f;
      while (p->decoder.next(f)) {
        if (p->first) {
          if (f.type == daq::protocol::FrameType::Hello) ++hellos;
          if (f.type == daq::protocol::FrameType::End) ++ends, p->refused = true;
          p->first = false;
        } else if (f.type == daq::protocol::FrameType::Data) {
          ++data_frames;
        }
      }
      if (p->first || p->reader || p->refused) read(p);  // a refused peer reads on to see the close
    });
  }
  asio::io_context io_;
  std::vector<std::shared_ptr<Peer>> peers_;
  std::thread thread_;
};

// Waits up to timeout_s for `done`: liveness, not timing (a hang fails instead of waiting).
template <typename F>
bool eventually(F done, double timeout_s = 10) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace radar::test
