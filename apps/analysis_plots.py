"""Plots of a granular-impact campaign (issue 6), like the study's figures.

Usage: analysis_plots.py CAMPAIGN_CSV OUT_DIR [--per-run]

CAMPAIGN_CSV: one row per run, the columns of docs/analysis.md ("The campaign table"); an
optional `trajectory_csv` column names each run's model file (t_s, z_m, v_mps, z_model_m,
v_model_mps), relative to the campaign file. Writes into OUT_DIR (created if needed):
  trajectories.png  z(t) and v(t) with the fitted model, overlaid (--per-run: one row per run)
  drag_speed.png    gamma and kappa against the impact speed, with error bars
  zmax_speed.png    z_max against the impact speed
  zmax_power.png    z_max against h and against H = h + z_max, log-log, with the fitted power
                    law and the 1/3 and 1/2 laws (each with its best prefactor) for comparison
Only runs with status "ok" are drawn. Measured (source "radar") and simulated (source "csv",
DEM) runs have their own marker and legend entry. Bad input: one line on stderr, exit 2;
matplotlib missing: exit 3 (the input is checked first, with numpy alone); drawing or writing
failed: one line, exit 4, and no figure changed (all are written, then renamed into place).
"""
import csv
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from figure_files import run, save_all  # noqa: E402 - beside this script, installed or not

COLUMNS = ["run", "source", "h_m", "impact_speed_mps", "impact_speed_sigma_mps", "z_max_m", "z_max_sigma_m", "H_m",
           "gamma_kg_per_m", "gamma_sigma", "kappa_n_per_m", "kappa_sigma", "status"]
NUMBERS = [c for c in COLUMNS if c not in ("run", "source", "status")]
SIGMAS = {"impact_speed_sigma_mps", "z_max_sigma_m", "gamma_sigma", "kappa_sigma"}  # may be empty: no error bar
MODEL_COLUMNS = ["t_s", "z_m", "v_mps", "z_model_m", "v_model_mps"]
SOURCES = {"radar": ("o", "measured (radar)"), "csv": ("s", "simulated (DEM, csv)")}


class BadInput(Exception):
    pass


def number(text, where, allow_empty):
    text = text.strip()
    if text == "" and allow_empty:
        return math.nan
    try:
        v = float(text)
    except ValueError:
        raise BadInput(f"{where}: '{text}' is not a number") from None
    if not math.isfinite(v):
        raise BadInput(f"{where}: '{text}' is not a finite number")
    return v


