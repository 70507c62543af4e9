#!/usr/bin/env bash
# apps/analysis_plots.py on a small synthetic campaign (issue 6): the plots are written (when
# matplotlib is installed), measured and simulated runs both drawn; bad input exits 2 with one
# line on stderr naming the file, the line and the column.
# Usage: analysis_plots.sh RADAR_BINARY SOURCE_DIR (the binary is unused: the script is Python)
set -uo pipefail

source "$(dirname "$0")/common.bash"

py=/usr/bin/python3  # Debian's, with numpy and matplotlib (DESIGN.md §4)
plots="$src/apps/analysis_plots.py"
$py -c "import numpy" 2>/dev/null || { echo "analysis_plots.sh: skipped (no numpy for $py)"; exit 0; }

# Eight runs, z_max = 0.05 h^(1/3) with 5 % noise (fixed seed), measured (radar), CSV
# trajectories and DEM runs in turn; three with a model file (one of each source); one failed
# run with its results left empty.
$py - "$tmp" <<'PY' || fail "generating the campaign"
import math, random, sys
random.seed(6)
d = sys.argv[1]
head = ("run,source,h_m,impact_speed_mps,impact_speed_sigma_mps,z_max_m,z_max_sigma_m,H_m,"
        "gamma_kg_per_m,gamma_sigma,kappa_n_per_m,kappa_sigma,status,trajectory_csv")
rows = [head]
for i in range(8):
    h = 0.02 * 50 ** (i / 7)
    v = math.sqrt(2 * 9.81 * h)
    z = 0.05 * h ** (1 / 3) * (1 + random.gauss(0, 0.05))
    g = 0.008 + 0.022 * math.exp(-v)
    traj = f"run{i}.csv" if i < 3 else ""
    rows.append(f"r{i},{('radar', 'csv', 'dem')[i % 3]},{h:.5f},{v:.4f},0.01,{z:.6f},{0.05 * z:.6f},{h + z:.6f},"
                f"{g:.6f},{0.02 * g:.7f},{0.4 + 0.02 * v:.4f},0.01,ok,{traj}")
    if traj:
        with open(f"{d}/{traj}", "w") as f:
            f.write("t_s,z_m,v_mps,z_model_m,v_model_mps\n")
            for n in range(40):
                t = n * 1e-3
                zm, vm = z * (1 - math.exp(-t / 0.008)), z / 0.008 * math.exp(-t / 0.008)
                f.write(f"{t},{zm + random.gauss(0, 1e-4)},{vm + random.gauss(0, 0.01)},{zm},{vm}\n")
rows.append("r8,radar,0.5,,,,,,,,,,no impact found,")
open(f"{d}/campaign.csv", "w").write("\n".join(rows) + "\n")
PY

if $py -c "import matplotlib" 2>/dev/null; then
  $py "$plots" "$tmp/campaign.csv" "$tmp/plots" >"$tmp/stdout" 2>"$tmp/err" || fail "plots: $(cat "$tmp/err")"
  grep -q "^8 runs plotted" "$tmp/stdout" || fail "the failed run is plotted, or runs are missing: $(cat "$tmp/stdout")"
  # Sizes: figsize [in] x 110 dpi (apps/analysis_plots.py). Colours: a floor that axes with
  # labels and a grid alone (256, measured) do not reach, well below what the figures give as
  # drawn (measured: trajectories 2856, drag_speed 778, zmax_speed 438, zmax_power 694).
  for spec in trajectories:1320,440:1000 drag_speed:1320,495:500 zmax_speed:825,495:350 zmax_power:1320,605:500; do
    IFS=: read -r png size colours <<<"$spec"
    $py "$src/tests/cli/figure_check.py" "$tmp/plots/$png.png" --size "$size" --min-colours "$colours" || fail "$png.png"
  done
  $py "$plots" "$tmp/campaign.csv" "$tmp/per-run" --per-run >/dev/null 2>"$tmp/err" || fail "--per-run: $(cat "$tmp/err")"
  # One row of panels per run with a model (three): 3.2 in each + 0.8 in, at 110 dpi.
  $py "$src/tests/cli/figure_check.py" "$tmp/per-run/trajectories.png" --size 1320,1144 --min-colours 1000 || fail "--per-run: trajectories.png"
  # The figures as drawn (issue 21, items 2 and 7): every source in a legend, no legend over
  # any axes (so none hides data), the model lines above the data, no "u" for micro.
  $py - "$plots" "$tmp/campaign.csv" <<'PY' || fail "the figures' layout"
