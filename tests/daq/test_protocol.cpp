#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>
#include <zlib.h>

#include <cstring>
#include <random>

#include "daq/protocol.h"
#include "libradar/base/errors.h"
#include "tests/support.h"

using namespace radar;
using namespace radar::daq;
namespace proto = radar::daq::protocol;

namespace {

StreamInfo int16_stream() {
  StreamInfo info;
  const SimOptions o = test::sample_scene(0.2, 1);
  info.recording = sim_recording_info(o);
  info.recording.sample_type = SampleType::Int16;
  info.recording.scale = 3.0e-5;
  info.source = "test";
  info.block_samples = 100;
  return info;
}

Block counting_block(const StreamInfo& info, std::uint64_t seq, std::uint32_t n) {
  Block b;
  b.sequence = seq;
  b.first_index = seq * n;
  b.timestamp_ns = 1'700'000'000'000'000'000 + std::int64_t(seq);
  b.num_samples = n;
  b.samples.resize(n * info.bytes_per_sample());
  for (std::size_t i = 0; i < b.samples.size(); ++i) b.samples[i] = std::uint8_t(i * 7 + seq);
  return b;
}

}  // namespace

TEST_CASE("Protocol: a data frame round-trips bit for bit") {
  const StreamInfo info = int16_stream();
  const Block b = counting_block(info, 42, 100);
  const auto frame = proto::encode_data(info, b);
  CHECK(frame.size() == proto::kHeaderBytes + proto::kDataMetaBytes + b.samples.size() + proto::kTrailerBytes);
  proto::FrameDecoder dec;
  dec.feed(frame.data(), frame.size());
  proto::Frame f;
  REQUIRE(dec.next(f));
  CHECK(f.type == proto::FrameType::Data);
  Block back;
  proto::decode_data(info, f, back, "peer");
  CHECK(back.sequence == 42);
  CHECK(back.first_index == b.first_index);
  CHECK(back.timestamp_ns == b.timestamp_ns);
  CHECK(back.samples == b.samples);
  CHECK_FALSE(dec.next(f));
  CHECK(dec.malformed() == 0);
}

TEST_CASE("Protocol: frames split at every byte boundary decode the same") {
  const StreamInfo info = int16_stream();
  std::vector<std::uint8_t> wire;
  for (std::uint64_t s = 0; s < 3; ++s) {
    const auto f = proto::encode_data(info, counting_block(info, s, 10));
    wire.insert(wire.end(), f.begin(), f.end());
  }
  const auto hello = proto::encode_json(proto::FrameType::Hello, proto::hello_json(info));
  wire.insert(wire.end(), hello.begin(), hello.end());
  for (std::size_t step : {1, 7, 1000}) {
    proto::FrameDecoder dec;
    std::vector<proto::FrameType> types;
    proto::Frame f;
    for (std::size_t at = 0; at < wire.size(); at += step) {
      dec.feed(wire.data() + at, std::min(step, wire.size() - at));
      while (dec.next(f)) types.push_back(f.type);
    }
    CHECK(types.size() == 4);
    CHECK(types.back() == proto::FrameType::Hello);
    CHECK(dec.malformed() == 0);
  }
}

TEST_CASE("Protocol: corrupted frames are counted and the stream resynchronises") {
  const StreamInfo info = int16_stream();
  std::vector<std::uint8_t> good = proto::encode_data(info, counting_block(info, 1, 10));
  auto bad_crc = proto::encode_data(info, counting_block(info, 2, 10));
  bad_crc[proto::kHeaderBytes + 30] ^= 0x01;  // one flipped bit in the samples
  auto bad_version = proto::encode_data(info, counting_block(info, 3, 10));
  bad_version[4] = 9;
  std::vector<std::uint8_t> garbage = {'x', 'R', 'D', 'R', 0, 1, 2};
  std::vector<std::uint8_t> wire;
  for (const std::vector<std::uint8_t>* part : {&garbage, &bad_crc, &good, &bad_version, &good})
    wire.insert(wire.end(), part->begin(), part->end());
  proto::FrameDecoder dec;
  dec.feed(wire.data(), wire.size());
  proto::Frame f;
  int decoded = 0;
  while (dec.next(f)) {
    CHECK(f.sequence == 1);
    ++decoded;
  }
  CHECK(decoded == 2);
  CHECK(dec.malformed() == 3);  // the garbage, the flipped bit, the version
}

