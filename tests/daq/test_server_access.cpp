// Who may use `radar serve` (docs/protocol.md, "Who may connect"; issue 20, items 7, 8, 10):
// nothing beyond loopback without the token, idle sockets that cannot keep a token holder
// out, the queue towards the network thread bounded in bytes.
//
// "Beyond loopback" is exercised two ways: a server that does not trust loopback
// (trust_loopback = false: every peer is treated as one beyond it, the same code path), and
// where this machine has an address of its own beyond loopback, a real connection to it.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "daq/auth.h"
#include "daq/protocol.h"
#include "daq/sources.h"
#include "libradar/base/errors.h"
#include "tests/daq/daq_support.h"
#include "tests/daq/net_faults.h"

using namespace radar;
using namespace radar::daq;
using json = nlohmann::json;
using boost::asio::ip::tcp;
namespace asio = boost::asio;
namespace proto = radar::daq::protocol;

namespace {

using test::own_address;
using test::paced_device;

// Everything a raw connection that sends nothing receives until the server closes it.
std::vector<proto::Frame> frames_until_closed(const std::string& host, unsigned short port, double timeout_s) {
  asio::io_context io;
  tcp::socket s(io);
  s.connect({asio::ip::make_address(host), port});
  std::vector<std::uint8_t> bytes;
  REQUIRE(test::closed_within(s, timeout_s, &bytes));
  proto::FrameDecoder d;
  d.feed(bytes.data(), bytes.size());
  std::vector<proto::Frame> frames;
  for (proto::Frame f; d.next(f);) frames.push_back(f);
  return frames;
}

// Nothing without the token from `host`: no hello, no status, no stream; all with it.
void check_needs_token(const std::string& host, unsigned short port, test::RunningServer& srv, double handshake_s) {
  CHECK_THROWS_WITH(daq::control(host, port, "status"), Catch::Contains("needs its token"));
  CHECK_THROWS_WITH(daq::control(host, port, "status", "lab-tokeN"), Catch::Contains("needs its token"));
  CHECK_THROWS_WITH(StreamClient(host, port), Catch::Contains("needs its token"));
  // A client that says nothing gets nothing but the refusal, once the handshake is over.
  const auto t0 = std::chrono::steady_clock::now();
  const auto frames = frames_until_closed(host, port, handshake_s + 3);  // liveness bound
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  REQUIRE(frames.size() == 1);
  CHECK(frames[0].type == proto::FrameType::End);
  CHECK(waited >= handshake_s * 0.9);  // the timer's own resolution is far below 10 %
  CHECK(json::parse(daq::control(host, port, "status", "lab-token"))["ok"] == true);
  StreamClient holder(host, port, 5.0, Reading::Default, "lab-token");
  Block b;
  std::string text;
  CHECK(holder.next(b, text, 5.0) == StreamClient::Event::Data);
  CHECK(srv.server().status().refused_clients >= 4);
}

}  // namespace

