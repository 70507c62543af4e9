#pragma once
// The stream protocol of docs/protocol.md: framed binary over TCP, little-endian.
//   header  magic "RDRS", u16 version, u16 type, u32 payload bytes, u64 sequence  (20 bytes)
//   payload
//   trailer u32 CRC-32 (IEEE, as zlib's crc32) of header and payload
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "daq/stream.h"

namespace radar::daq::protocol {

// Version 2 (docs/protocol.md, "Versions"): the end frame counts what the source produced and
// says whether it failed, the data meta's flags byte marks a scene reset, clients declare
// whether they read lossless. A version-1 peer's frames are read as well: the framing is the same.
inline constexpr std::uint16_t kVersion = 2, kOldestVersion = 1;
inline constexpr std::size_t kHeaderBytes = 20, kTrailerBytes = 4, kDataMetaBytes = 24;
inline constexpr std::uint32_t kMaxPayloadBytes = 64u << 20;
inline constexpr std::uint8_t kFlagReset = 1;  // data meta byte 23: Block::reset
// What a client may send the server: control frames, whose JSON is under 200 bytes. The
// server's decoder holds at most this much per client, and each CRC it checks costs at most
// this much however the bytes are chosen (docs/protocol.md, limits).
inline constexpr std::uint32_t kMaxControlPayloadBytes = 4096;
// JSON from the wire is refused beyond this nesting depth: nlohmann's dump() recurses, and
// a hello of a million '[' overflows the stack. The protocol's own JSON nests 4 deep.
inline constexpr int kMaxJsonDepth = 32;

enum class FrameType : std::uint16_t {
  Hello = 1,    // JSON: the stream description (server to client, front end to server)
  Data = 2,     // a block: meta (kDataMetaBytes) then samples
  Notice = 3,   // JSON: drops, warnings, state changes (server to client)
  Control = 4,  // JSON: {"command": ..., "token": ...} (client to server)
  Reply = 5,    // JSON: the answer to a Control frame
  End = 6,      // JSON: the stream ended, {"reason": ...}
};
const char* name(FrameType t);

struct Frame {
  FrameType type = FrameType::Notice;
  std::uint64_t sequence = 0;  // Data: the block's sequence; other frames: 0
  std::vector<std::uint8_t> payload;
};

std::vector<std::uint8_t> encode(FrameType type, std::uint64_t sequence, const void* payload, std::size_t bytes);
std::vector<std::uint8_t> encode_json(FrameType type, const std::string& json_text);
std::vector<std::uint8_t> encode_data(const StreamInfo& info, const Block& block);

// Parses JSON from the wire: a discarded value (is_discarded()) for a syntax error or more
// than kMaxJsonDepth levels of nesting.
nlohmann::json parse_json(const std::string& text);

// The end frame (type End): why the stream ended, whether the source failed, and where it
// stood: the stream index one past its last sample and the sequence of its next block, so
// that a client can tell a loss at the tail, which no later block would reveal.
struct EndInfo {
  std::string reason;
  bool failed = false;          // the source failed (a device fault, a read error): not a normal end
  bool has_counts = false;      // a version-1 peer's end carries none of the three below
  std::uint64_t end_index = 0;  // the stream index after the last sample produced
  std::uint64_t end_sequence = 0;  // the sequence the next block would have had
  std::uint64_t samples = 0;    // produced since the source started (discarded ones included)
};
std::string end_json(const EndInfo& end);
// Never throws: a reason-less or malformed end is an end all the same (its text the reason).
EndInfo parse_end(const std::string& json_text);

std::string hello_json(const StreamInfo& info);
// DataError naming `peer` and the bad key.
StreamInfo parse_hello(const std::string& json_text, const std::string& peer);
// Checks the meta against the stream (receivers, type, sizes); DataError naming `peer`.
void decode_data(const StreamInfo& info, const Frame& frame, Block& out, const std::string& peer);

// Splits a byte stream into frames. A frame with a bad magic, version, type, length or
// checksum is counted as malformed and skipped: decoding resumes at the next magic. A run
// of bytes between frames that starts with no magic counts once, however it was read. A length
// beyond max_payload is refused from the header alone, before any of its payload is awaited,
// so the buffer never holds more than one frame of max_payload plus one read.
class FrameDecoder {
 public:
  explicit FrameDecoder(std::uint32_t max_payload = kMaxPayloadBytes) : max_payload_(max_payload) {}
  void feed(const void* data, std::size_t bytes);
  bool next(Frame& out);  // false: more bytes needed
  std::uint64_t malformed() const { return malformed_; }
  std::uint64_t oversized() const { return oversized_; }  // of malformed(): length beyond max_payload
  const std::string& last_error() const { return last_error_; }
  std::size_t buffered_bytes() const { return buf_.size() - pos_; }

 private:
  void reject(const std::string& why, bool garbage = false);
  std::vector<std::uint8_t> buf_;
  std::size_t pos_ = 0;
  std::uint32_t max_payload_;
  std::uint64_t malformed_ = 0, oversized_ = 0;
  bool resyncing_ = false;  // since the last rejection, no magic seen yet
  std::string last_error_;
};

}  // namespace radar::daq::protocol
