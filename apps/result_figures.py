#!/usr/bin/python3
"""Figures and the run report of a radar-result file (docs/figures.md), for `radar plot` and
`radar report`, which check the files before they call this.

    result_figures.py plot   RESULT.h5 OUTDIR   [--recording REC.h5]
    result_figures.py report RESULT.h5 OUT.html [--recording REC.h5]

plot writes iq.png, paths.png, motion.png and residuals.png into OUTDIR (iq.png only when
the recording is found: the result names it as given to radar process). report writes one
self-contained HTML page: the figures inline, the numbers with their sigmas, the diagnostics
and the provenance. Exit codes: 0 drawn; 2 bad arguments; 4 failed, said in one line, no
figure changed (all are written, then renamed into place)."""
import argparse
import base64
import html
import io
import json
import os
import sys

import h5py
import matplotlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from figure_files import run, save_all  # noqa: E402 - beside this script, installed or not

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
    rec = recording_path or r["attrs"].get("input_file", "")
    r["recording"] = rec if rec and os.path.exists(rec) else None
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


def fig_iq(r):
    iq, c = r["iq_raw"], r["iq"]
    R = iq.shape[1]
    fig, axes = plt.subplots(1, R, figsize=(4 * R, 4), squeeze=False)
    phi = np.linspace(0, 2 * np.pi, 400)
    for k, ax in enumerate(axes[0]):
        i, q = iq[:, k, 0], iq[:, k, 1]
        ax.plot(i, q, ",", color="tab:blue", label="raw")
        if c is not None:
            g, psi, i0, q0, a = (c[n][k] for n in ("gain", "skew_rad", "dc_i_v", "dc_q_v", "amplitude_v"))
            ax.plot(a * np.cos(phi) + i0, g * a * np.sin(phi + psi) + q0, "k-", lw=0.8, label="fitted ellipse (at rest)")
            ic = i - i0
            qc = ((q - q0) / g - ic * np.sin(psi)) / np.cos(psi)
            ax.plot(ic, qc, ",", color="tab:orange", label="corrected")
            ax.set_title(f"receiver {k}: g = {g:.4f}, psi = {np.degrees(psi):.2f} deg")
        ax.set(xlabel="I [V]", ylabel="Q [V]", aspect="equal")
    axes[0][0].legend(loc="upper right", markerscale=20, fontsize=8)
    fig.tight_layout()
    return fig


def fig_paths(r):
    fig, ax = plt.subplots(figsize=(8, 4))
    for k in range(r["path"].shape[1]):
        ax.plot(r["t"], 1e3 * (r["path"][:, k] - r["path"][0, k]), label=f"receiver {k}")
    ax.set(xlabel="t [s]", ylabel="path change [mm]", title="bistatic paths")
    ax.legend()
    fig.tight_layout()
    return fig


