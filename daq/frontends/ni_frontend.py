#!/usr/bin/env python3
"""NI-DAQmx front end for `radar serve --network HOST:PORT` (daq/frontends/README.md).

Runs on the computer with the NI card: acquires 2R analog inputs (I and Q per receiver)
continuously, listens on a TCP port, and sends each connection a hello and then data frames
(docs/protocol.md). Acquisition never waits for the network: block numbers and sample
indices count from the start of acquisition, blocks read while nobody is connected are
discarded, and the receiver sees them as a gap.

    python3 ni_frontend.py --config ni.json --port 5021 [--bind ADDR --token-file F]

With a token (--token-file F, or $RADAR_TOKEN), a peer gets nothing before its first frame
shows it ({"command": "auth", "token": ...}, as `radar serve --network` sends it), within
HANDSHAKE_S; beyond loopback a token is required. The first connection accepted is kept: a
new one is refused while it lives (a peer that closed is noticed at once).

Exit codes: 0 stopped by SIGINT/SIGTERM, 1 device or runtime failure, 2 bad usage or config.
"""
import argparse
import datetime
import hmac
import ipaddress
import json
import os
import queue
import select
import signal
import socket
import stat
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import radar_frames as rf  # noqa: E402

PROG = "ni_frontend"
TERMINALS = {"default": ["DEFAULT"], "rse": ["RSE"], "nrse": ["NRSE"],
             "diff": ["DIFF", "DIFFERENTIAL"], "pseudo_diff": ["PSEUDO_DIFF", "PSEUDODIFFERENTIAL"]}
DEFAULTS = {"range_v": [-10.0, 10.0], "terminal_config": "default", "sample_rate_hz": 200000.0,
            "block_samples": 2000, "sample_type": "float32", "buffer_s": 1.0, "queue_blocks": 500}
SEND_TIMEOUT_S = 10.0  # a peer that takes no bytes for this long is dropped
HANDSHAKE_S = 2.0      # for a new peer's token
MAX_CANDIDATES = 8     # connections showing their token at once; beyond, closed at once


class ConfigError(Exception):
    pass


def log(message):
    print("%s: %s" % (PROG, message), file=sys.stderr, flush=True)


def one_line(error):
    """DAQmx messages span lines; the log and the end frame want one."""
    return "; ".join(line.strip() for line in str(error).splitlines() if line.strip())


def load_config(path):
    """The validated config, DEFAULTS filled in; ConfigError naming the file and the key."""
    def bad(key, why):
        raise ConfigError("%s: key '%s' %s" % (path, key, why))
    try:
        with open(path, encoding="utf-8") as f:
            cfg = json.load(f)
    except OSError as e:
        raise ConfigError("%s: cannot read: %s" % (path, e.strerror))
    except ValueError as e:
        raise ConfigError("%s: not JSON: %s" % (path, e))
    if not isinstance(cfg, dict):
        raise ConfigError("%s: expected a JSON object" % path)
    for key in cfg:
        if key not in DEFAULTS and key not in ("channels", "setup"):
            bad(key, "is unknown")
    cfg = dict(DEFAULTS, **cfg)
    number = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)  # noqa: E731
    ch = cfg.get("channels")
    if not isinstance(ch, list) or not ch or not all(
            isinstance(p, list) and len(p) == 2 and all(isinstance(c, str) and c for c in p) for p in ch):
        bad("channels", "must list one [I, Q] pair of channel names per receiver, e.g. [[\"Dev1/ai0\", \"Dev1/ai1\"]]")
    names = [c for pair in ch for c in pair]
    if len(set(names)) != len(names):
        bad("channels", "names a channel twice")
    lo_hi = cfg["range_v"]
    if not (isinstance(lo_hi, list) and len(lo_hi) == 2 and all(map(number, lo_hi))
            and -100 <= lo_hi[0] < lo_hi[1] <= 100):
        bad("range_v", "must be [min, max] in volts, -100 <= min < max <= 100")
    if cfg["terminal_config"] not in TERMINALS:
        bad("terminal_config", "must be one of %s" % ", ".join(TERMINALS))
    if not number(cfg["sample_rate_hz"]) or not 0 < cfg["sample_rate_hz"] <= 1e7:
        bad("sample_rate_hz", "must be in (0, 1e7] Hz")
    frame_limit = (rf.MAX_PAYLOAD - rf.META.size) // (len(names) * 4)
    if not isinstance(cfg["block_samples"], int) or not 1 <= cfg["block_samples"] <= frame_limit:
        bad("block_samples", "must be an integer in [1, %d]" % frame_limit)
    if cfg["sample_type"] not in ("float32", "int16"):
        bad("sample_type", "must be \"float32\" (volts) or \"int16\" (counts)")
    if not number(cfg["buffer_s"]) or not 0.01 <= cfg["buffer_s"] <= 60:
        bad("buffer_s", "must be in [0.01, 60] s")
    if not isinstance(cfg["queue_blocks"], int) or not 1 <= cfg["queue_blocks"] <= 10**6:
        bad("queue_blocks", "must be an integer in [1, 1e6]")
    setup = cfg.get("setup")
    if not isinstance(setup, dict) or not isinstance(setup.get("geometry"), dict):
        bad("setup", "must be a scene-file object with 'geometry' (docs/scene.md)")
    for key in ("sample_rate_hz", "sample_type"):
        if key in setup:
            bad("setup." + key, "is set by the front end (the config's top-level '%s')" % key)
    rx = setup["geometry"].get("rx")
    if not isinstance(rx, list) or len(rx) != len(ch):
        bad("setup.geometry.rx", "must list one antenna per [I, Q] pair of 'channels' (%d)" % len(ch))
    return cfg


