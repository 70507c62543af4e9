#include "daq/server.h"

#include <boost/asio.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <deque>
#include <future>
#include <list>
#include <thread>

#include "daq/auth.h"
#include "daq/protocol.h"
#include "libradar/base/errors.h"

namespace radar::daq {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using json = nlohmann::json;
using FramePtr = std::shared_ptr<const std::vector<std::uint8_t>>;
namespace proto = protocol;

constexpr std::size_t kWriteBatch = 64;           // frames per gathered write
// After the end, a client that has not taken a byte for this long is closed; one that reads
// on gets the rest of its queue, however long that takes (its queue is bounded).
constexpr auto kEndGrace = std::chrono::seconds(2);
// A client that sent this many malformed frames does not speak the protocol: it is closed,
// which bounds the decoding work one connection can cause (each frame at most one CRC of
// kMaxControlPayloadBytes).
constexpr std::uint64_t kMaxMalformedPerClient = 64;
// Replies not yet written to a client: beyond this its frames are no longer read (TCP then
// holds the sender back), so a client that sends commands and never reads cannot make the
// server queue replies without end.
constexpr std::size_t kMaxPendingReplies = 16;
// accept() failing for a lack of file descriptors (EMFILE, ENFILE) or memory: try again
// after this, with the pending connections left in the listen backlog.
constexpr auto kAcceptRetry = std::chrono::milliseconds(100);

FramePtr json_frame(proto::FrameType type, const json& j) {
  return std::make_shared<const std::vector<std::uint8_t>>(proto::encode_json(type, j.dump()));
}

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

struct Client {
  tcp::socket socket;
  std::string peer, address;
  bool loopback = false;
  asio::steady_timer handshake;  // the `auth` deadline of a pending client
  std::deque<FramePtr> queue;
  std::vector<FramePtr> in_flight;
  std::uint64_t sent = 0, dropped = 0, unreported_blocks = 0, unreported_samples = 0;
  std::uint64_t written_bytes = 0, written_at_tick = 0;  // the end's grace: progress since the last tick
  std::uint64_t unexpected = 0, counted_malformed = 0;
  proto::FrameDecoder decoder{proto::kMaxControlPayloadBytes};
  std::array<std::uint8_t, 4096> read_buffer{};
  std::size_t pending_replies = 0;
  bool closing = false;      // an end frame is queued: close once it is written
  bool read_paused = false;  // kMaxPendingReplies replies wait to be written
  bool counted = false;      // admitted: one of max_clients + reserved_clients
  bool pending = false;      // waits for its `auth`: sent nothing yet, reads only that
  bool holder = false;       // showed the token
  bool lossless = false;     // a source without a clock waits for it (docs/daq.md)
  std::chrono::steady_clock::time_point write_started;  // of the write in flight (the idle timeout)
  std::uint64_t malformed() const { return unexpected + decoder.malformed(); }
  Client(tcp::socket s, asio::io_context& io) : socket(std::move(s)), handshake(io) {
    boost::system::error_code ec;
    const auto ep = socket.remote_endpoint(ec);
    address = ec ? "?" : ep.address().to_string();
    loopback = !ec && is_loopback_address(address);
    peer = ec ? "?" : fmt::format("{}:{}", address, ep.port());
  }
};
using ClientPtr = std::shared_ptr<Client>;

}  // namespace

