#!/usr/bin/env bash
# radar dem run on the bundled small scene (data-samples/dem_small.json: 3137 beads 60 mm deep,
# a glass sphere; 25-35 s on one core), then the whole chain on that one run (issue 21,
# item 8): dem fields -> dem cavity -> dem pressure -> analyze drag of RUN/result.h5 ->
# analyze campaign with the run beside the bundled radar recording, their numbers checked
# against each other and the scene. Before it: bad scenes exit 2 with one line naming the
# field, a failing engine exits 1 with its last error line.
# Usage: dem_run.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"

scene="$src/data-samples/dem_small.json"
# Bad input, before anything runs or is written.
echo '{"fill_height": 0.04}' >"$tmp/typo.json"
expect_one_line 2 "typo.json: unknown key 'fill_height'" -- "$radar" dem run "$tmp/typo.json" -o "$tmp/r0"
echo '{"impact_speed_mps": 1, "release_height_m": 0.1}' >"$tmp/both.json"
expect_one_line 2 "scene.release_height_m" -- "$radar" dem run "$tmp/both.json" -o "$tmp/r0"
echo '{"restitution": 1.5}' >"$tmp/range.json"
expect_one_line 2 "scene.restitution = 1.5" -- "$radar" dem run "$tmp/range.json" -o "$tmp/r0"
expect_one_line 2 "--np" -- "$radar" dem run "$scene" -o "$tmp/r0" --np 0
[[ ! -e "$tmp/r0" ]] || fail "a bad scene left its run directory behind"
mkdir "$tmp/full" && touch "$tmp/full/x"
expect_one_line 2 "exists and is not empty" -- "$radar" dem run "$scene" -o "$tmp/full"
# An engine that fails as LIGGGHTS does: the error line among its output, exit 1.
printf '#!/bin/sh\necho "LIGGGHTS (fake)"\necho "ERROR: Illegal fix wall/gran command (fake.cpp:1)"\necho "more noise"\nexit 1\n' >"$tmp/fake"
chmod +x "$tmp/fake"
run_expecting 1 "the settle run failed (exit 1" "$radar" dem run "$scene" -o "$tmp/r1" --engine "$tmp/fake" -q
grep -q "ERROR: Illegal fix wall/gran command (fake.cpp:1)$" "$tmp/err" || fail "not the last error line: $(cat "$tmp/err")"
run_expecting 2 "none: cannot run it" "$radar" dem run "$scene" -o "$tmp/r2" --engine "$tmp/none" -q
# The same under mpirun (--np 2: the real run below is on one process): two engines started,
# the error line still found among their output.
run_expecting 1 "ERROR: Illegal fix wall/gran command (fake.cpp:1)" "$radar" dem run "$scene" -o "$tmp/r3" --engine "$tmp/fake" --np 2 -q
[[ $(grep -c "^LIGGGHTS (fake)" "$tmp/r3/settle.out") == 2 ]] || fail "--np 2: not two engines: $(cat "$tmp/r3/settle.out")"

# The real run (Debian's liggghts; the README's apt-get line installs it), on one process: a
# bed this small is faster so (docs/dem.md: MPI's exchanges cost more than they share), and
# the suite's other tests have the second core. Launched with a relative -o: the result must
# still name its input absolutely.
(cd "$tmp" && "$radar" dem run "$scene" -o run --np 1) >"$tmp/out" 2>"$tmp/err" || fail "dem run: $(cat "$tmp/err")"
grep -q "^radar dem run: 3137 beads settled" "$tmp/out" || fail "summary: $(cat "$tmp/out")"
for f in scene.json settle.liggghts impact.liggghts settle.dump impact.dump sphere.dump result.h5 trajectory.csv drag_scene.json; do
  [[ -s "$tmp/run/$f" ]] || fail "no $f in the run"
