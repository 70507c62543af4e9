#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <thread>

#include "daq/client.h"
#include "daq/protocol.h"
#include "daq/server.h"
#include "daq/sources.h"
#include "tests/daq/daq_support.h"

using namespace radar;
using namespace radar::daq;
using json = nlohmann::json;

TEST_CASE("Server: every client gets the hello, then every block in order, then the end") {
  const SimOptions scene = test::sample_scene(0.05, 2);
  SimSourceOptions so;
  so.paced = false;
  ServerOptions opt;
  opt.wait_for_clients = 2;
  test::RunningServer srv(std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(scene, so, "sim"), 300), opt);
  StreamClient a("127.0.0.1", srv.port()), b("127.0.0.1", srv.port());
  CHECK(a.info().num_receivers() == 3);
  CHECK(a.info().source == "sim");
  const test::Received ra = test::receive_all(a), rb = test::receive_all(b);
  for (const test::Received* r : {&ra, &rb}) {
    CHECK(r->ended);
    CHECK(r->gaps == 0);
    CHECK(r->dropped_reported == 0);
  }
  CHECK(ra.blocks == 300);
  CHECK(ra.last_sequence == 299);
  CHECK(rb.last_sequence == 299);
  CHECK(ra.checksum_of_tail(rb));
}

TEST_CASE("Server: a source that fails ends every stream with its error, which the status keeps") {
  SimSourceOptions so;
  so.paced = false;
  ServerOptions opt;
  opt.wait_for_clients = 1;
  test::RunningServer srv(std::make_unique<test::FailingSource>(std::make_unique<SimSource>(test::sample_scene(0.05, 2), so, "sim"), 20), opt);
  StreamClient c("127.0.0.1", srv.port());
  Block b;
  std::string text;
  std::uint64_t blocks = 0;
  StreamClient::Event ev;
  while ((ev = c.next(b, text, 10)) == StreamClient::Event::Data || ev == StreamClient::Event::Notice) blocks += ev == StreamClient::Event::Data;
  REQUIRE(ev == StreamClient::Event::End);
  CHECK(blocks == 20);  // every block before the failure
  CHECK(json::parse(text)["reason"] == "source failed: /dev/comedi0: buffer overrun: samples were lost");
  CHECK(srv.server().status().source_error == "/dev/comedi0: buffer overrun: samples were lost");
}

TEST_CASE("Server: a device's slow client is told what it missed, the others and the source never wait") {
  const SimOptions scene = test::sample_scene(0.05, 2);
  SimSourceOptions so;
  so.paced = false;
  ServerOptions opt;
  // The fast reader's slack: 0.26 s. The slow one overflows it in 0.34 s, and drains it in 1 s
  // after the end, within the server's 2 s of grace.
  opt.client_queue_blocks = 128;
  opt.wait_for_clients = 2;
  const std::uint64_t total = 1000;  // 10 s of samples in 2 s: 5x real time
  test::RunningServer srv(std::make_unique<test::PacedSource>(
                              std::make_unique<test::DeviceSource>(std::make_unique<SimSource>(scene, so, "sim")), total,
                              std::chrono::microseconds(2000)),
                          opt);
  StreamClient fast("127.0.0.1", srv.port()), slow("127.0.0.1", srv.port());
  std::thread fast_reader([&] {
    const test::Received r = test::receive_all(fast);
    CHECK(r.ended);
    CHECK(r.gaps == 0);
    CHECK(r.blocks == total);
  });
  const test::Received r = test::receive_all(slow, 0.008);  // 8 ms a block: 4x too slow
  fast_reader.join();
  CHECK(r.ended);
  CHECK(r.dropped_reported > 0);
  CHECK(r.gaps > 0);  // the drops show as sequence gaps, as the notices said
  CHECK(r.blocks + r.dropped_reported == total);
}