import importlib.util, os, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
spec = importlib.util.spec_from_file_location("analysis_plots", sys.argv[1])
ap = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ap)
runs = [r for r in ap.read_campaign(sys.argv[2]) if r["ok"]]
with_model = [r for r in runs if r["trajectory"]]
models = [ap.read_model(os.path.join(os.path.dirname(sys.argv[2]), r["trajectory"])) for r in with_model]
figures = {"trajectories": ap.plot_trajectories(plt, with_model, models, False),
           "per-run": ap.plot_trajectories(plt, with_model, models, True),
           "drag_speed": ap.plot_drag(plt, runs), "zmax_speed": ap.plot_zmax_speed(plt, runs),
           "zmax_power": ap.plot_power(plt, runs)}
for name, fig in figures.items():
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    axes = [a for a in fig.axes if a.get_visible()]
    legends = [a.get_legend() for a in axes if a.get_legend()]
    assert legends, name
    text = " ".join(t.get_text() for l in legends for t in l.get_texts())
    for source in ("radar", "dem", "csv"):
        assert source in text.lower() or source.upper() in text, (name, source, text)
    for l in legends:
        box = l.get_window_extent(r)
        inside = box.x0 >= 0 and box.y0 >= 0 and box.x1 <= fig.bbox.x1 + 0.5 and box.y1 <= fig.bbox.y1 + 0.5
        assert inside, (name, "a legend outside the figure", box, fig.bbox)
        for a in axes:
            assert not box.overlaps(a.get_window_extent(r)), (name, "a legend over the axes", text[:60])
    for a in axes:
        marked = [l.get_zorder() for l in a.get_lines() if l.get_marker() not in ("None", "", None) and l.get_linestyle() == "None"]
        drawn = [l.get_zorder() for l in a.get_lines() if l.get_linestyle() not in ("None", "")]
        if marked and drawn:
            assert min(drawn) > max(marked), (name, "a model line under the data", drawn, marked)
        labels = a.get_xlabel() + a.get_ylabel() + text
        assert "[u" not in labels and "(u" not in labels, (name, labels)
print("layout ok")
PY
else
  echo "analysis_plots.sh: matplotlib missing for $py: PNG checks skipped"
fi

# Bad input, each checked before any plot: exit 2, one line naming what is wrong.
c="$tmp/campaign.csv"
expect_one_line 2 "usage" -- $py "$plots" "$c"
expect_one_line 2 "missing.csv: cannot open" -- $py "$plots" "$tmp/missing.csv" "$tmp/x"
cut -d, -f1-12,14 "$c" >"$tmp/nostatus.csv"
expect_one_line 2 "line 1: missing column status" -- $py "$plots" "$tmp/nostatus.csv" "$tmp/x"
sed '3s/^r1,csv,[^,]*,/r1,csv,tall,/' "$c" >"$tmp/text.csv"
expect_one_line 2 "line 3, column h_m: 'tall' is not a number" -- $py "$plots" "$tmp/text.csv" "$tmp/x"
sed '2s/^r0,radar,/r0,lidar,/' "$c" >"$tmp/source.csv"
expect_one_line 2 "line 2, column source: 'lidar'" -- $py "$plots" "$tmp/source.csv" "$tmp/x"
sed '2s/,ok,run0.csv/,ok,gone.csv/' "$c" >"$tmp/gonec.csv"
expect_one_line 2 "gone.csv: cannot open" -- $py "$plots" "$tmp/gonec.csv" "$tmp/x"
sed '4s/^0.002,/0.0005,/' "$tmp/run1.csv" >"$tmp/back.csv" && sed '3s/run1.csv/back.csv/' "$c" >"$tmp/backc.csv"
expect_one_line 2 "back.csv: line 4, column t_s: time does not increase" -- $py "$plots" "$tmp/backc.csv" "$tmp/x"
sed 's/,ok,/,failed,/' "$c" >"$tmp/none.csv"
expect_one_line 2 "no run with status ok" -- $py "$plots" "$tmp/none.csv" "$tmp/x"
head -1 "$c" >"$tmp/short.csv" && echo "r0,radar,0.1" >>"$tmp/short.csv"
expect_one_line 2 "line 2: 3 fields, expected 14" -- $py "$plots" "$tmp/short.csv" "$tmp/x"
[[ ! -e "$tmp/x" ]] || fail "an output directory was made for bad input"
echo "analysis_plots.sh: all checks passed"
