#!/usr/bin/env bash
# radar import end to end: a good CSV converts and `radar info` reads the result; a bad CSV
# exits 2 with one line on stderr naming the file and the line, and leaves no output.
# Usage: import.sh RADAR_BINARY SOURCE_DIR
set -euo pipefail

radar=${1:?usage: import.sh RADAR_BINARY SOURCE_DIR}
[[ -x "$radar" ]] || { echo "FAIL: $radar is not executable" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cat > "$tmp/setup.json" <<'EOF'
{
  "geometry": {"tx": [1.4, 0.0, 0.9], "rx": [[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65]]},
  "scene": {"initial_position_m": [0.0, 0.0, 0.205], "projectile_radius_m": 0.005},
  "carrier_frequency_hz": 1e10,
  "description": "cli test"
}
EOF

# 200 samples at 10 kHz, with a time column that must agree with the stated rate.
awk 'BEGIN {
  print "# written by tests/cli/import.sh"
  print "t,I0,Q0,I1,Q1,I2,Q2"
  for (n = 0; n < 200; n++) printf "%.6f,%.4f,%.4f,0.5,0.25,-0.125,0.0625\n", n / 10000, n / 1000, -n / 1000
}' > "$tmp/good.csv"

set +e
"$radar" import "$tmp/good.csv" --setup "$tmp/setup.json" -o "$tmp/good.h5" --time-column t --sample-rate 10000 \
  > "$tmp/stdout" 2> "$tmp/stderr"
rc=$?
set -e
[[ $rc -eq 0 ]] || fail "good CSV: exit $rc, stderr: $(cat "$tmp/stderr")"
grep -q "200 samples x 3 receivers" "$tmp/stdout" || fail "good CSV: unexpected summary: $(cat "$tmp/stdout")"
[[ -f "$tmp/good.h5" ]] || fail "good CSV: no output file"
"$radar" info "$tmp/good.h5" > "$tmp/info" 2>&1 || fail "radar info failed on the import: $(cat "$tmp/info")"
grep -q "N = 200" "$tmp/info" || fail "radar info does not show 200 samples: $(cat "$tmp/info")"

# Refuses to overwrite without --force (exit 2), and overwrites with it.
set +e
"$radar" import "$tmp/good.csv" --setup "$tmp/setup.json" -o "$tmp/good.h5" --sample-rate 10000 2> "$tmp/stderr"
rc=$?
set -e
[[ $rc -eq 2 ]] || fail "existing output without --force: exit $rc, expected 2"
"$radar" import "$tmp/good.csv" --setup "$tmp/setup.json" -o "$tmp/good.h5" --sample-rate 10000 --force -q \
  || fail "--force did not overwrite"

# Line 5 (after the comment and the header) holds a non-number.
head -n 4 "$tmp/good.csv" > "$tmp/bad.csv"
echo "0.000300,0.1,oops,0.5,0.25,-0.125,0.0625" >> "$tmp/bad.csv"
tail -n 20 "$tmp/good.csv" >> "$tmp/bad.csv"
set +e
"$radar" import "$tmp/bad.csv" --setup "$tmp/setup.json" -o "$tmp/bad.h5" --sample-rate 10000 \
  > "$tmp/stdout" 2> "$tmp/stderr"
rc=$?
set -e
[[ $rc -eq 2 ]] || fail "bad CSV: exit $rc, expected 2"
[[ $(wc -l < "$tmp/stderr") -eq 1 ]] || fail "bad CSV: expected one line on stderr, got: $(cat "$tmp/stderr")"
grep -q "$tmp/bad.csv: line 5" "$tmp/stderr" || fail "bad CSV: stderr does not name the file and line 5: $(cat "$tmp/stderr")"
[[ ! -e "$tmp/bad.h5" ]] || fail "bad CSV: an output file was left behind"
leftover=$(find "$tmp" -name '*bad.h5*' | wc -l)  # the writer's temporary is .bad.h5.tmp-*
[[ $leftover -eq 0 ]] || fail "bad CSV: a temporary output was left behind"

echo "ok: radar import"
