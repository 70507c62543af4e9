#!/usr/bin/env bash
# radar process --online: the online tracker over a recording (docs/daq.md) writes a result
# with every drop and prints the impact; options the online tracker cannot run are bad usage
# naming the field; --iq-from reuses an earlier result's IQ corrections from the first drop;
# a recording where nothing moves gives no drop (exit 1).
# Usage: process_online.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

radar=${1:?usage: process_online.sh RADAR_BINARY SOURCE_DIR}
src=${2:?usage: process_online.sh RADAR_BINARY SOURCE_DIR}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The bundled drop released after 0.3 s of rest (the tracker learns 50 ms, holds 200 ms).
sed -e 's/"release_time_s": 0.04/"release_time_s": 0.3/' -e 's/"duration_s": 0.4/"duration_s": 0.7/' \
  "$src/data-samples/drop_h20cm.json" >"$tmp/late.json"
"$radar" sim "$tmp/late.json" -o "$tmp/late.h5" >/dev/null || fail "sim"
"$radar" process --online "$tmp/late.h5" -o "$tmp/r.h5" >"$tmp/out" 2>"$tmp/err" || fail "--online: $(cat "$tmp/err")"
grep -q "impact speed 1.98" "$tmp/out" || fail "--online: no impact speed: $(cat "$tmp/out")"
grep -q "drop 1: .* positions, impact 1.98" "$tmp/err" || fail "--online: no drop line: $(cat "$tmp/err")"
"$radar" info "$tmp/r.h5" >/dev/null || fail "info cannot read the online result"

# --iq-from: an earlier result's IQ corrections, the first drop's from its start ("given");
# a file that is no result is bad input naming it (exit 2).
"$radar" process "$tmp/late.h5" -o "$tmp/offline.h5" -q || fail "offline process"
"$radar" process --online "$tmp/late.h5" -o "$tmp/g.h5" --iq-from "$tmp/offline.h5" >"$tmp/out" 2>"$tmp/err" ||
  fail "--iq-from: $(cat "$tmp/err")"
grep -q "drop 1: .* impact 1.98.*IQ fit: given" "$tmp/err" || fail "--iq-from: the drop did not reuse them: $(cat "$tmp/err")"
"$radar" process --online "$tmp/late.h5" -o "$tmp/g2.h5" --iq-from "$tmp/late.h5" >"$tmp/out" 2>"$tmp/err"
rc=$?
[[ $rc == 2 ]] || fail "--iq-from a recording exited $rc, expected 2"
grep -q "late.h5: .*radar-result" "$tmp/err" || fail "--iq-from a recording: $(cat "$tmp/err")"
[[ ! -e $tmp/g2.h5 ]] || fail "--iq-from a recording left its output"

"$radar" process --online "$tmp/late.h5" -o "$tmp/b.h5" --mode batch >"$tmp/out" 2>"$tmp/err"
rc=$?
[[ $rc == 2 ]] || fail "--online --mode batch exited $rc, expected 2"
grep -q "process.batch" "$tmp/err" || fail "--online --mode batch: $(cat "$tmp/err")"
[[ ! -e $tmp/b.h5 ]] || fail "--online --mode batch left its output"

# The bundled sample is released 40 ms in: the trigger starts after its 50 ms of learning, the
# rest reference is the first 25 ms, before the release: tracked.
"$radar" process --online "$src/data-samples/drop_h20cm.h5" -o "$tmp/s.h5" >"$tmp/out" 2>"$tmp/err" ||
  fail "--online on the bundled sample: $(cat "$tmp/err")"
grep -q "impact speed 1.98" "$tmp/out" || fail "--online on the bundled sample: $(cat "$tmp/out")"

# Nothing moves: no drop, exit 1 naming the file and what the tracker saw.
sed -e 's/"release_time_s": 0.04/"release_time_s": 0.399/' "$src/data-samples/drop_h20cm.json" >"$tmp/still.json"
"$radar" sim "$tmp/still.json" -o "$tmp/still.h5" >/dev/null || fail "sim still"
"$radar" process --online "$tmp/still.h5" -o "$tmp/n.h5" >"$tmp/out" 2>"$tmp/err"
rc=$?
[[ $rc == 1 ]] || fail "--online without motion exited $rc, expected 1: $(cat "$tmp/err")"
grep -q "still.h5: no drop tracked online (0 drops; at rest" "$tmp/err" || fail "--online without motion: $(cat "$tmp/err")"
[[ ! -e $tmp/n.h5 ]] || fail "--online without motion left its output"
echo "process_online.sh: ok"
