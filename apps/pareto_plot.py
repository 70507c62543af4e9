"""Pareto front of `radar bench`: error against throughput, one panel per error measure.

Usage: pareto_plot.py bench.csv pareto.png   (called by `radar bench`)
"""
import csv
import os
import sys

import matplotlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from figure_files import run, save_all  # noqa: E402 - beside this script, installed or not

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def front(points):
    """Indices of the points no other point beats in both speed and error."""
    best, out = float("inf"), []
    for i in sorted(range(len(points)), key=lambda i: -points[i][0]):
        if points[i][1] < best:
            best = points[i][1]
            out.append(i)
    return out


def main(csv_path, png_path):
    rows = [r for r in csv.DictReader(open(csv_path)) if float(r["realtime"]) > 0]
    scenes = sorted({r["scene"] for r in rows}, key=[r["scene"] for r in rows].index)
    panels = [("speed_error_rms_mps", "impact speed error [m/s]"), ("z_rmse_m", "height RMSE [m]")]
    colour = {s: plt.cm.tab20(i % 20) for i, s in enumerate(scenes)}  # one colour per scene in both panels
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax, (key, label) in zip(axes, panels):
        for s in scenes:
            pts = [(float(r["realtime"]), float(r[key]), r["rung"]) for r in rows if r["scene"] == s and float(r[key]) > 0]
            if not pts:
                continue
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], label=s, s=18, color=colour[s], alpha=0.7, zorder=2)
            f = sorted((pts[i] for i in front(pts)), key=lambda p: p[0])
            ax.plot([p[0] for p in f], [p[1] for p in f], color=colour[s], lw=1.2, zorder=5)  # the front over its points
            if s == scenes[0]:
                for p in pts:
                    ax.annotate(p[2], (p[0], p[1]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("throughput [× real time, one thread]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    # One legend below the panels, where it hides no point; the height panel has every scene (a
    # release at the surface has no speed error).
    handles, labels = axes[1].get_legend_handles_labels()
    ncol = 4
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=7, frameon=False)
    fig.suptitle("radar bench: error against throughput (lines: the Pareto front per scene)")
    fig.tight_layout(rect=(0, min(0.4, 0.035 * -(-len(labels) // ncol) + 0.01), 1, 1))
    save_all([(fig, png_path)], 110)
    return 0


if __name__ == "__main__":
    run(lambda: main(sys.argv[1], sys.argv[2]), "pareto_plot.py")
