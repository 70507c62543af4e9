#!/usr/bin/env bash
# radar serve --replay --fast into radar record, as the issue tried it: a replay has no clock,
# so it waits for its slowest lossless reader and the recording equals the file sample for
# sample, on every one of three runs, the last with a slow lossless reader beside the
# recorder; a replay whose file cannot be read halfway fails serve and record (exit 1) and
# leaves the recording incomplete with the reason.
# Usage: serve_replay.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

radar=${1:?usage: serve_replay.sh RADAR_BINARY SOURCE_DIR}
src=${2:?usage: serve_replay.sh RADAR_BINARY SOURCE_DIR}
py=/usr/bin/python3
tmp=$(mktemp -d)
serve_pid=
trap '[[ -n $serve_pid ]] && kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# 4 s of the bundled drop, int16: 800000 samples, 400 blocks of 10 ms.
"$py" -c "import json, sys; s = json.load(open(sys.argv[1])); s['duration_s'] = 4.0; json.dump(s, open(sys.argv[2], 'w'))" \
  "$src/data-samples/drop_h20cm.json" "$tmp/scene.json"
"$radar" sim "$tmp/scene.json" --int16 -o "$tmp/source.h5" >/dev/null 2>"$tmp/sim.err" || fail "sim: $(cat "$tmp/sim.err")"

# serve ARGS...: starts radar serve on a free port; sets serve_pid and port.
serve() {
  "$radar" serve "$@" --port 0 >"$tmp/serve.out" 2>"$tmp/serve.err" &
  serve_pid=$!
  port=
  for _ in $(seq 100); do
    port=$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$tmp/serve.out")
    [[ -n $port ]] && return 0
    kill -0 $serve_pid 2>/dev/null || fail "serve exited: $(cat "$tmp/serve.err")"
    sleep 0.1
  done
  fail "serve printed no port: $(cat "$tmp/serve.out" "$tmp/serve.err")"
}

# A lossless reader at 3 ms a block (the replay itself makes one in well under 1 ms): every
# block must arrive, in order, and the stream end with the count of what was produced.
slow_reader() {
  PYTHONPATH=$src/daq/frontends "$py" - "$port" <<'PY'
import json, socket, sys, time
import radar_frames as rf
s = socket.create_connection(("127.0.0.1", int(sys.argv[1])))
dec, blocks, expect = rf.Decoder(), 0, None
while True:
    data = s.recv(1 << 16)
    if not data:
        sys.exit("closed before the end frame")
    dec.feed(data)
    while (f := dec.next()) is not None:
        ftype, seq, payload = f
        if ftype == rf.DATA:
            d = rf.decode_data(payload)
            if expect is not None and d["first_index"] != expect:
                sys.exit("block %d: first_index %d, expected %d" % (seq, d["first_index"], expect))
            expect = d["first_index"] + d["num_samples"]
            blocks += 1
            time.sleep(0.003)
        elif ftype == rf.END:
            end = json.loads(payload)
            if end["end_index"] != expect or end["failed"]:
                sys.exit("end %r after index %d" % (end, expect))
            print(blocks)
            sys.exit(0)
PY
}

for run in 1 2 3; do
  wait_clients=1
  [[ $run == 3 ]] && wait_clients=2
  serve --replay "$tmp/source.h5" --fast --wait-clients $wait_clients
  "$radar" record --port "$port" -o "$tmp/run$run.h5" >"$tmp/rec.out" 2>"$tmp/rec.err" &
  rec_pid=$!
  if [[ $run == 3 ]]; then
    blocks=$(slow_reader) || fail "run $run: the slow reader: $blocks"
    [[ $blocks == 400 ]] || fail "run $run: the slow reader got $blocks blocks, not 400"
  fi
  wait $rec_pid || fail "run $run: record exited $?: $(cat "$tmp/rec.out" "$tmp/rec.err")"
  wait $serve_pid || fail "run $run: serve exited $?: $(cat "$tmp/serve.err")"
  serve_pid=
  grep -q "1 file, 800000 samples, 0 gaps" "$tmp/rec.out" || fail "run $run: $(cat "$tmp/rec.out")"
done
"$py" - "$tmp/source.h5" "$tmp"/run{1,2,3}.h5 <<'PY' || fail "a replayed recording differs from its file"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r") as f:
    want = f["iq"][()]
for path in sys.argv[2:]:
    with h5py.File(path, "r") as f:
        assert int(f.attrs["recording_complete"]) == 1, path
        assert f["gaps"].shape[0] == 0, path
        assert np.array_equal(f["iq"][()], want), path + ": not sample for sample the file"
PY

# A file that cannot be read halfway: its 10th gzip chunk overwritten.
"$py" - "$tmp/source.h5" "$tmp/broken.h5" <<'PY' || fail "making the broken file"
import sys, h5py
with h5py.File(sys.argv[1], "r") as a, h5py.File(sys.argv[2], "w") as b:
    for k, v in a.attrs.items():
        b.attrs[k] = v
    for name in a:
        if name != "iq":
            a.copy(name, b)
    iq = b.create_dataset("iq", data=a["iq"][()], chunks=(4096, 3, 2), compression="gzip")
    for k, v in a["iq"].attrs.items():
        iq.attrs[k] = v
    at = iq.id.get_chunk_info(10).byte_offset
with open(sys.argv[2], "r+b") as f:
    f.seek(at + 10)
    f.write(bytes(200))
PY
serve --replay "$tmp/broken.h5" --fast --wait-clients 1
"$radar" record --port "$port" -o "$tmp/broken-rec.h5" >"$tmp/rec.out" 2>"$tmp/rec.err"
[[ $? == 1 ]] || fail "record of a replay that failed did not exit 1: $(cat "$tmp/rec.out" "$tmp/rec.err")"
wait $serve_pid
[[ $? == 1 ]] || fail "serve of a file it cannot read did not exit 1: $(cat "$tmp/serve.err")"
serve_pid=
grep -q "radar: error: the source failed: .*broken.h5: /iq: cannot read samples" "$tmp/serve.err" ||
  fail "serve's error: $(cat "$tmp/serve.err")"
[[ $(wc -l <"$tmp/serve.err") == 1 ]] || fail "serve's error is not one line: $(cat "$tmp/serve.err")"
"$radar" info "$tmp/broken-rec.h5" | grep -q "INCOMPLETE: the recording ended on an error: source failed: .*cannot read samples" ||
  fail "info of the recording: $("$radar" info "$tmp/broken-rec.h5")"
echo "ok"
