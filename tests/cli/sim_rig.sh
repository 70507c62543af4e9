#!/usr/bin/env bash
# radar sim making a calibration set from the rig scene: the loop of data-samples/README.md
# runs (its release points read from there, so the documented commands are the tested ones),
# each file carries the nominal geometry with the true one in /truth; --release-point and
# --nominal-offset parse, and bad values exit 2 with one line naming the option and no file.
# Usage: sim_rig.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

source "$(dirname "$0")/common.bash"

rig="$src/data-samples/rig.json"
points=$(sed -n 's/^ *for point in \(.*\); do$/\1/p' "$src/data-samples/README.md")
[[ $(wc -w <<<"$points") == 6 ]] || fail "README: no loop over six release points found: '$points'"
n=0
for point in $points; do
  n=$((n + 1))
  "$radar" sim "$rig" -o "$tmp/drop$n.h5" --release-point $point --seed $((20260300 + n)) --force >"$tmp/out" 2>"$tmp/err" ||
    fail "drop $n at $point: $(cat "$tmp/err")"
done

if /usr/bin/python3 -c "import h5py" 2>/dev/null; then
  /usr/bin/python3 - "$rig" "$tmp" $points <<'EOF' || fail "the set's files"
import json, sys
import h5py, numpy as np
scene, tmp, points = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3:]
true, nominal = scene["geometry"], scene["nominal_geometry"]
iqs = []
for n, point in enumerate(points, 1):
    with h5py.File(f"{tmp}/drop{n}.h5", "r") as f:
        assert np.array_equal(f["geometry/tx"][()], nominal["tx"]), "file tx is not the nominal one"
        assert np.array_equal(f["geometry/rx"][()], nominal["rx"]), "file rx is not the nominal one"
        assert np.array_equal(f["truth/tx_m"][()], true["tx"]), "truth tx_m is not the true one"
        assert np.array_equal(f["truth/rx_m"][()], true["rx"]), "truth rx_m is not the true one"
        p0 = f["scene"].attrs["initial_position_m"]
        assert np.allclose(p0, [float(v) for v in point.split(",")], rtol=0, atol=1e-15), f"release {p0} != {point}"
        assert f["truth"].attrs["contact_time_s"] > 0, "no contact within the recording"
        assert f["iq"].dtype == np.int16 and f["iq"].shape == (60000, 3, 2)
        iqs.append(f["iq"][:8000])
# Own noise per drop: even the rest before the release differs between drops.
assert not any(np.array_equal(iqs[0], x) for x in iqs[1:]), "two drops share their noise"
EOF
fi

# A random nominal geometry instead of the scene's: deterministic per seed, said in the description.
sed '/"nominal_geometry"/,/^  },/d' "$rig" >"$tmp/plain.json"
grep -q '"nominal_geometry"' "$tmp/plain.json" && fail "could not strip nominal_geometry from the rig"
for name in a b; do
  "$radar" sim "$tmp/plain.json" -o "$tmp/$name.h5" --nominal-offset 0.01 --nominal-seed 5 >/dev/null 2>"$tmp/err" ||
    fail "--nominal-offset: $(cat "$tmp/err")"
done
"$radar" sim "$tmp/plain.json" -o "$tmp/c.h5" --nominal-offset 0.01 --nominal-seed 6 >/dev/null || fail "--nominal-seed 6"
"$radar" info "$tmp/a.h5" >"$tmp/a.txt" && "$radar" info "$tmp/b.h5" >"$tmp/b.txt" && "$radar" info "$tmp/c.h5" >"$tmp/c.txt" ||
  fail "radar info of the perturbed files"
grep -q "N(0, (0.01 m)^2) per coordinate, seed 5" "$tmp/a.txt" || fail "the description does not say the offsets: $(cat "$tmp/a.txt")"
[[ $(grep -A4 '^geometry' "$tmp/a.txt") == $(grep -A4 '^geometry' "$tmp/b.txt") ]] || fail "same seed, different geometry"
[[ $(grep -A4 '^geometry' "$tmp/a.txt") != $(grep -A4 '^geometry' "$tmp/c.txt") ]] || fail "seeds 5 and 6 gave one geometry"

x="$tmp/x.h5"
expect 2 "$x" "--release-point" -- "$radar" sim "$rig" -o "$x" --release-point 0,0
expect 2 "$x" "--release-point" -- "$radar" sim "$rig" -o "$x" --release-point 0,zero,0.2
expect 2 "$x" "--release-point" -- "$radar" sim "$rig" -o "$x" --release-point 0,0,nan
expect 2 "$x" "--release-point" -- "$radar" sim "$rig" -o "$x" --release-point
expect 2 "$x" "inside the bed" -- "$radar" sim "$rig" -o "$x" --release-point 0.2,0,0.2
expect 2 "$x" "above first contact" -- "$radar" sim "$rig" -o "$x" --release-point 0,0,-0.01
expect 2 "$x" "after the recording ends" -- "$radar" sim "$rig" -o "$x" --release-point 0,0,0.5
expect 2 "$x" "--nominal-offset" -- "$radar" sim "$rig" -o "$x" --nominal-offset 0.01
expect 2 "$x" "--nominal-offset" -- "$radar" sim "$tmp/plain.json" -o "$x" --nominal-offset 0.5
expect 2 "$x" "--nominal-offset" -- "$radar" sim "$tmp/plain.json" -o "$x" --nominal-seed 3
echo '{"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1],[1,-0.2,1]]},"nominal_geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]}}' >"$tmp/bad.json"
expect 2 "$x" "nominal_geometry.rx count" -- "$radar" sim "$tmp/bad.json" -o "$x"
ls -A "$tmp" | grep -q '^\.' && fail "a temporary file was left: $(ls -A "$tmp")"
echo "sim_rig.sh: all checks passed"
