#!/usr/bin/env bash
# daq/frontends/ni_frontend.py against the stand-in nidaqmx (tests/daq/fake_nidaqmx): the
# hello and data frames per docs/protocol.md, the samples equal to the stand-in's signal,
# counting kept across a reconnection (a gap), a clean end frame on SIGTERM, and one-line
# errors with the right exit code when nidaqmx is missing, the device fails or the config
# is bad; through radar serve --network and radar record, the samples bit for bit, and an
# overrun that fails serve and record and leaves the file incomplete with its reason.
# Checked with /usr/bin/python3 (ni_frames_check.py).
# Usage: ni_frontend.sh RADAR_BINARY SOURCE_DIR
set -euo pipefail

radar=${1:?usage: ni_frontend.sh RADAR_BINARY SOURCE_DIR}
src=${2:?usage: ni_frontend.sh RADAR_BINARY SOURCE_DIR}
py=/usr/bin/python3
frontend=$src/daq/frontends/ni_frontend.py
check=$src/tests/daq/ni_frames_check.py
export PYTHONPATH=$src/tests/daq/fake_nidaqmx PYTHONDONTWRITEBYTECODE=1  # keeps the source tree clean
tmp=$(mktemp -d)
fe_pid=
trap '[[ -n $fe_pid ]] && kill $fe_pid 2>/dev/null; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# config NAME RATE BLOCK TYPE [DEVICE]: three receivers on DEVICE/ai0..ai5, +-1 V.
config() {
  local dev=${5:-Dev1}
  cat > "$tmp/$1.json" <<EOF
{"channels": [["$dev/ai0", "$dev/ai1"], ["$dev/ai2", "$dev/ai3"], ["$dev/ai4", "$dev/ai5"]],
 "range_v": [-1, 1], "sample_rate_hz": $2, "block_samples": $3, "sample_type": "$4",
 "setup": {"carrier_frequency_hz": 1e10, "description": "ni_frontend.sh",
           "geometry": {"tx": [1.4, 0.0, 0.9], "rx": [[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65]]},
           "scene": {"initial_position_m": [0.0, 0.0, 0.205], "projectile_radius_m": 0.005}}}
EOF
}

# start NAME [ARGS...]: runs the front end on a free port; sets fe_pid and port.
start() {
  local name=$1
  shift
  set -- "$name" "$@"
  "$py" "$frontend" --config "$tmp/$1.json" --port 0 "${@:2}" 2> "$tmp/$1.log" &
  fe_pid=$!
  for _ in $(seq 100); do
    port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$tmp/$1.log")
    [[ -n $port ]] && return 0
    kill -0 $fe_pid 2>/dev/null || fail "$1: the front end exited: $(cat "$tmp/$1.log")"
    sleep 0.1
  done
  fail "$1: the front end does not listen: $(cat "$tmp/$1.log")"
}