TEST_CASE("Server access: tokens are compared in full, and read from a flag, a file or the environment") {
  CHECK(tokens_equal("lab-token", "lab-token"));
  CHECK_FALSE(tokens_equal("lab-toke", "lab-token"));   // a prefix
  CHECK_FALSE(tokens_equal("lab-token!", "lab-token"));  // longer
  CHECK_FALSE(tokens_equal("", "lab-token"));
  CHECK_FALSE(tokens_equal("Lab-token", "lab-token"));  // the first byte differs
  const auto dir = std::filesystem::temp_directory_path() / ("radar-token-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "token").string();
  std::ofstream(file) << "from-file  \nsecond line\n";
  std::filesystem::permissions(file, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  std::vector<std::string> warnings;
  ::setenv("RADAR_TOKEN", "from-env", 1);
  CHECK(resolve_token("from-flag", file, warnings) == "from-flag");
  CHECK(resolve_token("", file, warnings) == "from-file");  // the first line, trailing blanks dropped
  CHECK(warnings.empty());
  CHECK(resolve_token("", "", warnings) == "from-env");
  ::unsetenv("RADAR_TOKEN");
  CHECK(resolve_token("", "", warnings).empty());
  std::filesystem::permissions(file, std::filesystem::perms::others_read, std::filesystem::perm_options::add);
  resolve_token("", file, warnings);
  REQUIRE(warnings.size() == 1);
  CHECK(warnings[0].find("readable by group or others") != std::string::npos);
  CHECK_THROWS_WITH(resolve_token("", (dir / "missing").string(), warnings), Catch::Contains("--token-file"));
  std::ofstream(dir / "empty") << "\n";
  CHECK_THROWS_WITH(resolve_token("", (dir / "empty").string(), warnings), Catch::Contains("empty"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("Server access: beyond loopback, no hello, stream or status without the token") {
  ServerOptions opt;
  opt.token = "lab-token";
  opt.handshake_s = 0.3;
  SECTION("loopback not trusted: every peer is beyond it") {
    opt.trust_loopback = false;
    test::RunningServer srv(paced_device(41), opt);
    check_needs_token("127.0.0.1", srv.port(), srv, opt.handshake_s);
  }
  SECTION("this machine's own address beyond loopback") {
    const auto address = own_address();
    if (!address) {
      WARN("no IPv4 address beyond loopback here: the section above covers the path");
      return;
    }
    opt.bind_address = "0.0.0.0";
    test::RunningServer srv(paced_device(42), opt);
    check_needs_token(*address, srv.port(), srv, opt.handshake_s);
    // Loopback, trusted by default, reads and asks for status as before tokens were checked.
    CHECK(json::parse(daq::control("127.0.0.1", srv.port(), "status"))["ok"] == true);
  }
}

TEST_CASE("Server access: 40 idle sockets do not keep a token holder out") {
  ServerOptions opt;  // max_clients 32, reserved_clients 4
  opt.token = "lab-token";
  opt.handshake_s = 0.3;
  test::RunningServer srv(paced_device(43), opt);
  asio::io_context io;
  std::vector<tcp::socket> idle;
  for (int i = 0; i < 40; ++i) idle.push_back(test::connect_raw(io, srv.port()));
  REQUIRE(test::eventually([&] { return srv.server().status().clients.size() == 32; }));
  // An anonymous 41st is refused (after waiting the handshake for a token it never shows) ...
  CHECK_THROWS_WITH(daq::control("127.0.0.1", srv.port(), "status"), Catch::Contains("too many clients"));
  // ... a token holder gets a reserved slot and the stream, every block, lossless as record reads.
  StreamClient holder("127.0.0.1", srv.port(), 5.0, Reading::Lossless, "lab-token");
  test::Received r;
  Block b;
  std::string text;
  std::uint64_t next = 0, got = 0;
  while (got < 50) {
    const auto ev = holder.next(b, text, 5.0);  // liveness: a block comes every 10 ms
    REQUIRE(ev != StreamClient::Event::End);
    REQUIRE(ev != StreamClient::Event::Closed);
    REQUIRE(ev != StreamClient::Event::Timeout);
    if (ev != StreamClient::Event::Data) continue;
    if (got++ > 0) CHECK(b.first_index == next);
    next = b.first_index + b.num_samples;
  }
  CHECK(json::parse(daq::control("127.0.0.1", srv.port(), "status", "lab-token"))["ok"] == true);
}

TEST_CASE("Server access: a client that takes nothing is closed after the idle timeout") {
  ServerOptions opt;
  opt.idle_timeout_s = 0.3;
  SimOptions scene = test::sample_scene(0.05, 44);
  SimSourceOptions so;
  so.paced = false;  // its socket buffers fill at once
  so.block_samples = 2000;
  test::RunningServer srv(std::make_unique<test::DeviceSource>(std::make_unique<SimSource>(scene, so, "sim")), opt);
  asio::io_context io;
  tcp::socket stuck(io);
  stuck.open(tcp::v4());
  stuck.set_option(asio::socket_base::receive_buffer_size(4096));
  stuck.connect({asio::ip::make_address("127.0.0.1"), srv.port()});
  // Liveness: the buffers take well under a second to fill, then idle_timeout_s passes.
  CHECK(test::eventually([&] { return srv.server().status().idle_clients == 1; }, 10));
  CHECK(srv.server().status().clients.empty());
}

TEST_CASE("Server access: one address holds at most max_per_address connections") {
  ServerOptions opt;
  opt.token = "lab-token";
  opt.trust_loopback = false;  // loopback is then one address among others
  opt.max_per_address = 3;
  test::RunningServer srv(paced_device(45), opt);
  std::vector<std::unique_ptr<StreamClient>> kept;
  for (int i = 0; i < 3; ++i) kept.push_back(std::make_unique<StreamClient>("127.0.0.1", srv.port(), 5.0, Reading::Default, "lab-token"));
  CHECK_THROWS_WITH(StreamClient("127.0.0.1", srv.port(), 5.0, Reading::Default, "lab-token"),
                    Catch::Contains("too many connections from 127.0.0.1 (at most 3)"));
  kept.pop_back();
  CHECK(test::eventually([&] {
    try {
      StreamClient again("127.0.0.1", srv.port(), 5.0, Reading::Default, "lab-token");
      return true;
    } catch (const DataError&) {
      return false;  // the closed one may not be forgotten yet
    }
  }));
}

namespace {

// Big blocks as fast as it can, a device; status() holds the network thread while `slow`.
class SlowStatusSource : public test::DeviceSource {
 public:
  using DeviceSource::DeviceSource;
  std::string status() const override {
    if (slow) std::this_thread::sleep_for(std::chrono::milliseconds(500));
    return DeviceSource::status();
  }
  std::atomic<bool> slow{false};
};

}  // namespace

TEST_CASE("Server access: the queue towards the network thread is bounded in bytes, what exceeds it is dropped and counted") {
  SimOptions scene = test::sample_scene(0.05, 46);
  SimSourceOptions so;
  so.paced = false;
  so.block_samples = 20000;  // 3 receivers x I/Q: 240 kB or more a block
  auto source = std::make_unique<SlowStatusSource>(std::make_unique<SimSource>(scene, so, "sim"));
  SlowStatusSource* s = source.get();
  ServerOptions opt;
  opt.network_queue_bytes = std::size_t(1) << 20;  // four blocks or fewer
  test::RunningServer srv(std::move(source), opt);
  StreamClient reader("127.0.0.1", srv.port());
  s->slow = true;
  srv.server().status();  // the network thread is held for 0.5 s while the source runs on
  s->slow = false;
  const ServerStatus st = srv.server().status();
  // The old bound was 100 000 frames: never reached by this many blocks, so nothing dropped.
  CHECK(st.blocks < 100000);
  CHECK(st.overload_blocks > 0);
  CHECK(st.network_queue_bytes <= opt.network_queue_bytes);
  CHECK_THROWS_WITH([] {
    ServerOptions bad;
    bad.network_queue_bytes = 1000;
    bad.validate();
  }(), Catch::Contains("serve.network_queue_bytes"));
}