struct Server::Impl {
  std::unique_ptr<Source> source;
  ServerOptions opt;
  asio::io_context io;
  tcp::acceptor acceptor{io};
  asio::steady_timer end_timer{io}, accept_timer{io}, idle_timer{io};
  FramePtr hello;
  std::list<ClientPtr> clients;
  std::atomic<bool> streaming{true}, ended{false}, running{false};
  std::atomic<std::uint64_t> blocks{0}, samples{0}, discarded{0}, overload{0}, posted{0}, malformed_total{0};
  std::atomic<std::size_t> posted_bytes{0};
  std::uint64_t closed_clients = 0, refused_clients = 0, idle_clients = 0, accept_errors = 0;  // the network thread's
  std::string source_error;                                                  // the network thread's
  proto::EndInfo end_info;                                                   // the network thread's, once ended
  // A source without a clock waits for its lossless clients: the acquisition posts a block only
  // while posted + lossless_backlog < client_queue_blocks, so no lossless queue ever overflows.
  bool waits = false;
  std::atomic<std::size_t> lossless_backlog{0};  // the longest lossless client's queue (network thread's)
  std::size_t accepted = 0;  // clients admitted (within max_clients + reserved_clients), connected now
  std::size_t pending = 0;   // clients waiting for their `auth`
  std::thread acquisition;
  std::mutex start_mutex;
  std::condition_variable start_wake;
  bool start_allowed = false, stop_requested = false;