# stream NAME: two connections with a pause between, then SIGTERM during a third.
stream() {
  start "$1"
  out=$("$py" "$check" "$src" "$port" "$tmp/$1.json" --blocks 30) || fail "$1: first connection"
  last=${out#last_sequence=}
  sleep 0.3  # blocks acquired now are discarded: the next connection sees a gap
  out=$("$py" "$check" "$src" "$port" "$tmp/$1.json" --blocks 10 --after "$last") || fail "$1: reconnection"
  last=${out#last_sequence=}
  "$py" "$check" "$src" "$port" "$tmp/$1.json" --until-end --after "$last" --ready-file "$tmp/$1.ready" > "$tmp/$1.end" &
  client=$!
  for _ in $(seq 200); do [[ -e $tmp/$1.ready ]] && break; sleep 0.05; done
  [[ -e $tmp/$1.ready ]] || fail "$1: the third connection received no data"
  kill -TERM $fe_pid
  wait $fe_pid || fail "$1: the front end exited $? on SIGTERM: $(cat "$tmp/$1.log")"
  fe_pid=
  wait $client || fail "$1: the connection open at SIGTERM"
  grep -q "^end=front end stopped (SIGTERM)" "$tmp/$1.end" || fail "$1: no end frame: $(cat "$tmp/$1.end")"
}

config float32 30000 500 float32   # 30 kHz: the stand-in coerces it to 20 MHz / 667
stream float32
config int16 200000 2000 int16
stream int16

# expect_error NAME RC PATTERN: the front end fails at once with one line on stderr.
expect_error() {
  set +e
  "$py" "$frontend" --config "$tmp/$1.json" --port 0 > "$tmp/$1.out" 2> "$tmp/$1.err"
  local rc=$?
  set -e
  [[ $rc -eq $2 ]] || fail "$1: exit $rc, want $2: $(cat "$tmp/$1.err")"
  [[ $(grep -cv "listening on" "$tmp/$1.err") -eq 1 ]] || fail "$1: want one error line: $(cat "$tmp/$1.err")"
  grep -q "$3" "$tmp/$1.err" || fail "$1: error does not mention '$3': $(cat "$tmp/$1.err")"
}
# ---- the token, and the first connection kept (issue 20, item 11) ---------------------------
# Without the token or with a wrong one a peer gets only a refusal, no hello; with it the
# stream; a second peer with the token is refused while the first reads on, every block.
config token 30000 500 float32
printf 'fe-secret\n' > "$tmp/token"
chmod 600 "$tmp/token"
start token --token-file "$tmp/token"
"$py" "$check" "$src" "$port" "$tmp/token.json" --expect-refusal "needs its token" > /dev/null ||
  fail "token: a peer without the token"
"$py" "$check" "$src" "$port" "$tmp/token.json" --token fe-secreT --expect-refusal "needs its token" > /dev/null ||
  fail "token: a peer with a wrong token"
"$py" "$check" "$src" "$port" "$tmp/token.json" --token fe-secret --until-end --ready-file "$tmp/token.ready" \
  > "$tmp/token.end" &
first=$!
for _ in $(seq 200); do [[ -e $tmp/token.ready ]] && break; sleep 0.05; done
[[ -e $tmp/token.ready ]] || fail "token: the peer with the token received no data"
"$py" "$check" "$src" "$port" "$tmp/token.json" --token fe-secret --expect-refusal "busy" > /dev/null ||
  fail "token: a second peer replaced the first"
sleep 0.2  # the first reads on
kill -TERM $fe_pid
wait $fe_pid || fail "token: the front end exited $? on SIGTERM: $(cat "$tmp/token.log")"
fe_pid=
wait $first || fail "token: the first peer's stream, after the second was refused"
grep -q "^end=front end stopped (SIGTERM)" "$tmp/token.end" || fail "token: no end frame: $(cat "$tmp/token.end")"
# Beyond loopback a token is required: one line, exit 2.
set +e
RADAR_TOKEN= "$py" "$frontend" --config "$tmp/token.json" --port 0 --bind 0.0.0.0 > /dev/null 2> "$tmp/bind.err"
rc=$?
set -e
[[ $rc -eq 2 && $(wc -l < "$tmp/bind.err") -eq 1 ]] && grep -q "token is required" "$tmp/bind.err" ||
  fail "token: --bind 0.0.0.0 without a token: exit $rc: $(cat "$tmp/bind.err")"

config bad_device 200000 2000 float32 Dev9
expect_error bad_device 1 "Device identifier is invalid.*Dev9"
config bad_block 200000 0 float32
expect_error bad_block 2 "key 'block_samples' must be an integer"
cp "$tmp/int16.json" "$tmp/no_nidaqmx.json"
PYTHONPATH= expect_error no_nidaqmx 1 "cannot import nidaqmx"

# ---- radar serve --network / radar record: the toolkit reads the same stream -------------
# One second recorded through serve must hold the stand-in's samples; serve shows the front
# end its token (--token-file), the recorder on loopback needs none.
config serve 200000 2000 int16
start serve --token-file "$tmp/token"
sport=$("$py" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$radar" serve --network "127.0.0.1:$port" --port "$sport" --token-file "$tmp/token" > "$tmp/serve.out" 2> "$tmp/serve.err" &
serve_pid=$!
trap 'kill $fe_pid $serve_pid 2>/dev/null || true; rm -rf "$tmp"' EXIT
for _ in $(seq 100); do
  "$py" -c "import socket; socket.create_connection(('127.0.0.1', $sport), timeout=1)" 2>/dev/null && break
  kill -0 $serve_pid 2>/dev/null || fail "radar serve exited: $(cat "$tmp/serve.err")"
  sleep 0.1
done
"$radar" record --port "$sport" --seconds 1 -o "$tmp/rec.h5" > "$tmp/record.out" 2> "$tmp/record.err" ||
  fail "radar record: $(cat "$tmp/record.err")"
"$py" - "$tmp/rec.h5" "$tmp/serve.json" <<'EOF_PY' || fail "the recording does not hold the front end's samples"
import json, sys
import h5py, numpy as np
from nidaqmx import fake_signal
cfg = json.load(open(sys.argv[2]))
n, rate = cfg["block_samples"], cfg["sample_rate_hz"]
with h5py.File(sys.argv[1], "r") as f:
    iq, scale = f["/iq"][...], f["/iq"].attrs["scale"]
    assert f.attrs["format"] in ("radar-iq", b"radar-iq"), f.attrs["format"]
    assert f.attrs["sample_rate_hz"] == rate and iq.dtype == np.int16 and iq.shape[1:] == (3, 2), iq.shape
assert abs(scale - 1 / 32767) < 1e-15 and iq.shape[0] >= 0.9 * rate, (scale, iq.shape)
# The recording starts at a block boundary of the stream: find which one by the first sample.
counts = lambda c, idx: np.clip(np.rint(fake_signal.volts(c, idx, rate) / scale), -32768, 32767).astype(np.int16)
starts = np.arange(0, 10**6) * n
match = np.all([counts(c, starts) == iq[0, c // 2, c % 2] for c in range(6)], axis=0)
assert match.any(), "the first sample is no block of the stand-in's signal"
first = starts[np.argmax(match)]
idx = np.arange(first, first + iq.shape[0])
for c in range(6):
    assert np.array_equal(iq[:, c // 2, c % 2], counts(c, idx)), "receiver %d component %d" % (c // 2, c % 2)
EOF_PY
kill -TERM $serve_pid $fe_pid
wait $serve_pid $fe_pid || true

# ---- a device failure is not a normal end ---------------------------------------------------
# The card overruns once the recorder has data: serve exits 1 with the reason, record exits 1
# and leaves its file incomplete with the reason in `incomplete_reason`.
config overrun 200000 2000 int16
FAKE_NIDAQMX_OVERRUN_FILE=$tmp/overrun.now start overrun
"$radar" serve --network "127.0.0.1:$port" --port "$sport" > "$tmp/serve2.out" 2> "$tmp/serve2.err" &
serve_pid=$!
for _ in $(seq 100); do
  "$py" -c "import socket; socket.create_connection(('127.0.0.1', $sport), timeout=1)" 2>/dev/null && break
  sleep 0.1
done
"$radar" record --port "$sport" --seconds 20 -o "$tmp/overrun.h5" > "$tmp/record2.out" 2> "$tmp/record2.err" &
rec_pid=$!
for _ in $(seq 100); do [[ -e $tmp/overrun.h5 ]] && break; sleep 0.1; done
touch "$tmp/overrun.now"
set +e
wait $rec_pid; rec_rc=$?
wait $serve_pid; serve_rc=$?
wait $fe_pid
set -e
[[ $rec_rc == 1 ]] || fail "record of a failed device exited $rec_rc: $(cat "$tmp/record2.out" "$tmp/record2.err")"
[[ $serve_rc == 1 ]] || fail "serve of a failed device exited $serve_rc: $(cat "$tmp/serve2.out" "$tmp/serve2.err")"
grep -q "the source failed: .*the front end failed: device error: The application is not able to keep up" "$tmp/serve2.err" ||
  fail "serve's error: $(cat "$tmp/serve2.err")"
grep -q "the stream ended on an error" "$tmp/record2.err" || fail "record's log: $(cat "$tmp/record2.err")"
"$py" - "$tmp/overrun.h5" <<'EOF_PY' || fail "the recording of a failed device"
import sys, h5py
with h5py.File(sys.argv[1], "r") as f:
    assert int(f.attrs["recording_complete"]) == 0, "a failed device's recording looks complete"
    reason = f.attrs["incomplete_reason"]
    reason = reason.decode() if isinstance(reason, bytes) else reason
    assert "keep up with the acquisition" in reason, reason
    assert f["iq"].shape[0] > 0
EOF_PY
"$radar" info "$tmp/overrun.h5" | grep -q "INCOMPLETE: the recording ended on an error: source failed" ||
  fail "info on the failed recording: $("$radar" info "$tmp/overrun.h5")"
echo "ok"