done
/usr/bin/python3 - "$tmp/run" <<'PY' || fail "result.h5"
import os, sys, json, h5py, numpy as np
run = sys.argv[1]
f = h5py.File(run + "/result.h5", "r")
assert f.attrs["format"] == "radar-result" and f.attrs["num_receivers"] == 0, dict(f.attrs)
# Its input named absolutely, wherever the run was launched, with the input's size.
inp = f.attrs["input_file"]
assert inp == os.path.realpath(run + "/drag_scene.json"), inp
assert f.attrs["input_size_bytes"] == os.path.getsize(inp), dict(f.attrs)
t, pos, vel = f["trajectory/time_s"][:], f["trajectory/position_m"][:], f["trajectory/velocity_mps"][:]
assert f["trajectory/path_m"].shape == (len(t), 0)
# Every trajectory_interval_s (1e-4 s rounded to the engine's steps: within one step).
dt = np.diff(t)
assert np.all(np.abs(dt - 1e-4) < 8e-6), (dt.min(), dt.max())
imp = f["impact"].attrs
# The sphere flies free until it touches the bed, so its speed there is the scene's 1 m/s up
# to how far the bed's top under it moved between the settled dump and the contact: measured
# 4 um (np 1) and 0.5 um (np 2) here (0.3 % of a bead's radius; the beads still creep and the
# restart drops the walls' contact history); 10 um allowed: g 10 um / v = 1e-4 m/s. The
# dump's 6 digits add 5e-7 m/s.
assert imp["found"] == 1 and abs(imp["speed_mps"] - 1.0) < 9.81 * 10e-6 / 1.0, dict(imp)
# It stops in the bed (plastic beads 60 mm deep, a 2500 kg/m^3 sphere: 34 mm measured), its
# bottom above the floor (z = 0) by more than a bead.
scene = json.load(open(run + "/drag_scene.json"))["scene"]
# lam of the drag law: the container's radius (20 mm), not the seed paper's 0.15 m.
assert scene["drag_length_m"] == json.load(open(run + "/scene.json"))["container_radius_m"], scene
depth = imp["position_m"][2] - pos[:, 2]
assert 0.02 < depth.max() and pos[:, 2].min() - scene["projectile_radius_m"] > 3e-3, (depth.max(), pos[:, 2].min())
assert abs(vel[-1, 2]) < 0.05, vel[-1]
PY

# The bed's fields from the impact dump, at the decks' step; the sphere (type 2) as the intruder.
step=$(awk '$1 == "timestep" { print $2 }' "$tmp/run/impact.liggghts")
[[ -n $step ]] || fail "no timestep line in impact.liggghts"
"$radar" dem fields "$tmp/run/impact.dump" -o "$tmp/fields.h5" --timestep "$step" --intruder-type 2 -q ||
  fail "dem fields: $(cat "$tmp/err")"
"$radar" dem cavity "$tmp/fields.h5" >"$tmp/cavity" 2>"$tmp/err" || fail "dem cavity: $(cat "$tmp/err")"
"$radar" dem pressure "$tmp/fields.h5" >"$tmp/pressure" 2>"$tmp/err" || fail "dem pressure: $(cat "$tmp/err")"
/usr/bin/python3 - "$tmp/run" "$tmp/fields.h5" <<'PY' || fail "the fields, the cavity, the pressure length"
import sys, json, h5py, numpy as np
run, fields = sys.argv[1:]
scene = json.load(open(run + "/scene.json"))
surface = json.load(open(run + "/drag_scene.json"))["scene"]["bed_surface_z_m"]
r = h5py.File(run + "/result.h5", "r")
t_run, z_run = r["trajectory/time_s"][:], r["trajectory/position_m"][:, 2]
f = h5py.File(fields, "r")
t = f["time_s"][:]
# A frame every output_interval_s over the impact run, its first at the run's start.
assert len(t) == round(scene["impact_time_s"] / scene["output_interval_s"]) + 1 and t[0] == 0, t
# The intruder of the fields is the trajectory's sphere: at the frames' times the same height,
# to the dumps' 6 digits (0.1 um at 0.06 m) and the interpolation between the sphere's samples
# (1e-4 s apart: a dt^2 / 8 = 1.25e-9 m per m/s^2 of deceleration, 0.1 um at 80 m/s^2).
zi = f["intruder/position_m"][:, 2]
flying = ~np.isnan(zi)
assert flying.sum() >= len(t) - 1, zi
assert np.allclose(zi[flying], np.interp(t[flying], t_run, z_run), atol=2e-7, rtol=0), np.abs(zi[flying] - np.interp(t[flying], t_run, z_run)).max()
# The settled bed's packing at the first frame, in its bulk (off the walls, the floor and the
# surface by 4 w, the kernel's reach): 0.596 measured (the nodes' scatter 0.012), the scene's
# 0.6 expected; any random packing lies between random loose (0.55) and random close (0.64),
# plus the kernel's 1 % (tests/libradar/dem): [0.55, 0.66].
rho, z, phi = f["rho_m"][:], f["z_m"][:], f["packing_fraction"][0]
w = f.attrs["width_m"]
bulk = phi[np.ix_((z > 4 * w) & (z < surface - 4 * w), rho < scene["container_radius_m"] - 4 * w)]
assert 0.55 < np.nanmean(bulk) < 0.66, np.nanmean(bulk)
# The cavity pinches off behind the sphere: a neck below the surface and above the sphere's
# deepest point, inside the run's time, and a power law with a finite, nonzero sigma.
c = dict(f["cavity"].attrs)
assert np.isfinite(c["alpha"]) and 0 < c["alpha_sigma"] < c["alpha"] < 1, c
assert 0 < c["collapse_time_s"] < scene["impact_time_s"] and c["fit_points"] >= 5, c
assert 0 < c["collapse_depth_m"] and c["collapse_z_m"] > z_run.min(), (c, z_run.min())
# The kinetic pressure ahead of the sphere decays over a length of the order of 2D/5 (4 mm):
# finite, its sigma nonzero and smaller than it, and well within one diameter.
p = dict(f["pressure_profile"].attrs)
D = 2 * scene["sphere_radius_m"]
assert np.isfinite(p["decay_length_m"]) and 0 < p["decay_length_sigma_m"] < p["decay_length_m"] < D, p
PY

