#!/usr/bin/python3
"""Do the reported sigmas cover the errors on the independent generator's bench (issue 19,
"Done when")? Seeded runs of bench_generator.py over its rigs, with random heights, SNRs and,
in a fraction of the runs, one bench effect at a random strength, through `radar process`
in the default preset (no flags) and in accurate mode, scored by scoring.py against /truth.

A measurement: it prints tables per effect and per rig (speed pulls' RMS and the fractions
within 2 and 3 sigmas, the heights' pulls' RMS, the issue's targets missed, runs refused) and
the runs outside 3 sigmas with the diagnosis each printed. test_coverage.py is the ctest that
asserts on a small subset what holds today.

Usage: coverage.py RADAR_BINARY [--runs 40] [--seed 1] [--jobs 2] [--modes default,accurate]
           [--rigs bundled,low4,ring5,tri3,low6] [--effect-fraction 0.333] [--json rows.json]
           [--workdir DIR]
"""
import argparse
import concurrent.futures
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_generator as bg  # noqa: E402
import scoring  # noqa: E402

RIGS = ("bundled", "low4", "ring5", "tri3", "low6")
MODES = ("default", "accurate")
HEIGHTS_M = (0.01, 0.30)  # drawn log-uniform: as many short falls as long ones
SNR_DB = (12, 40)  # drawn uniform, whole dB
TIMEOUT_S = 300  # a run of `radar process` that takes longer is recorded as refused (exit "timeout")


def _echo_plane(rng, rig):
    """A vertical mirror 0.3-0.6 m from the drop's axis, behind the bed as the transmitter sees
    it (within 45 degrees of straight behind): a wall or a cabinet."""
    tx = bg.RIGS[rig]()["tx"]
    az = math.atan2(tx[1], tx[0]) + math.pi + rng.uniform(-math.pi / 4, math.pi / 4)
    d = rng.uniform(0.3, 0.6)
    c, s = math.cos(az), math.sin(az)
    return f"{d * c:.4f},{d * s:.4f},0,{c:.4f},{s:.4f},0", f"{d:.2f} m"


def _dc_poly(rng, rig):
    f, degree = rng.uniform(0.05, 0.20), int(rng.integers(1, 4))
    return ["--dc-drift", f"{f:.4f}", "--dc-drift-degree", str(degree)], f"{100 * f:.0f} % deg {degree}"


def _dc_walk(rng, rig):
    f = rng.uniform(0.05, 0.20)
    return ["--dc-drift", f"{f:.4f}", "--dc-drift-kind", "walk"], f"{100 * f:.0f} %"


def _echo(rng, rig):
    f, phase = rng.uniform(0.02, 0.10), rng.uniform(-math.pi, math.pi)
    plane, distance = _echo_plane(rng, rig)
    return (["--echo", f"{f:.4f}", f"--echo-phase={phase:.4f}", f"--echo-plane={plane}"],
            f"{100 * f:.0f} % at {distance}")


def _crosstalk(rng, rig):
    f = rng.uniform(0.005, 0.03)
    return ["--crosstalk", f"{f:.4f}"], f"{100 * f:.1f} %"


def _carrier(rng, rig):
    ppm = rng.choice([-1.0, 1.0]) * math.exp(rng.uniform(0.0, math.log(10.0)))  # 1-10 ppm, log-uniform
    return ["--carrier-drift-ppm", f"{ppm:.3f}"], f"{ppm:+.1f} ppm"


def _clutter(rng, rig):
    f, path = rng.uniform(0.1, 1.0), rng.uniform(2.0, 5.0)
    return ["--clutter", f"{f:.4f}", "--clutter-path", f"{path:.3f}"], f"{100 * f:.0f} % at {path:.1f} m"


def _iq_skew(rng, rig):
    f = rng.uniform(0.05, 0.5)
    return ["--iq-skew", f"{f:.3f}"], f"{f:.2f} sample"


# One bench effect per affected run, at the strengths: name -> draw(rng, rig) =
# (generator options, strength as printed).
EFFECTS = {"dc drift poly": _dc_poly, "dc drift walk": _dc_walk, "echo": _echo, "crosstalk": _crosstalk,
           "carrier drift": _carrier, "clutter": _clutter, "iq skew": _iq_skew}


