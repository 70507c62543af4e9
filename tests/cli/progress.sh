#!/usr/bin/env bash
# Long work shows a progress line with the time left in a terminal and nothing in a pipe:
# radar process on a 30 s recording, once under a pseudo-terminal (script(1)), once piped.
# Usage: progress.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

source "$(dirname "$0")/common.bash"

sed -e 's/"duration_s": 0.4/"duration_s": 30/' "$src/data-samples/drop_h20cm.json" >"$tmp/long.json"
"$radar" sim "$tmp/long.json" -o "$tmp/long.h5" >/dev/null || fail "sim"
script -qec "'$radar' process '$tmp/long.h5' -o '$tmp/a.h5' --threads 1" /dev/null >"$tmp/tty" || fail "process in a terminal"
tr '\r' '\n' <"$tmp/tty" | grep -qE '^radar process \[#*\.*\] +[0-9]+%' || fail "no progress line in a terminal: $(cat -v "$tmp/tty")"
grep -q "100%" "$tmp/tty" || fail "the progress line never reached 100 %"
"$radar" process "$tmp/long.h5" -o "$tmp/b.h5" --threads 1 >"$tmp/out" 2>"$tmp/err" || fail "process in a pipe"
[[ ! -s "$tmp/err" ]] || fail "a pipe got output on stderr: $(cat -v "$tmp/err")"
echo "progress.sh: all checks passed"
