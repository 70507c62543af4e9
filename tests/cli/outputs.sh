#!/usr/bin/env bash
# What every subcommand does with its outputs (docs/reliability.md, "Offline"): no output is
# ever an input, --force or not, however it is spelled (a link, ../, a hard link), refused in
# one line naming both (exit 2) with the input untouched; scripts run without a shell (a quote
# and a ;touch in a path stay characters); a folder that cannot be made is one line (exit 2);
# a figure script that fails leaves no figure, no temporary and no traceback.
# Usage: outputs.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"

rec="$src/data-samples/drop_h20cm.h5"
scene="$src/data-samples/drop_h20cm.json"
cp "$rec" "$tmp/rec.h5"
"$radar" process "$tmp/rec.h5" -o "$tmp/run.h5" -q || fail "process"
"$radar" analyze drag "$tmp/run.h5" -q || fail "analyze drag"
/usr/bin/python3 "$src/tests/cli/drag_law_csv.py" 0.008 2.0 1.4 >"$tmp/dem.csv" || fail "dem.csv"
sums() { md5sum "$tmp/rec.h5" "$tmp/run.h5" "$tmp/dem.csv"; }
before=$(sums)
mkdir -p "$tmp/sub"
ln -s run.h5 "$tmp/link.h5"
ln "$tmp/rec.h5" "$tmp/hard.h5"

# refused CODE OUTPUT INPUT -- command: one line naming both, and the inputs unchanged.
refused() {
  local out=$1 in=$2
  shift 3
  expect_one_line 2 "would overwrite the input" -- "$@"
  grep -qF -- "$out" "$tmp/err" && grep -qF -- "$in" "$tmp/err" || fail "'$*' does not name $out and $in: $(cat "$tmp/err")"
  [[ $(sums) == "$before" ]] || fail "'$*' changed an input"
}
refused "$tmp/run.h5" "$tmp/run.h5" -- "$radar" analyze drag "$tmp/run.h5" --model "$tmp/run.h5" --force -q
refused "$tmp/sub/../run.h5" "$tmp/run.h5" -- "$radar" analyze drag "$tmp/run.h5" --model "$tmp/sub/../run.h5" --force
refused "$tmp/link.h5" "$tmp/run.h5" -- "$radar" analyze drag "$tmp/run.h5" --model "$tmp/link.h5" --force
refused "$tmp/dem.csv" "$tmp/dem.csv" -- "$radar" analyze drag "$tmp/dem.csv" --csv-scene "$scene" --model "$tmp/dem.csv" --force
refused "$tmp/rec.h5" "$tmp/rec.h5" -- "$radar" process "$tmp/rec.h5" -o "$tmp/rec.h5" --force
refused "$tmp/hard.h5" "$tmp/rec.h5" -- "$radar" process "$tmp/rec.h5" -o "$tmp/hard.h5" --force
refused "$tmp/rec.h5" "$tmp/rec.h5" -- "$radar" process "$tmp/rec.h5" -o "$tmp/x.h5" --csv "$tmp/rec.h5" --force
expect_one_line 2 "two outputs cannot be one file" -- "$radar" process "$tmp/rec.h5" -o "$tmp/x.h5" --csv "$tmp/x.h5"
refused "$tmp/run.h5" "$tmp/run.h5" -- "$radar" report "$tmp/run.h5" -o "$tmp/run.h5" --force
mkdir -p "$tmp/figs" && ln -s ../rec.h5 "$tmp/figs/paths.png"
refused "$tmp/figs/paths.png" "$tmp/rec.h5" -- "$radar" plot "$tmp/run.h5" -o "$tmp/figs" --recording "$tmp/rec.h5" --force
rm "$tmp/figs/paths.png"
refused "$tmp/rec.h5" "$tmp/rec.h5" -- "$radar" analyze campaign "$tmp/rec.h5" -o "$tmp/rec.h5" --no-plots
# A campaign merged into the folder of one of its tables would write that table over.
mkdir -p "$tmp/part" && "$radar" analyze campaign "$tmp/dem.csv" --csv-scene "$scene" -o "$tmp/part" -q --no-plots ||
  fail "campaign part"
table_before=$(md5sum <"$tmp/part/campaign.csv")
expect_one_line 2 "would overwrite the input" -- "$radar" analyze campaign --merge "$tmp/part/campaign.csv" -o "$tmp/part"
[[ $(md5sum <"$tmp/part/campaign.csv") == "$table_before" ]] || fail "the merged table was written over"