def read_table(path, required):
    """Rows of a CSV with a header, as (line number, dict); every required column present."""
    try:
        f = open(path, newline="", encoding="utf-8-sig")  # utf-8-sig: a spreadsheet's byte-order mark
    except OSError as e:
        raise BadInput(f"{path}: cannot open: {e.strerror}") from None
    with f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header:
            raise BadInput(f"{path}: empty: no header line")
        header = [h.strip() for h in header]
        missing = [c for c in required if c not in header]
        if missing:
            raise BadInput(f"{path}: line 1: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
        rows = []
        for fields in reader:
            if not fields or all(not x.strip() for x in fields):
                continue
            if len(fields) != len(header):
                raise BadInput(f"{path}: line {reader.line_num}: {len(fields)} fields, expected {len(header)}")
            rows.append((reader.line_num, dict(zip(header, (x.strip() for x in fields)))))
    return rows


def read_campaign(path):
    runs = []
    for line, r in read_table(path, COLUMNS):
        if r["source"] not in SOURCES:
            raise BadInput(f"{path}: line {line}, column source: '{r['source']}' is neither 'radar' nor 'csv'")
        ok = r["status"] == "ok"
        run = {"line": line, "run": r["run"], "source": r["source"], "ok": ok, "trajectory": r.get("trajectory_csv", "")}
        for c in NUMBERS:  # a failed run may leave its results empty
            run[c] = number(r[c], f"{path}: line {line}, column {c}", allow_empty=c in SIGMAS or not ok)
        # h = 0 is a release at the surface: kept, but off the log-log axis of h.
        if ok and not (run["h_m"] >= 0 and run["z_max_m"] > 0 and run["H_m"] > 0):
            raise BadInput(f"{path}: line {line}: z_max_m and H_m must be > 0 and h_m >= 0 (log-log axes)")
        runs.append(run)
    if not any(r["ok"] for r in runs):
        raise BadInput(f"{path}: no run with status ok")
    return runs


def read_model(path):
    rows = read_table(path, MODEL_COLUMNS)
    if len(rows) < 2:
        raise BadInput(f"{path}: {len(rows)} data lines: a trajectory needs at least 2")
    data = {c: np.array([number(r[c], f"{path}: line {n}, column {c}", False) for n, r in rows]) for c in MODEL_COLUMNS}
    if np.any(np.diff(data["t_s"]) <= 0):
        n = rows[int(np.argmax(np.diff(data["t_s"]) <= 0)) + 1][0]
        raise BadInput(f"{path}: line {n}, column t_s: time does not increase")
    return data


def fit_power(x, y, sy):
    """y = A x^b by weighted least squares in log space (sigma ln y = sy / y); the covariance
    scaled by the reduced chi-square when above 1 (as libradar/fit/power_law does)."""
    u, w = np.log(x), (y / sy if np.all(sy > 0) else np.ones_like(y))
    a = np.column_stack([np.ones_like(u), u]) * w[:, None]
    p, *_ = np.linalg.lstsq(a, np.log(y) * w, rcond=None)
    chi2 = float(np.sum((a @ p - np.log(y) * w) ** 2))
    cov = np.linalg.inv(a.T @ a) * max(1.0, chi2 / (len(x) - 2)) if len(x) > 2 else np.full((2, 2), np.nan)
    return math.exp(p[0]), p[1], math.sqrt(cov[1, 1])


def fixed_prefactor(x, y, sy, b0):
    w = (y / sy) ** 2 if np.all(sy > 0) else np.ones_like(y)
    return math.exp(np.sum(w * (np.log(y) - b0 * np.log(x))) / np.sum(w))


def by_source(runs):
    for s, (marker, label) in SOURCES.items():
        sel = [r for r in runs if r["source"] == s]
        if sel:
            yield sel, marker, label


def col(runs, key):
    return np.array([r[key] for r in runs])


def bars(runs, key):
    v = col(runs, key)
    return None if np.all(np.isnan(v)) else np.nan_to_num(v)


def points_by_source(ax, runs, x, y, x_sigma, y_sigma):
    """Measured and simulated runs with their own marker and legend entry, with error bars."""
    for sel, marker, name in by_source(runs):
        ax.errorbar(col(sel, x), col(sel, y), xerr=bars(sel, x_sigma) if x_sigma else None, yerr=bars(sel, y_sigma),
                    fmt=marker, ms=5, capsize=2, label=name)


def plot_trajectories(plt, runs, models, per_run):
    n = len(models)
    rows = n if per_run else 1
    fig, axes = plt.subplots(rows, 2, figsize=(11, 3.2 * rows + 0.8), squeeze=False)
    for i, (run, m) in enumerate(zip(runs, models)):
        ax_z, ax_v = axes[i if per_run else 0]
        colour = plt.cm.tab10(i % 10)
        style = "o" if run["source"] == "radar" else "s"
        label = f"{run['run']} ({run['source']})"
        for ax, key, unit in ((ax_z, "z", "depth z [m]"), (ax_v, "v", "speed v [m/s]")):
            data = m[f"{key}_m" if key == "z" else "v_mps"]
            model = m[f"{key}_model_m" if key == "z" else "v_model_mps"]
            ax.plot(m["t_s"], data, style, ms=2, color=colour, alpha=0.5, label=f"{label} data")
            ax.plot(m["t_s"], model, "-", color=colour, lw=1.2, label=f"{label} model")
            ax.set_xlabel("time after contact [s]")
            ax.set_ylabel(unit)
            ax.grid(True, alpha=0.3)
    axes[0][0].invert_yaxis()  # depth grows downward, as the sphere goes
    for r in range(rows):
        axes[r][1].legend(fontsize=6)
    fig.suptitle("penetration: data (markers) and the fitted drag model (lines)")
    fig.tight_layout()
    return fig


def plot_drag(plt, runs):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, key, sig, label in ((axes[0], "gamma_kg_per_m", "gamma_sigma", "gamma [kg/m]"),
                                (axes[1], "kappa_n_per_m", "kappa_sigma", "kappa [N/m]")):
        points_by_source(ax, runs, "impact_speed_mps", key, "impact_speed_sigma_mps", sig)
        ax.set_xlabel("impact speed [m/s]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("drag coefficients against the impact speed")
    fig.tight_layout()
    return fig


def plot_zmax_speed(plt, runs):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    points_by_source(ax, runs, "impact_speed_mps", "z_max_m", "impact_speed_sigma_mps", "z_max_sigma_m")
    ax.set_xlabel("impact speed [m/s]")
    ax.set_ylabel("final depth z_max [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_power(plt, runs):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    everything = runs
    for ax, key, label in ((axes[0], "h_m", "fall height h [m]"), (axes[1], "H_m", "total drop H = h + z_max [m]")):
        runs = [r for r in everything if r[key] > 0]
        z, sz = col(runs, "z_max_m"), np.nan_to_num(col(runs, "z_max_sigma_m"))
        x = col(runs, key)
        points_by_source(ax, runs, key, "z_max_m", None, "z_max_sigma_m")
        grid = np.geomspace(x.min(), x.max(), 50)
        if len(runs) >= 3 and np.ptp(np.log(x)) > 0:
            a, b, sb = fit_power(x, z, sz)
            ax.plot(grid, a * grid ** b, "k-", lw=1.5, label=f"fit: b = {b:.3f} ± {sb:.3f}")
        for b0, style in ((1 / 3, "--"), (1 / 2, ":")):
            ax.plot(grid, fixed_prefactor(x, z, sz, b0) * grid ** b0, "k" + style, lw=1,
                    label=f"b = 1/{round(1 / b0)} law")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("final depth z_max [m]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("final depth against the drop height: power laws")
    fig.tight_layout()
    return fig


def main(argv):
    args = [a for a in argv if a != "--per-run"]
    if len(args) != 2:
        raise BadInput("usage: analysis_plots.py CAMPAIGN_CSV OUT_DIR [--per-run]")
    campaign, out = args
    runs = [r for r in read_campaign(campaign) if r["ok"]]
    base = os.path.dirname(os.path.abspath(campaign))
    with_model = [r for r in runs if r["trajectory"]]
    models = [read_model(os.path.join(base, r["trajectory"])) for r in with_model]
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("analysis_plots.py: matplotlib is not installed (apt install python3-matplotlib)", file=sys.stderr)
        return 3
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as e:
        raise BadInput(f"{out}: cannot create the output directory: {e.strerror}") from None
    figures = []
    if models:
        figures.append((plot_trajectories(plt, with_model, models, "--per-run" in argv), "trajectories.png"))
    for name, fn in (("drag_speed.png", plot_drag), ("zmax_speed.png", plot_zmax_speed), ("zmax_power.png", plot_power)):
        figures.append((fn(plt, runs), name))
    save_all([(fig, os.path.join(out, name)) for fig, name in figures], 110)
    print(f"{len(runs)} runs plotted into {out}: {', '.join(name for _, name in figures)}")
    return 0


def checked_main():
    try:
        return main(sys.argv[1:])
    except BadInput as e:
        print(f"analysis_plots.py: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    run(checked_main, "analysis_plots.py")
