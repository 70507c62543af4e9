#!/usr/bin/env bash
# The token of `radar serve` from a file or the environment, not only argv (issue 20, item 7):
# serve --token-file F --token-on-loopback refuses status, the stream and watch without it,
# with one line and exit 2; control, record and watch take the same --token-file or
# RADAR_TOKEN; the token never shows in `ps`; a token file readable by others is warned of.
# --token-on-loopback puts loopback clients on the path a client beyond loopback takes.
# Usage: serve_token.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

radar=${1:?usage: serve_token.sh RADAR_BINARY SOURCE_DIR}
tmp=$(mktemp -d)
serve_pid=
trap '[[ -n $serve_pid ]] && kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
unset RADAR_TOKEN

printf 'lab-secret-42\n' > "$tmp/token"
chmod 600 "$tmp/token"
"$radar" serve --simulate --port 0 --drop-every 0 --token-file "$tmp/token" --token-on-loopback --handshake 0.3 \
  >"$tmp/serve.out" 2>"$tmp/serve.err" &
serve_pid=$!
for _ in $(seq 50); do grep -q " on 127.0.0.1:" "$tmp/serve.out" && break; sleep 0.1; done
port=$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)$/\1/p' "$tmp/serve.out")
[[ -n $port ]] || fail "serve printed no port: $(cat "$tmp/serve.out" "$tmp/serve.err")"
ps -o args= -p $serve_pid | grep -q "lab-secret" && fail "the token shows in ps: $(ps -o args= -p $serve_pid)"
[[ -s $tmp/serve.err ]] && fail "serve warned of a private token file: $(cat "$tmp/serve.err")"

# Without the token: nothing, one line, exit 2 (the server refused the connection).
"$radar" control status --port "$port" >"$tmp/out" 2>"$tmp/err"
rc=$?
[[ $rc == 2 && $(wc -l <"$tmp/err") == 1 ]] && grep -q "needs its token" "$tmp/err" ||
  fail "status without the token: exit $rc: $(cat "$tmp/out" "$tmp/err")"
"$radar" watch --port "$port" --plain --seconds 0.5 >"$tmp/out" 2>"$tmp/err"
[[ $? == 2 ]] && grep -q "needs its token" "$tmp/err" || fail "watch without the token: $(cat "$tmp/err")"

# With it, from the file or the environment.
"$radar" control status --port "$port" --token-file "$tmp/token" >"$tmp/status" || fail "status --token-file: $(cat "$tmp/status")"
grep -q '"ok": true' "$tmp/status" || fail "status: $(cat "$tmp/status")"
RADAR_TOKEN=lab-secret-42 "$radar" control status --port "$port" >/dev/null || fail "status with RADAR_TOKEN"
"$radar" record --port "$port" --token-file "$tmp/token" --seconds 0.5 -o "$tmp/rec.h5" >"$tmp/rec.out" 2>"$tmp/rec.err" ||
  fail "record --token-file: $(cat "$tmp/rec.out" "$tmp/rec.err")"
grep -q "1 file, 100000 samples, 0 gaps" "$tmp/rec.out" || fail "record: $(cat "$tmp/rec.out")"
RADAR_TOKEN=lab-secret-42 "$radar" watch --port "$port" --plain --seconds 0.5 >"$tmp/watch.out" 2>&1 ||
  fail "watch with RADAR_TOKEN: $(cat "$tmp/watch.out")"

# A token file others can read works, with a warning.
chmod 644 "$tmp/token"
"$radar" control status --port "$port" --token-file "$tmp/token" >/dev/null 2>"$tmp/err" || fail "status, a 644 token file"
grep -q "warning: --token-file .*readable by group or others" "$tmp/err" || fail "no warning: $(cat "$tmp/err")"
"$radar" control status --port "$port" --token-file "$tmp/missing" >/dev/null 2>"$tmp/err"
[[ $? == 2 ]] && grep -q "token-file" "$tmp/err" || fail "a missing token file: $(cat "$tmp/err")"

kill -TERM $serve_pid
wait $serve_pid || fail "serve did not exit 0 on SIGTERM"
serve_pid=
echo "ok"
