// A front end that restarts (power cycle, firmware reload) starts counting its sequence and
// first_index from 0 again: `radar serve --network` must keep its own stream going forward,
// and `radar record` must mark the break in the file (docs/daq.md, "Faults").
#include <catch2/catch.hpp>

#include <boost/asio.hpp>

#include <algorithm>
#include <cstring>
#include <thread>

#include "daq/network_source.h"
#include "daq/protocol.h"
#include "daq/recorder.h"
#include "tests/daq/daq_support.h"

using namespace radar;
using namespace radar::daq;
namespace proto = radar::daq::protocol;
namespace asio = boost::asio;
using asio::ip::tcp;

namespace {

constexpr std::uint32_t kBlock = 200;  // 1 ms at 200 kHz
constexpr int kBlocks = 20;
constexpr std::int64_t kT0 = 1'800'000'000'000'000'000;

StreamInfo front_end_stream() {
  StreamInfo info;
  info.recording = sim_recording_info(test::sample_scene(0.05, 41));
  info.recording.sample_type = SampleType::Float32;
  info.source = "fake front end";
  info.block_samples = kBlock;
  return info;
}

float sample_value(int connection, std::size_t i) { return float(connection * 1'000'000 + int(i)) * 1e-6f; }

// By default two connections, each counting from sequence 0 and index 0: the second is the
// front end after a restart, its clock 100 ms past the end of its last block before it.
// `leap` is added to the index of the first connection's blocks from block 10 on.
class RestartingFrontEnd {
 public:
  explicit RestartingFrontEnd(int connections = 2, std::uint64_t leap = 0)
      : connections_(connections), leap_(leap), acceptor_(io_, {asio::ip::make_address("127.0.0.1"), 0}),
        thread_([this] { serve(); }) {}
  ~RestartingFrontEnd() { thread_.join(); }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }

 private:
  void serve() {
    const StreamInfo info = front_end_stream();
    const std::size_t values = kBlock * info.num_receivers() * 2;
    for (int connection = 0; connection < connections_; ++connection) {
      tcp::socket s(io_);
      acceptor_.accept(s);
      asio::write(s, asio::buffer(proto::encode_json(proto::FrameType::Hello, proto::hello_json(info))));
      for (int seq = 0; seq < kBlocks; ++seq) {
        Block b;
        b.sequence = seq;
        b.first_index = std::uint64_t(seq) * kBlock + (seq >= 10 ? leap_ : 0);
        b.timestamp_ns = kT0 + (connection ? (kBlocks + 100) * 1'000'000ll : 0) + seq * 1'000'000ll;
        b.num_samples = kBlock;
        std::vector<float> v(values);
        for (std::size_t i = 0; i < values; ++i) v[i] = sample_value(connection, seq * values + i);
        b.samples.resize(values * 4);
        std::memcpy(b.samples.data(), v.data(), b.samples.size());
        boost::system::error_code ec;  // a recorder that ended the file closes early
        asio::write(s, asio::buffer(proto::encode_data(info, b)), ec);
        if (ec) break;
      }
      boost::system::error_code ec;
      if (connection == connections_ - 1)
        asio::write(s, asio::buffer(proto::encode_json(proto::FrameType::End, R"({"reason":"done"})")), ec);
      s.shutdown(tcp::socket::shutdown_send, ec);
      std::array<char, 256> drain;  // wait for the server to close its end
      while (!ec) s.read_some(asio::buffer(drain), ec);
    }
  }
  int connections_;
  std::uint64_t leap_;
  asio::io_context io_;
  tcp::acceptor acceptor_;
  std::thread thread_;
};

}  // namespace

TEST_CASE("Restart: a front end counting from 0 again is one gap in the server's stream and in the recording") {
  test::TempDir tmp;
  RestartingFrontEnd fe;
  ServerOptions sopt;
  sopt.wait_for_clients = 1;
  test::RunningServer srv(std::make_unique<NetworkSource>("127.0.0.1", fe.port()), sopt);
  RecorderOptions ro;
  ro.port = srv.port();
  ro.output = tmp.file("run.h5");
  ro.reconnect_s = 5;
  ro.command_line = "test";
  Recorder rec(ro);
  std::vector<std::string> lines;
  const RecorderSummary sum = rec.run([&](const std::string& l) { lines.push_back(l); });

  // The gap is the front end's clock: 100 ms between its last block and its first after
  // the restart, exactly 20000 samples at 200 kHz (the timestamps are whole milliseconds).
  CHECK(sum.gaps == 1);
  CHECK(sum.missing_samples == 20000);
  CHECK(std::any_of(lines.begin(), lines.end(),
                    [](const std::string& l) { return l.find("restarted its counting before stream index 24000") != std::string::npos; }));
  RecordingReader file(tmp.file("run.h5"));
  const std::size_t R = file.info().num_receivers();
  REQUIRE(file.info().gaps.size() == 1);
  CHECK(file.info().gaps[0].file_index == kBlocks * kBlock);
  CHECK(file.info().gaps[0].missing == 20000);
  REQUIRE(file.info().num_samples == 2 * kBlocks * kBlock + 20000);
  CHECK(file.info().stream_first_index == 0);
  // Both halves bit for bit as the front end sent them (float32 volts, stored raw).
  std::vector<double> v(std::size_t(kBlocks) * kBlock * R * 2);
  for (int connection = 0; connection < 2; ++connection) {
    file.read(connection ? kBlocks * kBlock + 20000 : 0, kBlocks * kBlock, v.data());
    for (std::size_t i = 0; i < v.size(); ++i) REQUIRE(v[i] == double(sample_value(connection, i)));
  }
}

TEST_CASE("Restart: an index that leaps beyond any loss ends the recording instead of filling the disk with zeros") {
  test::TempDir tmp;
  RestartingFrontEnd fake_server(1, 1ull << 50);  // a recorder reads anything speaking the protocol
  RecorderOptions ro;
  ro.port = fake_server.port();
  ro.output = tmp.file("run.h5");
  ro.reconnect_s = 5;
  ro.command_line = "test";
  const RecorderSummary sum = Recorder(ro).run([](const std::string&) {});
  CHECK_THAT(sum.end_reason, Catch::Contains("leapt 1125899906842624 samples ahead"));
  CHECK(sum.gaps == 0);
  RecordingReader file(tmp.file("run.h5"));
  CHECK(file.info().num_samples == 10 * kBlock);  // the blocks before the leap, and nothing else
  CHECK(file.info().gaps.empty());
}
