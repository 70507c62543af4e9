#pragma once
// A relay that works on whole frames: it decodes what the server sends, lets a test drop or
// change frames (a block lost, a sequence number wrong), and re-encodes the rest, each with a
// valid checksum, so the client sees a well-formed stream that lies. Client-to-server bytes
// (control frames) pass untouched. One connection.
#include <boost/asio.hpp>
#include <sys/socket.h>

#include <atomic>
#include <functional>
#include <thread>

#include "daq/protocol.h"

namespace radar::test {

class FrameProxy {
 public:
  // Returns false to drop the frame; may change it.
  using Edit = std::function<bool(daq::protocol::Frame&)>;
  FrameProxy(unsigned short upstream_port, Edit edit)
      : upstream_(upstream_port), edit_(std::move(edit)),
        acceptor_(io_, {boost::asio::ip::make_address("127.0.0.1"), 0}), thread_([this] { serve(); }) {}
  ~FrameProxy() {
    ::shutdown(acceptor_.native_handle(), SHUT_RDWR);
    boost::system::error_code ec;
    down_.shutdown(boost::asio::socket_base::shutdown_both, ec);
    up_.shutdown(boost::asio::socket_base::shutdown_both, ec);
    thread_.join();
  }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }

 private:
  void serve() {
    namespace proto = daq::protocol;
    boost::system::error_code ec;
    acceptor_.accept(down_, ec);
    if (ec) return;
    up_.connect({boost::asio::ip::make_address("127.0.0.1"), upstream_}, ec);
    if (ec) return;
    std::thread back([this] {
      std::array<char, 4096> buf;
      boost::system::error_code e;
      for (;;) {
        const std::size_t n = down_.read_some(boost::asio::buffer(buf), e);
        if (e || !boost::asio::write(up_, boost::asio::buffer(buf.data(), n), e) || e) return;
      }
    });
    proto::FrameDecoder decoder;
    proto::Frame f;
    std::vector<std::uint8_t> buf(1 << 16);
    for (bool open = true; open;) {
      const std::size_t n = up_.read_some(boost::asio::buffer(buf), ec);
      if (ec) break;
      decoder.feed(buf.data(), n);
      while (open && decoder.next(f)) {
        if (!edit_(f)) continue;
        const auto out = proto::encode(f.type, f.sequence, f.payload.data(), f.payload.size());
        open = boost::asio::write(down_, boost::asio::buffer(out), ec) == out.size() && !ec;
      }
    }
    down_.shutdown(boost::asio::socket_base::shutdown_both, ec);
    up_.shutdown(boost::asio::socket_base::shutdown_both, ec);
    back.join();
  }
  unsigned short upstream_;
  Edit edit_;
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::ip::tcp::socket down_{io_}, up_{io_};
  std::thread thread_;
};

}  // namespace radar::test
