#!/usr/bin/env bash
# radar analyze drag on a processed run: /drag written into the result (atomically, and only
# replaced with --force), its numbers near the scene's truth; a run without penetration and a
# result whose recording is gone exit with one line naming the file.
# Usage: analyze.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"

"$radar" sim "$src/data-samples/drop_h20cm.json" -o "$tmp/run.h5" >/dev/null || fail "sim"
"$radar" process "$tmp/run.h5" -o "$tmp/result.h5" --mode accurate >/dev/null 2>&1 || fail "process"
"$radar" analyze drag "$tmp/result.h5" >"$tmp/out" 2>"$tmp/err" || fail "analyze drag: $(cat "$tmp/err")"
grep -q "^gamma 0.00" "$tmp/out" || fail "no gamma printed: $(cat "$tmp/out")"
if /usr/bin/python3 -c "import h5py" 2>/dev/null; then
  /usr/bin/python3 - "$tmp/result.h5" <<'PY' || fail "/drag"
import sys, h5py
d = h5py.File(sys.argv[1], "r")["drag"].attrs
# The scene's truth: gamma 0.006 kg/m, kappa 3 N/m, z_max 0.0909 m (data-samples/README.md).
assert abs(d["gamma_kg_per_m"] / 0.006 - 1) < 0.05 and abs(d["kappa_n_per_m"] / 3 - 1) < 0.10, dict(d)
assert abs(d["z_max_m"] - 0.0909) < 1e-3 and d["gamma_sigma_kg_per_m"] > 0 and d["accelerating_phase"] == 1, dict(d)
PY
fi
cp "$tmp/result.h5" "$tmp/before.h5"
expect 2 "" "--force" -- "$radar" analyze drag "$tmp/result.h5"
cmp -s "$tmp/result.h5" "$tmp/before.h5" || fail "a refused analysis changed the result"
"$radar" analyze drag "$tmp/result.h5" --force -q >"$tmp/out" 2>"$tmp/err" || fail "--force: $(cat "$tmp/err")"
[[ ! -s "$tmp/out" ]] || fail "-q printed: $(cat "$tmp/out")"
no_temporaries

# A result whose recording moved: named, with the option that points to it.
mv "$tmp/run.h5" "$tmp/moved.h5"
expect 2 "" "--recording" -- "$radar" analyze drag "$tmp/result.h5" --force
"$radar" analyze drag "$tmp/result.h5" --force -q --recording "$tmp/moved.h5" || fail "--recording"
# A drop cut before it reaches the bed: no impact, no penetration.
sed 's/"duration_s": 0.4/"duration_s": 0.2/' "$src/data-samples/drop_h20cm.json" >"$tmp/short.json"
"$radar" sim "$tmp/short.json" -o "$tmp/short.h5" >/dev/null && "$radar" process "$tmp/short.h5" -o "$tmp/short-r.h5" >/dev/null 2>&1 ||
  fail "short run"
expect 1 "" "no impact" -- "$radar" analyze drag "$tmp/short-r.h5"
expect 2 "" "missing.h5" -- "$radar" analyze drag "$tmp/missing.h5"
# A trajectory from elsewhere (a DEM code's CSV), fitted by the same code.
/usr/bin/python3 "$src/tests/cli/drag_law_csv.py" 0.01 4.0 1.8 >"$tmp/dem.csv" || fail "dem.csv"
"$radar" analyze drag "$tmp/dem.csv" --csv-scene "$src/data-samples/drop_h20cm.json" --model "$tmp/dem-model.csv" \
  >"$tmp/out" 2>"$tmp/err" || fail "drag on a CSV: $(cat "$tmp/err")"
grep -Eq "^gamma 0.0(0999|100)" "$tmp/out" && grep -Eq "kappa (3.99|4.00)" "$tmp/out" || fail "the CSV's law: $(cat "$tmp/out")"
[[ $(head -1 "$tmp/dem-model.csv") == "t_s,z_m,v_mps,z_model_m,v_model_mps" ]] || fail "--model"
expect 2 "" "--csv-scene" -- "$radar" analyze drag "$tmp/dem.csv"
echo "analyze: ok"
