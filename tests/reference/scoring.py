"""Runs `radar process` on a recording and scores its result (docs/format.md, "Result:
radar-result") against the recording's /truth: shared by test_bench_generator.py and
robustness_table.py. Reads only the files, never the generator's memory, so that the
format is what is tested."""
import os
import subprocess

import h5py
import numpy as np


def read_truth(path):
    with h5py.File(path, "r") as f:
        g = f["truth"]
        truth = {k: g[k][()] for k in ("time_s", "position_m", "velocity_mps")}
        truth.update({k: float(g.attrs[k]) for k in ("release_time_s", "contact_time_s", "stop_time_s",
                                                     "impact_speed_mps", "z_max_m")})
    return truth


def truth_height(truth, t):
    """z at the times t by cubic Hermite interpolation of /truth's heights and vertical
    velocities: exact on the parabola of the free fall, and off by the order of Δa h^2 / 8 at
    the kinks of contact and stop (Δa up to 40 m/s^2, h = 0.1 ms: below 1e-7 m)."""
    tt, z, v = truth["time_s"], truth["position_m"][:, 2], truth["velocity_mps"][:, 2]
    i = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(tt) - 2)
    h = tt[i + 1] - tt[i]
    u = (t - tt[i]) / h
    return ((2 * u**3 - 3 * u**2 + 1) * z[i] + (u**3 - 2 * u**2 + u) * h * v[i]
            + (-2 * u**3 + 3 * u**2) * z[i + 1] + (u**3 - u**2) * h * v[i + 1])


def run_process(radar, recording, result, mode, extra=(), timeout=None):
    """Runs `radar process` (mode "default": no --mode, the preset a user gets): (exit code,
    the warnings it printed: its stderr lines)."""
    preset = [] if mode == "default" else ["--mode", mode]
    done = subprocess.run([radar, "process", recording, "-o", result, *preset, "--force", *extra],
                          capture_output=True, text=True, timeout=timeout)
    lines = [line.strip() for line in done.stderr.splitlines() if line.strip()]
    return done.returncode, lines


def score(recording, result):
    """Impact-speed error and pull, contact-time error, heights' RMS error over the free fall
    (release to contact) and over the whole motion (release to 10 ms after the stop)."""
    truth = read_truth(recording)
    with h5py.File(result, "r") as f:
        imp = f["impact"].attrs
        out = dict(found=int(imp["found"]), speed=float(imp["speed_mps"]), sigma=float(imp["speed_sigma_mps"]),
                   contact=float(imp["time_s"]), motion_model=str(f.attrs["motion_model"]),
                   diagnostics=[d for d in str(f.attrs["diagnostics"]).split("\n") if d],
                   crb_speed=float(f.attrs.get("crb_speed_sigma_mps", 0.0)))
        t = f["trajectory/time_s"][()]
        z = f["trajectory/position_m"][:, 2]
        zs = f["trajectory/position_sigma_m"][:, 2] if "position_sigma_m" in f["trajectory"] else None
    v = truth["impact_speed_mps"]
    out["speed_error"] = out["speed"] - v
    out["speed_error_rel"] = out["speed_error"] / v
    out["pull"] = out["speed_error"] / out["sigma"] if out["sigma"] > 0 else float("inf")
    out["contact_error"] = out["contact"] - truth["contact_time_s"]
    err = z - truth_height(truth, t)
    fall = (t >= truth["release_time_s"]) & (t <= truth["contact_time_s"])
    end = truth["stop_time_s"] + 0.01 if truth["stop_time_s"] >= 0 else t[-1]
    motion = (t >= truth["release_time_s"]) & (t <= end)
    out["rmse_fall"] = float(np.sqrt(np.mean(err[fall] ** 2)))
    out["rmse_motion"] = float(np.sqrt(np.mean(err[motion] ** 2)))
    out["max_error_motion"] = float(np.max(np.abs(err[motion])))
    # The heights' pulls over the fall, 5 ms after the release to 2 ms before contact (the
    # smoothing window straddles neither end), against their reported sigmas.
    inner = (t > truth["release_time_s"] + 5e-3) & (t < truth["contact_time_s"] - 2e-3)
    out["height_pull_rms"] = (float(np.sqrt(np.mean((err[inner] / zs[inner]) ** 2)))
                              if zs is not None and inner.any() else float("nan"))
    return out


def generator(source_dir):
    return os.path.join(source_dir, "tests", "reference", "bench_generator.py")