class Link:
    """One connection: a sender thread draining a bounded queue, so a slow peer costs it
    blocks (a gap it sees) and never stalls the acquisition."""

    def __init__(self, conn, peer, hello_frame, queue_blocks):
        self.conn, self.peer = conn, peer
        self.frames = queue.Queue(maxsize=queue_blocks)
        self.alive = True
        self.dropped = 0
        self.thread = threading.Thread(target=self._send, args=(hello_frame,), daemon=True)
        self.thread.start()

    def _send(self, hello_frame):
        try:
            self.conn.sendall(hello_frame)
            while True:
                frame = self.frames.get()
                if frame is None:
                    break
                self.conn.sendall(frame)
        except OSError as e:
            log("connection from %s:%d lost: %s" % (self.peer[0], self.peer[1], e.strerror or e))
        finally:
            self.alive = False
            self.conn.close()

    def offer(self, frame):
        try:
            self.frames.put_nowait(frame)
        except queue.Full:
            self.dropped += 1
            if self.dropped in (1, 10, 100) or self.dropped % 1000 == 0:
                log("%s:%d reads too slowly: %d blocks dropped" % (self.peer[0], self.peer[1], self.dropped))

    def peer_gone(self):
        """Whether the peer has closed (an end of file waits to be read): a link that dies
        silently is noticed by the send timeout instead."""
        try:
            readable, _, _ = select.select([self.conn], [], [], 0)
            return bool(readable) and self.conn.recv(1, socket.MSG_PEEK) == b""
        except (OSError, ValueError):
            return True

    def finish(self, reason, failed=False):
        """Sends an end frame after what is queued and closes; waits a little for it. failed:
        the device failed, and `radar serve` fails with it instead of ending normally."""
        try:
            self.frames.put(rf.encode_json(rf.END, {"reason": reason, "failed": failed}), timeout=1.0)
            self.frames.put(None, timeout=1.0)
        except queue.Full:
            self.conn.close()
        self.thread.join(timeout=2.0)


def refuse(conn, reason):
    try:
        conn.sendall(rf.encode_json(rf.END, {"reason": reason, "failed": False}))
    except OSError:
        pass
    conn.close()


def shows_token(conn, token):
    """Whether the peer's first frame, within HANDSHAKE_S, is an `auth` with the token
    (compared in constant time)."""
    dec = rf.Decoder()
    deadline = time.monotonic() + HANDSHAKE_S
    while True:
        frame = dec.next()
        if frame is not None:
            break
        left = deadline - time.monotonic()
        if left <= 0 or dec.malformed:
            return False
        conn.settimeout(left)
        try:
            chunk = conn.recv(4096)
        except OSError:
            return False
        if not chunk:
            return False
        dec.feed(chunk)
    ftype, _, payload = frame
    try:
        j = json.loads(payload)
    except ValueError:
        return False
    given = j.get("token") if isinstance(j, dict) and j.get("command") == "auth" else None
    return isinstance(given, str) and hmac.compare_digest(given.encode("utf-8"), token.encode("utf-8"))


