#include "daq/client.h"

#include <boost/asio.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <array>
#include <chrono>
#include <utility>

#include "daq/protocol.h"
#include "libradar/base/errors.h"

namespace radar::daq {
namespace {
namespace asio = boost::asio;
using asio::ip::tcp;
namespace proto = protocol;

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

struct StreamClient::Impl {
  asio::io_context io;
  tcp::socket socket{io};
  std::string peer;
  StreamInfo info;
  proto::FrameDecoder decoder;
  bool reading_reply_due = false;  // the first reply answers the declared reading
  std::string reading_refused;
  std::array<std::uint8_t, 1 << 16> buffer{};

  // Runs the pending operation until it completes or the timeout passes (then cancels it).
  bool run_for(double timeout_s, const boost::system::error_code& result) {
    io.restart();
    io.run_for(seconds(timeout_s));
    if (result != asio::error::would_block) return true;
    boost::system::error_code ec;
    socket.cancel(ec);
    io.restart();
    io.run();
    return false;
  }

  // Reads until a frame is decoded; false on timeout, throws on a lost connection.
  enum class Read { Frame, Timeout, Closed };
  Read read_frame(proto::Frame& f, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + seconds(timeout_s);
    while (!decoder.next(f)) {
      const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
      if (left <= 0) return Read::Timeout;
      boost::system::error_code result = asio::error::would_block;
      std::size_t n = 0;
      socket.async_read_some(asio::buffer(buffer), [&](boost::system::error_code ec, std::size_t len) {
        result = ec;
        n = len;
      });
      if (!run_for(left, result)) return Read::Timeout;
      if (result) return Read::Closed;
      decoder.feed(buffer.data(), n);
    }
    return Read::Frame;
  }
};

StreamClient::StreamClient(const std::string& host, unsigned short port, double timeout_s, Reading reading,
                           const std::string& token)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.peer = fmt::format("{}:{}", host, port);
  tcp::resolver resolver(m.io);
  boost::system::error_code ec;
  const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
  if (ec) throw DataError(m.peer, "cannot resolve: " + ec.message());
  boost::system::error_code result = asio::error::would_block;
  asio::async_connect(m.socket, endpoints, [&](boost::system::error_code e, const tcp::endpoint&) { result = e; });
  if (!m.run_for(timeout_s, result)) throw DataError(m.peer, fmt::format("no connection within {} s", timeout_s));
  if (result) throw DataError(m.peer, "cannot connect: " + result.message());
  m.socket.set_option(tcp::no_delay(true), ec);
  // First of all: beyond loopback a server sends nothing, not even its hello, before it.
  if (!token.empty()) send_control("auth", token);
  if (reading != Reading::Default) {
    send_control(reading == Reading::Lossless ? "lossless" : "lossy", token);
    m.reading_reply_due = true;
  }
  proto::Frame f;
  const Impl::Read r = m.read_frame(f, timeout_s);
  if (r != Impl::Read::Frame) throw DataError(m.peer, r == Impl::Read::Timeout ? "no hello within the timeout" : "closed before its hello");
  const std::string text(f.payload.begin(), f.payload.end());
  if (f.type == proto::FrameType::End) throw DataError(m.peer, "refused the connection: " + text);
  if (f.type != proto::FrameType::Hello) throw DataError(m.peer, fmt::format("sent a {} frame before its hello", proto::name(f.type)));
  m.info = proto::parse_hello(text, m.peer);
}

StreamClient::~StreamClient() = default;
const StreamInfo& StreamClient::info() const { return impl_->info; }
const std::string& StreamClient::peer() const { return impl_->peer; }
std::uint64_t StreamClient::malformed() const { return impl_->decoder.malformed(); }
const std::string& StreamClient::reading_refused() const { return impl_->reading_refused; }

StreamClient::Event StreamClient::next(Block& block, std::string& text, double timeout_s) {
  Impl& m = *impl_;
  proto::Frame f;
  for (;;) {
    const Impl::Read r = m.read_frame(f, timeout_s);
    if (r == Impl::Read::Timeout) return Event::Timeout;
    if (r == Impl::Read::Closed) return Event::Closed;
    switch (f.type) {
      case proto::FrameType::Data:
        proto::decode_data(m.info, f, block, m.peer);
        return Event::Data;
      case proto::FrameType::Notice: text.assign(f.payload.begin(), f.payload.end()); return Event::Notice;
      case proto::FrameType::Reply:
        text.assign(f.payload.begin(), f.payload.end());
        if (!std::exchange(m.reading_reply_due, false)) return Event::Reply;
        // Typed look-ups only: a peer's odd reply is no reason to throw.
        if (const auto j = proto::parse_json(text); j.is_object() && j.contains("ok") && j["ok"] == false)
          m.reading_refused = j.contains("error") && j["error"].is_string() ? j["error"].get<std::string>() : text;
        break;
      case proto::FrameType::End: text.assign(f.payload.begin(), f.payload.end()); return Event::End;
      default: break;  // a hello again or a control frame: not for a client; skipped
    }
  }
}

void StreamClient::send_control(const std::string& command, const std::string& token) {
  nlohmann::json j = {{"command", command}};
  if (!token.empty()) j["token"] = token;
  const auto frame = proto::encode_json(proto::FrameType::Control, j.dump());
  boost::system::error_code ec;
  asio::write(impl_->socket, asio::buffer(frame), ec);
  if (ec) throw DataError(impl_->peer, "cannot send a control frame: " + ec.message());
}

std::string control(const std::string& host, unsigned short port, const std::string& command, const std::string& token,
                    double timeout_s) {
  // Lossy: a command's connection must not hold a replay back while it waits for the reply.
  StreamClient client(host, port, timeout_s, Reading::Lossy, token);
  client.send_control(command, token);
  Block block;
  std::string text;
  const auto deadline = std::chrono::steady_clock::now() + seconds(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    switch (client.next(block, text, timeout_s)) {
      case StreamClient::Event::Reply: return text;
      case StreamClient::Event::End: throw DataError(client.peer(), "the stream ended before the reply: " + text);
      case StreamClient::Event::Closed: throw DataError(client.peer(), "closed before the reply");
      default: break;  // data and notices stream past
    }
  }
  throw DataError(client.peer(), fmt::format("no reply to '{}' within {} s", command, timeout_s));
}

}  // namespace radar::daq
