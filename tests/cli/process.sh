#!/usr/bin/env bash
# radar process end to end on the command line: the bundled sample succeeds and prints the
# impact speed; bad input exits 2, data that cannot be processed exits 1, each with one line
# on stderr naming the file; no output is left behind and the input is never written over.
# Usage: process.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

source "$(dirname "$0")/common.bash"

sample="$src/data-samples/drop_h20cm.h5"
"$radar" process "$sample" -o "$tmp/r.h5" --csv "$tmp/r.csv" >"$tmp/out" 2>"$tmp/err" || fail "sample: $(cat "$tmp/err")"
grep -q "impact speed 1.98" "$tmp/out" || fail "sample: no impact speed printed: $(cat "$tmp/out")"
head -1 "$tmp/r.csv" | grep -q "^time_s,x_m,y_m,z_m" || fail "csv header"
"$radar" info "$tmp/r.h5" >/dev/null || fail "info cannot read the result"
# The rung options parse and run: a shorter impact window, g free, the batch mode.
"$radar" process "$sample" -o "$tmp/w.h5" --impact-window 0.05 --free-g -q || fail "--impact-window --free-g"
"$radar" process "$sample" -o "$tmp/b.h5" --mode batch -q || fail "--mode batch"
# The scene's declarations overridden: a drift modelled on the vertical drop (none found), the
# index estimated, constants from a file; contradicting overrides are bad usage.
"$radar" process "$sample" -o "$tmp/d.h5" --lateral-drift on -q 2>"$tmp/err" || fail "--lateral-drift on: $(cat "$tmp/err")"
grep -q "lateral drift: (" "$tmp/err" || fail "--lateral-drift on: no drift line: $(cat "$tmp/err")"
"$radar" process "$sample" -o "$tmp/e.h5" --bed-index estimate --lateral-drift off -q 2>/dev/null || fail "--bed-index estimate"
echo '[{"gain": 1.1, "skew_deg": 5}, null, {"gain": 1.2, "skew_deg": 10}]' >"$tmp/constants.json"
"$radar" process "$sample" -o "$tmp/c.h5" --receiver-constants "$tmp/constants.json" -q || fail "--receiver-constants"
expect 2 "$tmp/x.h5" "estimate-iq" -- "$radar" process "$sample" -o "$tmp/x.h5" --estimate-iq --receiver-constants "$tmp/constants.json"
# Out of its range: the option named as typed, with its range and unit.
expect 2 "$tmp/x.h5" "--smoothing-window = 2: must be in \[0, 1\] s" -- "$radar" process "$sample" -o "$tmp/x.h5" --smoothing-window 2
expect 2 "$tmp/x.h5" "--vertical-max-iterations = \"0.5\": must be an integer" -- "$radar" process "$sample" -o "$tmp/x.h5" --vertical-max-iterations 0.5
echo '[{"gain": 1.1}]' >"$tmp/bad-constants.json"
expect 2 "$tmp/x.h5" "receiver_constants\[0\]" -- "$radar" process "$sample" -o "$tmp/x.h5" --receiver-constants "$tmp/bad-constants.json"

touch "$tmp/existing.h5"
expect 2 "" "existing.h5" -- "$radar" process "$sample" -o "$tmp/existing.h5"
expect 2 "$tmp/x.h5" "missing.h5" -- "$radar" process "$tmp/missing.h5" -o "$tmp/x.h5"
echo "not hdf5" >"$tmp/text.h5"
expect 2 "$tmp/x.h5" "text.h5" -- "$radar" process "$tmp/text.h5" -o "$tmp/x.h5"
: >"$tmp/empty.h5"
expect 2 "$tmp/x.h5" "empty.h5" -- "$radar" process "$tmp/empty.h5" -o "$tmp/x.h5"
head -c 1000000 "$sample" >"$tmp/truncated.h5"
expect 2 "$tmp/x.h5" "truncated.h5" -- "$radar" process "$tmp/truncated.h5" -o "$tmp/x.h5"
expect 2 "" "--mode" -- "$radar" process "$sample" -o "$tmp/x.h5" --mode fastest

cp "$sample" "$tmp/input.h5"
before=$(sha1sum <"$tmp/input.h5")
expect 2 "" "input" -- "$radar" process "$tmp/input.h5" -o "$tmp/input.h5" --force
[[ $(sha1sum <"$tmp/input.h5") == "$before" ]] || fail "the input was modified"

# A recording at rest throughout: valid, but nothing to process.
sed -e 's/"release_time_s": 0.04/"release_time_s": 0.399/' "$src/data-samples/drop_h20cm.json" >"$tmp/still.json"
"$radar" sim "$tmp/still.json" -o "$tmp/still.h5" >/dev/null || fail "sim of a still scene"
expect 1 "$tmp/x.h5" "no motion" -- "$radar" process "$tmp/still.h5" -o "$tmp/x.h5"
ls -A "$tmp" | grep -q '^\.' && fail "a temporary file was left: $(ls -A "$tmp")"
echo "process.sh: all checks passed"
