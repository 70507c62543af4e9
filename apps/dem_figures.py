#!/usr/bin/python3
"""The study's figures of a DEM run's fields (radar dem plot; docs/dem.md, "Figures"), which
checks the file and the times before it calls this:

    dem_figures.py FIELDS.h5 OUTDIR [--times T1,T2,...] [--made-by "radar VERSION"]

writes into OUTDIR
  packing_fraction.png, velocity_z.png, velocity_rho.png, kinetic_pressure.png
      colour maps in (rho, z) at the chosen times (default: four spread over the run), the
      section mirrored to -rho so that it looks like the cylinder cut through its axis, one
      colour scale for all times; the intruder drawn as its circle where /intruder has it,
      and on the packing fraction the cavity's edge R(z, t) where /cavity has it;
  cavity.png
      the neck h(t) with the fitted h = A (t_c - t)^alpha, linear and log-log (from /cavity:
      radar dem cavity);
  pressure_profile.png
      the scaled kinetic pressure p_k(z') ahead of the intruder, each frame and their mean,
      with the exponential exp(-|z'| / xi), linear and semi-log (from /pressure_profile:
      radar dem pressure).
A figure whose group is missing is skipped with one line naming the command that makes it.
Exit codes: 0 drawn; 2 bad arguments; 4 failed, said in one line, no figure changed (all are
written, then renamed into place)."""
import argparse
import os
import sys
import warnings

import h5py
import matplotlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from figure_files import DATA, MODEL, run, save_all, value_sigma  # noqa: E402 - beside this script

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

DPI = 110
DEFAULT_TIMES = 4
# name, dataset, colour bar's label, colour map, symmetric about zero
MAPS = [("packing_fraction", "packing_fraction", "packing fraction φ", "viridis", False),
        ("velocity_z", "velocity_z_mps", "v_z [m/s] (up > 0)", "RdBu_r", True),
        ("velocity_rho", "velocity_rho_mps", "v_ρ [m/s] (outward > 0)", "RdBu_r", True),
        ("kinetic_pressure", "kinetic_pressure_pa", "kinetic pressure p_k [Pa]", "inferno", False)]


def number(v):
    """A numeric attribute as a float, or an array beyond one element (h5py's writers may
    store a scalar as a 1-element array)."""
    a = np.ravel(v).astype(np.float64)
    return float(a[0]) if a.size == 1 else a


def load(path):
    d = {}
    with h5py.File(path, "r") as f:
        for k in ("time_s", "rho_m", "z_m"):
            d[k] = f[k][()].astype(np.float64)
        for _, ds, *_ in MAPS:
            d[ds] = f[ds][()].astype(np.float64)
        d["intruder"] = None
        if "intruder" in f:
            g = f["intruder"]
            d["intruder"] = {"position_m": g["position_m"][()].astype(np.float64),
                             "radius_m": number(g.attrs.get("radius_m", np.nan))}
        axis = np.ravel(f.attrs.get("axis_m", [0.0, 0.0])).astype(np.float64)
        d["axis_m"] = axis if axis.size == 2 else np.zeros(2)
        for name in ("cavity", "pressure_profile"):
            d[name] = None
            if name in f:
                g = f[name]
                d[name] = {**{k: number(v) for k, v in g.attrs.items() if not isinstance(v, (bytes, str))},
                           **{k: g[k][()].astype(np.float64) for k in g}}
    return d


def chosen_frames(times, wanted):
    """The frames nearest the wanted times (radar dem plot checked they lie in the run), or
    DEFAULT_TIMES spread evenly over it."""
    if wanted:
        return sorted({int(np.argmin(np.abs(times - t))) for t in wanted})
    n = min(DEFAULT_TIMES, len(times))
    return sorted({int(round(x)) for x in np.linspace(0, len(times) - 1, n)})


def mirrored(rho, field):
    """The (rho, z) section and its mirror image at -rho, the axis's column once."""
    skip = 1 if rho[0] == 0 else 0
    x = np.concatenate([-rho[::-1][: len(rho) - skip], rho])
    return x, np.concatenate([field[:, ::-1][:, : len(rho) - skip], field], axis=1)


def colour_range(values, symmetric):
    finite = values[np.isfinite(values)]
    if not finite.size:
        return (-1, 1) if symmetric else (0, 1)
    if symmetric:
        m = np.percentile(np.abs(finite), 99.5) or 1e-12
        return -m, m
    return min(0.0, finite.min()), np.percentile(finite, 99.5) or 1e-12