def fig_motion(r):
    t, z, vz = r["t"], r["pos"][:, 2], r["vel"][:, 2]
    im, d = r["impact"], r["drag"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a.plot(t, 1e3 * z, label="z(t)")
    b.plot(t, vz, label="v_z(t)")
    if im.get("found"):
        tf = np.linspace(im["fit_start_s"], im["time_s"], 200)
        a.plot(tf, 1e3 * parabola(r, tf), "--", label="free-fall parabola")
        b.plot(tf, -im["speed_mps"] - r["gravity"] * (tf - im["time_s"]), "--", label="free fall")
        for ax in (a, b):
            ax.axvline(im["time_s"], color="k", lw=0.5)
    if d is not None and len(d.get("time_s", [])):
        zc = im["position_m"][2]
        law = f"drag model: gamma {d['gamma_kg_per_m']:.4g} kg/m, kappa {d['kappa_n_per_m']:.4g} N/m"
        a.plot(d["time_s"], 1e3 * (zc - d["model_depth_m"]), ":", lw=2, label=law)
        b.plot(d["time_s"], -d["model_speed_mps"], ":", lw=2, label="drag model")
    a.set(ylabel="height [mm]", title=f"impact {im.get('speed_mps', 0):.5f} m/s" if im.get("found") else "no impact")
    b.set(xlabel="t [s]", ylabel="vertical velocity [m/s]")
    a.legend(), b.legend()
    fig.tight_layout()
    return fig


def fig_residuals(r):
    im, d = r["impact"], r["drag"]
    panels = [p for p in ("fall", "drag") if (p == "fall" and im.get("found")) or (p == "drag" and d is not None)]
    fig, axes = plt.subplots(len(panels) or 1, 1, figsize=(8, 3 * max(1, len(panels))), squeeze=False)
    for ax, p in zip(axes[:, 0], panels):
        if p == "fall":
            m = (r["t"] >= im["fit_start_s"]) & (r["t"] <= im["fit_end_s"])
            ax.plot(r["t"][m], 1e6 * (r["pos"][m, 2] - parabola(r, r["t"][m])), ",")
            ax.set(ylabel="z - parabola [um]", title=f"free-fall fit: RMS {1e6 * im['fit_residual_rms_m']:.2f} um")
        else:
            ax.plot(d["time_s"], 1e6 * (d["depth_m"] - d["model_depth_m"]), ",")
            ax.set(ylabel="depth - model [um]", title=f"drag fit: RMS {1e6 * d['residual_rms_m']:.2f} um")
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
    out["motion"] = (fig_motion(r), "height and vertical velocity, the free-fall parabola and the drag model")
    out["residuals"] = (fig_residuals(r), "residuals of the free-fall and drag fits")
    return out


def pm(v, s, unit, fmt=".6g"):
    return f"{v:{fmt}} &plusmn; {s:.2g} {unit}" if s else f"{v:{fmt}} {unit}"


def drag_rows(d):
    """/drag (radar analyze drag) as the report's rows: every number it holds, with its sigma."""
    moving = d["stop_time_s"] < 0
    rows = [("drag gamma", pm(d["gamma_kg_per_m"], d["gamma_sigma_kg_per_m"], "kg/m")),
            ("drag kappa", pm(d["kappa_n_per_m"], d["kappa_sigma_n_per_m"], "N/m")),
            ("final depth z_max", pm(1e3 * d["z_max_m"], 1e3 * d["z_max_sigma_m"], "mm")
             + (" (the law's extrapolation: still moving at the end of the data)" if moving else "")),
            ("stop", "beyond the data" if moving else pm(d["stop_time_s"], d["stop_time_sigma_s"], "s")),
            ("impact speed of the drag fit", pm(d["impact_speed_mps"], d["impact_speed_sigma_mps"], "m/s")),
            ("accelerating phase", "yes: gravity above the drag at contact, it first speeds up"
             if int(d["accelerating_phase"]) else "no: the drag above gravity from the contact on"),
            ("drag fit residual RMS", f"{1e6 * d['residual_rms_m']:.3g} &micro;m over {int(d['points'])} points")]
    if d.get("message"):
        rows.append(("drag fit", html.escape(text(d["message"]))))
    return rows


def report(r, result_path, figs):
    a, im, d = r["attrs"], r["impact"], r["drag"]
    rows = []
    if im.get("found"):
        rows += [("impact speed", pm(im["speed_mps"], im["speed_sigma_mps"], "m/s")),
                 ("Cram&eacute;r&ndash;Rao bound on it", f"{a.get('crb_speed_sigma_mps', 0):.2g} m/s"),
                 ("impact time", f"{im['time_s']:.6f} s"), ("method", html.escape(im["method"]))]
        if im.get("fitted_gravity_mps2", 0) > 0:
            rows.append(("g from the fall", pm(im["fitted_gravity_mps2"], im["fitted_gravity_sigma_mps2"], "m/s&sup2;")))
    else:
        rows.append(("impact", "none: the projectile never reached the bed"))
    rows += [("motion model", html.escape(text(a.get("motion_model", "")))),
             ("path residual RMS", f"{1e6 * a.get('locate_residual_rms_m', 0):.3g} &micro;m"),
             ("height bound per sample", f"{1e6 * a.get('crb_z_sigma_m', 0):.3g} &micro;m")]
    if d is not None:
        rows += drag_rows(d)
    iq_rows = ""
    if r["iq"] is not None:
        c = r["iq"]
        for k in range(len(c["gain"])):
            iq_rows += (f"<tr><td>{k}</td><td>{pm(c['gain'][k], c['gain_sigma'][k], '')}</td>"
                        f"<td>{pm(np.degrees(c['skew_rad'][k]), np.degrees(c['skew_sigma_rad'][k]), 'deg', '.4f')}</td>"
                        f"<td>{c['arc_turns'][k]:.2f}</td><td>{1e3 * c['residual_rms_v'][k]:.3g} mV</td>"
                        f"<td>{html.escape(text(c['method'][k]))}</td></tr>")
    diags = [x for x in text(a.get("diagnostics", "")).split("\n") if x]
    try:
        options = json.dumps(json.loads(text(a.get("options", "{}"))), indent=1, sort_keys=True)
    except ValueError:
        options = text(a.get("options", ""))
    imgs = ""
    for name, (fig, caption) in figs.items():
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI)
        imgs += (f'<figure><img alt="{name}" src="data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}">'
                 f"<figcaption>{html.escape(caption)}</figcaption></figure>\n")
    table = "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>radar run report: {html.escape(os.path.basename(result_path))}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}} img{{max-width:100%}} pre{{background:#f4f4f4;padding:8px;overflow:auto}}
figcaption{{color:#555;font-size:90%}}</style></head><body>
<h1>Run report</h1>
<p>Result <code>{html.escape(result_path)}</code> of recording <code>{html.escape(text(a.get("input_file", "?")))}</code>.</p>
<h2>Numbers</h2><table>{table}</table>
<h2>IQ correction</h2><table><tr><th>receiver</th><th>gain</th><th>skew</th><th>arc [turns]</th><th>residual</th><th>method</th></tr>{iq_rows}</table>
<h2>Diagnostics</h2>{"<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in diags) + "</ul>" if diags else "<p>none</p>"}
<h2>Figures</h2>{imgs}{"" if r["recording"] else "<p>The recording was not found: no I/Q figure (radar report --recording).</p>"}
<h2>Provenance</h2><table><tr><th>toolkit</th><td>{html.escape(text(a.get("toolkit_version", "")))}</td></tr>
<tr><th>command</th><td><code>{html.escape(text(a.get("command_line", "")))}</code></td></tr>
<tr><th>geometry</th><td>{html.escape(text(a.get("geometry_source", "recording")))}</td></tr></table>
<h3>Options</h3><pre>{html.escape(options)}</pre>
</body></html>
"""


def main():
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=["plot", "report"])
    p.add_argument("result")
    p.add_argument("out")
    p.add_argument("--recording")
    a = p.parse_args()
    r = load(a.result, a.recording)
    figs = figures(r)
    if a.what == "plot":
        save_all([(fig, os.path.join(a.out, name + ".png")) for name, (fig, _) in figs.items()], DPI)
        print("\n".join(os.path.join(a.out, n + ".png") for n in figs))
    else:  # into radar's temporary page, renamed into place when this has succeeded
        with open(a.out, "w") as f:
            f.write(report(r, a.result, figs))
    if not r["recording"]:
        print(f"note: recording {r['attrs'].get('input_file', '')!r} not found: no I/Q figure", file=sys.stderr)
    return 0


if __name__ == "__main__":
    run(main, "result_figures.py")
