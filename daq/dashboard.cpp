#include "daq/dashboard.h"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <fmt/format.h>
#include <unistd.h>

#include <ctime>
#include <deque>
#include <filesystem>
#include <list>
#include <mutex>
#include <thread>

#include "daq/auth.h"
#include "daq/client.h"
#include "daq/dashboard_command.h"
#include "daq/protocol.h"
#include "daq/recorder.h"
#include "daq/server.h"
#include "libradar/base/errors.h"

namespace radar::daq {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using json = nlohmann::json;
using Message = std::shared_ptr<const std::string>;

constexpr std::size_t kMaxQueuedTicks = 8;      // a viewer this far behind skips ticks (then gets the whole state)
constexpr std::size_t kMaxQueuedMessages = 64;  // replies too: a viewer that sends and never reads is closed
constexpr std::size_t kMaxCommandBytes = 4096;
constexpr auto kServerStatusPeriod = std::chrono::milliseconds(500);

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

std::string_view sv(beast::string_view s) { return {s.data(), s.size()}; }

std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

void DashboardOptions::validate() const {
  validate_bind("dashboard", bind_address, token);
  require(stream_port >= 1, "dashboard.stream_port", stream_port, "in [1, 65535]");
  require(refresh_s >= 0.01 && refresh_s <= 10, "dashboard.refresh_s", refresh_s, "in [0.01, 10] s");
  require(max_viewers >= 1 && max_viewers <= 256, "dashboard.max_viewers", double(max_viewers), "in [1, 256]");
  require(reserved_viewers <= 64, "dashboard.reserved_viewers", double(reserved_viewers), "in [0, 64]");
  require(max_per_address >= 1 && max_per_address <= 256, "dashboard.max_per_address", double(max_per_address), "in [1, 256]");
  require(handshake_s >= 0.05 && handshake_s <= 60, "dashboard.handshake_s", handshake_s, "in [0.05, 60] s");
  require(idle_timeout_s >= 0.1 && idle_timeout_s <= 3600, "dashboard.idle_timeout_s", idle_timeout_s, "in [0.1, 3600] s");
  if (!trust_loopback && token.empty())
    throw ConfigError("dashboard.token: required when loopback is not trusted (trust_loopback = false)");
  for (const std::string& h : allowed_hosts)
    if (host_name_of(h).empty()) throw ConfigError("dashboard.allowed_hosts: an empty name");
  if (record_dir.empty()) throw ConfigError("dashboard.record_dir: must name a directory");
  model.validate();
}

struct Dashboard::Impl {
  class Viewer;
  class HttpSession;
  // One connection's place among the limits, shared by its HTTP session and its viewer.
  struct Slot {
    Impl& d;
    std::string address;
    bool loopback = false;
    bool holder = false;  // a request of it showed the token
    bool fresh = true;    // no request yet: the oldest fresh one makes room for a newcomer
    std::function<void()> close;
    Slot(Impl& dash, std::string a) : d(dash), address(std::move(a)), loopback(is_loopback_address(address)) {
      d.slots.push_back(this);
    }
    ~Slot() { d.slots.remove(this); }
  };

  DashboardOptions opt;
  std::function<std::string()> server_status;
  std::vector<std::string> own_names;  // what a Host header may name
  std::list<Slot*> slots;  // the network thread's: every connection (before io: they outlive it)
  asio::io_context io;
  tcp::acceptor acceptor{io};
  asio::steady_timer tick_timer{io};
  std::list<std::shared_ptr<Viewer>> viewers;  // the network thread's
  std::thread net, stream;
  std::atomic<bool> stopping{false};
  json server_json;                            // the network thread's, refreshed every kServerStatusPeriod
  std::chrono::steady_clock::time_point server_json_at;

  std::mutex m;  // what follows: shared by the stream thread, the recorder's and the network thread
  std::unique_ptr<DashboardModel> model;
  std::string stream_error;
  std::deque<std::string> controls;  // for the stream server, sent by the stream thread
  json last_command;                 // the stream server's last reply
  std::unique_ptr<Recorder> recorder;
  std::thread recorder_thread;
  bool recording = false;
  std::string recording_file, recording_log;
  std::int64_t recording_started_ns = 0;
  json last_recording;

  Impl(const DashboardOptions& o, std::function<std::string()> status)
      : opt(o), server_status(std::move(status)), own_names(own_host_names(o.bind_address, o.allowed_hosts)) {}

