#!/usr/bin/env bash
# radar calibrate as the lab uses it: five drops of the rig (data-samples/rig.json, files off
# by up to 2 cm) calibrated, a sixth processed with --geometry against its truth and against
# the nominal geometry; the plan; and every bad input exiting 2 (or 1) with one line, no file.
# Usage: calibrate.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"

rig="$src/data-samples/rig.json"
n=0
for point in -0.05,-0.04,0.205 0.05,-0.03,0.185 0.04,0.05,0.225 -0.04,0.05,0.195 0.00,0.00,0.215 0.02,-0.02,0.200; do
  n=$((n + 1))
  "$radar" sim "$rig" -o "$tmp/drop$n.h5" --release-point $point --seed $((20260400 + n)) >/dev/null 2>"$tmp/err" ||
    fail "sim drop $n: $(cat "$tmp/err")"
done
drops=("$tmp"/drop{1..5}.h5)
"$radar" calibrate "${drops[@]}" -o "$tmp/geometry.json" --report "$tmp/report.txt" --plots "$tmp/plots" \
  >"$tmp/out" 2>"$tmp/err" || fail "calibrate: $(cat "$tmp/err")"
[[ ! -s "$tmp/err" ]] || fail "calibrate warned: $(cat "$tmp/err")"
grep -q "along the line of sight known to" "$tmp/out" || fail "no precision in words: $(cat "$tmp/out")"
grep -q "rank 113 of 113" "$tmp/report.txt" || fail "the report file: $(cat "$tmp/report.txt")"
[[ -s "$tmp/plots/residuals.csv" ]] || fail "no residuals.csv"
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then [[ -s "$tmp/plots/residuals.png" ]] || fail "no residuals.png"; fi
compgen -G "$tmp/plots/*.tmp-*" >/dev/null && fail "a temporary figure left in $tmp/plots"
no_temporaries

for g in nominal calibrated; do
  opt=() && [[ $g == calibrated ]] && opt=(--geometry "$tmp/geometry.json")
  "$radar" process "$tmp/drop6.h5" -o "$tmp/$g.h5" --mode accurate "${opt[@]}" >/dev/null 2>"$tmp/err" ||
    fail "process with the $g geometry: $(cat "$tmp/err")"
done
if /usr/bin/python3 -c "import h5py" 2>/dev/null; then
  /usr/bin/python3 - "$tmp" <<'PY' || fail "the calibration does not meet the lab's acceptance"
import json, sys
import h5py, numpy as np
tmp = sys.argv[1]
g = json.load(open(f"{tmp}/geometry.json"))
assert len(g["rx_m"]) == 3 and len(g["covariance_m2"]["matrix"]) == 12 and len(g["receivers"]) == 3
assert g["fit"]["rank"] == g["fit"]["parameters"] and len(g["fit"]["runs"]) == 5
with h5py.File(f"{tmp}/drop6.h5", "r") as f:
    truth = f["truth"]
    v_true, tt, tz = truth.attrs["impact_speed_mps"], truth["time_s"][()], truth["position_m"][:, 2]
    release, contact = truth.attrs["release_time_s"], truth.attrs["contact_time_s"]
    # The calibrated antennas lie within 4 sigma of the true ones, coordinate by coordinate.
    z = (np.array(g["rx_m"]) - truth["rx_m"][()]) / np.array(g["rx_sigma_m"])
    assert np.all(np.abs(z) < 4), f"rx z-scores {z}"
err = {}
for name in ("nominal", "calibrated"):
    with h5py.File(f"{tmp}/{name}.h5", "r") as r:
        t, zr = r["trajectory/time_s"][()], r["trajectory/position_m"][:, 2]
        m = (t > release) & (t < contact)  # the free fall
        rmse = float(np.sqrt(np.mean((zr[m] - np.interp(t[m], tt, tz)) ** 2)))
        err[name] = (abs(r["impact"].attrs["speed_mps"] - v_true), rmse)
print(err)
(dv, dz), (nv, nz) = err["calibrated"], err["nominal"]
assert dv < 0.005 * v_true and dz < 0.5e-3, err          # the lab's 0.5 % and 0.5 mm
assert dv <= 0.5 * nv and dz <= 0.5 * nz, err             # at most half the nominal geometry's error
PY
fi

# The plan: predicted precision for proposed release points, no data.
"$radar" calibrate --plan "$rig" --release-point 0,0,0.2 --release-point 0.05,0,0.19 --release-point 0,0.05,0.21 \
  >"$tmp/plan.txt" 2>"$tmp/err" || fail "plan: $(cat "$tmp/err")"
grep -q "predicted for 3 release point(s)" "$tmp/plan.txt" || fail "plan output: $(cat "$tmp/plan.txt")"

# Stage runs: a garbled CSV names its line.
printf 't_s,x_m,y_m,z_m\n0.1,0,0,0.2\n0.05,0,0,0.2\n' >"$tmp/stage.csv"
x="$tmp/x.json"
expect 2 "$x" "stage.csv.*line 3" -- "$radar" calibrate --stage "$tmp/drop1.h5,$tmp/stage.csv" -o "$x"
expect 2 "$x" "missing.h5" -- "$radar" calibrate "$tmp/missing.h5" -o "$x"
expect 2 "$x" "-o GEOMETRY.json" -- "$radar" calibrate "${drops[@]}"
expect 2 "" "geometry.json" -- "$radar" calibrate "${drops[@]}" -o "$tmp/geometry.json"
expect 2 "$x" "--release-point" -- "$radar" calibrate --plan "$rig" --release-point 0,0
expect 2 "$x" "prior_sigma_m" -- "$radar" calibrate "${drops[@]}" -o "$x" --prior-sigma -1
# Another rig's drop in the set: one nominal geometry per set.
"$radar" sim "$src/data-samples/drop_h20cm.json" -o "$tmp/other.h5" >/dev/null || fail "sim other"
expect 2 "$x" "one nominal geometry" -- "$radar" calibrate "${drops[0]}" "$tmp/other.h5" -o "$x"
# A release at the bed: no free fall to calibrate with (the data, not the usage: exit 1).
"$radar" sim "$rig" -o "$tmp/low.h5" --release-point 0,0,0.007 >/dev/null 2>&1 || fail "sim low"
expect 1 "$x" "free fall" -- "$radar" calibrate "$tmp/low.h5" -o "$x"
no_temporaries
echo "calibrate: ok"
