#!/usr/bin/env bash
# radar process --geometry: a calibration's geometry file (radar-geometry v1) replaces the
# recording's antenna positions and gives its determined receiver constants; what it leaves
# undetermined is warned about; a missing or garbled file and a file for another receiver
# count are bad input: exit 2, one line naming the file, no output left behind.
# Usage: process_geometry.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"

sample="$src/data-samples/drop_h20cm.h5"
# The sample's geometry and receivers (data-samples/drop_h20cm.json) as a calibration gives
# them; it left rx[1].y and receiver 1's constants undetermined.
rx='[[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65]]'
cat >"$tmp/calib.json" <<EOF
{"format": "radar-geometry", "version": 1,
 "tx_m": [1.4, 0.0, 0.9], "rx_m": $rx,
 "tx_sigma_m": [1e-4, 1e-4, 1e-4], "rx_sigma_m": [[1e-4, 1e-4, 1e-4], [1e-4, null, 1e-4], [1e-4, 1e-4, 1e-4]],
 "receivers": [{"gain": 1.10, "gain_sigma": 1e-3, "skew_deg": 5.0, "skew_sigma_deg": 0.05},
               {"gain": 0.85, "gain_sigma": null, "skew_deg": -8.0, "skew_sigma_deg": null},
               {"gain": 1.20, "gain_sigma": 1e-3, "skew_deg": 10.0, "skew_sigma_deg": 0.05}],
 "fit": {"cost": 1.0}, "provenance": {"command_line": "radar calibrate ..."}}
EOF
"$radar" process "$sample" -o "$tmp/r.h5" --geometry "$tmp/calib.json" >"$tmp/out" 2>"$tmp/err" || fail "--geometry: $(cat "$tmp/err")"
grep -q "impact speed 1.98" "$tmp/out" || fail "--geometry: no impact speed: $(cat "$tmp/out")"
grep -q "warning: $tmp/calib.json: .*rx\[1\].y" "$tmp/err" || fail "--geometry: no warning on rx[1].y: $(cat "$tmp/err")"
grep -q "warning: .*receivers\[1\].*estimated" "$tmp/err" || fail "--geometry: no warning on receivers[1]: $(cat "$tmp/err")"
"$radar" info "$tmp/r.h5" >"$tmp/info" || fail "info cannot read the result"
grep -q "geometry.*from $tmp/calib.json" "$tmp/info" || fail "the result does not name the geometry file: $(cat "$tmp/info")"
# Receivers 0 and 2 take the file's constants (a circle fit), receiver 1 its own ellipse.
[[ $(grep -c " constants$" "$tmp/info") == 2 ]] || fail "not two receivers with the file's constants: $(cat "$tmp/info")"
"$radar" process "$sample" -o "$tmp/plain.h5" -q || fail "without --geometry"
grep -q "geometry.*the recording's" <("$radar" info "$tmp/plain.h5") || fail "the result does not say the recording's geometry"

# --receiver-constants and --estimate-iq win over the file's constants; the positions still apply.
echo '[{"gain": 1.1, "skew_deg": 5}, null, {"gain": 1.2, "skew_deg": 10}]' >"$tmp/constants.json"
"$radar" process "$sample" -o "$tmp/c.h5" --geometry "$tmp/calib.json" --receiver-constants "$tmp/constants.json" -q \
  2>"$tmp/err" || fail "--geometry --receiver-constants: $(cat "$tmp/err")"
grep -q "receivers\[1\]" "$tmp/err" && fail "--receiver-constants: warned about the file's receivers"
"$radar" process "$sample" -o "$tmp/e.h5" --geometry "$tmp/calib.json" --estimate-iq -q 2>/dev/null || fail "--estimate-iq"
grep -q " constants$" <("$radar" info "$tmp/e.h5") && fail "--estimate-iq: the file's constants were used"
"$radar" process "$sample" -o "$tmp/o.h5" --geometry "$tmp/calib.json" --online -q 2>/dev/null || fail "--online"

# A geometry 2 cm off changes the answer: the file's positions are the ones located with.
sed -e 's/"tx_m": \[1.4, 0.0, 0.9\]/"tx_m": [1.42, 0.0, 0.9]/' "$tmp/calib.json" >"$tmp/off.json"
"$radar" process "$sample" -o "$tmp/off.h5" --geometry "$tmp/off.json" >"$tmp/out" 2>/dev/null || fail "off geometry"
grep -q "impact speed 1.98090 " "$tmp/out" && fail "a geometry 2 cm off gave the right impact speed: $(cat "$tmp/out")"

expect_one_line 2 "$tmp/missing.json" -- "$radar" process "$sample" -o "$tmp/x.h5" --geometry "$tmp/missing.json"
echo '{"tx_m": [1.4, 0.0' >"$tmp/garbled.json"
expect_one_line 2 "$tmp/garbled.json" -- "$radar" process "$sample" -o "$tmp/x.h5" --geometry "$tmp/garbled.json"
echo "{\"tx_m\": [1.4, 0.0, 0.9], \"rx_m\": $rx, \"tx_sigma\": [0, 0, 0]}" >"$tmp/typo.json"
expect_one_line 2 "unknown key 'tx_sigma'" -- "$radar" process "$sample" -o "$tmp/x.h5" --geometry "$tmp/typo.json"
echo '{"tx_m": [1.4, 0.0, 0.9], "rx_m": [[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65], [1.3, 0, 0.8]]}' >"$tmp/four.json"
expect_one_line 2 "geometry ($tmp/four.json): 4 receivers, but the recording $sample has 3" -- \
  "$radar" process "$sample" -o "$tmp/x.h5" --geometry "$tmp/four.json"
expect_one_line 2 "4 receivers" -- "$radar" process "$sample" -o "$tmp/x.h5" --geometry "$tmp/four.json" --online
no_temporaries
echo "process_geometry.sh: all checks passed"
