#!/usr/bin/env bash
# radar dem cavity and radar dem pressure end to end, on synthetic dumps with a known answer
# (tests/cli/dem_synth.py): /cavity and /pressure_profile written into FIELDS.h5 atomically and
# replaced only with --force, alpha and xi within 4 sigma of the truth; a run without a
# pinch-off or without an intruder exits 1, a file that is no fields file exits 2. Then radar
# dem plot on both: the four maps at the times asked, the cavity's and the pressure's figures
# with their numbers, each skipped with the command that makes it where its group is missing.
# Usage: dem_analyses.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"
/usr/bin/python3 -c "import numpy, h5py" 2>/dev/null || { echo "skipped: no numpy/h5py"; exit 0; }

mkdir -p "$tmp/c" "$tmp/p"
/usr/bin/python3 "$src/tests/cli/dem_synth.py" collapse "$tmp/c" && /usr/bin/python3 "$src/tests/cli/dem_synth.py" pressure "$tmp/p" ||
  fail "dem_synth.py"
"$radar" dem fields "$tmp"/c/dump.*.txt -o "$tmp/c.h5" --timestep 1e-6 --axis 0,0 -q || fail "fields (collapse)"
"$radar" dem cavity "$tmp/c.h5" >"$tmp/out" 2>"$tmp/err" || fail "cavity: $(cat "$tmp/err")"
grep -q "^alpha 0\.[0-9]* +- " "$tmp/out" || fail "cavity printed: $(cat "$tmp/out")"
"$radar" dem fields "$tmp/p/dump.sphere.txt" -o "$tmp/p.h5" --timestep 1e-6 --axis 0,0 --intruder-type 2 -q ||
  fail "fields (pressure)"
"$radar" dem pressure "$tmp/p.h5" -q || fail "pressure"
/usr/bin/python3 - "$tmp/c.h5" "$tmp/p.h5" <<'PY' || fail "/cavity, /pressure_profile"
import sys, h5py, numpy as np
c = h5py.File(sys.argv[1], "r")["cavity"]
a = dict(c.attrs)
assert abs(a["alpha"] - 0.42) < 4 * a["alpha_sigma"], a
assert abs(a["collapse_time_s"] - 0.05) < 4 * a["collapse_time_sigma_s"], a
assert abs(a["collapse_z_m"] - 0.035) < 0.0095 and a["threshold"] == 0.64 and a["fit_points"] >= 10, a
assert abs(a["collapse_depth_m"] - (a["surface_z_m"] - a["collapse_z_m"])) < 1e-12, a
assert c["profile_m"].shape == (22, len(h5py.File(sys.argv[1], "r")["z_m"])), c["profile_m"].shape
p = h5py.File(sys.argv[2], "r")["pressure_profile"]
b = dict(p.attrs)
assert abs(b["decay_length_m"] - 4e-3) < 4 * b["decay_length_sigma_m"], b
assert p["scaled"].shape == (11, len(p["z_prime_m"])) and np.nanmax(p["scaled"][:]) == 1, p["scaled"].shape
assert b["fit_range_m"][0] > b["fit_range_m"][1] and b["sector_width_m"] == 0.01, b
PY
# A fields file as another tool writes it with h5py (float32 fields, a 32-bit version, a
# 1-element width, variable-length strings): read alike, alpha as from the original.
/usr/bin/python3 - "$tmp/c.h5" "$tmp/h5py.h5" <<'PY' || fail "h5py copy"
import sys, h5py, numpy as np
src, dst = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "w")
dst.attrs["format"] = "radar-dem-fields"
dst.attrs["format_version"] = np.int32(1)
dst.attrs["width_m"] = np.array([src.attrs["width_m"]])
dst.attrs["particle_density_kg_m3"] = src.attrs["particle_density_kg_m3"]
for name in ("time_s", "rho_m", "z_m", "packing_fraction", "velocity_z_mps", "velocity_rho_mps", "kinetic_pressure_pa"):
    dst[name] = src[name][:].astype(np.float32 if src[name].ndim == 3 else np.float64)
PY
"$radar" dem cavity "$tmp/h5py.h5" >"$tmp/out2" 2>"$tmp/err" || fail "cavity of an h5py file: $(cat "$tmp/err")"
/usr/bin/python3 -c "
import sys, h5py
a, b = (h5py.File(p, 'r')['cavity'].attrs for p in sys.argv[1:])
assert abs(a['alpha'] - b['alpha']) < 0.1 * a['alpha_sigma'], (a['alpha'], b['alpha'])" "$tmp/c.h5" "$tmp/h5py.h5" ||
  fail "float32 fields moved alpha"
# Replaced only with --force; a refused run leaves the file as it was.
cp "$tmp/c.h5" "$tmp/before.h5"
expect 2 "" "/cavity exists" -- "$radar" dem cavity "$tmp/c.h5"
cmp -s "$tmp/c.h5" "$tmp/before.h5" || fail "a refused analysis changed the file"
"$radar" dem cavity "$tmp/c.h5" --force --threshold 0.6 -q || fail "--force"
/usr/bin/python3 -c "import h5py,sys; assert h5py.File(sys.argv[1])['cavity'].attrs['threshold'] == 0.6" "$tmp/c.h5" ||
  fail "--force did not replace /cavity"