TEST_CASE("Server: control commands, the token, and malformed frames") {
  const SimOptions scene = test::sample_scene(0.05, 2);
  ServerOptions opt;
  opt.token = "s3cret";
  test::RunningServer srv(std::make_unique<SimSource>(scene, SimSourceOptions{}, "sim"), opt);
  const json status = json::parse(control("127.0.0.1", srv.port(), "status"));
  CHECK(status["ok"] == true);
  CHECK(status["source"] == "sim");
  const json refused = json::parse(control("127.0.0.1", srv.port(), "trigger"));
  CHECK(refused["ok"] == false);
  CHECK(refused["error"].get<std::string>().find("token") != std::string::npos);
  CHECK(json::parse(control("127.0.0.1", srv.port(), "trigger", "s3cret"))["ok"] == true);
  CHECK(json::parse(control("127.0.0.1", srv.port(), "fly"))["error"].get<std::string>().find("unknown command") !=
        std::string::npos);
  CHECK(json::parse(control("127.0.0.1", srv.port(), "stop", "s3cret"))["ok"] == true);
  CHECK(srv.server().status().streaming == false);

  // Garbage and a frame of a type clients may not send: both counted, the server carries on.
  test::send_raw("127.0.0.1", srv.port(), "this is not a frame at all, but it is long enough");
  const auto data = protocol::encode_json(protocol::FrameType::Data, "{}");
  test::send_raw("127.0.0.1", srv.port(), std::string(data.begin(), data.end()));
  for (int i = 0; i < 100 && srv.server().status().malformed_frames < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  CHECK(srv.server().status().malformed_frames == 2);
  CHECK(json::parse(control("127.0.0.1", srv.port(), "status"))["ok"] == true);
}

TEST_CASE("Server: binding beyond loopback without a token is refused") {
  const SimOptions scene = test::sample_scene(0.05, 2);
  ServerOptions opt;
  opt.bind_address = "0.0.0.0";
  CHECK_THROWS_WITH(Server(std::make_unique<SimSource>(scene, SimSourceOptions{}, "sim"), opt),
                    Catch::Contains("serve.token"));
  opt.bind_address = "localhost";
  CHECK_THROWS_WITH(Server(std::make_unique<SimSource>(scene, SimSourceOptions{}, "sim"), opt),
                    Catch::Contains("serve.bind_address = 'localhost'"));
}

TEST_CASE("Server: a source without a clock waits for its slowest lossless reader, and a lossy one still drops") {
  const SimOptions scene = test::sample_scene(0.05, 3);
  SimSourceOptions so;
  so.paced = false;  // as fast as it goes: only the readers hold it back
  ServerOptions opt;
  opt.client_queue_blocks = 8;  // small, so that the slow readers are behind at once
  opt.wait_for_clients = 3;
  const std::uint64_t total = 300;
  test::RunningServer srv(std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(scene, so, "sim"), total), opt);
  // Without a token every client is lossless unless it says otherwise.
  StreamClient fast("127.0.0.1", srv.port()), slow("127.0.0.1", srv.port());
  StreamClient viewer("127.0.0.1", srv.port(), 5.0, Reading::Lossy);
  test::Received rf, rv;
  std::thread fast_reader([&] { rf = test::receive_all(fast); });
  std::thread viewer_reader([&] { rv = test::receive_all(viewer, 0.004); });
  const test::Received rs = test::receive_all(slow, 0.002);  // 2 ms a block: the pace of the whole stream
  fast_reader.join();
  viewer_reader.join();
  for (const test::Received* r : {static_cast<const test::Received*>(&rf), &rs}) {
    CHECK(r->ended);
    CHECK(r->blocks == total);
    CHECK(r->gaps == 0);
    CHECK(r->dropped_reported == 0);
  }
  CHECK(rf.checksum_of_tail(rs));
  // The viewer, twice as slow as the slow reader, cannot keep a queue of 8 blocks filled at
  // its pace for 300 blocks: it loses some, and is told.
  CHECK(rv.dropped_reported > 0);
  CHECK(rv.blocks + rv.dropped_reported == total);
  CHECK(srv.server().status().overload_blocks == 0);
}

TEST_CASE("Server: with a token, reading lossless needs it, and a device never waits whatever a client asks") {
  const SimSourceOptions so;  // paced: light, nothing here needs its blocks
  ServerOptions opt;
  opt.token = "s3cret";
  test::RunningServer srv(std::make_unique<SimSource>(test::sample_scene(0.05, 4), so, "sim"), opt);
  const json without = json::parse(daq::control("127.0.0.1", srv.port(), "lossless"));
  CHECK(without["ok"] == false);
  CHECK(without["error"].get<std::string>().find("token") != std::string::npos);
  const json with = json::parse(daq::control("127.0.0.1", srv.port(), "lossless", "s3cret"));
  CHECK(with["ok"] == true);
  CHECK(with["lossless"] == true);
  CHECK(json::parse(daq::control("127.0.0.1", srv.port(), "lossy"))["lossless"] == false);  // never needs it
  test::RunningServer device(std::make_unique<test::DeviceSource>(std::make_unique<SimSource>(test::sample_scene(0.05, 4), so, "sim")),
                             ServerOptions{});
  const json asked = json::parse(daq::control("127.0.0.1", device.port(), "lossless"));
  CHECK(asked["ok"] == true);
  CHECK(asked["lossless"] == false);
  CHECK(asked["source_waits"] == false);
}