  void accept() {
    acceptor.async_accept([this](boost::system::error_code ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted || !acceptor.is_open()) return;  // closed: the stream ended
      if (ec) {  // EMFILE and the like: the server carries on with the clients it has
        ++accept_errors;
        accept_timer.expires_after(kAcceptRetry);
        accept_timer.async_wait([this](boost::system::error_code e) {
          if (!e) accept();
        });
        return;
      }
      auto c = std::make_shared<Client>(std::move(socket), io);
      c->socket.set_option(tcp::no_delay(true), ec);
      clients.push_back(c);
      if (ended) end_client(c, end_info);
      else if (beyond(*c) && connections_from(c->address) > opt.max_per_address)
        refuse(c, fmt::format("too many connections from {} (at most {})", c->address, opt.max_per_address));
      else if (needs_token(*c)) wait_for_auth(c);
      else if (accepted < opt.max_clients) admit(c);
      // Every anonymous slot taken: a token holder (its `auth` comes first) may still have one.
      else if (!opt.token.empty() && opt.reserved_clients > 0) wait_for_auth(c);
      else refuse(c, too_many());
      // Reading starts before acquisition may: on a server with a token, a `lossless` sent at
      // once is read within the first client_queue_blocks blocks, or their loss is a gap.
      if (!c->closing) read(c);
      accept();
    });
  }

  // Beyond loopback, or loopback not trusted: the token and the per-address limit apply.
  bool beyond(const Client& c) const { return !(opt.trust_loopback && c.loopback); }
  bool needs_token(const Client& c) const { return !opt.token.empty() && beyond(c); }
  std::string too_many() const { return fmt::format("too many clients (at most {})", opt.max_clients); }
  std::size_t connections_from(const std::string& address) const {
    return std::size_t(std::count_if(clients.begin(), clients.end(),
                                     [&](const ClientPtr& c) { return !c->closing && c->address == address; }));
  }

  void admit(const ClientPtr& c, bool holder = false) {
    c->counted = true, c->holder = holder;
    ++accepted;
    // Without a token anyone here may drive the server, and every client is waited for;
    // with one, a client must show it to hold the source back (the `lossless` command).
    c->lossless = waits && opt.token.empty();
    c->queue.push_back(hello);
    write(c);
    if (accepted >= opt.wait_for_clients) {
      std::lock_guard<std::mutex> lock(start_mutex);
      start_allowed = true;
      start_wake.notify_all();
    }
  }

  void refuse(const ClientPtr& c, const std::string& why) {
    ++refused_clients;
    end_client(c, proto::EndInfo{why});
  }

  // Nothing is sent before the token: the hello names the source, the stream is the lab's.
  // Pending clients are bounded like admitted ones: beyond max_clients, the oldest goes.
  void wait_for_auth(const ClientPtr& c) {
    c->pending = true;
    if (++pending > opt.max_clients)
      for (const ClientPtr& old : clients)
        if (old->pending) {
          refuse_pending(old);
          break;
        }
    c->handshake.expires_after(seconds(opt.handshake_s));
    c->handshake.async_wait([this, c](boost::system::error_code ec) {
      if (!ec && c->pending) refuse_pending(c);
    });
  }
  void refuse_pending(const ClientPtr& c) {
    leave_pending(c);
    refuse(c, needs_token(*c) ? "this server needs its token (auth) from beyond loopback" : too_many());
  }
  void leave_pending(const ClientPtr& c) {
    if (!c->pending) return;
    c->pending = false;
    --pending;
    c->handshake.cancel();
  }

  static bool is_auth(const json& j) {
    return j.is_object() && j.contains("command") && j["command"] == "auth";
  }
  // The one place a client's token is checked, in constant time.
  bool shows_token(const json& j) const {
    return !opt.token.empty() && j.is_object() && j.contains("token") && j["token"].is_string() &&
           tokens_equal(j["token"].get<std::string>(), opt.token);
  }

  // A pending client's frame: the token, or it is refused.
  void authenticate(const ClientPtr& c, const json& j) {
    if (!is_auth(j) || !shows_token(j)) return refuse_pending(c);
    leave_pending(c);
    if (accepted < opt.max_clients + opt.reserved_clients) admit(c, true);
    else refuse(c, too_many());
  }

  void read(const ClientPtr& c) {
    c->socket.async_read_some(asio::buffer(c->read_buffer), [this, c](boost::system::error_code ec, std::size_t n) {
      if (ec) return drop_client(c);  // EOF or RST, mid-frame or not: a partial frame is dropped with it
      if (!c->socket.is_open()) return;
      c->decoder.feed(c->read_buffer.data(), n);
      proto::Frame f;
      while (!c->closing && c->decoder.next(f)) {
        if (f.type == proto::FrameType::Control) {
          const json j = proto::parse_json(std::string(f.payload.begin(), f.payload.end()));
          if (c->pending) {
            authenticate(c, j);
          } else if (is_auth(j)) {  // admitted already (a free anonymous slot): the token counts, unanswered
            c->holder |= shows_token(j);
          } else {
            ++c->pending_replies;
            enqueue(c, json_frame(proto::FrameType::Reply, control(c, j)));
          }
        } else {
          ++c->unexpected;  // well-formed, but not a frame a client may send
        }
      }
      if (c->closing) return;  // refused: its end frame is on its way
      malformed_total += c->malformed() - c->counted_malformed;
      c->counted_malformed = c->malformed();
      if (c->decoder.oversized() > 0 || c->malformed() >= kMaxMalformedPerClient) {
        // Not a client of this protocol: closed at once, without an end frame it may never read.
        ++closed_clients;
        return drop_client(c);
      }
      if (c->pending_replies >= kMaxPendingReplies) {
        c->read_paused = true;  // write() resumes reading once the replies drain
        return;
      }
      read(c);
    });
  }

  json control(const ClientPtr& c, const json& j) {
    if (!j.is_object() || !j.contains("command") || !j["command"].is_string())
      return {{"ok", false}, {"error", "a control frame must be a JSON object with a string 'command'"}};
    const std::string cmd = j["command"];
    if (cmd == "status") return json::parse(status_now().json());
    if (cmd == "lossy") return set_lossless(c, false);
    if (cmd != "start" && cmd != "stop" && cmd != "trigger" && cmd != "lossless")
      return {{"ok", false}, {"error", fmt::format("unknown command '{}' (status, start, stop, trigger, lossless, lossy)", cmd)}};
    if (!opt.token.empty() && !shows_token(j))
      return {{"ok", false}, {"error", fmt::format("'{}' needs the server's token", cmd)}};
    if (cmd == "lossless") return set_lossless(c, true);
    if (cmd == "trigger") {
      if (!source->trigger()) return {{"ok", false}, {"error", "the source cannot be triggered now: " + source->status()}};
      broadcast(json_frame(proto::FrameType::Notice, {{"event", "source"}, {"state", "triggered"}}));
      return {{"ok", true}};
    }
    streaming = cmd == "start";
    broadcast(json_frame(proto::FrameType::Notice, {{"event", "streaming"}, {"state", cmd == "start" ? "started" : "stopped"}}));
    return {{"ok", true}};
  }

  json set_lossless(const ClientPtr& c, bool lossless) {
    c->lossless = lossless;
    update_backlog();
    // A device cannot wait: the answer says so rather than promise what it cannot keep.
    return {{"ok", true}, {"lossless", lossless && waits}, {"source_waits", waits}};
  }

  // The network thread, whenever a lossless queue may have shrunk or grown; wakes the
  // acquisition if it waits.
  void update_backlog() {
    if (!waits) return;
    std::size_t longest = 0;
    for (const ClientPtr& c : clients)
      if (c->lossless && !c->closing) longest = std::max(longest, c->queue.size());
    lossless_backlog = longest;
    std::lock_guard<std::mutex> lock(start_mutex);
    start_wake.notify_all();
  }

  void enqueue(const ClientPtr& c, FramePtr frame) {
    c->queue.push_back(std::move(frame));
    write(c);
  }
  // A client whose queue is full (it does not read) misses the notice: any client could
  // otherwise grow every other client's queue by sending commands.
  void broadcast(const FramePtr& frame) {
    for (const ClientPtr& c : clients)
      if (c->counted && !c->closing && c->queue.size() < opt.client_queue_blocks) enqueue(c, frame);
  }

  void distribute(const FramePtr& frame, std::uint32_t num_samples) {
    --posted;
    posted_bytes -= frame->size();
    for (const ClientPtr& c : clients) {
      if (c->closing || !c->counted) continue;  // pending: nothing before the token
      // A lossless client's queue holds at most client_queue_blocks blocks (the acquisition
      // waits) and the few notices and replies beside them: it is never dropped from.
      if (c->queue.size() >= opt.client_queue_blocks && !(waits && c->lossless)) {
        ++c->dropped;
        ++c->unreported_blocks;
        c->unreported_samples += num_samples;
        continue;
      }
      if (c->queue.size() < opt.client_queue_blocks / 2 + 1) report_drops(c);
      enqueue(c, frame);
    }
    update_backlog();
  }

  // Tells the client what it missed, before the next frame it does get.
  void report_drops(const ClientPtr& c) {
    if (!c->unreported_blocks) return;
    c->queue.push_back(json_frame(proto::FrameType::Notice, {{"event", "dropped"}, {"blocks", c->unreported_blocks},
                                                              {"samples", c->unreported_samples}, {"total_blocks", c->dropped}}));
    c->unreported_blocks = c->unreported_samples = 0;
  }

  void write(const ClientPtr& c) {
    if (!c->in_flight.empty() || c->queue.empty() || !c->socket.is_open()) return;
    std::vector<asio::const_buffer> buffers;
    while (!c->queue.empty() && c->in_flight.size() < kWriteBatch) {
      c->in_flight.push_back(std::move(c->queue.front()));
      c->queue.pop_front();
      buffers.push_back(asio::buffer(*c->in_flight.back()));
    }
    c->write_started = std::chrono::steady_clock::now();
    asio::async_write(c->socket, buffers, [this, c](boost::system::error_code ec, std::size_t n) {
      c->written_bytes += n;
      for (const FramePtr& f : c->in_flight) {
        if (f->size() <= proto::kHeaderBytes) continue;
        if ((*f)[6] == std::uint8_t(proto::FrameType::Data)) ++c->sent;
        if ((*f)[6] == std::uint8_t(proto::FrameType::Reply) && c->pending_replies > 0) --c->pending_replies;
      }
      c->in_flight.clear();
      if (ec) return drop_client(c);
      if (c->closing && c->queue.empty()) return drop_client(c);
      if (c->read_paused && c->pending_replies < kMaxPendingReplies / 2) {
        c->read_paused = false;
        read(c);
      }
      write(c);
      update_backlog();
    });
  }

  void end_client(const ClientPtr& c, const proto::EndInfo& end) {
    c->closing = true;
    report_drops(c);
    c->queue.push_back(std::make_shared<const std::vector<std::uint8_t>>(proto::encode_json(proto::FrameType::End, proto::end_json(end))));
    write(c);
  }

  void drop_client(const ClientPtr& c) {
    if (c->counted) c->counted = false, --accepted;
    leave_pending(c);
    boost::system::error_code ec;
    c->socket.shutdown(tcp::socket::shutdown_both, ec);
    c->socket.close(ec);
    clients.remove(c);
    update_backlog();
    if (ended && clients.empty()) end_timer.cancel();
  }

  void end_stream(const proto::EndInfo& end) {
    ended = true;
    end_info = end;
    acceptor.close();
    accept_timer.cancel();
    idle_timer.cancel();
    for (const ClientPtr& c : std::list<ClientPtr>(clients)) {
      c->written_at_tick = c->written_bytes;
      if (c->closing) continue;  // refused already
      if (c->pending) leave_pending(c);
      end_client(c, end);
    }
    end_grace();
  }

  // A client whose write has not completed for idle_timeout_s takes nothing: closed, so that
  // sockets connected and never read do not hold slots (or a replay) for ever.
  void idle_sweep() {
    const auto period = std::clamp(seconds(opt.idle_timeout_s / 4), seconds(0.01), seconds(1.0));
    idle_timer.expires_after(period);
    idle_timer.async_wait([this](boost::system::error_code ec) {
      if (ec || ended) return;
      const auto stalled_since = std::chrono::steady_clock::now() - seconds(opt.idle_timeout_s);
      for (const ClientPtr& c : std::list<ClientPtr>(clients))
        if (!c->in_flight.empty() && c->write_started < stalled_since) {
          ++idle_clients;
          drop_client(c);
        }
      idle_sweep();
    });
  }

  // Every kEndGrace, the clients that took nothing since the last look are closed.
  void end_grace() {
    if (clients.empty()) return;
    end_timer.expires_after(kEndGrace);
    end_timer.async_wait([this](boost::system::error_code ec) {
      if (ec) return;  // cancelled: the last client is gone
      for (const ClientPtr& c : std::list<ClientPtr>(clients))
        if (c->written_bytes == c->written_at_tick) drop_client(c);
        else c->written_at_tick = c->written_bytes;
      end_grace();
    });
  }

  void acquire() {
    {
      std::unique_lock<std::mutex> lock(start_mutex);
      start_wake.wait(lock, [this] { return start_allowed || stop_requested; });
    }
    proto::EndInfo end;
    end.has_counts = true;
    std::string error;
    try {
      Block block;
      while (source->next(block)) {
        ++blocks;
        samples += block.num_samples;
        end.end_index = block.first_index + block.num_samples;
        end.end_sequence = block.sequence + 1;
        if (block.restart_gap)  // posted before the block: clients hear of it before they see the gap
          asio::post(io, [this, gap = block.restart_gap, at = block.first_index] {
            broadcast(json_frame(proto::FrameType::Notice, {{"event", "source"}, {"state", "restarted"},
                                                             {"first_index", at}, {"missing_samples", gap}}));
          });
        if (!streaming) {
          ++discarded;
          continue;
        }
        if (waits) wait_for_lossless();
        auto frame = std::make_shared<const std::vector<std::uint8_t>>(proto::encode_data(source->info(), block));
        // Bounded in bytes, not frames: blocks of a wide card are large (docs/protocol.md).
        if (posted_bytes + frame->size() > opt.network_queue_bytes) {
          ++overload;
          continue;
        }
        ++posted;
        posted_bytes += frame->size();
        asio::post(io, [this, frame, n = block.num_samples] { distribute(frame, n); });
      }
    } catch (const std::exception& e) {
      error = e.what();
    }
    // Told as it ends: the source's state now, not as it was at the start.
    end.samples = samples;
    end.failed = !error.empty();
    end.reason = end.failed ? "source failed: " + error : (stopping() ? "the server stopped: " : "the source ended: ") + source->status();
    asio::post(io, [this, end, error] {
      source_error = error;
      end_stream(end);
    });
  }

  bool stopping() {
    std::lock_guard<std::mutex> lock(start_mutex);
    return stop_requested;
  }

  void wait_for_lossless() {
    std::unique_lock<std::mutex> lock(start_mutex);
    start_wake.wait(lock, [this] { return posted + lossless_backlog < opt.client_queue_blocks || stop_requested; });
  }

  ServerStatus status_now() const {
    ServerStatus s;
    s.source = source->info().source;
    s.source_state = source->status();
    s.streaming = streaming;
    s.blocks = blocks;
    s.samples = samples;
    s.discarded_blocks = discarded;
    s.overload_blocks = overload;
    s.malformed_frames = malformed_total;
    s.closed_clients = closed_clients;
    s.refused_clients = refused_clients;
    s.idle_clients = idle_clients;
    s.pending_clients = pending;
    s.network_queue_bytes = posted_bytes;
    s.accept_errors = accept_errors;
    s.source_error = source_error;
    for (const ClientPtr& c : clients)
      if (c->counted) s.clients.push_back({c->peer, c->sent, c->dropped, c->malformed(), c->queue.size(), waits && c->lossless, c->holder});
    return s;
  }
};

