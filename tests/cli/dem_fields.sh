#!/usr/bin/env bash
# radar dem fields on the bundled LIGGGHTS dump (data-samples/dem_pour.dump): FIELDS.h5 in
# its layout as h5py reads it, the sphere out of the bed and in /intruder, the bed's mass
# conserved; bad dumps exit 2 with one line naming the file and the line, leaving nothing.
# Usage: dem_fields.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"

dump="$src/data-samples/dem_pour.dump"
"$radar" dem fields "$dump" -o "$tmp/f.h5" --timestep 2e-6 --intruder-type 2 --axis 0,0 >"$tmp/out" 2>"$tmp/err" ||
  fail "dem fields: $(cat "$tmp/err")"
grep -q "^5 frames of 1 files, 295 bed particles" "$tmp/out" || fail "summary: $(cat "$tmp/out")"
if /usr/bin/python3 -c "import h5py" 2>/dev/null; then
  /usr/bin/python3 - "$tmp/f.h5" "$dump" <<'PY' || fail "FIELDS.h5"
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
assert f.attrs["format"] == "radar-dem-fields" and f.attrs["format_version"] == 1, dict(f.attrs)
assert abs(f.attrs["width_m"] - 1.5e-3) < 1e-12 and abs(f.attrs["particle_density_kg_m3"] - 92) < 1e-3
t, rho, z = f["time_s"][:], f["rho_m"][:], f["z_m"][:]
assert np.allclose(t, 2e-6 * np.arange(60000, 70001, 2500)), t
for name in ("packing_fraction", "velocity_z_mps", "velocity_rho_mps", "kinetic_pressure_pa"):
    assert f[name].shape == (5, len(z), len(rho)), (name, f[name].shape)
pos = f["intruder/position_m"][:]
assert np.isnan(pos[0]).all() and np.all(np.diff(pos[1:, 2]) < 0), pos  # absent, then falling
# The bed's mass (295 beads of 1.30062e-6 kg) is the integral of rho: within the 4.3 %-per-
# particle bound of the grid's sum at cell = w, averaged over 295 random offsets (0.3 %).
mass = (f["packing_fraction"][0] * 92 * 2 * np.pi * rho[None, :]).sum() * f.attrs["cell_rho_m"] * f.attrs["cell_z_m"]
assert abs(mass / (295 * 1.30062e-6) - 1) < 0.01, mass
PY
fi
expect 2 "" "exists" -- "$radar" dem fields "$dump" -o "$tmp/f.h5" --timestep 2e-6
# Bad dumps: one line, FILE:LINE, exit 2, no output.
expect_one_line 2 "dem_pour.dump:1: the frame has no ITEM: TIME" -- "$radar" dem fields "$dump" -o "$tmp/x.h5"
head -n 200 "$dump" >"$tmp/cut.dump"
expect_one_line 2 "cut.dump:200: truncated frame" -- "$radar" dem fields "$tmp/cut.dump" -o "$tmp/x.h5" --timestep 2e-6
sed '9s/ radius / r /' "$dump" >"$tmp/nocol.dump"
expect_one_line 2 "nocol.dump:9: ATOMS has no column 'radius'" -- "$radar" dem fields "$tmp/nocol.dump" -o "$tmp/x.h5" --timestep 2e-6
sed '4s/295/296/' "$dump" >"$tmp/count.dump"
expect_one_line 2 "count.dump:305: count mismatch" -- "$radar" dem fields "$tmp/count.dump" -o "$tmp/x.h5" --timestep 2e-6
expect_one_line 2 "timestep_s" -- "$radar" dem fields "$dump" -o "$tmp/x.h5" --timestep -1
no_temporaries
echo "dem fields: ok"
