#!/usr/bin/env bash
# Outputs bit-identical to the reference (tests/regression/README.md): the benchmark's scenes
# through every rung (regression_outputs), and the command line on the bundled sample and
# rig (sim, process in every mode, --online, --csv, analyze drag, calibrate, campaign,
# import), digested and compared with tests/regression/digests.json.
# Usage: regression.sh RADAR_BINARY SOURCE_DIR REGRESSION_OUTPUTS [--write DIGESTS.json]
set -euo pipefail
radar=$(realpath "${1:?usage: regression.sh RADAR SOURCE_DIR REGRESSION_OUTPUTS [--write FILE]}")
src=$(realpath "$2")
outputs=$(realpath "$3")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
run() { "$@" >/dev/null 2>"$tmp/err" || fail "$*: $(cat "$tmp/err")"; }

"$outputs" "$tmp/out/bench" || fail "regression_outputs"
mkdir -p "$tmp/out/cli" && cd "$tmp/out/cli"   # relative names: no message names $tmp
cp "$src/data-samples/drop_h20cm.h5" "$src/data-samples/drop_h20cm.json" "$src/data-samples/rig.json" .
run "$radar" sim drop_h20cm.json -o sim.h5
for mode in fast accurate batch; do
  run "$radar" process drop_h20cm.h5 -o "$mode.h5" --csv "$mode.csv" --mode "$mode"
done
run "$radar" process drop_h20cm.h5 -o online.h5 --online
run "$radar" analyze drag accurate.h5 --force
n=0
for point in -0.05,-0.04,0.205 0.05,-0.03,0.185 0.04,0.05,0.225 0.00,0.00,0.215; do
  n=$((n + 1))
  run "$radar" sim rig.json -o "rig$n.h5" --release-point $point --seed $((20260400 + n))
done
run "$radar" calibrate rig1.h5 rig2.h5 rig3.h5 -o geometry.json
run "$radar" process rig4.h5 -o rig4-result.h5 --mode accurate --geometry geometry.json
for h in 0.10 0.15; do
  sed "s/\"initial_position_m\": \[0.0, 0.0, 0.205\]/\"initial_position_m\": [0.0, 0.0, $h]/" drop_h20cm.json >"h$h.json"
  run "$radar" sim "h$h.json" -o "h$h.h5"
done
run "$radar" analyze campaign h0.10.h5 h0.15.h5 drop_h20cm.h5 -o campaign --no-plots
awk 'BEGIN { print "t,I0,Q0,I1,Q1,I2,Q2"; for (n = 0; n < 500; n++) { t = n / 10000; printf "%.6f", t;
  for (k = 0; k < 3; k++) printf ",%.6f,%.6f", cos(40 * t + k), 0.9 * sin(40 * t + k + 0.1); print "" } }' >lab.csv
cat >setup.json <<'JSON'
{"geometry": {"tx": [1.4, 0.0, 0.9], "rx": [[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65]]},
 "scene": {"initial_position_m": [0.0, 0.0, 0.205], "projectile_radius_m": 0.005}, "carrier_frequency_hz": 1e10}
JSON
run "$radar" import lab.csv --setup setup.json -o lab.h5 --sample-rate 10000
rm drop_h20cm.h5 drop_h20cm.json rig.json lab.csv setup.json h0.10.json h0.15.json  # inputs, not outputs

if [[ "${4:-}" == "--write" ]]; then
  /usr/bin/python3 "$src/tests/regression/digest.py" "$tmp/out" -o "$5"
else
  /usr/bin/python3 "$src/tests/regression/digest.py" "$tmp/out" --check "$src/tests/regression/digests.json"
fi
