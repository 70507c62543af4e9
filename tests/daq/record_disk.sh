#!/usr/bin/env bash
# `radar record` when the file cannot be written. A full disk is simulated without root by a
# file size limit (ulimit -f, RLIMIT_FSIZE) with SIGXFSZ ignored, so that write() fails with
# EFBIG as it fails with ENOSPC on a full disk: the recorder must stop with exit 3 and one
# line naming the file, and leave a file that opens (plainly: it was closed cleanly), says
# incomplete and holds at least what it had flushed, every sample bit for bit as a reference
# recorder got it. An output directory it may not write:
# exit 2, one line, before any data flows, nothing left.
# Usage: record_disk.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/../cli/common.bash"
py=/usr/bin/python3
serve_pid= ref_pid=
trap '[[ -n $ref_pid ]] && kill $ref_pid 2>/dev/null; [[ -n $serve_pid ]] && kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT

# At rest throughout: a drop would end each plain recording at its reset (docs/daq.md).
"$radar" serve --simulate --port 0 --drop-every 0 --seed 8 >"$tmp/serve.out" 2>"$tmp/serve.err" &
serve_pid=$!
for _ in $(seq 50); do grep -q " on 127.0.0.1:" "$tmp/serve.out" && break; sleep 0.1; done
port=$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$tmp/serve.out")
[[ -n $port ]] || fail "serve printed no port: $(cat "$tmp/serve.out" "$tmp/serve.err")"

"$radar" record --port "$port" -o "$tmp/ref.h5" >/dev/null 2>"$tmp/ref.err" &
ref_pid=$!
for _ in $(seq 50); do [[ -e $tmp/ref.h5 ]] && break; sleep 0.1; done

# 12 MiB: about 2 s of 3 receivers at 200 kHz in float32 (4.8 MB/s), less the recorder's
# reserve. No `trap '' XFSZ`: the recorder itself ignores SIGXFSZ.
( ulimit -f 12288; exec "$radar" record --port "$port" -o "$tmp/full.h5" ) >"$tmp/out" 2>"$tmp/err"
rc=$?
[[ $rc == 3 ]] || fail "record at the file size limit exited $rc, expected 3: $(cat "$tmp/err")"
[[ $(wc -l <"$tmp/err") == 1 ]] || fail "more than one line on stderr: $(cat "$tmp/err")"
grep -q "full.h5: cannot write: the file size limit is reached" "$tmp/err" || fail "the message: $(cat "$tmp/err")"
kept=$(sed -n 's/.*keeps at least the \([0-9]*\) samples.*/\1/p' "$tmp/err")
[[ -n $kept && $kept -gt 0 ]] || fail "the message does not say what the file keeps: $(cat "$tmp/err")"
sleep 0.5  # the reference must hold everything the limited file does
kill -INT $ref_pid
wait $ref_pid || fail "the reference recorder exited $?: $(cat "$tmp/ref.err")"
ref_pid=

"$py" - "$tmp" "$kept" <<'PY' || fail "the file left at the size limit"
import os, sys, h5py
tmp, kept = sys.argv[1], int(sys.argv[2])
with h5py.File(f"{tmp}/ref.h5", "r") as ref, h5py.File(f"{tmp}/full.h5", "r") as f:
    assert int(f.attrs["recording_complete"]) == 0, "a recording cut by the size limit says complete"
    n = f["iq"].shape[0]
    assert n >= kept, f"{n} samples in the file, the message said {kept}"
    assert os.path.getsize(f"{tmp}/full.h5") <= 12 << 20, "the file outgrew the size limit"
    at = int(f.attrs["stream_first_index"]) - int(ref.attrs["stream_first_index"])
    assert at >= 0 and at + n <= ref["iq"].shape[0], "outside the reference"
    assert f["iq"][:n].tobytes() == ref["iq"][at:at + n].tobytes(), "samples differ from the reference"
    print(f"size limit: the message said {kept} samples ({kept / 200e3:.2f} s) at least; the file has {n}")
PY
"$radar" info "$tmp/full.h5" >"$tmp/info" 2>&1 || fail "info on the cut file: $(cat "$tmp/info")"
grep -q "INCOMPLETE" "$tmp/info" || fail "info does not say the cut file is incomplete: $(cat "$tmp/info")"

# Permission denied: as root access() would allow anything, so the recorder then runs as
# nobody (setpriv, util-linux).
mkdir "$tmp/ro"
chmod 555 "$tmp/ro"
chmod 755 "$tmp"
as_user=()
[[ $(id -u) == 0 ]] && as_user=(setpriv --reuid=65534 --regid=65534 --clear-groups)
expect 2 "$tmp/ro/x.h5" "ro/x.h5: cannot write in directory .*Permission denied" -- \
  "${as_user[@]}" "$radar" record --port "$port" --seconds 1 -o "$tmp/ro/x.h5"
[[ -z $(ls -A "$tmp/ro") ]] || fail "something was left in the directory: $(ls -A "$tmp/ro")"
echo "ok"