Server::Server(std::unique_ptr<Source> source, const ServerOptions& opt) : impl_(std::make_unique<Impl>()) {
  opt.validate();
  Impl& m = *impl_;
  m.source = std::move(source);
  m.opt = opt;
  m.streaming = !opt.start_stopped;
  m.start_allowed = opt.wait_for_clients == 0;
  m.waits = !m.source->has_clock();
  m.hello = json_frame(proto::FrameType::Hello, json::parse(proto::hello_json(m.source->info())));
  const tcp::endpoint ep(asio::ip::make_address(opt.bind_address), opt.port);
  boost::system::error_code ec;
  m.acceptor.open(ep.protocol(), ec);
  if (!ec) m.acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) m.acceptor.bind(ep, ec);
  if (!ec) m.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw DataError(fmt::format("{}:{}", opt.bind_address, opt.port), "cannot listen: " + ec.message());
}

Server::~Server() {
  stop();
  if (impl_->acquisition.joinable()) impl_->acquisition.join();
}

unsigned short Server::port() const { return impl_->acceptor.local_endpoint().port(); }
const StreamInfo& Server::info() const { return impl_->source->info(); }

void Server::run() {
  Impl& m = *impl_;
  m.accept();
  m.idle_sweep();
  m.running = true;
  m.acquisition = std::thread([&m] { m.acquire(); });
  m.io.run();
  m.acquisition.join();
  m.running = false;
}

void Server::stop() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.start_mutex);
    m.stop_requested = true;
  }
  m.start_wake.notify_all();
  m.source->stop();
}

ServerStatus Server::status() const {
  Impl& m = *impl_;
  if (!m.running) return m.status_now();
  auto promise = std::make_shared<std::promise<ServerStatus>>();
  auto result = promise->get_future();
  asio::post(m.io, [&m, promise] { promise->set_value(m.status_now()); });
  // The network thread may have just ended (running turns false after it has): its status
  // is then the last one, read here.
  for (int waited_ms = 0; waited_ms < 2000; waited_ms += 10) {
    if (result.wait_for(std::chrono::milliseconds(10)) == std::future_status::ready) return result.get();
    if (!m.running) return m.status_now();
  }
  throw ProcessingError("server status: the network thread did not answer within 2 s");
}

}  // namespace radar::daq