  void run_stream();
  void tick();
  std::string refuse(const http::request<http::string_body>& req) const;
  std::string refuse_viewer(const http::request<http::string_body>& req, Slot& slot) const;
  bool room_for(const tcp::socket& s);
  json command(const std::string& text);
  json start_recording();
  json recording_json();
  void accept();
};

class Dashboard::Impl::Viewer : public std::enable_shared_from_this<Viewer> {
 public:
  Viewer(Impl& d, tcp::socket s, std::shared_ptr<Slot> slot) : d_(d), ws_(std::move(s)), slot_(std::move(slot)) {}
  bool needs_history = true;  // the next message must carry the whole state

  void accept(http::request<http::string_body> req) {
    // Pings at half the idle timeout, answered by any browser: what stays silent is gone.
    websocket::stream_base::timeout timeouts{};
    timeouts.handshake_timeout = seconds(d_.opt.handshake_s);
    timeouts.idle_timeout = seconds(d_.opt.idle_timeout_s);
    timeouts.keep_alive_pings = true;
    ws_.set_option(timeouts);
    ws_.read_message_max(kMaxCommandBytes);
    ws_.text(true);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->d_.viewers.push_back(self);
      self->read();
    });
  }
  // A tick is dropped when the viewer is behind: it then gets the whole state next time.
  void send(Message msg, bool tick) {
    if (tick && queue_.size() >= kMaxQueuedTicks) {
      needs_history = true;
      return;
    }
    if (queue_.size() >= kMaxQueuedMessages) return close();
    queue_.push_back(std::move(msg));
    if (queue_.size() == 1) write();
  }
  void close() {
    d_.viewers.remove(shared_from_this());
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

 private:
  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->close();
      const std::string text = beast::buffers_to_string(self->in_.data());
      self->in_.consume(self->in_.size());
      self->send(std::make_shared<const std::string>(self->d_.command(text).dump()), false);
      self->read();
    });
  }
  void write() {
    ws_.async_write(asio::buffer(*queue_.front()), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->close();
      self->queue_.pop_front();
      if (!self->queue_.empty()) self->write();
    });
  }
  Impl& d_;
  websocket::stream<beast::tcp_stream> ws_;
  std::shared_ptr<Slot> slot_;
  beast::flat_buffer in_;
  std::deque<Message> queue_;
};

class Dashboard::Impl::HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Impl& d, tcp::socket s) : d_(d), stream_(std::move(s)) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    slot_ = std::make_shared<Slot>(d, ec ? "?" : ep.address().to_string());
  }
  void read() {
    slot_->close = [w = weak_from_this()] {
      if (const auto self = w.lock()) self->stream_.close();
    };
    parser_.emplace();
    parser_->header_limit(8192);
    parser_->body_limit(kMaxCommandBytes);
    stream_.expires_after(seconds(d_.opt.handshake_s));
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->shutdown();  // closed, timed out, or not HTTP
      self->on_request(self->parser_->release());
    });
  }

 private:
  void on_request(http::request<http::string_body> req) {
    slot_->fresh = false;
    if (const std::string why = d_.refuse(req); !why.empty()) return respond(req, http::status::forbidden, "text/plain", why + "\n");
    if (const std::string why = d_.refuse_viewer(req, *slot_); !why.empty())
      return respond(req, why.rfind("too many", 0) == 0 ? http::status::service_unavailable : http::status::unauthorized,
                     "text/plain", why + "\n");
    const auto path = target_path(sv(req.target()));
    if (websocket::is_upgrade(req) && path == "/ws") {
      stream_.expires_never();
      return std::make_shared<Viewer>(d_, stream_.release_socket(), slot_)->accept(std::move(req));
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return respond(req, http::status::method_not_allowed, "text/plain", "only GET\n");
    if (path == "/" || path == "/index.html") {
      // The token of the address bar goes to a cookie: the page drops it from the address
      // (history.replaceState), and a reload still shows it.
      const std::string given = request_token(sv(req.target()), "", "");
      return respond(req, http::status::ok, "text/html; charset=utf-8", kDashboardPage,
                     !given.empty() && tokens_equal(given, d_.opt.token) ? percent_encoded(given) : "");
    }
    if (path != "/api/state")
      return respond(req, http::status::not_found, "text/plain", "not found: / (the page), /api/state (JSON), /ws (WebSocket)\n");
    std::unique_lock<std::mutex> lock(d_.m);
    json j = d_.model ? d_.model->full(unix_now_ns()) : json{{"type", "history"}, {"stream", nullptr}};
    j["recording"] = d_.recording_json();
    j["stream_error"] = d_.stream_error;
    lock.unlock();
    respond(req, http::status::ok, "application/json", j.dump());
  }
  void respond(const http::request<http::string_body>& req, http::status status, const char* type, std::string body,
               const std::string& cookie_token = "") {
    auto res = std::make_shared<http::response<http::string_body>>(status, req.version());
    res->set(http::field::server, "radar serve");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    if (!cookie_token.empty())
      res->set(http::field::set_cookie, "radar_token=" + cookie_token + "; Path=/; HttpOnly; SameSite=Strict");
    res->keep_alive(req.keep_alive() && status == http::status::ok);
    if (req.method() != http::verb::head) res->body() = std::move(body);
    res->prepare_payload();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec || res->need_eof()) return self->shutdown();
      self->read();
    });
  }
  void shutdown() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }
  Impl& d_;
  beast::tcp_stream stream_;
  std::shared_ptr<Slot> slot_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