TEST_CASE("Protocol: the hello carries rates, geometry and scene") {
  const StreamInfo info = int16_stream();
  const StreamInfo back = proto::parse_hello(proto::hello_json(info), "peer");
  CHECK(back.recording.sample_rate_hz == info.recording.sample_rate_hz);
  CHECK(back.recording.sample_type == SampleType::Int16);
  CHECK(back.recording.scale == info.recording.scale);
  CHECK(back.block_samples == 100);
  REQUIRE(back.num_receivers() == info.num_receivers());
  CHECK(back.recording.geometry.rx[2] == info.recording.geometry.rx[2]);
  CHECK(back.recording.scene.bed_surface_z_m == info.recording.scene.bed_surface_z_m);
}

// docs/protocol.md: a peer may send a whole scene file; what only the simulator uses is ignored.
TEST_CASE("Protocol: the hello's setup is the set-up, and a scene file's simulation keys are ignored") {
  const StreamInfo info = int16_stream();
  nlohmann::json j = nlohmann::json::parse(proto::hello_json(info));
  for (const char* key : {"duration_s", "snr_db", "seed", "drag", "receivers"}) CHECK_FALSE(j["setup"].contains(key));
  j["setup"]["snr_db"] = "not read";
  j["setup"]["drag"] = {{"gamma_kg_per_m", -1}};
  const StreamInfo back = proto::parse_hello(j.dump(), "peer");
  CHECK(back.recording.geometry.rx == info.recording.geometry.rx);
  CHECK(back.recording.description == info.recording.description);
  j["setup"]["snr"] = 3;  // nobody's key: the setup parser names it
  CHECK_THROWS_WITH(proto::parse_hello(j.dump(), "peer"), Catch::Contains("hello setup: unknown key 'snr'"));
}

TEST_CASE("Protocol: bad hellos and mismatched data frames name what is wrong") {
  const StreamInfo info = int16_stream();
  CHECK_THROWS_WITH(proto::parse_hello("[1,2]", "fe"), Catch::Contains("not a JSON object"));
  CHECK_THROWS_WITH(proto::parse_hello(R"({"protocol_version": 3})", "fe"), Catch::Contains("protocol_version 3"));
  std::string j = proto::hello_json(info);
  j.replace(j.find("\"block_samples\":100"), 19, "\"block_samples\":0");
  CHECK_THROWS_WITH(proto::parse_hello(j, "fe"), Catch::Contains("block_samples = 0"));

  StreamInfo float_stream = info;
  float_stream.recording.sample_type = SampleType::Float32;
  const auto frame = proto::encode_data(float_stream, counting_block(float_stream, 0, 4));
  proto::FrameDecoder dec;
  dec.feed(frame.data(), frame.size());
  proto::Frame f;
  REQUIRE(dec.next(f));
  Block b;
  CHECK_THROWS_WITH(proto::decode_data(info, f, b, "fe"), Catch::Contains("sample type 2"));
}

TEST_CASE("Protocol: a length beyond the decoder's limit is refused from the header, before any payload") {
  const StreamInfo info = int16_stream();
  const auto good = proto::encode_data(info, counting_block(info, 1, 10));
  for (const std::uint32_t bytes : {0xffffffffu, proto::kMaxPayloadBytes + 1}) {
    auto big = good;
    std::memcpy(big.data() + 8, &bytes, 4);
    proto::FrameDecoder dec;
    dec.feed(big.data(), proto::kHeaderBytes);  // the header alone: no payload will ever come
    proto::Frame f;
    CHECK_FALSE(dec.next(f));
    CHECK(dec.malformed() == 1);
    CHECK(dec.oversized() == 1);
    CHECK(dec.buffered_bytes() < proto::kHeaderBytes);  // nothing kept waiting for 4 GiB
    dec.feed(good.data(), good.size());  // and the next frame decodes
    REQUIRE(dec.next(f));
    CHECK(f.sequence == 1);
  }
  // The server's decoder: a data frame is more than a client may send.
  proto::FrameDecoder control_only(proto::kMaxControlPayloadBytes);
  const auto large = proto::encode_data(info, counting_block(info, 2, 2000));
  control_only.feed(large.data(), large.size());
  proto::Frame f;
  CHECK_FALSE(control_only.next(f));
  CHECK(control_only.oversized() == 1);
}

TEST_CASE("Protocol: garbage, then a frame whose magic is split across reads, still decodes") {
  const StreamInfo info = int16_stream();
  const auto good = proto::encode_data(info, counting_block(info, 5, 10));
  std::vector<std::uint8_t> wire(40, 'x');  // no magic in it
  wire.insert(wire.end(), good.begin(), good.end());
  for (std::size_t cut = 1; cut < wire.size(); ++cut) {
    proto::FrameDecoder dec;
    proto::Frame f;
    dec.feed(wire.data(), cut);
    bool got = dec.next(f);
    dec.feed(wire.data() + cut, wire.size() - cut);
    got = got || dec.next(f);
    INFO("split at byte " << cut);
    REQUIRE(got);
    CHECK(f.sequence == 5);
    CHECK(dec.malformed() >= 1);  // the garbage: once, or once per read
  }
}