def draw_intruder(ax, d, frame):
    g = d["intruder"]
    if g is None or not np.isfinite(g["radius_m"]):
        return
    p = g["position_m"][frame]
    if not np.all(np.isfinite(p)):
        return
    rho = np.hypot(p[0] - d["axis_m"][0], p[1] - d["axis_m"][1])
    for x, ls in ((rho, "-"), (-rho, "--")):  # the mirror image dashed: off the axis the two part
        for colour, lw, z in (("w", 1.5, 6), ("k", 0.7, 7)):
            ax.add_patch(Circle((1e3 * x, 1e3 * p[2]), 1e3 * g["radius_m"], fill=False, color=colour, lw=lw, ls=ls, zorder=z))


def draw_cavity_edge(ax, d, frame):
    c = d["cavity"]
    if c is None or "profile_m" not in c:
        return
    r = c["profile_m"][frame]
    z = 1e3 * d["z_m"]
    for sign, label in ((1, "cavity edge R(z)"), (-1, None)):
        ax.plot(sign * 1e3 * r, z, color="w", lw=1.2, ls="--", zorder=6, label=label)


def fig_map(d, frames, name, dataset, label, cmap, symmetric):
    field = d[dataset]
    lo, hi = colour_range(field[frames], symmetric)
    rho, z = 1e3 * d["rho_m"], 1e3 * d["z_m"]
    aspect = (z[-1] - z[0]) / (2 * rho[-1]) if rho[-1] > 0 else 1
    panel = min(3.0, 16.0 / len(frames))  # inches per panel, the whole under 18 in wide
    fig, axes = plt.subplots(1, len(frames), figsize=(panel * len(frames) + 1.4, float(np.clip(panel * aspect, 1.5, 7)) + 0.9),
                             squeeze=False, sharey=True, constrained_layout=True)
    mesh = None
    for ax, n in zip(axes[0], frames):
        x, f = mirrored(rho, field[n])
        ax.set_facecolor("0.8")  # grey where the field is NaN (no bed there), not a value's colour
        mesh = ax.pcolormesh(x, z, np.ma.masked_invalid(f), shading="nearest", cmap=cmap, vmin=lo, vmax=hi)
        if name == "packing_fraction":
            draw_cavity_edge(ax, d, n)
        draw_intruder(ax, d, n)
        ax.set(aspect="equal", xlabel="ρ [mm]", title=f"t = {1e3 * d['time_s'][n]:.4g} ms")
        ax.set_xlim(x[0], x[-1])
        ax.set_ylim(z[0], z[-1])
    axes[0, 0].set_ylabel("z [mm]")
    fig.colorbar(mesh, ax=axes[0].tolist(), label=label, shrink=0.9)
    return fig


def power_law(c, t):
    return c["amplitude"] * np.clip(c["collapse_time_s"] - t, 0, None) ** c["alpha"]


def fig_cavity(d):
    c, t = d["cavity"], d["time_s"]
    h = c["neck_radius_m"]
    fitted = (t >= c["fit_start_s"] - 1e-12) & (t <= c["fit_end_s"] + 1e-12) & np.isfinite(h)
    tc, alpha = c["collapse_time_s"], value_sigma(c["alpha"], c["alpha_sigma"])
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    a.plot(1e3 * t[~fitted], 1e3 * h[~fitted], color="0.5", label="h(t), not fitted", **{**DATA, "marker": "x", "ms": 4})
    a.plot(1e3 * t[fitted], 1e3 * h[fitted], color="tab:blue", label="h(t), fitted", **{**DATA, "ms": 5})
    tm = np.linspace(c["fit_start_s"], tc, 300)
    a.plot(1e3 * tm, 1e3 * power_law(c, tm), color="tab:red", label=f"A (t_c − t)^α, α = {alpha}", **MODEL)
    a.axvspan(1e3 * (tc - c["collapse_time_sigma_s"]), 1e3 * (tc + c["collapse_time_sigma_s"]), color="tab:red",
              alpha=0.15, zorder=1, label=f"t_c = {value_sigma(1e3 * tc, 1e3 * c['collapse_time_sigma_s'], 'ms')}")
    a.set(xlabel="t [ms]", ylabel="neck radius h [mm]",
          title=f"neck at z = {1e3 * c['collapse_z_m']:.3g} mm, {1e3 * c['collapse_depth_m']:.3g} mm below the surface")
    a.legend(loc="best", fontsize=8)
    before = np.isfinite(h) & (t < tc) & (h > 0)
    b.loglog(1e3 * (tc - t[before & ~fitted]), 1e3 * h[before & ~fitted], color="0.5", **{**DATA, "marker": "x", "ms": 4})
    b.loglog(1e3 * (tc - t[before & fitted]), 1e3 * h[before & fitted], color="tab:blue", **{**DATA, "ms": 5})
    dt = np.geomspace(max(1e-6, (tc - c["fit_end_s"]) / 2), tc - c["fit_start_s"] + 1e-9, 100)
    b.loglog(1e3 * dt, 1e3 * c["amplitude"] * dt ** c["alpha"], color="tab:red", **MODEL)
    b.set(xlabel="t_c − t [ms]", ylabel="h [mm]", title=f"α = {alpha} (fit residual RMS "
          f"{1e3 * c['residual_rms_m']:.2g} mm)")
    b.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig, f"alpha = {alpha}; t_c = {value_sigma(tc, c['collapse_time_sigma_s'], 's')}"


