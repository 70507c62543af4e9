// The stream protocol (daq/protocol.h) from untrusted bytes: a client or server reads frames
// from any TCP peer. The input is a byte stream fed to FrameDecoder in pieces (the first byte
// chooses the piece size); every frame it returns must be a verbatim frame of the input that
// re-encodes to the same bytes; Hello and Data payloads go through their parsers, which
// either throw DataError or return what re-encodes and re-parses to the same stream/block.
#include <algorithm>
#include <cstring>

#include "daq/protocol.h"
#include "libradar/base/errors.h"
#include "libradar/sim/simulator.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;
using namespace radar::daq;
namespace proto = radar::daq::protocol;

namespace {

StreamInfo stream(SampleType type) {
  SimOptions o;  // the default scene with three receivers
  o.geometry.tx = Vec3(1.4, 0, 0.9);
  o.geometry.rx = {Vec3(1.35, 0.25, 1.05), Vec3(1.45, -0.25, 0.95), Vec3(1.4, 0.05, 0.65)};
  StreamInfo info;
  info.recording = sim_recording_info(o);
  info.recording.sample_type = type;
  info.recording.scale = 3e-5;
  info.source = "fuzz";
  info.block_samples = 64;
  return info;
}

void check_hello(const std::string& text) {
  StreamInfo info;
  try {
    info = proto::parse_hello(text, "peer");
  } catch (const DataError&) {
    return;
  }
  // What parse_hello accepts must be a stream the rest of the toolkit can use.
  FUZZ_CHECK(info.block_samples >= 1 && info.bytes_per_sample() > 0 &&
                 info.block_samples <= (proto::kMaxPayloadBytes - proto::kDataMetaBytes) / info.bytes_per_sample(),
             "block_samples beyond the frame limit: " + std::to_string(info.block_samples));
  try {
    info.recording.validate();
  } catch (const ConfigError& e) {
    FUZZ_CHECK(false, std::string("parse_hello accepted an invalid stream: ") + e.what());
  }
  const StreamInfo again = proto::parse_hello(proto::hello_json(info), "self");
  FUZZ_CHECK(same_stream(info, again) && again.block_samples == info.block_samples, "hello does not round-trip");
}

void check_data(const proto::Frame& f) {
  static const StreamInfo streams[2] = {stream(SampleType::Int16), stream(SampleType::Float32)};
  for (const StreamInfo& info : streams) {
    Block b;
    try {
      proto::decode_data(info, f, b, "peer");
    } catch (const DataError&) {
      continue;
    }
    FUZZ_CHECK(b.samples.size() == std::size_t(b.num_samples) * info.bytes_per_sample(), "sample bytes");
    const auto wire = proto::encode_data(info, b);
    // Byte 23 of the meta is reserved: the decoder ignores it, the encoder writes 0.
    std::vector<std::uint8_t> want = f.payload;
    want[23] = 0;
    FUZZ_CHECK(std::equal(want.begin(), want.end(), wire.begin() + proto::kHeaderBytes), "data does not re-encode");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t piece = 1 + data[0] % 64;
  const std::uint8_t* wire = data + 1;
  const std::size_t n = size - 1;
  proto::FrameDecoder dec;
  proto::Frame f;
  std::size_t frames = 0;
  for (std::size_t at = 0; at < n; at += piece) {
    dec.feed(wire + at, std::min(piece, n - at));
    while (dec.next(f)) {
      ++frames;
      // Re-encoded, the frame is one of the input's: with the version it was read at (a
      // version-1 peer's frames are read too; the header's bytes 4-5 hold the version), whose
      // checksum the decoder checked (the trailer, which covers the version, left out here).
      auto again = proto::encode(f.type, f.sequence, f.payload.data(), f.payload.size());
      const auto body_end = again.end() - std::ptrdiff_t(proto::kTrailerBytes);
      bool found = std::search(wire, wire + n, again.begin(), again.end()) != wire + n;
      for (std::uint16_t v = proto::kOldestVersion; v <= proto::kVersion && !found; ++v) {
        again[4] = std::uint8_t(v & 0xff), again[5] = std::uint8_t(v >> 8);
        found = std::search(wire, wire + n, again.begin(), body_end) != wire + n;
      }
      FUZZ_CHECK(found, "a decoded frame is not a frame of the input");
      if (f.type == proto::FrameType::Hello) check_hello(std::string(f.payload.begin(), f.payload.end()));
      if (f.type == proto::FrameType::Data) check_data(f);
    }
    // The buffer holds at most one incomplete frame (plus the piece being fed).
    FUZZ_CHECK(dec.buffered_bytes() <= n, "decoder buffers more than it was fed");
  }
  FUZZ_CHECK(frames * (proto::kHeaderBytes + proto::kTrailerBytes) <= n, "more frames than bytes allow");
  // The JSON parser of the hello, also on the raw input: most inputs never pass the checksum.
  check_hello(std::string(reinterpret_cast<const char*>(wire), n));
  return 0;
}