def draw(seed, index, rigs, effect_fraction, effects=tuple(EFFECTS)):
    """Run `index` of campaign `seed`: its own random stream, so that a run does not change
    when the number of runs does."""
    rng = np.random.default_rng([seed, index])
    rig = rigs[int(rng.integers(len(rigs)))]
    height = math.exp(rng.uniform(math.log(HEIGHTS_M[0]), math.log(HEIGHTS_M[1])))
    snr = int(rng.integers(SNR_DB[0], SNR_DB[1] + 1))
    effect, options, strength = "nominal", [], "-"
    if rng.random() < effect_fraction:
        effect = effects[int(rng.integers(len(effects)))]
        options, strength = EFFECTS[effect](rng, rig)
    return dict(index=index, rig=rig, height_m=round(height, 4), snr_db=snr, effect=effect, strength=strength,
                options=options, generator_seed=seed * 100000 + index)


def targets(snr_db):
    """The issue's targets: the impact speed within 0.05 % and the heights within 0.2 mm RMS,
    relaxed to 0.1 % and 0.3 mm at 10-12 dB."""
    return (1e-3, 3e-4) if snr_db <= 12 else (5e-4, 2e-4)


def measure(radar, workdir, run, modes):
    """Generates run's recording, processes it in each mode, scores it; removes the files."""
    recording = os.path.join(workdir, f"run{run['index']}.h5")
    made = subprocess.run([sys.executable, scoring.generator(bg.SOURCE_DIR), recording, "--force", "--rig", run["rig"],
                           "--height", str(run["height_m"]), "--seed", str(run["generator_seed"]),
                           "--snr-db", str(run["snr_db"]), *run["options"]], capture_output=True, text=True)
    if made.returncode != 0:
        raise RuntimeError(f"bench_generator.py for run {run['index']}: {made.stderr.strip()}")
    speed_target, height_target = targets(run["snr_db"])
    out = dict(run, modes={})
    for mode in modes:
        result = os.path.join(workdir, f"run{run['index']}-{mode}.h5")
        try:
            code, stderr = scoring.run_process(radar, recording, result, mode, timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            code, stderr = "timeout", [f"no result after {TIMEOUT_S} s"]
        row = dict(exit=code, stderr=stderr)
        if code == 0:
            s = scoring.score(recording, result)
            row.update({k: s[k] for k in ("speed_error_rel", "pull", "rmse_fall", "rmse_motion", "height_pull_rms",
                                          "motion_model", "diagnostics", "found")})
            # The reported sigma and the Cramer-Rao bound, relative: a target below them is
            # out of reach of any estimator on this fall and SNR, not a fault of the sigma.
            row["sigma_rel"] = s["sigma"] / s["speed"] if s["speed"] > 0 else float("nan")
            row["crb_rel"] = s["crb_speed"] / s["speed"] if s["speed"] > 0 else float("nan")
            row["speed_miss"] = not (s["found"] and abs(s["speed_error_rel"]) <= speed_target)
            row["speed_target"] = speed_target
            row["height_miss"] = not s["rmse_motion"] <= height_target
            os.remove(result)
        else:
            # A refusal is acceptable only with one clear error line (docs/cli.md: exit 1 or 2).
            row["clear"] = code in (1, 2) and any(line.startswith("radar: error: ") for line in stderr)
        out["modes"][mode] = row
    os.remove(recording)
    return out


def campaign(radar, planned, modes=MODES, jobs=2, workdir=None, progress=None):
    """Every planned run (draw's), at most `jobs` processes at once (each run's generator and
    its `radar process` calls are sequential)."""
    with tempfile.TemporaryDirectory() as tmp:
        where = workdir or tmp
        os.makedirs(where, exist_ok=True)
        with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            rows = []
            for row in pool.map(lambda run: measure(radar, where, run, modes), planned):
                rows.append(row)
                if progress:
                    progress(row)
    return rows


def _rms(values):
    values = np.asarray(values, float)
    return float(np.sqrt(np.mean(values**2))) if len(values) else float("nan")


def summary(rows, mode):
    """The coverage of one group of runs in one mode: over the runs that exited 0."""
    done = [r["modes"][mode] for r in rows if r["modes"][mode]["exit"] == 0]
    pulls = np.array([d["pull"] for d in done])
    hp = np.array([d["height_pull_rms"] for d in done])
    hp = hp[np.isfinite(hp)]
    refused = [r["modes"][mode] for r in rows if r["modes"][mode]["exit"] != 0]
    return dict(runs=len(rows), done=len(done), speed_pull_rms=_rms(pulls),
                within2=float(np.mean(np.abs(pulls) < 2)) if len(pulls) else float("nan"),
                within3=float(np.mean(np.abs(pulls) < 3)) if len(pulls) else float("nan"),
                height_pull_rms=_rms(hp), height_within3=float(np.mean(hp < 3)) if len(hp) else float("nan"),
                speed_misses=sum(d["speed_miss"] for d in done), height_misses=sum(d["height_miss"] for d in done),
                # a miss the sigma owns up to: the reported sigma itself is beyond the target
                speed_misses_declared=sum(d["speed_miss"] and d["sigma_rel"] > d["speed_target"] for d in done),
                worst_speed_pct=100 * max((abs(d["speed_error_rel"]) for d in done), default=float("nan")),
                worst_rmse_mm=1e3 * max((d["rmse_motion"] for d in done), default=float("nan")),
                confident_wrong=sum(abs(d["pull"]) >= 3 or d["height_pull_rms"] >= 3 for d in done),
                refused=len(refused), refused_unclear=sum(not d["clear"] for d in refused))


def table(rows, modes, key):
    """Markdown: one line per value of key (effect or rig) and mode, and one for all runs."""
    head = ("| " + key + " | mode | runs | refused (unclear) | speed pull RMS | within 2 | within 3 | heights pull RMS "
            "| heights within 3 | exit 0 beyond 3 sigma | speed misses (sigma > target) | heights misses | worst speed % "
            "| worst RMSE mm |")
    lines = [head, "|" + "---|" * 14]
    groups = sorted({r[key] for r in rows}) + ["all"]
    for g in groups:
        sel = rows if g == "all" else [r for r in rows if r[key] == g]
        for mode in modes:
            s = summary(sel, mode)
            lines.append(f"| {g} | {mode} | {s['runs']} | {s['refused']} ({s['refused_unclear']}) | "
                         f"{s['speed_pull_rms']:.2f} | {s['within2']:.3f} | {s['within3']:.3f} | "
                         f"{s['height_pull_rms']:.2f} | {s['height_within3']:.3f} | {s['confident_wrong']} | "
                         f"{s['speed_misses']} ({s['speed_misses_declared']}) | {s['height_misses']} | "
                         f"{s['worst_speed_pct']:.3f} | {s['worst_rmse_mm']:.3f} |")
    return "\n".join(lines)


def describe(run, mode):
    d = run["modes"][mode]
    what = (f"run {run['index']} {run['rig']} h={100 * run['height_m']:.1f} cm {run['snr_db']} dB "
            f"{run['effect']} {run['strength']} [{mode}]")
    if d["exit"] != 0:
        return f"{what}: exit {d['exit']}: {' / '.join(d['stderr'])[:300]}"
    warn = " / ".join(w[:160] for w in d["diagnostics"]) or "no warning"
    return (f"{what}: speed {100 * d['speed_error_rel']:+.4f} % (pull {d['pull']:+.1f}, sigma "
            f"{100 * d['sigma_rel']:.4f} %, CRB {100 * d['crb_rel']:.4f} %), heights RMSE "
            f"{1e3 * d['rmse_motion']:.3f} mm (fall {1e3 * d['rmse_fall']:.3f}, pull RMS {d['height_pull_rms']:.1f}), "
            f"model {d['motion_model']}: {warn}")


def outliers(rows, modes):
    """The runs beyond 3 sigmas, missing a target or refused: what the lead needs to see."""
    lines = []
    for mode in modes:
        for r in rows:
            d = r["modes"][mode]
            if (d["exit"] != 0 or abs(d["pull"]) >= 3 or d["height_pull_rms"] >= 3 or d["speed_miss"]
                    or d["height_miss"]):
                lines.append("- " + describe(r, mode))
    return "\n".join(lines) or "- none"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("radar", help="the radar binary")
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1, help="the campaign's seed (each run has its own stream)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (each one process at a time), 1-2 here")
    ap.add_argument("--modes", default=",".join(MODES), help="default (no flags), fast, accurate, batch")
    ap.add_argument("--rigs", default=",".join(RIGS))
    ap.add_argument("--effect-fraction", type=float, default=1 / 3, help="runs with one bench effect")
    ap.add_argument("--json", help="also write every run as JSON")
    ap.add_argument("--workdir", help="where the recordings are written (default a temporary folder)")
    a = ap.parse_args(argv)
    os.nice(10)  # the generator and radar inherit it: the machine is shared
    modes, rigs = a.modes.split(","), a.rigs.split(",")

    def progress(row):
        print(f"run {row['index']}: {row['rig']} {row['effect']} exits "
              f"{[row['modes'][m]['exit'] for m in modes]}", file=sys.stderr)

    planned = [draw(a.seed, i, rigs, a.effect_fraction) for i in range(a.runs)]
    rows = campaign(a.radar, planned, modes, a.jobs, a.workdir, progress)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    print(f"## {a.runs} runs, seed {a.seed}\n\n### Per effect\n\n{table(rows, modes, 'effect')}\n\n"
          f"### Per rig\n\n{table(rows, modes, 'rig')}\n\n### Beyond 3 sigmas, missing a target, or refused\n\n"
          f"{outliers(rows, modes)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