// Another site's page in the lab's browser can reach the server too, on any bind: a DNS
// name of that site rebound to this machine's address. The Host must be one of this
// server's own names (or a loopback literal), and a request's Origin that Host, or its
// commands would be another site's.
std::string Dashboard::Impl::refuse(const http::request<http::string_body>& req) const {
  const std::string host(req[http::field::host]);
  const std::string name = host_name_of(host);
  if (!is_loopback_address(name) && !std::binary_search(own_names.begin(), own_names.end(), name))
    // The names themselves are not told: a stranger learns nothing of the machine.
    return fmt::format("Host '{}': this dashboard answers to its own names only (--allowed-host adds one)", host);
  const auto origin = req.find(http::field::origin);
  if (origin != req.end() && std::string(origin->value()) != "http://" + host && std::string(origin->value()) != "https://" + host)
    return fmt::format("Origin '{}': this dashboard is for its own page (http://{})", std::string(origin->value()), host);
  return {};
}

// The token, beyond loopback, for the page, its state and its WebSocket alike; and a slot.
std::string Dashboard::Impl::refuse_viewer(const http::request<http::string_body>& req, Slot& slot) const {
  if (!opt.token.empty() && !slot.holder) {
    const std::string given = request_token(sv(req.target()), sv(req[http::field::cookie]), sv(req[http::field::authorization]));
    slot.holder = !given.empty() && tokens_equal(given, opt.token);
  }
  if (!opt.token.empty() && !slot.holder && !(opt.trust_loopback && slot.loopback))
    return "this dashboard needs its token: open it once as http://HOST:PORT/?token=... (docs/dashboard.md)";
  // Connections yet to send a request do not count: the next newcomer evicts them (room_for).
  const auto anonymous = std::count_if(slots.begin(), slots.end(), [](const Slot* s) { return !s->holder && !s->fresh; });
  if (!slot.holder && std::size_t(anonymous) > opt.max_viewers)
    return fmt::format("too many viewers (at most {} without the token)", opt.max_viewers);
  return {};
}

// Whether a new connection may have a slot: beyond the limits, the oldest connection that has
// sent no request yet makes room, so that idle sockets cannot keep anyone out.
bool Dashboard::Impl::room_for(const tcp::socket& s) {
  beast::error_code ec;
  const std::string address = s.remote_endpoint(ec).address().to_string();
  if (ec) return false;
  if (!(opt.trust_loopback && is_loopback_address(address)) &&
      std::size_t(std::count_if(slots.begin(), slots.end(), [&](const Slot* x) { return x->address == address; })) >=
          opt.max_per_address)
    return false;
  if (slots.size() < opt.max_viewers + opt.reserved_viewers) return true;
  const auto oldest = std::find_if(slots.begin(), slots.end(), [](const Slot* x) { return x->fresh && x->close; });
  if (oldest == slots.end()) return false;
  (*oldest)->fresh = false;
  (*oldest)->close();
  return true;
}

void Dashboard::Impl::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (!acceptor.is_open()) return;
    if (!ec) {
      if (!room_for(socket)) socket.close(ec);  // refused: the others keep their share
      else std::make_shared<HttpSession>(*this, std::move(socket))->read();
    }
    accept();
  });
}

