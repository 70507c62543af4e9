#!/usr/bin/env bash
# radar watch against radar serve --simulate: status lines with a tracked drop and a latency
# figure, exit 0 after --seconds or on SIGINT; and a clear error when nothing listens.
# Usage: watch.sh RADAR_BINARY SOURCE_DIR
set -euo pipefail

radar=${1:?usage: watch.sh RADAR_BINARY SOURCE_DIR}
tmp=$(mktemp -d)
serve_pid=
trap '[[ -n $serve_pid ]] && kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$radar" serve --simulate --port 0 --drop-every 2 --first-drop 0.3 > "$tmp/serve.log" 2>&1 &
serve_pid=$!
port=
for _ in $(seq 100); do
  port=$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$tmp/serve.log")
  [[ -n $port ]] && break
  kill -0 $serve_pid 2>/dev/null || fail "serve exited: $(cat "$tmp/serve.log")"
  sleep 0.05
done
[[ -n $port ]] || fail "serve does not listen: $(cat "$tmp/serve.log")"

"$radar" watch --plain --seconds 2 --port "$port" > "$tmp/watch.log" 2>&1 || fail "watch exited $?: $(cat "$tmp/watch.log")"
lines=$(grep -c '^watch t=' "$tmp/watch.log" || true)
(( lines >= 10 )) || fail "$lines status lines in 2 s at 10 Hz: $(cat "$tmp/watch.log")"
grep -q 'state=tracking' "$tmp/watch.log" || fail "no line while tracking: $(cat "$tmp/watch.log")"
grep -Eq '^drop [0-9]+: .* positions, impact [0-9.]+ m/s' "$tmp/watch.log" || fail "no tracked drop: $(cat "$tmp/watch.log")"
grep -Eq 'latency_ms=[0-9]+\.[0-9]' "$tmp/watch.log" || fail "no latency figure: $(cat "$tmp/watch.log")"
grep -Eq '^radar watch: seconds after [0-9]+ blocks: [0-9]+ drops \([1-9][0-9]* tracked\), max latency [0-9.]+ ms' \
  "$tmp/watch.log" || fail "no summary with a tracked drop: $(tail -1 "$tmp/watch.log")"
# Until SIGINT: a clean exit with the summary.
"$radar" watch --plain --port "$port" > "$tmp/int.log" 2>&1 &
watch_pid=$!
sleep 0.7
kill -INT $watch_pid
rc=0
wait $watch_pid || rc=$?
(( rc == 0 )) || fail "watch exited $rc on SIGINT: $(cat "$tmp/int.log")"
grep -q '^radar watch: stopped after' "$tmp/int.log" || fail "no summary after SIGINT: $(tail -1 "$tmp/int.log")"

kill -TERM $serve_pid
wait $serve_pid || fail "serve exited $? on SIGTERM"
serve_pid=

# Nothing listens on the port now: one line on stderr, exit 2.
rc=0
"$radar" watch --plain --seconds 1 --port "$port" > "$tmp/none.log" 2>&1 || rc=$?
(( rc == 2 )) || fail "watch without a server exited $rc, not 2"
grep -q "127.0.0.1:$port" "$tmp/none.log" || fail "the error does not name the address: $(cat "$tmp/none.log")"
echo "watch.sh: ok ($lines status lines)"
