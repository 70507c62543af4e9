#!/usr/bin/env bash
# radar analyze campaign: runs side by side, one failing without stopping the rest, resumed
# without redoing, merged from two jobs (as a job array would), a trajectory CSV beside the
# recordings; the table, the laws and the figures.
# Usage: campaign.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"

scene="$src/data-samples/drop_h20cm.json"
for h in 0.10 0.15 0.20; do
  sed "s/\"initial_position_m\": \[0.0, 0.0, 0.205\]/\"initial_position_m\": [0.0, 0.0, $(awk "BEGIN { print $h + 0.005 }")]/" "$scene" >"$tmp/h$h.json"
  "$radar" sim "$tmp/h$h.json" -o "$tmp/h$h.h5" >/dev/null || fail "sim $h"
done
echo "not a recording" >"$tmp/broken.h5"
"$radar" analyze campaign "$tmp"/h0.{10,15,20}.h5 "$tmp/broken.h5" -o "$tmp/c" --jobs 2 >"$tmp/out" 2>"$tmp/err" ||
  fail "campaign: $(cat "$tmp/err")"
grep -q "4 run(s), 3 ok (3 radar), 1 failed" "$tmp/out" || fail "summary: $(cat "$tmp/out")"
grep -q "broken.h5: failed" "$tmp/err" || fail "the failing run is not reported: $(cat "$tmp/err")"
grep -q "z_max against h (3 radar): z_max = " "$tmp/out" || fail "no power law: $(cat "$tmp/out")"
# Read from each run's /drag: at 1.4 to 2 m/s, gamma v^2 (0.012 to 0.024 N) is below m g
# (0.040 N), so all three first speed up.
grep -q "3 of the runs accelerate at first" "$tmp/err" || fail "the accelerating phase not said: $(cat "$tmp/err")"
[[ $(grep -c ',"ok",' "$tmp/c/campaign.csv") == 3 ]] || fail "table: $(cat "$tmp/c/campaign.csv")"
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
  for png in trajectories drag_speed zmax_speed zmax_power; do [[ -s "$tmp/c/$png.png" ]] || fail "no $png.png"; done
fi

# Resumed: the three are read back, not redone (their results untouched).
result="$tmp/c/h0.10-result.h5"  # runs of one folder: their outputs side by side
[[ -f $result ]] || fail "no result of h0.10: $(ls -R "$tmp/c")"
stamp=$(stat -c %Y.%N "$result")
"$radar" analyze campaign "$tmp"/h0.{10,15,20}.h5 -o "$tmp/c" --no-plots 2>"$tmp/err" >/dev/null || fail "resume"
grep -q "3 of the runs done before" "$tmp/err" || fail "resumed runs not said: $(cat "$tmp/err")"
[[ $(stat -c %Y.%N "$result") == "$stamp" ]] || fail "a done run was redone"

# Two days' runs of one name: each its own result and row. Then day 1 re-recorded (another
# height) under the same name: its stored result is redone, and said so; day 2's is kept.
mkdir -p "$tmp/day1" "$tmp/day2"
"$radar" sim "$tmp/h0.10.json" -o "$tmp/day1/drop-001.h5" >/dev/null || fail "sim day 1"
"$radar" sim "$tmp/h0.20.json" -o "$tmp/day2/drop-001.h5" >/dev/null || fail "sim day 2"
speeds() {  # the table's impact speeds of day 1 and day 2, 2 decimals
  /usr/bin/python3 -c 'import csv, sys
rows = {r["run"].split("/")[-2]: r for r in csv.DictReader(open(sys.argv[1]))}
assert len(rows) == 2, rows
print(" ".join("%.2f" % float(rows[d]["impact_speed_mps"]) for d in ("day1", "day2")))' "$tmp/days/campaign.csv"
}
"$radar" analyze campaign "$tmp"/day{1,2}/drop-001.h5 -o "$tmp/days" -q --no-plots || fail "two days"
# sqrt(2 g h): 1.40 m/s from 0.10 m, 1.98 from 0.20 (the fits are good to 1e-3 m/s, docs/analysis.md).
[[ $(speeds) == "1.40 1.98" ]] || fail "two runs of one name: impact speeds $(speeds), expected 1.40 1.98"
[[ -f "$tmp/days/day1/drop-001-result.h5" && -f "$tmp/days/day2/drop-001-result.h5" ]] || fail "not two results: $(ls -R "$tmp/days")"
sleep 0.01  # a new modification time even on a coarse clock
"$radar" sim "$tmp/h0.15.json" -o "$tmp/day1/drop-001.h5" --force >/dev/null || fail "re-record day 1"
"$radar" analyze campaign "$tmp"/day{1,2}/drop-001.h5 -o "$tmp/days" --no-plots >/dev/null 2>"$tmp/err" || fail "resume days"
[[ $(speeds) == "1.72 1.98" ]] || fail "re-recorded run: impact speeds $(speeds), expected 1.72 1.98"
grep -q "day1/drop-001.h5: its stored result was redone (.*its content differs" "$tmp/err" || fail "the redone run is not said: $(cat "$tmp/err")"
grep -q "1 of the runs done before" "$tmp/err" || fail "day 2 not reused: $(cat "$tmp/err")"
# Day 2 re-recorded with another noise seed, its size and modification time put back as they
# were (cp -p, an archive restored): only the content hash tells, and it does.
touch -r "$tmp/day2/drop-001.h5" "$tmp/stamp"
size=$(stat -c %s "$tmp/day2/drop-001.h5")
"$radar" sim "$tmp/h0.20.json" -o "$tmp/day2/drop-001.h5" --force --seed 99 >/dev/null || fail "re-record day 2"
touch -r "$tmp/stamp" "$tmp/day2/drop-001.h5"
[[ $(stat -c %s "$tmp/day2/drop-001.h5") == "$size" ]] || fail "the re-recording changed the size: cannot test the hash alone"
"$radar" analyze campaign "$tmp"/day{1,2}/drop-001.h5 -o "$tmp/days" --no-plots >/dev/null 2>"$tmp/err" || fail "resume days again"
grep -q "day2/drop-001.h5: its stored result was redone (its content differs)" "$tmp/err" || fail "the hash did not tell: $(cat "$tmp/err")"

