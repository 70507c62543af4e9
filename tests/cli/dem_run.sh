#!/usr/bin/env bash
# radar dem run on the bundled small scene (data-samples/dem_small.json: 2092 beads, about
# 40 s on two cores): the run's files, its result in the radar-result layout, and the drag fit
# and the campaign taking it as a radar run; bad scenes exit 2 with one line naming the field,
# a failing engine exits 1 with its last error line.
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

# The real run (Debian's liggghts; the README's apt-get line installs it).
np=$(( $(nproc) > 1 ? 2 : 1 ))
"$radar" dem run "$scene" -o "$tmp/run" --np "$np" >"$tmp/out" 2>"$tmp/err" || fail "dem run: $(cat "$tmp/err")"
grep -q "^radar dem run: 2092 beads settled" "$tmp/out" || fail "summary: $(cat "$tmp/out")"
for f in scene.json settle.liggghts impact.liggghts settle.dump impact.dump sphere.dump result.h5 trajectory.csv drag_scene.json; do
  [[ -s "$tmp/run/$f" ]] || fail "no $f in the run"
done
/usr/bin/python3 - "$tmp/run" <<'PY' || fail "result.h5"
import sys, json, h5py, numpy as np
run = sys.argv[1]
f = h5py.File(run + "/result.h5", "r")
assert f.attrs["format"] == "radar-result" and f.attrs["num_receivers"] == 0, dict(f.attrs)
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
# It stops in the bed (plastic beads 40 mm deep, a 1000 kg/m^3 sphere), above the floor.
scene = json.load(open(run + "/drag_scene.json"))["scene"]
depth = imp["position_m"][2] - pos[:, 2]
assert 0.01 < depth.max() < scene["bed_surface_z_m"], depth.max()
assert abs(vel[-1, 2]) < 0.05, vel[-1]
PY
"$radar" analyze drag "$tmp/run/result.h5" >"$tmp/drag" 2>"$tmp/err" || fail "analyze drag: $(cat "$tmp/err")"
"$radar" analyze drag "$tmp/run/trajectory.csv" --csv-scene "$tmp/run/drag_scene.json" >"$tmp/drag_csv" 2>"$tmp/err" ||
  fail "analyze drag csv: $(cat "$tmp/err")"
cmp -s "$tmp/drag" "$tmp/drag_csv" || fail "the result and its CSV fit apart: $(cat "$tmp/drag" "$tmp/drag_csv")"
"$radar" analyze campaign "$tmp/run/trajectory.csv" --csv-scene "$tmp/run/drag_scene.json" -o "$tmp/c" --no-plots -q ||
  fail "campaign"
[[ $(grep -c ',"ok",' "$tmp/c/campaign.csv") == 1 ]] || fail "campaign table: $(cat "$tmp/c/campaign.csv")"