def fig_pressure(d):
    p = d["pressure_profile"]
    zp, s = 1e3 * p["z_prime_m"], p["scaled"]
    xi, xs = p["decay_length_m"], p["decay_length_sigma_m"]
    used = [n for n in range(s.shape[0]) if np.isfinite(s[n]).any()]
    with warnings.catch_warnings():  # rows no frame reaches are NaN, said by the NaN itself
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(s[used], axis=0) if used else np.full_like(zp, np.nan)
    lo, hi = sorted(1e3 * np.ravel(p["fit_range_m"])[:2])
    win = (zp >= lo) & (zp <= hi) & (mean > 0)
    # The exponential through the mean profile over the window, its slope the fitted 1/xi.
    c = np.mean(np.log(mean[win]) - zp[win] / (1e3 * xi)) if win.any() else 0.0
    zm = np.linspace(lo, min(hi + 0.3 * (hi - lo), zp[np.isfinite(mean)].max(initial=hi)), 200)
    model = np.exp(c + zm / (1e3 * xi))
    label = f"exp(z′/ξ), ξ = {value_sigma(1e3 * xi, 1e3 * xs, 'mm')} = {xi / p['sector_width_m']:.2g} D"
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, log in zip(axes, (False, True)):
        for k, n in enumerate(used):
            ax.plot(zp, s[n], color="tab:blue", lw=0.6, alpha=0.35, zorder=2, label="each frame" if k == 0 else None)
        ax.plot(zp, mean, color="tab:blue", label="mean of the frames", **{**DATA, "ms": 4, "alpha": 0.8})
        ax.plot(zm, model, color="tab:red", label=label, **MODEL)
        ax.axvspan(lo, hi, color="tab:red", alpha=0.08, zorder=1, label="fit window")
        ax.set(xlabel="z′ = z − z_intruder [mm] (ahead < 0)", ylabel="p_k / max p_k")
        if log:
            ax.set_yscale("log")
            ax.set_ylim(max(1e-3, 0.3 * np.nanmin(mean[win], initial=1.0)), 1.5)
        else:
            ax.legend(loc="best", fontsize=8)
    axes[0].set_title(f"sector D = {1e3 * p['sector_width_m']:.3g} mm, {int(p['frames_fitted'])} frames fitted", fontsize=9)
    axes[1].set_title(label, fontsize=9)
    fig.tight_layout()
    return fig, f"xi = {value_sigma(1e3 * xi, 1e3 * xs, 'mm')}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("fields")
    ap.add_argument("out")
    ap.add_argument("--times", default="", help="T1,T2,... [s]: the maps' frames nearest them")
    ap.add_argument("--made-by", default="", help="the toolkit that asked, named in each PNG's metadata")
    a = ap.parse_args()
    wanted = [float(x) for x in a.times.split(",") if x.strip()]
    d = load(a.fields)
    frames = chosen_frames(d["time_s"], wanted)
    times = ", ".join(f"{1e3 * d['time_s'][n]:.4g}" for n in frames) + " ms"
    meta = {"Source": os.path.abspath(a.fields), "Software": a.made_by or "dem_figures.py"}
    out = [(fig_map(d, frames, *m), m[0], f"{m[2]} at t = {times}") for m in MAPS]
    notes = []
    for name, group, command, draw in (("cavity", "cavity", "radar dem cavity", fig_cavity),
                                       ("pressure_profile", "pressure_profile", "radar dem pressure", fig_pressure)):
        if d[group] is None:
            notes.append(f"note: {name}.png skipped: {a.fields} has no /{group} ({command} {a.fields} writes it)")
            continue
        fig, numbers = draw(d)
        out.append((fig, name, numbers))
    save_all([(fig, os.path.join(a.out, name + ".png"), {**meta, "Description": what}) for fig, name, what in out], DPI)
    for _, name, what in out:
        print(f"{os.path.join(a.out, name + '.png')}: {what}")
    for line in notes:
        print(line, file=sys.stderr)
    return 0


if __name__ == "__main__":
    run(main, "dem_figures.py")
