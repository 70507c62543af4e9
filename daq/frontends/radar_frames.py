"""The stream protocol of docs/protocol.md (version 2) in Python: frames for front ends that
speak to `radar serve --network`, and a decoder for the tests. Standard library only, so a
DAQ computer needs nothing beyond Python to use it.

Frame: header "RDRS", u16 version, u16 type, u32 payload bytes, u64 sequence (20 bytes),
the payload, then the CRC-32 (zlib.crc32, IEEE 802.3) of header and payload. Little-endian.
"""
import json
import struct
import zlib

MAGIC = b"RDRS"
VERSION = 2
OLDEST_VERSION = 1  # a version-1 peer's frames are read too: the framing is the same
HELLO, DATA, NOTICE, CONTROL, REPLY, END = 1, 2, 3, 4, 5, 6
MAX_PAYLOAD = 64 << 20
INT16, FLOAT32 = 1, 2  # the data meta's sample type codes
SAMPLE_BYTES = {INT16: 2, FLOAT32: 4}

HEADER = struct.Struct("<4sHHIQ")  # magic, version, type, length, sequence
META = struct.Struct("<QqIHBB")    # first_index, timestamp_ns, n, receivers, type, reserved
TRAILER = struct.Struct("<I")


def sample_type_code(name):
    """"int16" or "float32" (the scene file's sample_type) -> the data meta's code."""
    return {"int16": INT16, "float32": FLOAT32}[name]


def encode(frame_type, sequence, payload):
    if len(payload) > MAX_PAYLOAD:
        raise ValueError("frame payload of %d bytes exceeds %d" % (len(payload), MAX_PAYLOAD))
    body = HEADER.pack(MAGIC, VERSION, frame_type, len(payload), sequence) + payload
    return body + TRAILER.pack(zlib.crc32(body) & 0xFFFFFFFF)


def encode_json(frame_type, obj):
    return encode(frame_type, 0, json.dumps(obj).encode("utf-8"))


def encode_data(sequence, first_index, timestamp_ns, num_samples, receivers, sample_type, samples):
    """samples: bytes of [num_samples, receivers, 2] little-endian values of sample_type."""
    if len(samples) != num_samples * receivers * 2 * SAMPLE_BYTES[sample_type]:
        raise ValueError("block %d: %d sample bytes for %d samples x %d receivers"
                         % (sequence, len(samples), num_samples, receivers))
    meta = META.pack(first_index, timestamp_ns, num_samples, receivers, sample_type, 0)
    return encode(DATA, sequence, meta + samples)


def hello(source, block_samples, start_time, scale, setup, toolkit_version="ni-frontend-1"):
    """The hello's JSON object; setup is the scene-file form (docs/scene.md)."""
    return {"protocol_version": VERSION, "toolkit_version": toolkit_version, "source": source,
            "block_samples": block_samples, "start_time": start_time, "scale": scale,
            "setup": setup}


def decode_data(payload):
    """A data frame's payload -> dict of the meta and the raw sample bytes."""
    if len(payload) < META.size:
        raise ValueError("data payload of %d bytes is shorter than its meta" % len(payload))
    first, ts, n, receivers, stype, _ = META.unpack_from(payload)
    samples = payload[META.size:]
    if stype not in SAMPLE_BYTES or len(samples) != n * receivers * 2 * SAMPLE_BYTES[stype]:
        raise ValueError("data payload: %d sample bytes for %d samples x %d receivers, type %d"
                         % (len(samples), n, receivers, stype))
    return {"first_index": first, "timestamp_ns": ts, "num_samples": n, "receivers": receivers,
            "sample_type": stype, "samples": samples}


class Decoder:
    """Splits a byte stream into (type, sequence, payload). A frame with a bad magic, version,
    type, length or checksum is counted in `malformed` and skipped; decoding resumes at the
    next magic, as the C++ FrameDecoder does."""

    def __init__(self):
        self.buf = bytearray()
        self.malformed = 0
        self.last_error = ""

    def feed(self, data):
        self.buf += data

    def _reject(self, why):
        self.malformed += 1
        self.last_error = why
        at = self.buf.find(MAGIC, 1)
        del self.buf[:at if at >= 0 else max(0, len(self.buf) - 3)]

    def next(self):
        """The next whole frame, or None when more bytes are needed."""
        while len(self.buf) >= HEADER.size:
            magic, version, ftype, length, seq = HEADER.unpack_from(self.buf)
            if magic != MAGIC:
                self._reject("bad magic")
            elif not OLDEST_VERSION <= version <= VERSION:
                self._reject("protocol version %d" % version)
            elif not HELLO <= ftype <= END:
                self._reject("unknown frame type %d" % ftype)
            elif length > MAX_PAYLOAD:
                self._reject("payload of %d bytes" % length)
            else:
                total = HEADER.size + length + TRAILER.size
                if len(self.buf) < total:
                    return None
                body = bytes(self.buf[:HEADER.size + length])
                (crc,) = TRAILER.unpack_from(self.buf, HEADER.size + length)
                if crc != zlib.crc32(body) & 0xFFFFFFFF:
                    self._reject("checksum mismatch")
                    continue
                del self.buf[:total]
                return ftype, seq, body[HEADER.size:]
        return None