class Server:
    """The listening socket and the one link. The first connection accepted is kept: a new
    one is refused while it lives, so that nobody can take the stream over; `radar serve`
    reconnecting after a link failure gets in as soon as the old link is noticed dead."""

    def __init__(self, bind, port, token=""):
        self.sock = socket.create_server((bind, port))
        self.sock.settimeout(0.2)
        self.address = self.sock.getsockname()[:2]
        self.token = token
        self.link = None
        self.lock = threading.Lock()
        self.closing = threading.Event()
        self.candidates = threading.Semaphore(MAX_CANDIDATES)

    def start(self, hello_frame, queue_blocks):
        self.hello_frame, self.queue_blocks = hello_frame, queue_blocks
        self.thread = threading.Thread(target=self._accept, daemon=True)
        self.thread.start()

    def _accept(self):
        while not self.closing.is_set():
            try:
                conn, peer = self.sock.accept()
            except socket.timeout:
                continue
            except OSError:
                break
            if not self.candidates.acquire(blocking=False):
                conn.close()  # a crowd: its members wait their turn in the listen backlog no more
                continue
            threading.Thread(target=self._admit, args=(conn, peer[:2]), daemon=True).start()

    def _admit(self, conn, peer):
        try:
            if self.token and not shows_token(conn, self.token):
                log("connection from %s:%d refused: no token" % peer)
                return refuse(conn, "this front end needs its token (auth)")
            with self.lock:
                old = self.link
                if old is not None and old.alive and not old.peer_gone():
                    log("connection from %s:%d refused: streaming to %s:%d" % (peer + old.peer))
                    return refuse(conn, "busy: streaming to another peer")
                conn.settimeout(SEND_TIMEOUT_S)
                log("connection from %s:%d" % peer)
                self.link = Link(conn, peer, self.hello_frame, self.queue_blocks)
            if old is not None:  # its peer is gone: its sender thread ends on the closed socket
                try:
                    old.frames.put_nowait(None)
                except queue.Full:
                    pass
                old.conn.close()
        finally:
            self.candidates.release()

    def connected(self):
        link = self.link
        return link is not None and link.alive

    def offer(self, frame):
        link = self.link
        if link is not None and link.alive:
            link.offer(frame)

    def close(self, reason, failed=False):
        self.closing.set()
        if hasattr(self, "thread"):
            self.thread.join()
        self.sock.close()
        with self.lock:
            link, self.link = self.link, None
        if link is not None and link.alive:
            link.finish(reason, failed)


def read_token(path):
    """The token from the file's first line, else $RADAR_TOKEN, else ""; ConfigError naming
    --token-file when it cannot be read or is empty."""
    if not path:
        return os.environ.get("RADAR_TOKEN", "")
    try:
        with open(path, encoding="utf-8") as f:
            token = f.readline().rstrip()
        mode = os.stat(path).st_mode
    except OSError as e:
        raise ConfigError("--token-file %s: cannot read: %s" % (path, e.strerror))
    if not token:
        raise ConfigError("--token-file %s: its first line is empty" % path)
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        log("warning: --token-file %s is readable by group or others (chmod 600 it)" % path)
    return token


def is_loopback(bind):
    try:
        return ipaddress.ip_address(bind).is_loopback
    except ValueError:
        return bind == "localhost"


