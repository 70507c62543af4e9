"""Client side of tests/daq/ni_frontend.sh: connects to the front end, reads the hello and
data frames, and checks them against docs/protocol.md and the stand-in's signal
(tests/daq/fake_nidaqmx). Prints "last_sequence=K" and, if one came, "end=REASON".

    ni_frames_check.py SOURCE_DIR PORT CONFIG [--blocks N] [--after K] [--until-end] [--ready-file F]
                       [--token T] [--expect-refusal TEXT]

--after K: the previous connection's last block was K; this one must start later, with a
gap (blocks read while nobody listened are discarded), and keep counting from acquisition
start. --token T: shows it first (an `auth` frame). --expect-refusal TEXT: the first frame
must be an end whose reason holds TEXT, and nothing else may come. Exit 1 with "FAIL: ..." on
the first violation.
"""
import argparse
import json
import socket
import sys
import time

import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("source_dir")
ap.add_argument("port", type=int)
ap.add_argument("config")
ap.add_argument("--blocks", type=int, default=20)
ap.add_argument("--after", type=int, default=-1)
ap.add_argument("--until-end", action="store_true")
ap.add_argument("--ready-file", help="created once the first data frame has been checked")
ap.add_argument("--token")
ap.add_argument("--expect-refusal")
args = ap.parse_args()
sys.path.insert(0, args.source_dir + "/daq/frontends")
import radar_frames as rf  # noqa: E402
from nidaqmx import fake_signal  # noqa: E402  (PYTHONPATH: the stand-in)


def fail(message):
    print("FAIL: " + message, file=sys.stderr)
    sys.exit(1)


cfg = json.load(open(args.config))
R = len(cfg["channels"])
sock = socket.create_connection(("127.0.0.1", args.port), timeout=10)
dec = rf.Decoder()
if args.token is not None:
    sock.sendall(rf.encode_json(rf.CONTROL, {"command": "auth", "token": args.token}))


def next_frame():
    while True:
        frame = dec.next()
        if frame is not None:
            return frame
        chunk = sock.recv(1 << 16)
        if not chunk:
            fail("connection closed before the frames expected")
        dec.feed(chunk)


# The hello: first, JSON, the config's stream.
ftype, seq, payload = next_frame()
if args.expect_refusal is not None:
    if ftype != rf.END or args.expect_refusal not in json.loads(payload)["reason"]:
        fail("want an end frame saying %r first, got type %d: %r" % (args.expect_refusal, ftype, payload[:200]))
    if sock.recv(1 << 16):
        fail("bytes after the refusal")
    print("refused=%s" % json.loads(payload)["reason"])
    sys.exit(0)
if ftype != rf.HELLO or seq != 0:
    fail("first frame is type %d sequence %d, not a hello" % (ftype, seq))
hello = json.loads(payload)
setup = hello["setup"]
for key, want in (("protocol_version", rf.VERSION), ("block_samples", cfg["block_samples"])):
    if hello[key] != want:
        fail("hello %s = %r, want %r" % (key, hello[key], want))
if setup["sample_type"] != cfg["sample_type"] or len(setup["geometry"]["rx"]) != R:
    fail("hello setup: sample_type %r, %d receivers" % (setup["sample_type"], len(setup["geometry"]["rx"])))
rate = setup["sample_rate_hz"]
# The stand-in coerces the rate to a divisor of its 20 MHz timebase, as a card does.
if abs(rate - 20e6 / round(20e6 / cfg["sample_rate_hz"])) > 1e-9 * rate:
    fail("hello sample_rate_hz = %r: not the card's coerced rate" % rate)
int16 = cfg["sample_type"] == "int16"
want_scale = max(map(abs, cfg["range_v"])) / 32767 if int16 else 1.0
if abs(hello["scale"] - want_scale) > 1e-12 * want_scale:
    fail("hello scale = %r, want %r" % (hello["scale"], want_scale))
n = cfg["block_samples"]

# Data frames: contiguous, counted from acquisition start, carrying the stand-in's samples.
first_seq = last = None
last_ts = 0
end = None
count = 0
while args.until_end or count < args.blocks:
    ftype, seq, payload = next_frame()
    if ftype == rf.END:
        end = json.loads(payload)["reason"]
        break
    if ftype != rf.DATA:
        fail("frame type %d among data frames" % ftype)
    d = rf.decode_data(payload)
    if first_seq is None:
        first_seq = seq
        if args.after >= 0 and seq <= args.after + 1:
            fail("after reconnecting, block %d follows %d: the blocks in between should be missing" % (seq, args.after))
    elif seq != last + 1:
        fail("block %d follows %d on one connection" % (seq, last))
    if d["first_index"] != seq * n or d["num_samples"] != n or d["receivers"] != R:
        fail("block %d: first_index %d, n %d, R %d" % (seq, d["first_index"], d["num_samples"], d["receivers"]))
    if d["sample_type"] != rf.sample_type_code(cfg["sample_type"]):
        fail("block %d: sample type %d" % (seq, d["sample_type"]))
    if not (d["timestamp_ns"] > last_ts and abs(d["timestamp_ns"] / 1e9 - time.time()) < 60):
        fail("block %d: timestamp %d not increasing or not near now" % (seq, d["timestamp_ns"]))
    got = np.frombuffer(d["samples"], dtype="<i2" if int16 else "<f4").reshape(n, R, 2)
    index = np.arange(d["first_index"], d["first_index"] + n)
    for c in range(2 * R):  # channel c = receiver c // 2, component c % 2 (I then Q)
        v = fake_signal.volts(c, index, rate)
        want = np.clip(np.rint(v / want_scale), -32768, 32767).astype(np.int16) if int16 else v.astype(np.float32)
        if not np.array_equal(got[:, c // 2, c % 2], want):
            fail("block %d: receiver %d component %d differs from the stand-in's signal" % (seq, c // 2, c % 2))
    last, last_ts = seq, d["timestamp_ns"]
    count += 1
    if count == 1 and args.ready_file:
        open(args.ready_file, "w").close()
if dec.malformed:
    fail("%d malformed frames (%s)" % (dec.malformed, dec.last_error))
if count == 0:
    fail("no data frames")
print("last_sequence=%d" % last)
if end is not None:
    print("end=%s" % end)
