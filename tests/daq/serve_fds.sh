#!/usr/bin/env bash
# `radar serve` out of file descriptors: run under `ulimit -n 40`, it is sent 150 connections
# at once (Python sockets held open for 2 s). accept() then fails with EMFILE: the server must
# not crash nor stop accepting, must keep streaming to the clients it has, and once the
# crowd is gone must answer `status` (counting the failed accepts) and serve a recorder
# without a gap.
# Usage: serve_fds.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/../cli/common.bash"
py=/usr/bin/python3
serve_pid=
trap '[[ -n $serve_pid ]] && kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT

( ulimit -n 40; exec "$radar" serve --simulate --port 0 --drop-every 0 --max-clients 1000 ) >"$tmp/serve.out" 2>"$tmp/serve.err" &
serve_pid=$!
for _ in $(seq 50); do grep -q " on 127.0.0.1:" "$tmp/serve.out" && break; sleep 0.1; done
port=$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$tmp/serve.out")
[[ -n $port ]] || fail "serve printed no port: $(cat "$tmp/serve.out" "$tmp/serve.err")"

"$py" - "$port" <<'PY' || fail "the crowd"
import socket, sys, time
port = int(sys.argv[1])
crowd = []
for _ in range(150):
    s = socket.create_connection(("127.0.0.1", port), timeout=5)  # the kernel's backlog completes it
    crowd.append(s)
time.sleep(2)
served = 0
for s in crowd:
    s.settimeout(0.01)
    try:
        served += bool(s.recv(4))
    except OSError:
        pass
    s.close()
# Some get a hello only as the ones before them close (the backlog drains): how many is
# timing; that the limit bit is what status's accept_errors shows below.
assert served > 0, "none of 150 connections was served"
print(f"{served} of 150 connections served under ulimit -n 40")
PY
kill -0 $serve_pid 2>/dev/null || fail "serve died: $(cat "$tmp/serve.err")"
status=
for _ in $(seq 50); do  # the failed accepts drain from the backlog once descriptors are free
  status=$("$radar" control status --port "$port" 2>/dev/null) && break
  sleep 0.2
done
[[ -n $status ]] || fail "no status after the crowd left"
"$py" -c 'import json, sys; s = json.loads(sys.argv[1]); assert s["accept_errors"] > 0, s' "$status" ||
  fail "status does not count the failed accepts: $status"
"$radar" record --port "$port" --seconds 1 -o "$tmp/after.h5" >"$tmp/rec.out" 2>"$tmp/rec.err" ||
  fail "record after the crowd: $(cat "$tmp/rec.err")"
grep -q "1 file, 200000 samples, 0 gaps" "$tmp/rec.out" || fail "record summary: $(cat "$tmp/rec.out")"
kill -TERM $serve_pid
wait $serve_pid || fail "serve did not exit 0 on SIGTERM: $(cat "$tmp/serve.err")"
serve_pid=
echo "ok"
