#!/usr/bin/python3
"""Figures and the run report of a radar-result file (docs/figures.md), for `radar plot` and
`radar report`, which check the files before they call this.

    result_figures.py plot   RESULT.h5 OUTDIR   [--recording REC.h5]
    result_figures.py report RESULT.h5 OUT.html [--recording REC.h5] [--made-by "radar VERSION"]

plot writes iq.png, paths.png, motion.png and residuals.png into OUTDIR (iq.png only when
the recording is found: the result names it as given to radar process). report writes one
self-contained HTML page (result_report.py): the figures inline, the numbers with their
sigmas, the analyses, the diagnostics and the provenance. Exit codes: 0 drawn; 2 bad
arguments; 4 failed, said in one line, no figure changed (all are written, then renamed into
place)."""
import argparse
import os
import sys

import h5py
import matplotlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from figure_files import DATA, MODEL, run, save_all, value_sigma  # noqa: E402 - beside this script
from result_report import report  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

DPI = 110


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def load(result_path, recording_path):
    r = {}
    with h5py.File(result_path, "r") as f:
        r["attrs"] = {k: (text(v) if isinstance(v, (bytes, str)) else v) for k, v in f.attrs.items()}
        t = f["trajectory"]
        r["t"], r["pos"], r["vel"], r["path"] = (t[k][()] for k in ("time_s", "position_m", "velocity_mps", "path_m"))
        r["impact"] = {k: (text(v) if isinstance(v, (bytes, str)) else v) for k, v in f["impact"].attrs.items()}
        r["motion"] = dict(f["motion"].attrs)
        r["iq"] = {k: f["iq_correction"][k][()] for k in f["iq_correction"]} if "iq_correction" in f else None
        r["drag"] = None
        if "drag" in f:
            g = f["drag"]
            r["drag"] = {**{k: (text(v) if isinstance(v, (bytes, str)) else v) for k, v in g.attrs.items()},
                         **{k: g[k][()] for k in g}}
        # Every analysis that ran on the result: the groups that carry their options.
        r["analyses"] = [(k, text(f[k].attrs["options"])) for k in f if isinstance(f[k], h5py.Group) and "options" in f[k].attrs]
    rec = recording_path or r["attrs"].get("input_file", "")
    # The input as found now, a recording only when it is HDF5: a DEM run's is its scene JSON.
    r["input"] = rec if rec and os.path.isfile(rec) else None
    r["recording"] = r["input"] if r["input"] and h5py.is_hdf5(r["input"]) else None
    r["gravity"] = 9.81
    if r["recording"]:
        with h5py.File(r["recording"], "r") as f:
            r["gravity"] = float(f["scene"].attrs.get("gravity_mps2", 9.81))
            n = f["iq"].shape[0]
            step = max(1, n // 20000)
            raw = f["iq"][::step].astype(np.float64)
            if "scale" in f["iq"].attrs and f["iq"].dtype.kind == "i":
                raw *= float(f["iq"].attrs["scale"])
            r["iq_raw"] = raw
    g_fit = float(r["impact"].get("fitted_gravity_mps2", 0))
    if g_fit > 0:
        r["gravity"] = g_fit
    return r


def parabola(r, t):
    """The free fall the impact fit found: z(t) through the contact point with its speed."""
    im = r["impact"]
    dt = t - im["time_s"]
    return im["position_m"][2] - im["speed_mps"] * dt - 0.5 * r["gravity"] * dt**2


def legend_below(fig, axes, ncol=4):
    """One legend for the figure, below its panels: it hides no data."""
    handles, labels = {}, []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in handles:
                handles[lab] = h
                labels.append(lab)
    if labels:
        fig.legend([handles[lab] for lab in labels], labels, loc="lower center", ncol=min(ncol, len(labels)),
                   fontsize=8, markerscale=4, frameon=False)
    rows = -(-len(labels) // ncol) if labels else 0
    fig.tight_layout(rect=(0, min(0.3, 0.045 * rows + 0.01 * bool(rows)), 1, 1))


def fig_iq(r):
    iq, c = r["iq_raw"], r["iq"]
    R = iq.shape[1]
    fig, axes = plt.subplots(1, R, figsize=(4 * R, 4.5), squeeze=False)
    phi = np.linspace(0, 2 * np.pi, 400)
    for k, ax in enumerate(axes[0]):
        i, q = iq[:, k, 0], iq[:, k, 1]
        ax.plot(i, q, ".", ms=1, color="tab:blue", alpha=0.5, zorder=2, label="raw")
        if c is not None:
            g, psi, i0, q0, a = (c[n][k] for n in ("gain", "skew_rad", "dc_i_v", "dc_q_v", "amplitude_v"))
            ic = i - i0
            qc = ((q - q0) / g - ic * np.sin(psi)) / np.cos(psi)
            ax.plot(ic, qc, ".", ms=1, color="tab:orange", alpha=0.5, zorder=2, label="corrected")
            ax.plot(a * np.cos(phi) + i0, g * a * np.sin(phi + psi) + q0, "k-", label="fitted ellipse (at rest)", **MODEL)
            ax.set_title(f"receiver {k}: g = {value_sigma(g, c['gain_sigma'][k])}\n"
                         f"ψ = {value_sigma(np.degrees(psi), np.degrees(c['skew_sigma_rad'][k]), '°')}", fontsize=9)
        ax.set(xlabel="I [V]", ylabel="Q [V]")
        ax.set_aspect("equal", adjustable="datalim")  # the panels alike in size: the titles all fit
    legend_below(fig, axes[0], ncol=3)
    return fig


def fig_paths(r):
    fig, ax = plt.subplots(figsize=(8, 4.4))
    for k in range(r["path"].shape[1]):
        ax.plot(r["t"], 1e3 * (r["path"][:, k] - r["path"][0, k]), label=f"receiver {k}")
    ax.set(xlabel="t [s]", ylabel="path change [mm]", title="bistatic paths")
    legend_below(fig, [ax])
    return fig


def zoom_window(r):
    """Around the contact and the penetration: from a fifth of the penetration's time before the
    contact to a tenth past the stop (the drag fit's, else the end of the motion)."""
    im, d = r["impact"], r["drag"]
    t0 = im["time_s"]
    end = d["stop_time_s"] if d is not None and d["stop_time_s"] > t0 else r["motion"].get("stop_time_s", t0 + 0.03)
    end = end if end > t0 else t0 + 0.03
    margin = 0.2 * (end - t0)
    return t0 - margin, end + 0.5 * margin


def draw_motion(a, b, r):
    t, z, vz = r["t"], r["pos"][:, 2], r["vel"][:, 2]
    im, d = r["impact"], r["drag"]
    a.plot(t, 1e3 * z, color="tab:blue", label="measured", **DATA)
    b.plot(t, vz, color="tab:blue", label="measured", **DATA)
    if im.get("found"):
        tf = np.linspace(im["fit_start_s"], im["time_s"], 200)
        a.plot(tf, 1e3 * parabola(r, tf), color="tab:orange", label="free-fall fit", **MODEL)
        b.plot(tf, -im["speed_mps"] - r["gravity"] * (tf - im["time_s"]), color="tab:orange", label="free-fall fit", **MODEL)
        for ax in (a, b):
            ax.axvline(im["time_s"], color="k", lw=0.6, ls=":", zorder=1, label="first contact")
    if d is not None and len(d.get("time_s", [])):
        zc = im["position_m"][2]
        a.plot(d["time_s"], 1e3 * (zc - d["model_depth_m"]), color="tab:red", label="drag model", **MODEL)
        b.plot(d["time_s"], -d["model_speed_mps"], color="tab:red", label="drag model", **MODEL)


def fig_motion(r):
    im, d = r["impact"], r["drag"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex="col", gridspec_kw={"width_ratios": [3, 2]})
    for col in range(2):
        draw_motion(axes[0, col], axes[1, col], r)
        axes[1, col].set_xlabel("t [s]")
    axes[0, 0].set(ylabel="height [mm]")
    axes[1, 0].set(ylabel="vertical velocity [m/s]")
    title = f"impact {value_sigma(im['speed_mps'], im['speed_sigma_mps'], 'm/s')}" if im.get("found") else "no impact"
    if d is not None:
        title += (f"; drag gamma {value_sigma(d['gamma_kg_per_m'], d['gamma_sigma_kg_per_m'], 'kg/m')}, "
                  f"kappa {value_sigma(d['kappa_n_per_m'], d['kappa_sigma_n_per_m'], 'N/m')}")
    fig.suptitle(title, fontsize=10)
    if im.get("found"):
        lo, hi = zoom_window(r)
        m = (r["t"] >= lo) & (r["t"] <= hi)
        axes[0, 1].set_xlim(lo, hi)
        for ax, y in ((axes[0, 1], 1e3 * r["pos"][m, 2]), (axes[1, 1], r["vel"][m, 2])):
            if m.any():
                pad = 0.05 * (y.max() - y.min() or 1)
                ax.set_ylim(y.min() - pad, y.max() + pad)
        axes[0, 1].set_title("contact and penetration", fontsize=9)
    else:
        axes[0, 1].set_title("no contact to zoom on", fontsize=9)
    legend_below(fig, axes[:, 0])
    return fig


def fig_residuals(r):
    im, d = r["impact"], r["drag"]
    panels = [p for p in ("fall", "drag") if (p == "fall" and im.get("found")) or (p == "drag" and d is not None)]
    fig, axes = plt.subplots(len(panels) or 1, 1, figsize=(8, 3 * max(1, len(panels))), squeeze=False)
    for ax, p in zip(axes[:, 0], panels):
        if p == "fall":
            m = (r["t"] >= im["fit_start_s"]) & (r["t"] <= im["fit_end_s"])
            ax.plot(r["t"][m], 1e6 * (r["pos"][m, 2] - parabola(r, r["t"][m])), color="tab:blue", **DATA)
            ax.set(ylabel="z − parabola [µm]", title=f"free-fall fit: RMS {1e6 * im['fit_residual_rms_m']:.2f} µm")
        else:
            ax.plot(d["time_s"], 1e6 * (d["depth_m"] - d["model_depth_m"]), color="tab:blue", **DATA)
            ax.set(ylabel="depth − model [µm]", title=f"drag fit: RMS {1e6 * d['residual_rms_m']:.2f} µm")
        ax.axhline(0, color="k", lw=0.8, zorder=5)
        ax.set(xlabel="t [s]")
    if not panels:
        axes[0, 0].text(0.5, 0.5, "no fit to show", ha="center")
    fig.tight_layout()
    return fig


def figures(r):
    out = {}
    if r["recording"]:
        out["iq"] = (fig_iq(r), "I/Q of each receiver before and after correction, with the fitted ellipse")
    out["paths"] = (fig_paths(r), "bistatic path changes")
    out["motion"] = (fig_motion(r), "height and vertical velocity (dots), the free-fall fit and the drag model "
                                    "(lines); right: the contact and the penetration")
    out["residuals"] = (fig_residuals(r), "residuals of the free-fall and drag fits")
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=["plot", "report"])
    p.add_argument("result")
    p.add_argument("out")
    p.add_argument("--recording")
    p.add_argument("--made-by", default="", help="the toolkit that asked, named in the provenance")
    a = p.parse_args()
    r = load(a.result, a.recording)
    figs = figures(r)
    if a.what == "plot":
        meta = {"Source": os.path.abspath(a.result), "Software": a.made_by or "result_figures.py"}
        save_all([(fig, os.path.join(a.out, name + ".png"), {**meta, "Description": caption})
                  for name, (fig, caption) in figs.items()], DPI)
        print("\n".join(os.path.join(a.out, n + ".png") for n in figs))
    else:  # into radar's temporary page, renamed into place when this has succeeded
        with open(a.out, "w") as f:
            f.write(report(r, a.result, figs, DPI, a.made_by))
    if not r["recording"]:
        why = "is no recording" if r["input"] else "not found"
        print(f"note: recording {r['attrs'].get('input_file', '')!r} {why}: no I/Q figure", file=sys.stderr)
    return 0


if __name__ == "__main__":
    run(main, "result_figures.py")