// The stream thread: a client of the stream server, as `radar watch` is; it reconnects
// after a lost connection and stops at the stream's end.
void Dashboard::Impl::run_stream() {
  Block block;
  std::string text;
  while (!stopping) {
    try {
      StreamClient client(opt.stream_host, opt.stream_port, 5.0, Reading::Lossy, opt.token);  // a viewer: never holds a replay back
      {
        std::lock_guard<std::mutex> lock(m);
        model = std::make_unique<DashboardModel>(opt.model, client.info(), client.peer());
        stream_error.clear();
      }
      for (;;) {
        std::deque<std::string> todo;
        {
          std::lock_guard<std::mutex> lock(m);
          todo.swap(controls);
        }
        for (const std::string& c : todo) client.send_control(c, opt.token);
        if (stopping) return;
        const auto ev = client.next(block, text, 0.05);
        std::lock_guard<std::mutex> lock(m);
        if (ev == StreamClient::Event::Data) {
          model->on_block(block);
        } else if (ev == StreamClient::Event::Notice) {
          const json j = protocol::parse_json(text);
          if (j.is_object() && j.value("event", "") == "dropped" && j.contains("blocks") && j["blocks"].is_number_unsigned())
            model->on_server_dropped(j["blocks"].get<std::uint64_t>());
        } else if (ev == StreamClient::Event::Reply) {
          last_command = protocol::parse_json(text);
        } else if (ev == StreamClient::Event::End) {
          const json j = protocol::parse_json(text);
          model->on_end(j.is_object() && j.contains("reason") && j["reason"].is_string() ? j["reason"].get<std::string>() : text);
          return;
        } else if (ev == StreamClient::Event::Closed) {
          model->on_end("connection lost");
          break;
        }
      }
    } catch (const ConfigError& e) {  // a stream the tracker cannot locate: trying again would not help
      std::lock_guard<std::mutex> lock(m);
      stream_error = e.what();
      return;
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(m);
      stream_error = e.what();
    }
    for (int i = 0; i < 10 && !stopping; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

json Dashboard::Impl::recording_json() {
  json j = {{"active", recording}, {"directory", opt.record_dir}, {"last", last_recording}};
  if (recording)
    j.update({{"file", recording_file}, {"seconds", 1e-9 * double(unix_now_ns() - recording_started_ns)}, {"log", recording_log}});
  return j;
}

json Dashboard::Impl::start_recording() {
  if (recording) return {{"ok", false}, {"error", "already recording to " + recording_file}};
  if (recorder_thread.joinable()) recorder_thread.join();  // the previous recording, already over
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  std::string path = (std::filesystem::path(opt.record_dir) / fmt::format("radar-{}.h5", stamp)).string();
  for (int n = 2; std::filesystem::exists(path); ++n)  // never overwrite: a second recording within the second
    path = (std::filesystem::path(opt.record_dir) / fmt::format("radar-{}-{}.h5", stamp, n)).string();
  RecorderOptions ro;
  ro.host = opt.stream_host, ro.port = opt.stream_port, ro.output = path;
  ro.token = opt.token;  // lossless on a server with a token too
  ro.command_line = "radar serve --dashboard: the page's Record button";
  recorder = std::make_unique<Recorder>(ro);
  recording = true, recording_file = path, recording_log.clear(), recording_started_ns = unix_now_ns();
  recorder_thread = std::thread([this, path] {
    RecorderSummary s;
    std::string error;
    try {
      s = recorder->run([this](const std::string& line) {
        std::lock_guard<std::mutex> lock(m);
        recording_log = line;
      });
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::lock_guard<std::mutex> lock(m);
    recording = false;
    last_recording = {{"file", path}, {"complete", error.empty() && !s.files.empty()}, {"samples", s.samples},
                      {"gaps", s.gaps}, {"missing_samples", s.missing_samples}, {"error", error}};
  });
  return {{"ok", true}, {"file", path}};
}

json Dashboard::Impl::command(const std::string& text) {
  const ViewerCommand c = check_viewer_command(text, opt.token);
  json reply = {{"type", "reply"}};
  if (c.command.empty()) {
    reply.update({{"ok", false}, {"error", c.error}});
    return reply;
  }
  const std::string& cmd = c.command;
  reply["command"] = cmd;
  if (stopping) {
    reply.update({{"ok", false}, {"error", "the server is stopping"}});
  } else if (!c.error.empty()) {
    reply.update({{"ok", false}, {"error", c.error}});
  } else {
    std::lock_guard<std::mutex> lock(m);
    if (cmd == "trigger") {
      controls.push_back("trigger");  // the stream server answers; its reply shows in the state
      reply["ok"] = true;
    } else if (cmd == "record_start") {
      try {
        reply.update(start_recording());
      } catch (const std::exception& e) {
        recording = false;
        reply.update({{"ok", false}, {"error", e.what()}});
      }
    } else if (!recording) {
      reply.update({{"ok", false}, {"error", "not recording"}});
    } else {
      recorder->stop();  // its thread closes the file and reports it in the state
      reply.update({{"ok", true}, {"file", recording_file}});
    }
  }
  return reply;
}

void Dashboard::Impl::tick() {
  const auto now = std::chrono::steady_clock::now();
  if (now - server_json_at >= kServerStatusPeriod) {
    server_json_at = now;
    try {
      server_json = json::parse(server_status());
    } catch (const std::exception& e) {
      server_json = {{"ok", false}, {"error", e.what()}};
    }
  }
  bool any_new = false;
  for (const auto& v : viewers) any_new |= v->needs_history;
  json t, full;
  {
    std::lock_guard<std::mutex> lock(m);
    const std::int64_t ns = unix_now_ns();
    t = model ? model->tick(ns) : json{{"type", "tick"}, {"stream", nullptr}};
    if (any_new) full = model ? model->full(ns) : json{{"type", "history"}, {"stream", nullptr}};
    const json common = {{"recording", recording_json()}, {"stream_error", stream_error},
                         {"server", server_json}, {"server_reply", last_command}, {"needs_token", !opt.token.empty()}};
    t.update(common);
    if (any_new) full.update(common);
  }
  const Message tick_msg = std::make_shared<const std::string>(t.dump());
  const Message full_msg = any_new ? std::make_shared<const std::string>(full.dump()) : nullptr;
  for (auto it = viewers.begin(); it != viewers.end();) {
    const auto v = *it++;  // send() may close the viewer, removing it from the list
    if (v->needs_history) {
      v->needs_history = false;
      v->send(full_msg, false);
    } else {
      v->send(tick_msg, true);
    }
  }
  tick_timer.expires_after(std::chrono::duration_cast<asio::steady_timer::duration>(std::chrono::duration<double>(opt.refresh_s)));
  tick_timer.async_wait([this](beast::error_code ec) {
    if (!ec) tick();
  });
}

Dashboard::Dashboard(const DashboardOptions& opt, std::function<std::string()> server_status)
    : impl_(std::make_unique<Impl>(opt, std::move(server_status))) {
  opt.validate();
  std::error_code fec;
  if (!std::filesystem::is_directory(opt.record_dir, fec) || ::access(opt.record_dir.c_str(), W_OK | X_OK) != 0)
    throw DataError(opt.record_dir, "the dashboard's recording directory does not exist or is not writable");
  Impl& d = *impl_;
  boost::system::error_code ec;
  const tcp::endpoint ep(asio::ip::make_address(opt.bind_address), opt.port);
  d.acceptor.open(ep.protocol(), ec);
  if (!ec) d.acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) d.acceptor.bind(ep, ec);
  if (!ec) d.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw DataError(fmt::format("{}:{}", opt.bind_address, opt.port), "dashboard: cannot listen: " + ec.message());
}

Dashboard::~Dashboard() { stop(); }

unsigned short Dashboard::port() const { return impl_->acceptor.local_endpoint().port(); }

void Dashboard::start() {
  Impl& d = *impl_;
  d.accept();
  d.tick();
  d.net = std::thread([&d] { d.io.run(); });
  d.stream = std::thread([&d] { d.run_stream(); });
}

void Dashboard::stop() {
  Impl& d = *impl_;
  if (d.stopping.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lock(d.m);
    if (d.recording) d.recorder->stop();
  }
  if (d.recorder_thread.joinable()) d.recorder_thread.join();
  if (d.stream.joinable()) d.stream.join();
  asio::post(d.io, [&d] {
    boost::system::error_code ec;
    d.acceptor.close(ec);
    d.tick_timer.cancel();
    while (!d.viewers.empty()) d.viewers.front()->close();
    d.io.stop();  // HTTP sessions waiting for a request go with the io_context
  });
  if (d.net.joinable()) d.net.join();
}

}  // namespace radar::daq