# The drag law of the run as a radar run's (the scene from its drag_scene.json), and from its CSV.
"$radar" analyze drag "$tmp/run/result.h5" >"$tmp/drag" 2>"$tmp/err" || fail "analyze drag: $(cat "$tmp/err")"
"$radar" analyze drag "$tmp/run/trajectory.csv" --csv-scene "$tmp/run/drag_scene.json" >"$tmp/drag_csv" 2>"$tmp/err" ||
  fail "analyze drag csv: $(cat "$tmp/err")"
cmp -s "$tmp/drag" "$tmp/drag_csv" || fail "the result and its CSV fit apart: $(cat "$tmp/drag" "$tmp/drag_csv")"
/usr/bin/python3 - "$tmp/run" <<'PY' || fail "/drag"
import sys, json, h5py, numpy as np
run = sys.argv[1]
r = h5py.File(run + "/result.h5", "r")
d = dict(r["drag"].attrs)
for k in ("gamma_kg_per_m", "kappa_n_per_m", "z_max_m"):
    s = d[k.replace("_kg_per_m", "_sigma_kg_per_m").replace("_n_per_m", "_sigma_n_per_m").replace("_max_m", "_max_sigma_m")]
    assert np.isfinite(d[k]) and d[k] > 0 and 0 < s < 0.2 * d[k], (k, d)
# z_max within the bed (its centre above the floor by its radius), and equal to the
# trajectory's last depth (the sphere at rest there: 9 mm/s measured, 1 um per 0.1 ms) within
# the fit's error of it: z_max's sigma and the data's scatter about the law (residual RMS),
# 3 sigma of the two together.
scene = json.load(open(run + "/drag_scene.json"))["scene"]
assert 0 < d["z_max_m"] < scene["bed_surface_z_m"], (d["z_max_m"], scene)
contact = r["impact"].attrs["position_m"][2]
last = contact - r["trajectory/position_m"][-1, 2]
assert abs(d["z_max_m"] - last) < 3 * np.hypot(d["z_max_sigma_m"], d["residual_rms_m"]), (d["z_max_m"], last, d)
assert d["stop_time_s"] > 0, d  # it stops inside the run
PY

# The fit a campaign makes of a DEM run: its impact held at the engine's (--fixed-impact).
"$radar" analyze drag "$tmp/run/trajectory.csv" --csv-scene "$tmp/run/drag_scene.json" --fixed-impact >"$tmp/fixed" ||
  fail "analyze drag --fixed-impact"

# The campaign: the DEM run (as RUN/result.h5) beside the bundled radar recording.
cp "$src/data-samples/drop_h20cm.h5" "$tmp/drop_h20cm.h5"
sum_before=$(sha256sum <"$tmp/run/result.h5")
"$radar" analyze campaign "$tmp/drop_h20cm.h5" "$tmp/run/result.h5" -o "$tmp/c" --jobs 2 >"$tmp/out" 2>"$tmp/err" ||
  fail "campaign: $(cat "$tmp/err")"
