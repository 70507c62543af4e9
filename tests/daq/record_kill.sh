#!/usr/bin/env bash
# Crash safety of `radar record`: 16 recorders of one `radar serve --simulate` stream are
# killed with SIGKILL at times drawn from a fixed seed, uniform in [0.2, 3] s after their
# start, four at a time. A reference recorder beside them records the whole stream. After
# each kill the file must open (SWMR read, h5py and `radar info`), say it is incomplete, have
# no gap, hold every sample up to 0.5 s before the kill (`--flush 0.5`, the largest allowed),
# and each sample must be bit for bit the reference's at the same stream index. A recorder
# killed before it made its file (the first ~0.1 s) must leave no file under the final name.
# Usage: record_kill.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/../cli/common.bash"
py=/usr/bin/python3
serve_pid= ref_pid=
trap '[[ -n $ref_pid ]] && kill $ref_pid 2>/dev/null; [[ -n $serve_pid ]] && kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT
now() { date +%s.%N; }

# At rest throughout: a drop would end each plain recording at its reset (docs/daq.md).
"$radar" serve --simulate --port 0 --drop-every 0 --seed 7 >"$tmp/serve.out" 2>"$tmp/serve.err" &
serve_pid=$!
for _ in $(seq 50); do grep -q " on 127.0.0.1:" "$tmp/serve.out" && break; sleep 0.1; done
port=$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$tmp/serve.out")
[[ -n $port ]] || fail "serve printed no port: $(cat "$tmp/serve.out" "$tmp/serve.err")"

"$radar" record --port "$port" -o "$tmp/ref.h5" >"$tmp/ref.out" 2>"$tmp/ref.err" &
ref_pid=$!
for _ in $(seq 50); do [[ -e $tmp/ref.h5 ]] && break; sleep 0.1; done
[[ -e $tmp/ref.h5 ]] || fail "the reference recorder made no file: $(cat "$tmp/ref.err")"

# Fixed seed: the same 16 kill times on every run.
mapfile -t delays < <("$py" -c 'import random; r = random.Random(20261214); print("\n".join(f"{r.uniform(0.2, 3.0):.3f}" for _ in range(16)))')
for group in 0 1 2 3; do
  killers=()
  for j in 0 1 2 3; do
    i=$((group * 4 + j))
    (
      start=$(now)
      "$radar" record --port "$port" --flush 0.5 -o "$tmp/k$i.h5" >/dev/null 2>&1 &
      pid=$!
      sleep "${delays[$i]}"
      kill -KILL $pid
      echo "$i $start $(now)" >>"$tmp/kills"
      wait $pid 2>/dev/null
    ) &
    killers+=($!)
  done
  wait "${killers[@]}"
done

kill -INT $ref_pid
wait $ref_pid || fail "the reference recorder exited $?: $(cat "$tmp/ref.err")"
ref_pid=

"$py" - "$tmp" <<'PY' || fail "the killed recordings"
import sys, datetime, h5py, numpy as np
tmp = sys.argv[1]
FS = 200e3
# The flush interval (0.5 s) plus slack: the recorder flushes in its receive loop, which
# wakes at least every 0.1 s, and only after a whole 10 ms block arrived; 0.09 s more for
# scheduling on two loaded cores and for the shell's `date` around the kill.
LOSS_S = 0.5 + 0.1 + 0.01 + 0.09

def unix(iso):
    return datetime.datetime.fromisoformat(iso.rstrip("Z")).replace(tzinfo=datetime.timezone.utc).timestamp()

with h5py.File(f"{tmp}/ref.h5", "r") as ref:
    assert int(ref.attrs["recording_complete"]) == 1
    assert ref["gaps"].shape[0] == 0, "the reference has gaps"
    ref_first = int(ref.attrs["stream_first_index"])
    ref_iq = ref["iq"][()]
worst = []
for line in open(f"{tmp}/kills"):
    i, start, killed = line.split()
    start, killed = float(start), float(killed)
    path = f"{tmp}/k{i}.h5"
    try:
        f = h5py.File(path, "r", swmr=True)
    except FileNotFoundError:
        assert killed - start <= LOSS_S, f"k{i}: killed {killed - start:.2f} s after its start and no file"
        worst.append(0.0)
        continue
    with f:
        assert int(f.attrs["recording_complete"]) == 0, f"k{i}: a killed recording says complete"
        assert f["gaps"].shape[0] == 0, f"k{i}: gaps"
        n = f["iq"].shape[0]
        first = int(f.attrs["stream_first_index"])
        # Samples the server had sent by the kill: the stream's clock is the block timestamps.
        st = f.attrs["start_time"]
        available = (killed - unix(st.decode() if isinstance(st, bytes) else str(st))) * FS
        lost_s = (available - n) / FS
        assert lost_s <= LOSS_S, f"k{i}: {n} samples, {lost_s:.3f} s short of the {available:.0f} sent before the kill"
        at = first - ref_first
        assert at >= 0 and at + n <= ref_iq.shape[0], f"k{i}: outside the reference"
        assert f["iq"][:n].tobytes() == ref_iq[at:at + n].tobytes(), f"k{i}: samples differ from the reference"
        worst.append(lost_s)
print(f"{len(worst)} kills; lost at most {max(worst):.3f} s (bound {LOSS_S} s)")
PY
for f in "$tmp"/k*.h5; do
  "$radar" info "$f" >"$tmp/info" 2>&1 || fail "info on $(basename "$f"): $(cat "$tmp/info")"
  grep -q "INCOMPLETE" "$tmp/info" || fail "info on $(basename "$f") does not say it is incomplete"
done
echo "ok"
