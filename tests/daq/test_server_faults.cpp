// `radar serve` against peers that misbehave (docs/protocol.md, "Limits and faults"): each
// test keeps a well-behaved client reading a paced source beside the fault and checks that
// it sees every block in order, and that the source was never held back.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <cstring>

#include "daq/protocol.h"
#include "daq/sources.h"
#include "tests/daq/daq_support.h"
#include "tests/daq/net_faults.h"

using namespace radar;
using namespace radar::daq;
using json = nlohmann::json;
using boost::asio::ip::tcp;
namespace asio = boost::asio;
namespace proto = radar::daq::protocol;

namespace {

using test::paced_device;

// Reads `blocks` data blocks: every one must follow the previous (no gap, nothing dropped).
void expect_continuous(StreamClient& c, int blocks) {
  Block b;
  std::string text;
  std::uint64_t next = 0;
  bool first = true;
  for (int got = 0; got < blocks;) {
    const auto ev = c.next(b, text, 5.0);  // liveness: a paced block comes every 10 ms
    REQUIRE((ev == StreamClient::Event::Data || ev == StreamClient::Event::Notice));
    if (ev != StreamClient::Event::Data) continue;
    if (!first) REQUIRE(b.first_index == next);
    first = false;
    next = b.first_index + b.num_samples;
    ++got;
  }
}

std::string header_with_length(std::uint32_t bytes) {
  auto f = proto::encode_json(proto::FrameType::Control, "{}");
  std::memcpy(f.data() + 8, &bytes, 4);
  return std::string(f.begin(), f.begin() + proto::kHeaderBytes);
}

}  // namespace

TEST_CASE("Server faults: an oversized length field closes that client at once, the others and the source go on") {
  ServerOptions opt;
  test::RunningServer srv(paced_device(31), opt);
  StreamClient good("127.0.0.1", srv.port());
  asio::io_context io;
  // 4 GiB, 64 MiB (the data frame limit) and one byte over the control limit: a client
  // only ever sends control frames, so all three are refused from the header alone.
  for (const std::uint32_t bytes : {0xffffffffu, proto::kMaxPayloadBytes, proto::kMaxControlPayloadBytes + 1}) {
    auto s = test::connect_raw(io, srv.port());
    asio::write(s, asio::buffer(header_with_length(bytes)));
    CHECK(test::closed_within(s, 5.0));  // liveness bound, not a timing claim
  }
  const ServerStatus st = srv.server().status();
  CHECK(st.closed_clients == 3);
  CHECK(st.malformed_frames == 3);
  CHECK(st.clients.size() == 1);
  CHECK(st.overload_blocks == 0);
  expect_continuous(good, 50);
}

TEST_CASE("Server faults: corrupt frames are skipped and counted, the connection survives, 64 of them close it") {
  ServerOptions opt;
  test::RunningServer srv(paced_device(32), opt);
  StreamClient good("127.0.0.1", srv.port());
  asio::io_context io;
  const auto bad = test::corrupt_frame();
  {
    // 10 corrupt frames, then a good one: the decoder resynchronises at its magic.
    auto s = test::connect_raw(io, srv.port());
    for (int i = 0; i < 10; ++i) asio::write(s, asio::buffer(bad));
    const auto ok = proto::encode_json(proto::FrameType::Control, R"({"command":"status"})");
    asio::write(s, asio::buffer(ok));
    CHECK(test::eventually([&] { return srv.server().status().malformed_frames == 10; }));
    CHECK(srv.server().status().closed_clients == 0);
    test::reset(s);
  }
  {
    auto s = test::connect_raw(io, srv.port());
    for (int i = 0; i < 64; ++i) asio::write(s, asio::buffer(bad));
    CHECK(test::closed_within(s, 5.0));
  }
  CHECK(srv.server().status().closed_clients == 1);
  CHECK(srv.server().status().malformed_frames == 74);
  expect_continuous(good, 50);
}