no_temporaries
# The bundled LIGGGHTS dump: a sphere barely in, no pinch-off, too few frames ahead of it.
"$radar" dem fields "$src/data-samples/dem_pour.dump" -o "$tmp/pour.h5" --timestep 2e-6 --axis 0,0 -q || fail "pour"
expect 1 "" "processing failed" -- "$radar" dem cavity "$tmp/pour.h5"
expect 1 "" "no intruder" -- "$radar" dem pressure "$tmp/pour.h5"
expect 2 "" "not an HDF5 file" -- "$radar" dem cavity "$tmp/p/dump.sphere.txt"
expect 2 "" "not 'radar-dem-fields'" -- "$radar" dem pressure "$src/data-samples/drop_h20cm.h5"
expect 2 "" "cavity.threshold" -- "$radar" dem cavity "$tmp/c.h5" --force --threshold 2

# radar dem plot. Sizes: figsize x 110 dpi (apps/dem_figures.py): a map row is 3 in a frame
# + 1.4 in wide, so the width says how many frames were drawn; colours: a floor a blank
# canvas or one line does not reach (a colour map of the packing gives thousands).
check_png() { /usr/bin/python3 "$src/tests/cli/figure_check.py" "$@" || fail "dem plot: $1"; }
"$radar" dem plot "$tmp/c.h5" -o "$tmp/cf" --times 0.01,0.04 >"$tmp/out" 2>"$tmp/err" || fail "dem plot: $(cat "$tmp/err")"
for f in packing_fraction velocity_z velocity_rho kinetic_pressure; do
  check_png "$tmp/cf/$f.png" --width 814 --height-range 264,869 --min-colours "$([[ $f == packing_fraction ]] && echo 1500 || echo 300)" \
    --text "Source=$(realpath "$tmp/c.h5")" --text "Description=at t = 10, 40 ms"
done
grep -q "packing_fraction.png: .* at t = 10, 40 ms" "$tmp/out" || fail "dem plot: the frames nearest --times: $(cat "$tmp/out")"
alpha=$(/usr/bin/python3 - "$src/apps" "$tmp/c.h5" <<'PY'
import sys, h5py
sys.path.insert(0, sys.argv[1])
from figure_files import value_sigma
a = h5py.File(sys.argv[2], "r")["cavity"].attrs
print(value_sigma(a["alpha"], a["alpha_sigma"]))
PY
)
check_png "$tmp/cf/cavity.png" --size 1210,495 --min-colours 300 --text "Description=alpha = $alpha;"
[[ ! -e "$tmp/cf/pressure_profile.png" && $(wc -l <"$tmp/err") == 1 ]] || fail "dem plot without /pressure_profile: $(cat "$tmp/err")"
grep -q "pressure_profile.png skipped: .*c.h5 has no /pressure_profile (radar dem pressure " "$tmp/err" ||
  fail "dem plot: the skip not said: $(cat "$tmp/err")"
# The intruder's run: four frames by default, the pressure's figure with xi, no cavity.
"$radar" dem plot "$tmp/p.h5" -q >"$tmp/out" 2>"$tmp/err" || fail "dem plot (pressure): $(cat "$tmp/err")"
[[ ! -s "$tmp/out" ]] || fail "dem plot -q printed: $(cat "$tmp/out")"
check_png "$tmp/p/kinetic_pressure.png" --width 1474 --min-colours 1000
xi=$(/usr/bin/python3 -c "
import sys, h5py; sys.path.insert(0, sys.argv[1]); from figure_files import value_sigma
a = h5py.File(sys.argv[2], 'r')['pressure_profile'].attrs
print(value_sigma(1e3 * a['decay_length_m'], 1e3 * a['decay_length_sigma_m'], 'mm'))" "$src/apps" "$tmp/p.h5")
check_png "$tmp/p/pressure_profile.png" --size 1210,495 --min-colours 300 --text "Description=xi = $xi"
[[ ! -e "$tmp/p/cavity.png" ]] && grep -q "cavity.png skipped: .*(radar dem cavity " "$tmp/err" || fail "dem plot: no cavity skip"
expect 2 "" "packing_fraction.png: exists" -- "$radar" dem plot "$tmp/p.h5"
"$radar" dem plot "$tmp/p.h5" --force -q 2>/dev/null || fail "dem plot --force"
# Bad input: one line, exit 2, no folder; a drawing that fails: exit 1, its line, no folder.
expect_one_line 2 "not an HDF5 file" -- "$radar" dem plot "$tmp/p/dump.sphere.txt" -o "$tmp/x.h5"
expect_one_line 2 "not 'radar-dem-fields'" -- "$radar" dem plot "$src/data-samples/drop_h20cm.h5" -o "$tmp/x.h5"
expect_one_line 2 "--times 0.5: outside the run's frames, 0 to 0.0525 s" -- "$radar" dem plot "$tmp/c.h5" -o "$tmp/x.h5" --times 0.01,0.5
printf 'import sys\nprint("dem_figures.py: the figures could not be drawn: disk full", file=sys.stderr)\nsys.exit(4)\n' >"$tmp/fail.py"
expect 1 "$tmp/nofig" "disk full" -- "$radar" dem plot "$tmp/c.h5" -o "$tmp/nofig" --script "$tmp/fail.py"
no_temporaries
echo "dem analyses: ok"
