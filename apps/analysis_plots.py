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
Only runs with status "ok" are drawn. Each source (radar: measured; dem: a `radar dem run`;
csv: a trajectory read from CSV) has its own colour, marker and legend entry; the data are
drawn small and light under the model lines, and every legend sits outside the axes, so that
it hides no data. Bad input: one line on stderr, exit 2;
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
# source: marker, colour map (one shade per run in trajectories.png), legend name
SOURCES = {"radar": ("o", "Blues", "measured (radar)"), "dem": ("s", "Oranges", "simulated (DEM run)"),
           "csv": ("^", "Greens", "trajectory (CSV)")}
DATA = {"ms": 3, "alpha": 0.45, "zorder": 2}  # the points: small and light
MODEL = {"zorder": 4}                           # the model lines: on top of them
OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0, "fontsize": 7}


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
            raise BadInput(f"{path}: line {line}, column source: '{r['source']}' is none of {', '.join(SOURCES)}")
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
    for s, (marker, cmap, label) in SOURCES.items():
        sel = [r for r in runs if r["source"] == s]
        if sel:
            yield sel, marker, cmap, label


def shade(plt, cmap, i, n):
    """The i-th of n runs of one source: mid to dark shades of its colour map (light ones vanish on white)."""
    return plt.get_cmap(cmap)(0.55 + 0.4 * (i / max(1, n - 1)))


def short_names(runs):
    """The runs' names without the folder they all share (a DEM run is RUN/result.h5: its folder names it)."""
    names = [r["run"] for r in runs]
    folders = [os.path.dirname(n) for n in names]
    try:
        common = os.path.commonpath(folders) if len(names) > 1 and all(folders) else ""
    except ValueError:  # absolute and relative names mixed
        common = ""
    short = [os.path.relpath(n, common) if common else n for n in names]
    return [os.path.dirname(n) if os.path.basename(n) == "result.h5" and os.path.dirname(n) else n for n in short]


def col(runs, key):
    return np.array([r[key] for r in runs])


def bars(runs, key):
    v = col(runs, key)
    return None if np.all(np.isnan(v)) else np.nan_to_num(v)


def points_by_source(plt, ax, runs, x, y, x_sigma, y_sigma):
    """Each source with its own marker, colour and legend entry (with its count), with error bars."""
    for sel, marker, cmap, name in by_source(runs):
        ax.errorbar(col(sel, x), col(sel, y), xerr=bars(sel, x_sigma) if x_sigma else None, yerr=bars(sel, y_sigma),
                    fmt=marker, ms=5, alpha=0.7, capsize=2, color=shade(plt, cmap, 1, 2), zorder=2,
                    label=f"{name}: {len(sel)} run{'s' if len(sel) > 1 else ''}")


def plot_trajectories(plt, runs, models, per_run):
    n = len(models)
    rows = n if per_run else 1
    fig, axes = plt.subplots(rows, 2, figsize=(12, 3.2 * rows + 0.8), squeeze=False)
    names = short_names(runs)
    index = {s: [i for i, r in enumerate(runs) if r["source"] == s] for s in SOURCES}
    for i, (run, m) in enumerate(zip(runs, models)):
        ax_z, ax_v = axes[i if per_run else 0]
        marker, cmap, _ = SOURCES[run["source"]]
        same = index[run["source"]]
        colour = shade(plt, cmap, same.index(i), len(same))
        for ax, data, model, unit in ((ax_z, "z_m", "z_model_m", "depth z [m]"), (ax_v, "v_mps", "v_model_mps", "speed v [m/s]")):
            ax.plot(m["t_s"], m[data], marker, color=colour, mew=0, label=f"{names[i]} ({run['source']})", **DATA)
            ax.plot(m["t_s"], m[model], "-", color="black", lw=2.4, zorder=MODEL["zorder"] - 1)  # a halo: seen on any data
            ax.plot(m["t_s"], m[model], "-", color=colour, lw=1.3, **MODEL)
            ax.set_xlabel("time after contact [s]")
            ax.set_ylabel(unit)
            ax.grid(True, alpha=0.3)
    for r in range(rows):
        axes[r][0].invert_yaxis()  # depth grows downward, as the sphere goes
        handles, labels = axes[r][1].get_legend_handles_labels()
        model = plt.Line2D([], [], color="black", lw=1.5, label="fitted drag model (line, the run's colour)")
        axes[r][1].legend(handles + [model], labels + [model.get_label()], markerscale=2, **OUTSIDE)
    fig.suptitle("penetration: data (markers, per source) and the fitted drag model (lines)")
    fig.tight_layout()
    return fig