TEST_CASE("Server faults: clients cut off mid-frame, by RST or FIN, reading or sending, are forgotten") {
  ServerOptions opt;
  test::RunningServer srv(paced_device(33), opt);
  StreamClient good("127.0.0.1", srv.port());
  asio::io_context io;
  const auto control = proto::encode_json(proto::FrameType::Control, R"({"command":"status"})");
  for (int i = 0; i < 20; ++i) {
    auto s = test::connect_raw(io, srv.port());
    if (i % 2 == 0) {
      // A data client: read part of the stream, so that the cut falls inside a frame the
      // server is writing.
      std::array<std::uint8_t, 3000> some;
      asio::read(s, asio::buffer(some));
    } else {
      asio::write(s, asio::buffer(control.data(), control.size() / 2));  // half a control frame
    }
    if (i % 4 < 2) test::reset(s);
    else s.close();
  }
  CHECK(test::eventually([&] { return srv.server().status().clients.size() == 1; }));
  CHECK(srv.server().status().malformed_frames == 0);  // a cut frame is not a malformed one
  CHECK(srv.server().status().overload_blocks == 0);
  expect_continuous(good, 50);
}

TEST_CASE("Server faults: 300 clients at once, half never reading: beyond max_clients refused, the rest served") {
  ServerOptions opt;
  opt.max_clients = 251;  // the good client and 250 of the crowd
  test::RunningServer srv(paced_device(34), opt);
  StreamClient good("127.0.0.1", srv.port());
  const std::uint64_t blocks_before = srv.server().status().blocks;
  test::Crowd crowd(srv.port(), 300, 2);
  // Liveness bounds: 300 connections take well under a second here.
  REQUIRE(test::eventually([&] { return crowd.hellos + crowd.ends + crowd.failed == 300; }, 30));
  CHECK(crowd.failed == 0);
  CHECK(crowd.hellos == 250);
  CHECK(crowd.ends == 50);  // told "too many clients", then closed
  CHECK(test::eventually([&] { return crowd.closed == 50; }));
  expect_continuous(good, 100);  // 1 s of the stream, every block, while the crowd is connected
  const ServerStatus st = srv.server().status();  // answers within its 2 s, or throws
  CHECK(st.refused_clients == 50);
  CHECK(st.clients.size() == 251);
  CHECK(st.overload_blocks == 0);
  CHECK(st.blocks >= blocks_before + 100);
  CHECK(crowd.data_frames > 0);
  // One more is refused with the reason, as a clean error, not a hang.
  CHECK_THROWS_WITH(daq::control("127.0.0.1", srv.port(), "status"), Catch::Contains("too many clients (at most 251)"));
}

TEST_CASE("Server faults: a client that sends commands and never reads cannot grow the server without bound") {
  ServerOptions opt;
  test::RunningServer srv(paced_device(35), opt);
  StreamClient good("127.0.0.1", srv.port());
  asio::io_context io;
  tcp::socket s(io);
  s.open(tcp::v4());
  // Small buffers on this side, so that the replies back up at once; the server's receive
  // buffer (autotuned, a few MB on loopback) is what the sender can still fill.
  s.set_option(asio::socket_base::receive_buffer_size(4096));
  s.set_option(asio::socket_base::send_buffer_size(4096));
  s.connect({asio::ip::make_address("127.0.0.1"), srv.port()});
  s.non_blocking(true);
  // 1M status commands (29 MB), never reading a reply: the server stops reading this client
  // after kMaxPendingReplies unsent replies, so TCP stops the sender long before the end.
  const auto one = proto::encode_json(proto::FrameType::Control, R"({"command":"status"})");
  std::size_t sent = 0;
  for (int i = 0; i < 1000000; ++i) {
    boost::system::error_code ec;
    const std::size_t n = s.write_some(asio::buffer(one), ec);
    if (ec) break;  // would block: the server holds back
    sent += n;
  }
  CHECK(sent < 1000000 * one.size());
  expect_continuous(good, 50);
  CHECK(srv.server().status().overload_blocks == 0);
}

TEST_CASE("Server faults: on loopback, start, stop and trigger need the token, status does not") {
  ServerOptions opt;
  opt.bind_address = "0.0.0.0";
  opt.token = "lab-token";
  test::RunningServer srv(paced_device(36), opt);
  for (const char* cmd : {"start", "stop", "trigger"}) {
    const json without = json::parse(daq::control("127.0.0.1", srv.port(), cmd));
    CHECK(without["ok"] == false);
    CHECK(without["error"].get<std::string>().find("token") != std::string::npos);
    CHECK(json::parse(daq::control("127.0.0.1", srv.port(), cmd, "wrong"))["ok"] == false);
  }
  CHECK(srv.server().status().streaming == true);  // nothing was stopped
  CHECK(json::parse(daq::control("127.0.0.1", srv.port(), "status"))["ok"] == true);
  CHECK(json::parse(daq::control("127.0.0.1", srv.port(), "stop", "lab-token"))["ok"] == true);
  CHECK(srv.server().status().streaming == false);
}
