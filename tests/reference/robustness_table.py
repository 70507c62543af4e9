#!/usr/bin/python3
"""The toolkit's baseline on the real bench (issue 19): recordings of bench_generator.py with
each bench effect at three strengths, on two rigs, through `radar process` fast and accurate;
a table of the impact-speed error (%), its pull (error / reported sigma), the heights' RMS
error (mm, over the free fall and over the whole motion), the exit code and the warnings.
A measurement, not a test: nothing here passes or fails.

Usage: robustness_table.py RADAR_BINARY [--rigs bundled,low4] [--modes fast,accurate]
           [--effects DC,echo] [--height 0.2] [--seed 11] [--json table.json] [--workdir DIR]
           [--compact]
Prints the table as Markdown on stdout (--compact: one row per recording).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_generator as bg  # noqa: E402
import scoring  # noqa: E402

# (effect, [(strength as printed, generator options)]): three strengths each.
EFFECTS = [
    ("DC drift (poly 3)", [(f"{s} %", ["--dc-drift", str(s / 100)]) for s in (5, 10, 20)]),
    ("DC drift (walk)", [(f"{s} %", ["--dc-drift", str(s / 100), "--dc-drift-kind", "walk"]) for s in (5, 10, 20)]),
    ("echo (wall x=-0.6)", [(f"{s} %", ["--echo", str(s / 100)]) for s in (2, 5, 10)]),
    ("SNR", [(f"{s} dB", ["--snr-db", str(s)]) for s in (20, 15, 10)]),
    ("carrier drift", [(f"{s} ppm", ["--carrier-drift-ppm", str(s)]) for s in (1, 10, 100)]),
    ("IQ skew", [(f"{s} sample", ["--iq-skew", str(s)]) for s in (0.1, 0.25, 0.5)]),
    ("crosstalk", [(f"{s} %", ["--crosstalk", str(s / 100)]) for s in (1, 3, 10)]),
    ("static clutter", [(f"{s} %", ["--clutter", str(s / 100)]) for s in (20, 50, 100)]),
]


def measure(radar, workdir, rig, effect, label, options, modes, height, seed):
    recording = os.path.join(workdir, "rec.h5")
    subprocess.run([sys.executable, scoring.generator(bg.SOURCE_DIR), recording, "--force", "--rig", rig,
                    "--height", str(height), "--seed", str(seed), *options], check=True)
    rows = []
    for mode in modes:
        result = os.path.join(workdir, "result.h5")
        if os.path.exists(result):
            os.remove(result)
        # "fast+vertical": the mode with the motion model forced (--motion-model vertical)
        base, _, model = mode.partition("+")
        code, stderr = scoring.run_process(radar, recording, result, base, ["--motion-model", model] if model else [])
        row = dict(rig=rig, effect=effect, strength=label, mode=mode, exit=code)
        if code == 0:
            s = scoring.score(recording, result)
            row.update({k: s[k] for k in ("speed_error_rel", "pull", "rmse_fall", "rmse_motion", "motion_model")})
            row["warnings"] = s["diagnostics"]
        else:
            row["warnings"] = stderr
        rows.append(row)
    return rows


def markdown(rows):
    head = "| rig | effect | strength | mode | exit | speed err % | pull | RMSE fall mm | RMSE motion mm | model | warnings |"
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        if r["exit"] == 0:
            nums = (f"{100 * r['speed_error_rel']:+.4f} | {r['pull']:+.1f} | {1e3 * r['rmse_fall']:.4f} | "
                    f"{1e3 * r['rmse_motion']:.4f} | {r['motion_model']}")
        else:
            nums = "— | — | — | — | —"
        warnings = "<br>".join(w.replace("|", "/") for w in r["warnings"]) or "none"
        lines.append(f"| {r['rig']} | {r['effect']} | {r['strength']} | {r['mode']} | {r['exit']} | {nums} | {warnings} |")
    return "\n".join(lines)


# Short forms of the warnings for the compact table (the full text is in the long one).
SHORT = [("no rest before the motion", "no rest"), ("motion is not vertical", "not vertical: 3-D"),
         ("depth scale is poorly determined", "depth scale"), ("free 3-D model: after smoothing", None)]


def short_warnings(warnings):
    out = []
    for w in warnings:
        tag = next((t for key, t in SHORT if key in w), w[:60])
        if tag and tag not in out:
            out.append(tag)
    return ", ".join(out) or "none"


def compact(rows, modes):
    """One row per recording: each mode's speed error, pull and RMSE side by side."""
    head = "| rig | effect | strength | " + " | ".join(
        f"{m}: exit, speed err %, pull, RMSE fall mm, warnings" for m in modes) + " |"
    lines = [head, "|" + "---|" * (3 + len(modes))]
    for i in range(0, len(rows), len(modes)):
        group = rows[i:i + len(modes)]
        cells = []
        for r in group:
            if r["exit"] == 0:
                cells.append(f"{r['exit']}, {100 * r['speed_error_rel']:+.4f}, {r['pull']:+.1f}, "
                             f"{1e3 * r['rmse_fall']:.3f}, {short_warnings(r['warnings'])}")
            else:
                cells.append(f"{r['exit']}, {short_warnings(r['warnings'])}")
        lines.append(f"| {group[0]['rig']} | {group[0]['effect']} | {group[0]['strength']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("radar", help="the radar binary")
    ap.add_argument("--rigs", default="bundled,low4")
    ap.add_argument("--modes", default="fast,accurate", help="comma-separated; MODE+MODEL forces --motion-model MODEL")
    ap.add_argument("--height", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--effects", default="", help="comma-separated effect names' prefixes (default all)")
    ap.add_argument("--json", help="also write the rows as JSON")
    ap.add_argument("--compact", action="store_true", help="one row per recording, the warnings abbreviated")
    ap.add_argument("--workdir", help="keep the files here (default a temporary folder)")
    a = ap.parse_args(argv)
    modes, rigs = a.modes.split(","), a.rigs.split(",")
    chosen = [e for e in EFFECTS if not a.effects or any(e[0].startswith(p) for p in a.effects.split(","))]
    with tempfile.TemporaryDirectory() as tmp:
        workdir = a.workdir or tmp
        os.makedirs(workdir, exist_ok=True)
        rows = []
        for rig in rigs:
            rows += measure(a.radar, workdir, rig, "nominal", "-", [], modes, a.height, a.seed)
            for effect, strengths in chosen:
                for label, options in strengths:
                    rows += measure(a.radar, workdir, rig, effect, label, options, modes, a.height, a.seed)
                    print(f"{rig} {effect} {label}: exits {[r['exit'] for r in rows[-len(modes):]]}", file=sys.stderr)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    print(compact(rows, modes) if a.compact else markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