[[ $(sha256sum <"$tmp/run/result.h5") == "$sum_before" ]] || fail "the campaign rewrote the DEM run's result.h5"
grep -q "2 run(s), 2 ok (1 radar, 1 dem), 0 failed" "$tmp/out" || fail "summary: $(cat "$tmp/out")"
grep -q "^gamma against the impact speed (1 radar, 1 dem): not fitted" "$tmp/out" || fail "the laws' sources: $(cat "$tmp/out")"
check_rows() {  # TABLE: the DEM row is the run's fit with its impact held; the radar row its recording's
  /usr/bin/python3 - "$1" "$tmp/run/result.h5" "$tmp/fixed" <<'PY'
import sys, csv, os, re, h5py, numpy as np
table, result, fixed = sys.argv[1:]
rows = {r["source"]: r for r in csv.DictReader(open(table))}
assert sorted(rows) == ["dem", "radar"] and all(r["status"] == "ok" for r in rows.values()), rows
dem, radar = rows["dem"], rows["radar"]
h = h5py.File(result, "r")
d, imp = h["drag"].attrs, h["impact"].attrs
# Its impact speed is result.h5's, the engine's (the table prints 9 digits), with no sigma.
v = float(dem["impact_speed_mps"])
assert abs(v / imp["speed_mps"] - 1) < 1e-8 and float(dem["impact_speed_sigma_mps"]) == 0, (v, imp["speed_mps"], dem)
# gamma, kappa and z_max are analyze drag --fixed-impact's (printed to 5 digits), with sigmas.
g, k, z = (float(x) for x in re.match(r"gamma (\S+) .* kappa (\S+) .* z_max (\S+) \+-", open(fixed).read()).groups())
for col, want in (("gamma_kg_per_m", g), ("kappa_n_per_m", k), ("z_max_m", 1e-3 * z)):
    assert abs(float(dem[col]) / want - 1) < 1e-4, (col, dem[col], want)
for col in ("gamma_sigma", "kappa_sigma", "z_max_sigma_m"):
    assert 0 < float(dem[col]) < np.inf, (col, dem)
# Held or refined, the two fits of one run agree within the refined one's sigmas (3 of them).
for col, key, sig in (("gamma_kg_per_m", "gamma_kg_per_m", "gamma_sigma_kg_per_m"),
                      ("kappa_n_per_m", "kappa_n_per_m", "kappa_sigma_n_per_m")):
    assert abs(float(dem[col]) - d[key]) < 3 * d[sig], (col, dem[col], d[key], d[sig])
# h is the height the contact speed implies (v^2 / 2g), H = h + z_max.
assert abs(float(dem["h_m"]) - v * v / (2 * 9.81)) < 1e-8 and abs(float(dem["H_m"]) - float(dem["h_m"]) - float(dem["z_max_m"])) < 1e-8, dem
# The radar run: the bundled drop, 0.2 m at 1.9809 m/s to z_max 0.0909 m (data-samples/README.md;
# the fits are good to 1e-3 m/s and 1 mm there).
assert abs(float(radar["h_m"]) - 0.2) < 1e-9 and abs(float(radar["impact_speed_mps"]) - 1.9809) < 1e-3, radar
assert abs(float(radar["z_max_m"]) - 0.0909) < 1e-3, radar
base = os.path.dirname(table)
for r in rows.values():
    assert os.path.getsize(os.path.join(base, r["trajectory_csv"])) > 0, r
PY
}
check_rows "$tmp/c/campaign.csv" || fail "campaign rows: $(cat "$tmp/c/campaign.csv")"
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
  for png in trajectories drag_speed zmax_speed zmax_power; do [[ -s "$tmp/c/$png.png" ]] || fail "no $png.png"; done
fi
# The campaign's own radar result and the run's folder given back as runs: neither reprocessed
# (the radar result is read as it is, not its recording), the same rows.
"$radar" analyze campaign "$tmp/c/drop_h20cm-result.h5" "$tmp/run" -o "$tmp/c2" -q --no-plots || fail "campaign of results"
check_rows "$tmp/c2/campaign.csv" || fail "campaign of results: $(cat "$tmp/c2/campaign.csv")"
[[ ! -e "$tmp/c2/drop_h20cm-result-result.h5" ]] || fail "a result given as a run was processed again"
# A campaign that would rewrite one of its runs (drop_h20cm.h5's result is c/drop_h20cm-result.h5): refused.
expect 2 "" "drop_h20cm-result.h5" -- "$radar" analyze campaign "$tmp/c/drop_h20cm-result.h5" "$tmp/drop_h20cm.h5" -o "$tmp/c" -q
[[ $(sha256sum <"$tmp/run/result.h5") == "$sum_before" ]] || fail "a campaign rewrote the DEM run's result.h5"
# The run cut at 40 ms (the sphere stops at 84 ms), its folder moved (its scene found beside
# it): the campaign says it is still moving at the end of its data, with its name.
mkdir "$tmp/short" && cp "$tmp/run/drag_scene.json" "$tmp/short/"
/usr/bin/python3 - "$tmp/run/result.h5" "$tmp/short/result.h5" <<'PY' || fail "cutting the run"
import sys, h5py, numpy as np
src, dst = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "w")
for k, v in src.attrs.items():
    dst.attrs[k] = v
dst.attrs["input_file"] = "elsewhere/drag_scene.json"
keep = src["trajectory/time_s"][:] < 0.04
for name, obj in src.items():
    if name == "trajectory":
        g = dst.create_group(name)
        for k, d in obj.items():
            g[k] = d[:][keep] if d.shape[0] == len(keep) else d[:]
    elif name != "drag":
        src.copy(obj, dst, name)
PY
"$radar" analyze campaign "$tmp/short" -o "$tmp/c3" -q --no-plots 2>"$tmp/err" || fail "the cut run: $(cat "$tmp/err")"
grep -q "still moving at the end of their data.*short/result.h5" "$tmp/err" || fail "still moving not said: $(cat "$tmp/err")"
echo "dem_run: ok"
