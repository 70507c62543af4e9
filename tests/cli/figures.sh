#!/usr/bin/env bash
# radar plot and radar report on a processed drop with its drag fit: the four figures (each of
# its size, drawn, naming its source) and a self-contained page holding them, the numbers with
# the digits their sigmas support, the analyses with their options, the dates, the commit, the
# input's hash and the options as a table; a bad result is named (exit 2) and leaves nothing;
# existing figures are kept without --force.
# Usage: figures.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

source "$(dirname "$0")/common.bash"

"$radar" process "$src/data-samples/drop_h20cm.h5" -o "$tmp/run.h5" -q || fail "process"
"$radar" analyze drag "$tmp/run.h5" -q || fail "analyze drag"
"$radar" plot "$tmp/run.h5" -o "$tmp/figs" >"$tmp/out" 2>"$tmp/err" || fail "plot: $(cat "$tmp/err")"
# Sizes: figsize [in] x 110 dpi (apps/result_figures.py); colours: a floor an empty canvas or
# a lone line does not reach (a panel of markers, lines and labels gives several hundred).
commit=$("$radar" --version | sed -n 's/.*(commit \(.*\))/\1/p')
for spec in iq:1320,495:1000 paths:880,484:600 motion:1320,770:2000 residuals:880,660:250; do
  IFS=: read -r f size colours <<<"$spec"
  /usr/bin/python3 "$src/tests/cli/figure_check.py" "$tmp/figs/$f.png" --size "$size" --min-colours "$colours" \
    --text "Source=$(realpath "$tmp/run.h5")" --text "Software=+$commit" || fail "plot: $f.png"
done
expect 2 "" "iq.png: exists" -- "$radar" plot "$tmp/run.h5" -o "$tmp/figs"
"$radar" plot "$tmp/run.h5" -o "$tmp/figs" --force >/dev/null || fail "plot --force"