TEST_CASE("Protocol: a hello nested too deep is refused without a crash") {
  // A million '[': nlohmann's dump() recursion would overflow the stack.
  const std::string deep = R"({"protocol_version": 1, "setup": )" + std::string(1000000, '[') + std::string(1000000, ']') + "}";
  CHECK_THROWS_WITH(proto::parse_hello(deep, "fe"), Catch::Contains("nested deeper than"));
  CHECK(proto::parse_json("[[1]]")[0][0] == 1);
}

// Found by fuzz_protocol (tests/fuzz/corpus/protocol/regress-hello-*).
TEST_CASE("Protocol: a hello's block_samples that would wrap the frame size, or an invalid stream, is a DataError") {
  const StreamInfo info = int16_stream();
  const std::string j = proto::hello_json(info);
  auto with = [&](const std::string& from, const std::string& to) {
    std::string out = j;
    REQUIRE(out.find(from) != std::string::npos);
    return out.replace(out.find(from), from.size(), to);
  };
  // 2^62 samples of 12 bytes: the product is 0 modulo 2^64.
  CHECK_THROWS_WITH(proto::parse_hello(with("\"block_samples\":100", "\"block_samples\":4611686018427387904"), "fe"),
                    Catch::Contains("fe") && Catch::Contains("block_samples = 4611686018427387904"));
  CHECK_THROWS_AS(proto::parse_hello(with("\"sample_rate_hz\":200000.0", "\"sample_rate_hz\":-5.0"), "fe"), DataError);
  CHECK_THROWS_WITH(proto::parse_hello(with("\"sample_rate_hz\":200000.0", "\"sample_rate_hz\":-5.0"), "fe"),
                    Catch::Contains("hello: sample_rate_hz = -5"));
}

TEST_CASE("Protocol: version 2 reads a version-1 peer, whose end has no counts, and the reset flag round-trips") {
  const StreamInfo info = int16_stream();
  Block b = counting_block(info, 3, 100);
  b.reset = true;
  auto frame = proto::encode_data(info, b);
  // The same frame as a version-1 peer sends it: the version field, and the checksum over it.
  auto v1 = frame;
  v1[4] = 1;
  v1[23 + proto::kHeaderBytes] = 0;  // version 1 had no flags
  const std::uint32_t crc = static_cast<std::uint32_t>(::crc32_z(0L, v1.data(), v1.size() - proto::kTrailerBytes));
  std::memcpy(v1.data() + v1.size() - proto::kTrailerBytes, &crc, 4);
  proto::FrameDecoder dec;
  dec.feed(frame.data(), frame.size());
  dec.feed(v1.data(), v1.size());
  proto::Frame f;
  Block out;
  REQUIRE(dec.next(f));
  proto::decode_data(info, f, out, "peer");
  CHECK(out.reset);
  REQUIRE(dec.next(f));
  proto::decode_data(info, f, out, "peer");
  CHECK_FALSE(out.reset);
  CHECK(out.samples == b.samples);
  CHECK(dec.malformed() == 0);

  const proto::EndInfo old = proto::parse_end(R"j({"reason": "front end stopped (SIGTERM)"})j");
  CHECK(old.reason == "front end stopped (SIGTERM)");
  CHECK_FALSE(old.failed);
  CHECK_FALSE(old.has_counts);
  // Counts come all three or not at all; odd types are no counts, and never an exception.
  CHECK_FALSE(proto::parse_end(R"({"reason": "r", "end_index": 5, "end_sequence": 1})").has_counts);
  CHECK_FALSE(proto::parse_end(R"({"reason": "r", "end_index": -5, "end_sequence": 1, "samples": 5})").has_counts);
  CHECK_FALSE(proto::parse_end(R"({"reason": 7, "failed": "yes"})").failed);
  CHECK(proto::parse_end("not json").reason == "not json");
  proto::EndInfo e{"source failed: x", true, true, 400, 2, 400};
  const proto::EndInfo back = proto::parse_end(proto::end_json(e));
  CHECK((back.reason == e.reason && back.failed && back.has_counts && back.end_index == 400 && back.end_sequence == 2 &&
         back.samples == 400));
}
