#include "daq/protocol.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <zlib.h>

#include <algorithm>
#include <cstring>

#include "libradar/base/errors.h"
#include "libradar/files/scene_json.h"
#include "libradar/base/version.h"

// Frames are little-endian on the wire and copied with memcpy: a big-endian host would need
// byte swaps, and none of the lab's machines is one.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the protocol code assumes a little-endian host");

namespace radar::daq::protocol {
namespace {

using json = nlohmann::json;
constexpr std::uint8_t kMagic[4] = {'R', 'D', 'R', 'S'};
constexpr std::uint8_t kTypeInt16 = 1, kTypeFloat32 = 2;

template <typename T>
void put(std::uint8_t* at, T v) {
  std::memcpy(at, &v, sizeof v);
}
template <typename T>
T get(const std::uint8_t* at) {
  T v;
  std::memcpy(&v, at, sizeof v);
  return v;
}

// zlib's (Debian's libhdf5-dev pulls zlib1g-dev in): 3-4 GB/s here, where Boost.CRC's
// byte table does 230 MB/s, which capped the server at ~25 x real time.
std::uint32_t frame_crc(const std::uint8_t* data, std::size_t bytes) {
  return static_cast<std::uint32_t>(::crc32_z(0L, data, bytes));
}

void write_header(std::uint8_t* at, FrameType type, std::uint64_t sequence, std::size_t payload_bytes) {
  std::memcpy(at, kMagic, 4);
  put<std::uint16_t>(at + 4, kVersion);
  put<std::uint16_t>(at + 6, static_cast<std::uint16_t>(type));
  put<std::uint32_t>(at + 8, static_cast<std::uint32_t>(payload_bytes));
  put<std::uint64_t>(at + 12, sequence);
}

void seal(std::vector<std::uint8_t>& frame) {
  const std::size_t body = frame.size() - kTrailerBytes;
  put<std::uint32_t>(frame.data() + body, frame_crc(frame.data(), body));
}

}  // namespace

const char* name(FrameType t) {
  switch (t) {
    case FrameType::Hello: return "hello";
    case FrameType::Data: return "data";
    case FrameType::Notice: return "notice";
    case FrameType::Control: return "control";
    case FrameType::Reply: return "reply";
    case FrameType::End: return "end";
  }
  return "unknown";
}

std::vector<std::uint8_t> encode(FrameType type, std::uint64_t sequence, const void* payload, std::size_t bytes) {
  if (bytes > kMaxPayloadBytes) throw ConfigError(fmt::format("frame payload of {} bytes: must be <= {}", bytes, kMaxPayloadBytes));
  std::vector<std::uint8_t> frame(kHeaderBytes + bytes + kTrailerBytes);
  write_header(frame.data(), type, sequence, bytes);
  if (bytes) std::memcpy(frame.data() + kHeaderBytes, payload, bytes);
  seal(frame);
  return frame;
}

std::vector<std::uint8_t> encode_json(FrameType type, const std::string& json_text) {
  return encode(type, 0, json_text.data(), json_text.size());
}

std::vector<std::uint8_t> encode_data(const StreamInfo& info, const Block& block) {
  const std::size_t sample_bytes = std::size_t(block.num_samples) * info.bytes_per_sample();
  if (block.samples.size() != sample_bytes)
    throw ConfigError(fmt::format("block {}: {} sample bytes for {} samples of {} bytes", block.sequence,
                                  block.samples.size(), block.num_samples, info.bytes_per_sample()));
  const std::size_t payload = kDataMetaBytes + sample_bytes;
  if (payload > kMaxPayloadBytes) throw ConfigError(fmt::format("block of {} samples exceeds the frame limit", block.num_samples));
  std::vector<std::uint8_t> frame(kHeaderBytes + payload + kTrailerBytes);
  std::uint8_t* p = frame.data();
  write_header(p, FrameType::Data, block.sequence, payload);
  std::uint8_t* meta = p + kHeaderBytes;
  put<std::uint64_t>(meta, block.first_index);
  put<std::int64_t>(meta + 8, block.timestamp_ns);
  put<std::uint32_t>(meta + 16, block.num_samples);
  put<std::uint16_t>(meta + 20, static_cast<std::uint16_t>(info.num_receivers()));
  meta[22] = info.recording.sample_type == SampleType::Int16 ? kTypeInt16 : kTypeFloat32;
  meta[23] = block.reset ? kFlagReset : 0;
  std::memcpy(meta + kDataMetaBytes, block.samples.data(), sample_bytes);
  seal(frame);
  return frame;
}

json parse_json(const std::string& text) {
  // The callback sees each value's depth as it is parsed: refusing there keeps a deep
  // document from ever being built.
  bool too_deep = false;
  const json::parser_callback_t limit = [&too_deep](int depth, json::parse_event_t, json&) {
    if (depth > kMaxJsonDepth) too_deep = true;
    return !too_deep;
  };
  json j = json::parse(text, limit, false);
  return too_deep ? json(json::value_t::discarded) : j;
}

std::string end_json(const EndInfo& end) {
  json j = {{"reason", end.reason}, {"failed", end.failed}};
  if (end.has_counts) j.update({{"end_index", end.end_index}, {"end_sequence", end.end_sequence}, {"samples", end.samples}});
  return j.dump();
}

EndInfo parse_end(const std::string& text) {
  const json j = parse_json(text);
  EndInfo e;
  if (!j.is_object()) return e.reason = text, e;
  e.reason = j.contains("reason") && j["reason"].is_string() ? j["reason"].get<std::string>() : text;
  e.failed = j.contains("failed") && j["failed"].is_boolean() && j["failed"].get<bool>();
  const auto count = [&j](const char* key, std::uint64_t& out) {
    if (!j.contains(key) || !j[key].is_number_unsigned()) return false;
    out = j[key].get<std::uint64_t>();
    return true;
  };
  // All three or none: a partial count would be a shortfall computed from nothing.
  EndInfo c = e;
  if (count("end_index", c.end_index) && count("end_sequence", c.end_sequence) && count("samples", c.samples))
    c.has_counts = true, e = c;
  return e;
}

std::string hello_json(const StreamInfo& info) {
  const RecordingInfo& r = info.recording;
  const json j = {{"protocol_version", kVersion},
                  {"toolkit_version", toolkit_version_with_commit()},
                  {"source", info.source},
                  {"block_samples", info.block_samples},
                  {"start_time", r.start_time},
                  {"scale", r.scale},
                  {"setup", json::parse(to_setup_json(r))}};  // the set-up's keys of a scene file
  return j.dump();
}

StreamInfo parse_hello(const std::string& json_text, const std::string& peer) {
  const json j = parse_json(json_text);
  if (j.is_discarded() || !j.is_object())
    throw DataError(peer, fmt::format("hello: not a JSON object (or nested deeper than {})", kMaxJsonDepth));
  auto need = [&](const char* key) -> const json& {
    if (!j.contains(key)) throw DataError(peer, fmt::format("hello: missing key '{}'", key));
    return j[key];
  };
  const json& version = need("protocol_version");
  if (!version.is_number_integer() || version.get<std::int64_t>() < kOldestVersion || version.get<std::int64_t>() > kVersion)
    throw DataError(peer, fmt::format("hello: unsupported protocol_version {} (this side knows {} to {})", version.dump(),
                                      kOldestVersion, kVersion));
  StreamInfo info;
  try {
    // A peer may send a whole scene file (docs/protocol.md): what only the simulator uses
    // describes no stream.
    RecordingInfo& r = info.recording;
    r = RecordingInfo(parse_setup(need("setup").dump(), peer + ": hello setup", SimulationKeys::Ignored));
    info.source = need("source").get<std::string>();
    info.block_samples = need("block_samples").get<std::size_t>();
    r.start_time = need("start_time").get<std::string>();
    r.scale = need("scale").get<double>();
    // A peer's stream must be one the recorder could write: rates, geometry and scene as a
    // file's (a hello with sample_rate_hz -5 was accepted; found by fuzz_protocol).
    r.validate();
  } catch (const json::exception& e) {
    throw DataError(peer, fmt::format("hello: {}", e.what()));
  } catch (const std::runtime_error& e) {  // the scene parser's ConfigError or DataError
    throw DataError(peer, fmt::format("hello: {}", e.what()));
  }
  // Divided, not multiplied: block_samples = 2^62 wrapped the product to 0 and was accepted
  // (fuzz_protocol), and a client then sized its buffers by it.
  if (info.num_receivers() > 0xffff)
    throw DataError(peer, fmt::format("hello: {} receivers: a data frame counts at most 65535", info.num_receivers()));
  if (info.block_samples == 0 || info.block_samples > (kMaxPayloadBytes - kDataMetaBytes) / info.bytes_per_sample())
    throw DataError(peer, fmt::format("hello: block_samples = {}: must be in [1, frame limit]", info.block_samples));
  if (info.recording.sample_type == SampleType::Int16 && !(info.recording.scale > 0))
    throw DataError(peer, fmt::format("hello: scale = {}: must be > 0 V per count for int16", info.recording.scale));
  return info;
}

void decode_data(const StreamInfo& info, const Frame& frame, Block& out, const std::string& peer) {
  const std::vector<std::uint8_t>& p = frame.payload;
  if (p.size() < kDataMetaBytes) throw DataError(peer, fmt::format("data frame {}: {} bytes, shorter than its meta", frame.sequence, p.size()));
  out.sequence = frame.sequence;
  out.first_index = get<std::uint64_t>(p.data());
  out.timestamp_ns = get<std::int64_t>(p.data() + 8);
  out.num_samples = get<std::uint32_t>(p.data() + 16);
  out.reset = (p[23] & kFlagReset) != 0;
  const std::uint16_t receivers = get<std::uint16_t>(p.data() + 20);
  const std::uint8_t type = p[22];
  const std::uint8_t want = info.recording.sample_type == SampleType::Int16 ? kTypeInt16 : kTypeFloat32;
  if (receivers != info.num_receivers())
    throw DataError(peer, fmt::format("data frame {}: {} receivers, the stream has {}", frame.sequence, receivers, info.num_receivers()));
  if (type != want) throw DataError(peer, fmt::format("data frame {}: sample type {}, the stream's is {}", frame.sequence, type, want));
  const std::size_t bytes = std::size_t(out.num_samples) * info.bytes_per_sample();
  if (p.size() != kDataMetaBytes + bytes)
    throw DataError(peer, fmt::format("data frame {}: {} sample bytes for {} samples", frame.sequence, p.size() - kDataMetaBytes, out.num_samples));
  out.samples.assign(p.begin() + kDataMetaBytes, p.end());
}

void FrameDecoder::feed(const void* data, std::size_t bytes) {
  if (pos_ > 0 && pos_ * 2 >= buf_.size()) {  // compact: keeps the buffer near one frame
    buf_.erase(buf_.begin(), buf_.begin() + pos_);
    pos_ = 0;
  }
  const auto* b = static_cast<const std::uint8_t*>(data);
  buf_.insert(buf_.end(), b, b + bytes);
}

void FrameDecoder::reject(const std::string& why, bool garbage) {
  // Bytes without a magic right after a rejection belong to the same bad stretch (the rest
  // of a frame, or garbage split across reads): one count, however it was read.
  if (!(garbage && resyncing_)) ++malformed_;
  resyncing_ = true;
  last_error_ = why;
  // Resynchronise: the next frame starts at the next magic after this one's. Without one,
  // the last 3 bytes are kept: they may be the start of a magic the next read completes.
  const auto from = buf_.begin() + pos_ + 1;
  const auto at = std::search(from, buf_.end(), std::begin(kMagic), std::end(kMagic));
  pos_ = at != buf_.end() ? std::size_t(at - buf_.begin()) : std::max(pos_ + 1, buf_.size() - (sizeof kMagic - 1));
}

bool FrameDecoder::next(Frame& out) {
  while (buffered_bytes() >= kHeaderBytes) {
    const std::uint8_t* h = buf_.data() + pos_;
    if (std::memcmp(h, kMagic, 4) != 0) {
      reject("bad magic", true);
      continue;
    }
    resyncing_ = false;
    const auto version = get<std::uint16_t>(h + 4), type = get<std::uint16_t>(h + 6);
    const auto bytes = get<std::uint32_t>(h + 8);
    if (version < kOldestVersion || version > kVersion) {
      reject(fmt::format("protocol version {} (this side knows {} to {})", version, kOldestVersion, kVersion));
      continue;
    }
    if (type < 1 || type > 6) {
      reject(fmt::format("unknown frame type {}", type));
      continue;
    }
    if (bytes > max_payload_) {
      ++oversized_;
      reject(fmt::format("payload of {} bytes exceeds {}", bytes, max_payload_));
      continue;
    }
    const std::size_t total = kHeaderBytes + bytes + kTrailerBytes;
    if (buffered_bytes() < total) return false;
    if (get<std::uint32_t>(h + kHeaderBytes + bytes) != frame_crc(h, kHeaderBytes + bytes)) {
      reject(fmt::format("checksum mismatch in a {} frame", name(static_cast<FrameType>(type))));
      continue;
    }
    out.type = static_cast<FrameType>(type);
    out.sequence = get<std::uint64_t>(h + 12);
    out.payload.assign(h + kHeaderBytes, h + kHeaderBytes + bytes);
    pos_ += total;
    return true;
  }
  return false;
}

}  // namespace radar::daq::protocol
