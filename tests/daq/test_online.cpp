#include <catch2/catch.hpp>

#include "daq/client.h"
#include "daq/server.h"
#include "daq/sources.h"
#include "libradar/process/online_recording.h"
#include "tests/daq/daq_support.h"

using namespace radar;
using namespace radar::daq;

namespace {

// A client feeding the online tracker until the stream's end, as `radar watch` does.
std::vector<OnlinePosition> track_stream(unsigned short port, std::vector<OnlineDrop>& drops) {
  StreamClient client("127.0.0.1", port);
  OnlineTracker tracker(OnlineTrackerOptions{}, client.info().recording);
  OnlineOutput out;
  std::vector<OnlinePosition> positions;
  std::vector<double> volts;
  Block block;
  std::string text;
  auto take = [&] {
    positions.insert(positions.end(), out.positions.begin(), out.positions.end());
    for (auto& d : out.finished) drops.push_back(std::move(d));
  };
  for (;;) {
    const auto ev = client.next(block, text, 10.0);
    if (ev == StreamClient::Event::Data) {
      volts.resize(std::size_t(block.num_samples) * client.info().num_receivers() * 2);
      to_volts(client.info(), block, volts.data());
      tracker.process(volts.data(), block.num_samples, out);
      take();
    } else if (ev != StreamClient::Event::Notice && ev != StreamClient::Event::Reply) {
      REQUIRE(ev == StreamClient::Event::End);  // a timeout or a lost connection is a failure here
      break;
    }
  }
  tracker.finish(out);
  take();
  return positions;
}

}  // namespace

TEST_CASE("Online: the streamed result equals the offline result of its recording") {
  SimOptions o = test::sample_scene(0.2, 401);
  o.release_time_s = 0.3;  // 50 ms for the trigger to learn the noise, 200 ms of rest held before the start
  o.duration_s += 0.41;    // and the rest that ends the drop
  test::TempDir tmp("radar-test-online");
  const std::string rec = tmp.file("drop.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  const OnlineRun offline = track_recording_online(rec, OnlineTrackerOptions{});
  REQUIRE(offline.drops.size() == 1);
  REQUIRE(offline.drops[0].tracked);
  for (std::size_t block : {997ul, 2000ul, 4096ul}) {
    INFO("server block " << block);
    ServerOptions so;
    so.wait_for_clients = 1;
    so.client_queue_blocks = 100000;  // an unpaced replay must not outrun the client: no block may be dropped
    test::RunningServer srv(std::make_unique<ReplaySource>(rec, block, false), so);
    std::vector<OnlineDrop> drops;
    const std::vector<OnlinePosition> streamed = track_stream(srv.port(), drops);
    REQUIRE(streamed.size() == offline.positions.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < streamed.size(); ++i)
      differ += streamed[i].index != offline.positions[i].index || streamed[i].position_m != offline.positions[i].position_m;
    CHECK(differ == 0);
    REQUIRE(drops.size() == 1);
    CHECK(drops[0].impact.speed_mps == offline.drops[0].impact.speed_mps);
  }
}