def acquire(cfg, nidaqmx, np, server, stop):
    """Runs the task until `stop`; returns the end frame's reason. DaqError propagates."""
    from nidaqmx.constants import AcquisitionType, TerminalConfiguration
    from nidaqmx.stream_readers import AnalogMultiChannelReader
    terminal = next(getattr(TerminalConfiguration, n) for n in TERMINALS[cfg["terminal_config"]]
                    if hasattr(TerminalConfiguration, n))
    names = [c for pair in cfg["channels"] for c in pair]  # I0, Q0, I1, Q1, ...: the [R, 2] order
    R, n = len(cfg["channels"]), cfg["block_samples"]
    lo, hi = cfg["range_v"]
    int16 = cfg["sample_type"] == "int16"
    scale = max(abs(lo), abs(hi)) / 32767.0 if int16 else 1.0  # the range's extreme is 32767 counts
    with nidaqmx.Task() as task:
        for name in names:
            task.ai_channels.add_ai_voltage_chan(name, terminal_config=terminal, min_val=lo, max_val=hi)
        buffer = max(int(cfg["buffer_s"] * cfg["sample_rate_hz"]), 2 * n)  # at least two blocks
        task.timing.cfg_samp_clk_timing(cfg["sample_rate_hz"], sample_mode=AcquisitionType.CONTINUOUS,
                                        samps_per_chan=buffer)
        rate = float(task.timing.samp_clk_rate)  # the card's clock divides a timebase: coerced
        if abs(rate - cfg["sample_rate_hz"]) > 1e-6 * cfg["sample_rate_hz"]:
            log("the card runs at %.9g Hz (asked %.9g): the hello says %.9g" % (rate, cfg["sample_rate_hz"], rate))
        reader = AnalogMultiChannelReader(task.in_stream)
        data = np.zeros((2 * R, n), dtype=np.float64)
        task.start()
        start = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
        setup = dict(cfg["setup"], sample_rate_hz=rate, sample_type=cfg["sample_type"])
        hello = rf.hello("ni-daqmx:" + ",".join(names), n, start, scale, setup)
        server.start(rf.encode_json(rf.HELLO, hello), cfg["queue_blocks"])
        log("acquiring %d channels at %.9g Hz, %d-sample blocks, %s" % (2 * R, rate, n, cfg["sample_type"]))
        code = rf.sample_type_code(cfg["sample_type"])
        block_ns = round(n * 1e9 / rate)
        sequence = 0
        while not stop.is_set():
            reader.read_many_sample(data, number_of_samples_per_channel=n, timeout=2.0 + 10.0 * n / rate)
            # The clock when the block's last sample arrived, less the block: the first sample's time.
            timestamp = time.time_ns() - block_ns
            if server.connected():
                if int16:
                    samples = np.clip(np.rint(data.T / scale), -32768, 32767).astype("<i2")
                else:
                    samples = data.T.astype("<f4")
                server.offer(rf.encode_data(sequence, sequence * n, timestamp, n, R, code,
                                            samples.tobytes(order="C")))
            sequence += 1
        task.stop()
    return "front end stopped (%s)" % stop.reason


def main(argv=None):
    ap = argparse.ArgumentParser(prog=PROG, description="NI-DAQmx front end for `radar serve --network`.")
    ap.add_argument("--config", required=True, help="JSON config (daq/frontends/README.md)")
    ap.add_argument("--port", type=int, required=True, help="TCP port to listen on (0: any free port)")
    ap.add_argument("--bind", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    ap.add_argument("--token-file", help="the token peers must show, from the file's first line (chmod 600); "
                    "default $RADAR_TOKEN; required beyond loopback")
    args = ap.parse_args(argv)
    try:
        cfg = load_config(args.config)
        token = read_token(args.token_file)
        if not token and not is_loopback(args.bind):
            raise ConfigError("--bind %s: beyond loopback a token is required (--token-file or RADAR_TOKEN)" % args.bind)
    except ConfigError as e:
        log(str(e))
        return 2
    try:
        import numpy as np
        import nidaqmx
        from nidaqmx.errors import DaqError
    except ImportError as e:
        log("cannot import %s: install NI-DAQmx and `pip install nidaqmx numpy` (README.md)" % (e.name or e))
        return 1
    try:
        server = Server(args.bind, args.port, token)
    except OSError as e:
        log("cannot listen on %s:%d: %s" % (args.bind, args.port, e.strerror or e))
        return 1
    log("listening on %s:%d" % server.address)
    stop = threading.Event()
    stop.reason = ""

    def on_signal(signum, frame):
        stop.reason = signal.Signals(signum).name
        stop.set()
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        reason = acquire(cfg, nidaqmx, np, server, stop)
    except DaqError as e:
        log("NI-DAQmx: %s" % one_line(e))
        server.close("device error: %s" % one_line(e), failed=True)
        return 1
    server.close(reason)
    log(reason)
    return 0


if __name__ == "__main__":
    sys.exit(main())
