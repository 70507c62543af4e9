#!/usr/bin/python3
"""Residuals of `radar calibrate` per run (rows) and receiver (columns), in noise sigmas.

usage: plot_residuals.py residuals.csv residuals.png
"""
import csv
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, dst):
    series = defaultdict(lambda: ([], [], []))
    names = {}
    with open(src, newline="") as f:
        for row in csv.DictReader(f):
            key = (int(row["run"]), int(row["receiver"]))
            names[key[0]] = row["recording"]
            t, ri, rq = series[key]
            t.append(float(row["t_s"]))
            ri.append(float(row["r_i"]))
            rq.append(float(row["r_q"]))
    runs = sorted({k[0] for k in series})
    receivers = sorted({k[1] for k in series})
    fig, axes = plt.subplots(len(runs), len(receivers), sharex=False, sharey=True, squeeze=False,
                             figsize=(3.2 * len(receivers), 1.8 * len(runs) + 0.6))
    for i, run in enumerate(runs):
        for j, k in enumerate(receivers):
            ax = axes[i][j]
            t, ri, rq = series[(run, k)]
            ax.plot(t, ri, ".", ms=1, color="tab:blue", label="I")
            ax.plot(t, rq, ".", ms=1, color="tab:orange", label="Q")
            for y in (-3, 3):
                ax.axhline(y, color="grey", lw=0.5, ls="--")
            if i == 0:
                ax.set_title(f"receiver {k}")
            if j == 0:
                ax.set_ylabel(f"run {run}\n[sigma]")
            if i == len(runs) - 1:
                ax.set_xlabel("t [s]")
    axes[0][0].legend(loc="upper right", markerscale=8, fontsize="small")
    fig.suptitle("calibration residuals (noise sigmas); runs: " +
                 ", ".join(f"{r} = {names[r].split('/')[-1]}" for r in runs), fontsize="small")
    fig.tight_layout()
    # Under a temporary name beside it, then renamed: a failure leaves no part of a figure.
    tmp = f"{dst}.tmp-{os.getpid()}"
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, dst)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