def fit_line(x, y, sy):
    """y = a + b x by weighted least squares (QR through lstsq), as the campaign's kappa law."""
    w = 1 / sy if np.all(sy > 0) else np.ones_like(y)
    (a, b), *_ = np.linalg.lstsq(np.column_stack([np.ones_like(x), x]) * w[:, None], y * w, rcond=None)
    return a, b


def fit_saturating(v, g, sg):
    """gamma = g_inf + (g_0 - g_inf) exp(-v / v_c), the campaign's gamma law; None when the runs
    cannot support it (fewer than 4, fewer than 3 speeds) or scipy is missing."""
    if len(v) < 4 or len(np.unique(v)) < 3:
        return None
    try:
        from scipy.optimize import curve_fit
        law = lambda x, gi, g0, vc: gi + (g0 - gi) * np.exp(-x / vc)  # noqa: E731
        p, _ = curve_fit(law, v, g, p0=(g.min(), g.max(), max(np.ptp(v), 1e-3)), sigma=sg if np.all(sg > 0) else None,
                         bounds=([-np.inf, -np.inf, 1e-3], [np.inf, np.inf, 1e3]), maxfev=5000)
    except (ImportError, RuntimeError, ValueError):
        return None
    return lambda x: law(x, *p)


def plot_drag(plt, runs):
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    v = col(runs, "impact_speed_mps")
    grid = np.linspace(v.min(), v.max(), 100)
    for ax, key, sig, label in ((axes[0], "gamma_kg_per_m", "gamma_sigma", "gamma [kg/m]"),
                                (axes[1], "kappa_n_per_m", "kappa_sigma", "kappa [N/m]")):
        points_by_source(plt, ax, runs, "impact_speed_mps", key, "impact_speed_sigma_mps", sig)
        y, sy = col(runs, key), np.nan_to_num(col(runs, sig))
        if key == "kappa_n_per_m" and len(runs) >= 3 and np.ptp(v) > 0:
            a, b = fit_line(v, y, sy)
            ax.plot(grid, a + b * grid, "k-", lw=1.5, label="line fit, all sources", **MODEL)
        elif key == "gamma_kg_per_m" and (law := fit_saturating(v, y, sy)) is not None:
            ax.plot(grid, law(grid), "k-", lw=1.5, label="saturating fit, all sources", **MODEL)
        ax.set_xlabel("impact speed [m/s]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(**OUTSIDE)
    fig.suptitle("drag coefficients against the impact speed")
    fig.tight_layout()
    return fig


def plot_zmax_speed(plt, runs):
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    points_by_source(plt, ax, runs, "impact_speed_mps", "z_max_m", "impact_speed_sigma_mps", "z_max_sigma_m")
    ax.set_xlabel("impact speed [m/s]")
    ax.set_ylabel("final depth z_max [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(**OUTSIDE)
    fig.tight_layout()
    return fig


def plot_power(plt, runs):
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    everything = runs
    for ax, key, label in ((axes[0], "h_m", "fall height h [m]"), (axes[1], "H_m", "total drop H = h + z_max [m]")):
        runs = [r for r in everything if r[key] > 0]
        z, sz = col(runs, "z_max_m"), np.nan_to_num(col(runs, "z_max_sigma_m"))
        x = col(runs, key)
        points_by_source(plt, ax, runs, key, "z_max_m", None, "z_max_sigma_m")
        grid = np.geomspace(x.min(), x.max(), 50)
        if len(runs) >= 3 and np.ptp(np.log(x)) > 0:
            a, b, sb = fit_power(x, z, sz)
            ax.plot(grid, a * grid ** b, "k-", lw=1.5, label=f"fit: b = {b:.3f} ± {sb:.3f}", **MODEL)
        for b0, style in ((1 / 3, "--"), (1 / 2, ":")):
            ax.plot(grid, fixed_prefactor(x, z, sz, b0) * grid ** b0, "k" + style, lw=1,
                    label=f"b = 1/{round(1 / b0)} law", **MODEL)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("final depth z_max [m]")
        ax.grid(True, which="both", alpha=0.3)
        # Below the axes: two panels side by side leave no room on the right of the first.
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=7)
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