"$radar" report "$tmp/run.h5" -o "$tmp/run.html" >/dev/null 2>"$tmp/err" || fail "report: $(cat "$tmp/err")"
page="$tmp/run.html"
[[ $(grep -o 'src="data:image/png;base64,' "$page" | wc -l) == 4 ]] || fail "report: not four inline figures"
# The impact speed as its sigma supports it: sigma to 2 significant digits (8.4e-06 m/s for the
# sample), the value to the same decimal, computed here from the file as the page must.
want=$(/usr/bin/python3 - "$src/apps" "$tmp/run.h5" <<'PY'
import sys, h5py
sys.path.insert(0, sys.argv[1])
from figure_files import value_sigma
im = h5py.File(sys.argv[2], "r")["impact"].attrs
print(value_sigma(im["speed_mps"], im["speed_sigma_mps"], "m/s"))
PY
)
grep -qF "impact speed</th><td>$want</td>" "$page" || fail "report: no impact speed '$want'"
# Independently of value_sigma: the value and a two-digit sigma (leading zeros aside) end at
# the same decimal.
shown=$(grep -oE "impact speed</th><td>[0-9.]+ ± [0-9.]+ m/s<" "$page") || fail "report: no 'value ± sigma' speed"
[[ $shown =~ \>([0-9]+)\.([0-9]+)\ ±\ 0\.(0*)([1-9][0-9])\  ]] || fail "report: speed '$shown' not value ± 0.0..XY"
(( ${#BASH_REMATCH[2]} == ${#BASH_REMATCH[3]} + 2 )) || fail "report: speed '$shown' not to sigma's digits"
grep -q "drag gamma</th><td>(5.99[0-9]* ± 0.00[0-9]*) × 10⁻³ kg/m" "$page" || fail "report: no drag gamma to its digits"
! grep -qE "&plusmn;| \+- |e-0[0-9] (m|kg|N)" "$page" || fail "report: a number not written by value_sigma"
# Every analysis that ran, with its options (/drag's: analyze drag's defaults).
grep -q "<code>/drag</code></td><td><code>radar analyze drag</code>" "$page" || fail "report: analyze drag not listed"
grep -q '<th class="key">max_step_s</th><td>5e-05</td><th class="key">refine_impact</th><td>yes</td>' "$page" ||
  fail "report: analyze drag's options"
# Provenance: the dates, the commit, the input's SHA-256; the options as a table, not JSON.
grep -q "<th>this page made</th><td>$(date -u +%Y-%m-%d) .* UTC by radar .*+$commit" "$page" || fail "report: no date or maker"
grep -q "<th>result written</th><td>$(date -u +%Y-%m-%d)" "$page" || fail "report: no date of the result"
grep -q "<th>commit</th><td><code>$commit</code>" "$page" || fail "report: no commit $commit"
sha=$(sha256sum "$src/data-samples/drop_h20cm.h5" | cut -c1-64)
grep -q "<th>input SHA-256</th><td><code>$sha</code>" "$page" || fail "report: no input SHA-256 $sha"
# The input's identity the result stored when it was written, and the recording found now
# checked against it (the page's own hash of it: the same as the toolkit's, or no match).
stored=$(/usr/bin/python3 -c 'import sys, h5py; v = h5py.File(sys.argv[1], "r").attrs["input_fnv1a64_ends"]; print(v.decode() if isinstance(v, bytes) else v)' "$tmp/run.h5")
[[ $stored =~ ^[0-9a-f]{16}$ ]] || fail "result: no input_fnv1a64_ends: '$stored'"
size=$(stat -c %s "$src/data-samples/drop_h20cm.h5")
grep -q "<th>input identity (stored)</th><td><code>$stored</code> ($size bytes;" "$page" || fail "report: no stored identity $stored"
grep -q "<th>input found now</th><td>matches" "$page" || fail "report: the recording not said to match"
grep -q '<th class="key">smoothing_window</th><td>0.002</td>' "$page" || fail "report: no options table row"
grep -q '<th class="key">effective.geometry_source</th><td>recording</td>' "$page" || fail "report: nested options not flattened"
! grep -q '"smoothing_window"' "$page" || fail "report: options as JSON"
# All of /drag: the sample's sphere stops at 0.3148 s (its truth, radar sim), and at 1.98 m/s
# gamma v^2 = 0.024 N is below m g = 0.040 N, so it first speeds up.
grep -q "<th>stop</th><td>0.314" "$page" || fail "report: no stop time of the drag fit"
grep -q "<th>accelerating phase</th><td>yes" "$page" || fail "report: no accelerating phase"
grep -q "<th>impact speed of the drag fit</th><td>1.98" "$page" || fail "report: no impact speed of the drag fit"
grep -q "radar process" "$page" || fail "report: no provenance"
! grep -qE '(src|href)="(https?:|file:|/)' "$page" || fail "report: refers to files outside the page"

# The recording gone from where it was processed: no I/Q figure, said so; --recording finds it.
cp "$src/data-samples/drop_h20cm.h5" "$tmp/rec.h5"
"$radar" process "$tmp/rec.h5" -o "$tmp/gone.h5" -q || fail "process a copy"
mv "$tmp/rec.h5" "$tmp/elsewhere.h5"
"$radar" report "$tmp/gone.h5" -o "$tmp/norec.html" >/dev/null 2>"$tmp/err" || fail "report without the recording"
[[ $(grep -o 'data:image/png' "$tmp/norec.html" | wc -l) == 3 ]] || fail "report without the recording: not three figures"
grep -q "not found" "$tmp/err" || fail "report without the recording: not said"
grep -q "<th>input SHA-256</th><td>the recording was not found" "$tmp/norec.html" || fail "report without the recording: a hash"
grep -q "<th>input found now</th><td>no: the recording was not found" "$tmp/norec.html" || fail "report without the recording: a match"
"$radar" report "$tmp/gone.h5" -o "$tmp/found.html" --recording "$tmp/elsewhere.h5" >/dev/null 2>&1 || fail "--recording"
[[ $(grep -o 'data:image/png' "$tmp/found.html" | wc -l) == 4 ]] || fail "report --recording: not four figures"
grep -q "<th>input found now</th><td>matches" "$tmp/found.html" || fail "report --recording: the moved recording not said to match"
# Another recording under that name (its header rewritten, as a re-recorded run's is): said.
cp "$tmp/elsewhere.h5" "$tmp/changed.h5"
/usr/bin/python3 -c 'import sys, h5py; h5py.File(sys.argv[1], "r+").attrs["description"] = "re-recorded"' "$tmp/changed.h5"
"$radar" report "$tmp/gone.h5" -o "$tmp/changed.html" --recording "$tmp/changed.h5" >/dev/null 2>&1 || fail "--recording changed"
grep -q "<th>input found now</th><td><strong>does not match</strong>" "$tmp/changed.html" || fail "report: a changed recording not told"
# A result whose input is no recording (a DEM run's is its scene JSON) and that stores no
# identity (written before results did): the page is made, without the I/Q figure, and says so.
cp "$tmp/gone.h5" "$tmp/dem.h5" && echo '{}' >"$tmp/drag_scene.json"
/usr/bin/python3 -c 'import sys, h5py
a = h5py.File(sys.argv[1], "r+").attrs
a["input_file"] = sys.argv[2]
del a["input_size_bytes"], a["input_fnv1a64_ends"]' "$tmp/dem.h5" "$tmp/drag_scene.json"
"$radar" report "$tmp/dem.h5" -o "$tmp/dem.html" >/dev/null 2>"$tmp/err" || fail "report of a DEM-like result: $(cat "$tmp/err")"
grep -q "is no recording: no I/Q figure" "$tmp/err" || fail "report of a DEM-like result: not said: $(cat "$tmp/err")"
[[ $(grep -o 'data:image/png' "$tmp/dem.html" | wc -l) == 3 ]] || fail "report of a DEM-like result: not three figures"
grep -q "<th>input found now</th><td>cannot be checked: the result stores no identity" "$tmp/dem.html" ||
  fail "report without a stored identity: not said"

echo "not hdf5" >"$tmp/bad.h5"
expect 2 "$tmp/bad.html" "bad.h5: not an HDF5 file" -- "$radar" report "$tmp/bad.h5" -o "$tmp/bad.html"
expect 2 "" "drop_h20cm.h5: root attribute format: \"radar-iq\", expected \"radar-result\"" -- \
  "$radar" plot "$src/data-samples/drop_h20cm.h5" -o "$tmp/nofigs"
[[ ! -e "$tmp/nofigs" ]] || fail "plot of a bad file made its folder"
no_temporaries
echo "figures.sh: all checks passed"
