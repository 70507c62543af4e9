#!/usr/bin/env bash
# radar serve and radar record on loopback, as the lab runs them: `serve --simulate` then
# `record --seconds 5` gives a radar-iq v1 file of 5 s at 200 kHz without gaps; a second
# recorder killed with SIGKILL after ~3.5 s of a 10 s recording leaves a file that opens and
# holds at least 2.5 s; an existing file is never overwritten without --force; SIGTERM stops
# the server cleanly.
# Usage: serve_record.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

radar=${1:?usage: serve_record.sh RADAR_BINARY SOURCE_DIR}
src=${2:?usage: serve_record.sh RADAR_BINARY SOURCE_DIR}
py=/usr/bin/python3
tmp=$(mktemp -d)
serve_pid=
trap '[[ -n $serve_pid ]] && kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$radar" serve --simulate --port 0 --drop-every 0 >"$tmp/serve.out" 2>"$tmp/serve.err" &
serve_pid=$!
for _ in $(seq 50); do grep -q " on 127.0.0.1:" "$tmp/serve.out" && break; sleep 0.1; done
port=$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$tmp/serve.out")
[[ -n $port ]] || fail "serve printed no port: $(cat "$tmp/serve.out" "$tmp/serve.err")"

"$radar" record --port "$port" --seconds 5 -o "$tmp/five.h5" >"$tmp/rec.out" 2>"$tmp/rec.err" &
rec5=$!
"$radar" record --port "$port" --seconds 10 -o "$tmp/killed.h5" >/dev/null 2>&1 &
rec10=$!
sleep 3.5
kill -KILL $rec10
wait $rec5 || fail "record --seconds 5 exited $?: $(cat "$tmp/rec.err")"
grep -q "1 file, 1000000 samples, 0 gaps" "$tmp/rec.out" || fail "record summary: $(cat "$tmp/rec.out")"

"$py" - "$tmp/five.h5" "$tmp/killed.h5" <<'PY' || fail "the recordings"
import sys, h5py
five, killed = sys.argv[1], sys.argv[2]
with h5py.File(five, "r") as f:
    assert f.attrs["format"] == "radar-iq" and int(f.attrs["format_version"]) == 1, "not radar-iq v1"
    assert f["iq"].shape == (1000000, 3, 2), f["iq"].shape
    assert float(f.attrs["sample_rate_hz"]) == 200e3
    assert int(f.attrs["recording_complete"]) == 1
    assert f["gaps"].shape[0] == 0, "gaps in a loopback recording"
with h5py.File(killed, "r", swmr=True) as f:   # SWMR read: the writer died with the file open
    n = f["iq"].shape[0]
    assert n >= 2.5 * 200e3, f"only {n} samples survived the SIGKILL"
    assert int(f.attrs["recording_complete"]) == 0, "a killed recording must not look complete"
PY
"$radar" info "$tmp/killed.h5" >"$tmp/info.out" 2>&1 || fail "info on the killed recording: $(cat "$tmp/info.out")"
grep -qi "incomplete" "$tmp/info.out" || fail "info does not say the killed recording is incomplete: $(cat "$tmp/info.out")"

# Never overwritten without being asked; with --force it is.
before=$(md5sum <"$tmp/five.h5")
"$radar" record --port "$port" --seconds 0.1 -o "$tmp/five.h5" >/dev/null 2>"$tmp/err"
[[ $? == 2 ]] || fail "record over an existing file did not exit 2"
grep -q "five.h5" "$tmp/err" || fail "the refusal does not name the file: $(cat "$tmp/err")"
[[ $(md5sum <"$tmp/five.h5") == "$before" ]] || fail "an existing recording was changed"
"$radar" record --port "$port" --seconds 0.1 -o "$tmp/five.h5" --force >/dev/null 2>&1 || fail "--force"

# Control: status answers without a token on loopback; trigger starts a drop at once.
"$radar" control status --port "$port" >"$tmp/status" || fail "control status"
grep -q '"streaming": true' "$tmp/status" || fail "status: $(cat "$tmp/status")"
"$radar" control trigger --port "$port" >/dev/null || fail "control trigger"
"$radar" control trigger --port "$port" >/dev/null 2>"$tmp/err"
[[ $? == 1 ]] && grep -q "dropping" "$tmp/err" || fail "a second trigger during the drop: $(cat "$tmp/err")"

kill -TERM $serve_pid
wait $serve_pid || fail "serve did not exit 0 on SIGTERM"
serve_pid=
grep -q "stopped after .* on a signal" "$tmp/serve.out" || fail "serve's last line: $(cat "$tmp/serve.out")"
echo "ok"
