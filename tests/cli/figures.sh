#!/usr/bin/env bash
# radar plot and radar report on a processed drop with its drag fit: the four figures and a
# self-contained page holding them, the numbers and the provenance; a bad result is named
# (exit 2) and leaves nothing; existing figures are kept without --force.
# Usage: figures.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

source "$(dirname "$0")/common.bash"

"$radar" process "$src/data-samples/drop_h20cm.h5" -o "$tmp/run.h5" -q || fail "process"
"$radar" analyze drag "$tmp/run.h5" -q || fail "analyze drag"
"$radar" plot "$tmp/run.h5" -o "$tmp/figs" >"$tmp/out" 2>"$tmp/err" || fail "plot: $(cat "$tmp/err")"
for f in iq paths motion residuals; do
  [[ $(stat -c %s "$tmp/figs/$f.png" 2>/dev/null || echo 0) -gt 20000 ]] || fail "plot: $f.png missing or empty"
  [[ $(head -c 4 "$tmp/figs/$f.png" | tail -c 3) == PNG ]] || fail "plot: $f.png is not a PNG"
done
expect 2 "" "iq.png: exists" -- "$radar" plot "$tmp/run.h5" -o "$tmp/figs"
"$radar" plot "$tmp/run.h5" -o "$tmp/figs" --force >/dev/null || fail "plot --force"

"$radar" report "$tmp/run.h5" -o "$tmp/run.html" >/dev/null 2>"$tmp/err" || fail "report: $(cat "$tmp/err")"
page="$tmp/run.html"
[[ $(grep -o 'src="data:image/png;base64,' "$page" | wc -l) == 4 ]] || fail "report: not four inline figures"
grep -q "impact speed</th><td>1.9809.* &plusmn; " "$page" || fail "report: no impact speed with its sigma"
grep -q "drag gamma" "$page" || fail "report: no drag fit"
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
"$radar" report "$tmp/gone.h5" -o "$tmp/found.html" --recording "$tmp/elsewhere.h5" >/dev/null 2>&1 || fail "--recording"
[[ $(grep -o 'data:image/png' "$tmp/found.html" | wc -l) == 4 ]] || fail "report --recording: not four figures"

echo "not hdf5" >"$tmp/bad.h5"
expect 2 "$tmp/bad.html" "bad.h5: not an HDF5 file" -- "$radar" report "$tmp/bad.h5" -o "$tmp/bad.html"
expect 2 "" "drop_h20cm.h5: root attribute format: \"radar-iq\", expected \"radar-result\"" -- \
  "$radar" plot "$src/data-samples/drop_h20cm.h5" -o "$tmp/nofigs"
[[ ! -e "$tmp/nofigs" ]] || fail "plot of a bad file made its folder"
no_temporaries
echo "figures.sh: all checks passed"