# Two runs that would share their outputs (one stem, side by side): refused before either runs.
cp "$tmp/dem.csv" "$tmp/rec.csv"
expect_one_line 2 "two outputs cannot be one file" -- "$radar" analyze campaign "$tmp/rec.h5" "$tmp/rec.csv" --csv-scene "$scene" -o "$tmp/both"
[[ ! -e "$tmp/both" ]] || fail "the refused campaign made its folder"

# No shell: an output folder whose name closes a quote and runs a command.
odd="$tmp/it's;touch $tmp/pwned;'"
"$radar" analyze campaign "$tmp/dem.csv" --csv-scene "$scene" -o "$odd" -q 2>"$tmp/err" || fail "campaign into $odd: $(cat "$tmp/err")"
"$radar" plot "$tmp/run.h5" -o "$odd/figs" >/dev/null 2>"$tmp/err" || fail "plot into $odd: $(cat "$tmp/err")"
[[ ! -e "$tmp/pwned" ]] || fail "a path ran as a shell command"
[[ -s "$odd/campaign.csv" && -s "$odd/figs/motion.png" ]] || fail "nothing written into $odd"
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then [[ -s "$odd/zmax_power.png" ]] || fail "no campaign figures in $odd"; fi

# A folder that cannot be made: one line, exit 2, before any work.
echo "a file" >"$tmp/file"
expect_one_line 2 "cannot create the folder" -- "$radar" plot "$tmp/run.h5" -o "$tmp/file/figs"
expect_one_line 2 "cannot create the folder" -- "$radar" analyze campaign "$tmp/rec.h5" -o "$tmp/file/c" --no-plots
[[ -z $(find "$tmp" -name '*-result.h5') ]] || fail "the campaign processed a run before it found its folder unusable"

# A drawing that fails after two of its figures were written: none is left, the old ones are
# kept, one line and no traceback; the same for the campaign's figures (a warning there).
cat >"$tmp/failing.py" <<PY
import sys
sys.argv[0] = "$src/apps/result_figures.py"
sys.path.insert(0, "$src/apps")
import figure_files, matplotlib.figure
saved = []
def failing_savefig(self, *a, **k):
    saved.append(1)
    if len(saved) == 3:
        raise OSError(28, "No space left on device")
    return real(self, *a, **k)
real, matplotlib.figure.Figure.savefig = matplotlib.figure.Figure.savefig, failing_savefig
import runpy
runpy.run_path(sys.argv[0], run_name="__main__")
PY
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
  expect_one_line 1 "No space left on device" -- "$radar" plot "$tmp/run.h5" -o "$tmp/fail" --recording "$tmp/rec.h5" --script "$tmp/failing.py"
  ! grep -q Traceback "$tmp/err" || fail "a traceback"
  [[ ! -e "$tmp/fail" ]] || fail "a failed plot left its folder: $(ls -A "$tmp/fail")"
  "$radar" plot "$tmp/run.h5" -o "$tmp/keep" >/dev/null 2>&1 || fail "plot"
  old=$(md5sum "$tmp"/keep/*.png)
  expect_one_line 1 "No space left on device" -- "$radar" plot "$tmp/run.h5" -o "$tmp/keep" --force --script "$tmp/failing.py"
  [[ $(md5sum "$tmp"/keep/*.png) == "$old" ]] || fail "a failed plot changed the figures it had"
  [[ -z $(ls -A "$tmp/keep" | grep '^\.') ]] || fail "a failed plot left a temporary: $(ls -A "$tmp/keep")"
  sed -i "s|result_figures.py|analysis_plots.py|" "$tmp/failing.py"
  "$radar" analyze campaign "$tmp/dem.csv" --csv-scene "$scene" -o "$tmp/cfail" -q --plot-script "$tmp/failing.py" \
    2>"$tmp/err" || fail "campaign with failing figures"
  [[ $(wc -l <"$tmp/err") == 2 ]] && grep -q "exited 4" "$tmp/err" || fail "not one line and the warning: $(cat "$tmp/err")"
  [[ -z $(find "$tmp/cfail" -name '*.png' -o -name '.*tmp*') ]] || fail "partial campaign figures: $(ls -A "$tmp/cfail")"
fi
no_temporaries
echo "outputs.sh: all checks passed"
