// How a stream ends (docs/protocol.md, the end frame): the server counts what its source
// produced, so a recorder can tell a loss at the tail; a source that fails ends every stream
// as a failure, and the recording says so.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "daq/network_source.h"
#include "daq/protocol.h"
#include "daq/recorder.h"
#include "daq/sources.h"
#include "tests/daq/daq_support.h"
#include "tests/daq/frame_proxy.h"

using namespace radar;
using namespace radar::daq;
namespace proto = radar::daq::protocol;

namespace {

constexpr std::uint64_t kBlocks = 50, kBlockSamples = 2000;

std::unique_ptr<Source> fifty_blocks(std::uint64_t seed) {
  SimSourceOptions so;
  so.paced = false;
  so.block_samples = kBlockSamples;
  return std::make_unique<test::LimitedSource>(std::make_unique<SimSource>(test::sample_scene(0.05, seed), so, "sim"), kBlocks);
}


ServerOptions one_client() {
  ServerOptions o;
  o.wait_for_clients = 1;
  return o;
}

RecorderSummary record_from(unsigned short port, const std::string& path) {
  RecorderOptions o;
  o.port = port;
  o.output = path;
  o.reconnect_s = 0;
  o.command_line = "test";
  return Recorder(o).run([](const std::string&) {});
}

// Reads until the end frame; its JSON.
nlohmann::json end_of(StreamClient& c) {
  Block b;
  std::string text;
  for (;;) {
    const auto ev = c.next(b, text, 10);
    REQUIRE(ev != StreamClient::Event::Timeout);
    REQUIRE(ev != StreamClient::Event::Closed);
    if (ev == StreamClient::Event::End) return nlohmann::json::parse(text);
  }
}

}  // namespace

TEST_CASE("Stream end: the end frame counts what the source produced, told when it ends") {
  test::RunningServer srv(fifty_blocks(40), one_client());
  StreamClient c("127.0.0.1", srv.port());
  const nlohmann::json end = end_of(c);
  CHECK(end["failed"] == false);
  CHECK(end["end_index"] == kBlocks * kBlockSamples);
  CHECK(end["end_sequence"] == kBlocks);
  CHECK(end["samples"] == kBlocks * kBlockSamples);
  // The source's state at the end, not at the start (was "streamed 0.0 s").
  CHECK(end["reason"].get<std::string>().find("0 drops, 0.5 s streamed") != std::string::npos);
}

TEST_CASE("Stream end: a block lost at the tail is a gap at the end of the file, and the recording fails") {
  test::TempDir tmp;
  test::RunningServer srv(fifty_blocks(41), one_client());
  // The last block vanishes on the way: no later block can show it, only the end's count.
  test::FrameProxy proxy(srv.port(), [](proto::Frame& f) { return !(f.type == proto::FrameType::Data && f.sequence == kBlocks - 1); });
  const RecorderSummary sum = record_from(proxy.port(), tmp.file("run.h5"));
  CHECK(sum.gaps == 1);
  CHECK(sum.missing_samples == kBlockSamples);
  CHECK(sum.lost_samples());
  RecordingReader file(tmp.file("run.h5"));
  CHECK(file.info().num_samples == kBlocks * kBlockSamples);  // the tail keeps its place, as zeros
  REQUIRE(file.info().gaps.size() == 1);
  CHECK(file.info().gaps[0].file_index == (kBlocks - 1) * kBlockSamples);
  CHECK(file.info().gaps[0].missing == kBlockSamples);
}

TEST_CASE("Stream end: a sequence number that does not follow its samples is an error, not only a log line") {
  test::TempDir tmp;
  test::RunningServer srv(fifty_blocks(42), one_client());
  // From block 10 on the sequence skips one, the samples do not: a block lost that the
  // indices do not show, as a source that numbers blocks and samples apart might do.
  test::FrameProxy proxy(srv.port(), [](proto::Frame& f) {
    if (f.type == proto::FrameType::Data && f.sequence >= 10) ++f.sequence;
    if (f.type == proto::FrameType::End) {  // the end agrees with the renumbered stream
      auto j = nlohmann::json::parse(std::string(f.payload.begin(), f.payload.end()));
      j["end_sequence"] = j["end_sequence"].get<std::uint64_t>() + 1;
      const std::string text = j.dump();
      f.payload.assign(text.begin(), text.end());
    }
    return true;
  });
  const RecorderSummary sum = record_from(proxy.port(), tmp.file("run.h5"));
  CHECK(sum.sequence_errors == 1);
  CHECK(sum.gaps == 0);
  CHECK(sum.lost_samples());
}

TEST_CASE("Stream end: a source that fails leaves the recording incomplete, with the reason in the file") {
  test::TempDir tmp;
  SimSourceOptions so;
  so.paced = false;
  test::RunningServer srv(std::make_unique<test::FailingSource>(std::make_unique<SimSource>(test::sample_scene(0.05, 43), so, "sim"), 20),
                          one_client());
  const RecorderSummary sum = record_from(srv.port(), tmp.file("run.h5"));
  CHECK(sum.source_failed);
  CHECK(sum.lost_samples());
  CHECK(sum.end_reason == "source failed: /dev/comedi0: buffer overrun: samples were lost");
  RecordingReader file(tmp.file("run.h5"));
  CHECK(file.info().num_samples == 20 * kBlockSamples);  // everything before the failure
  CHECK_FALSE(file.info().complete);
  CHECK(file.info().incomplete_reason == sum.end_reason);
}

TEST_CASE("Stream end: a front end's failure fails the server that reads it, and reaches its clients") {
  SimSourceOptions so;
  so.paced = false;
  // The front end: a server of its own (it speaks the same protocol), whose card overruns.
  test::RunningServer front(std::make_unique<test::FailingSource>(std::make_unique<SimSource>(test::sample_scene(0.05, 44), so, "sim"), 20),
                            one_client());
  test::RunningServer srv(std::make_unique<NetworkSource>("127.0.0.1", front.port()), one_client());
  StreamClient c("127.0.0.1", srv.port());
  const nlohmann::json end = end_of(c);
  CHECK(end["failed"] == true);
  CHECK(end["reason"].get<std::string>().find("the front end failed: source failed: /dev/comedi0: buffer overrun") != std::string::npos);
  CHECK(end["end_index"] == 20 * kBlockSamples);
  CHECK(srv.server().status().source_error.find("buffer overrun") != std::string::npos);
}

TEST_CASE("Stream end: on a server with a token, a recorder reads lossless with it, and says so when refused") {
  test::TempDir tmp;
  for (const std::string token : {"wrong", "s3cret"}) {
    ServerOptions opt = one_client();
    opt.token = "s3cret";
    test::RunningServer srv(fifty_blocks(45), opt);
    RecorderOptions o;
    o.port = srv.port();
    o.output = tmp.file(token + ".h5");
    o.token = token;
    o.command_line = "test";
    std::vector<std::string> lines;
    const RecorderSummary sum = Recorder(o).run([&](const std::string& l) { lines.push_back(l); });
    CHECK_FALSE(sum.lost_samples());  // 50 blocks fit its queue either way
    const bool told = std::any_of(lines.begin(), lines.end(), [](const std::string& l) {
      return l.find("the server refused lossless reading: 'lossless' needs the server's token") != std::string::npos;
    });
    CHECK(told == (token == "wrong"));
  }
}