# A recording cut 48 ms after the contact (at 0.202 s; the sphere stops at 0.315 s): /drag's stop
# is "beyond the data", said with the run's name.
sed 's/"duration_s": 0.4/"duration_s": 0.25/' "$tmp/h0.20.json" >"$tmp/short.json"
"$radar" sim "$tmp/short.json" -o "$tmp/short.h5" >/dev/null || fail "sim short"
"$radar" analyze campaign "$tmp/short.h5" -o "$tmp/cshort" -q --no-plots 2>"$tmp/err" || fail "short run: $(cat "$tmp/err")"
grep -q "still moving at the end of their data.*short.h5" "$tmp/err" || fail "still moving not said: $(cat "$tmp/err")"

# Two jobs (a job array), then their tables merged; a DEM-like trajectory CSV in one of them.
/usr/bin/python3 "$src/tests/cli/drag_law_csv.py" 0.008 2.0 1.4 >"$tmp/dem.csv" || fail "dem.csv"
"$radar" analyze campaign "$tmp/h0.10.h5" -o "$tmp/job1" -q --no-plots || fail "job 1"
"$radar" analyze campaign "$tmp/dem.csv" "$tmp/h0.20.h5" -o "$tmp/job2" -q --no-plots --csv-scene "$scene" || fail "job 2"
"$radar" analyze campaign --merge "$tmp/job1/campaign.csv" "$tmp/job2/campaign.csv" -o "$tmp/merged" --no-plots >"$tmp/out" ||
  fail "merge"
grep -q "3 run(s), 3 ok (2 radar, 1 csv), 0 failed" "$tmp/out" || fail "merged summary: $(cat "$tmp/out")"
grep -q '"../job2/dem-model.csv"' "$tmp/merged/campaign.csv" || fail "the merged table does not find the model CSVs: $(cat "$tmp/merged/campaign.csv")"
grep -q 'dem.csv",csv,0.09' "$tmp/merged/campaign.csv" || fail "the csv run: $(cat "$tmp/merged/campaign.csv")"
/usr/bin/python3 - "$tmp/merged/campaign.csv" <<'PY' || fail "the DEM run's drag law"
import csv, sys
row = next(r for r in csv.DictReader(open(sys.argv[1])) if r["run"].endswith("dem.csv"))
assert row["status"] == "ok" and abs(float(row["gamma_kg_per_m"]) / 0.008 - 1) < 0.01, row
assert abs(float(row["kappa_n_per_m"]) / 2 - 1) < 0.01, row
PY
# A trajectory CSV without the scene it needs: that run fails, named, the campaign goes on.
"$radar" analyze campaign "$tmp/dem.csv" "$tmp/h0.10.h5" -o "$tmp/c2" --no-plots >/dev/null 2>"$tmp/err" || fail "no scene"
grep -q "csv-scene" "$tmp/err" || fail "the missing --csv-scene is not named: $(cat "$tmp/err")"
expect 1 "" "missing.h5" -- "$radar" analyze campaign "$tmp/missing.h5" -o "$tmp/c3" --no-plots -q
expect 2 "" "not a campaign table" -- "$radar" analyze campaign --merge "$tmp/dem.csv" -o "$tmp/c4"
echo "campaign: ok"
