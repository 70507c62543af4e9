"""The run report of a radar-result file (radar report; docs/figures.md): one self-contained HTML
page with the numbers (each with the digits its sigma supports), every analysis that ran on
the result with its options, the diagnostics, the figures inline, and the provenance: when the
result and the page were made, the toolkit and its commit, the input's identity stored in the
result and whether the file found now still matches it, the input's SHA-256, the command line
and the options as a table. Called by result_figures.py, which loads the result."""
import base64
import datetime
import hashlib
import html
import io
import json
import os

import numpy as np

from figure_files import value_sigma

# The groups an analysis adds to a result, and the command that adds each (docs/format.md).
ANALYSES = {"drag": "radar analyze drag"}


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def pm(v, s, unit):
    return html.escape(value_sigma(float(v), float(s), unit))


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def fnv1a64_ends(path):
    """The input's identity as write_result stores it (libradar/files/result_file.h): 64-bit
    FNV-1a of the first and last MiB, the whole file under 2 MiB; 16 hex digits."""
    chunk, size = 1 << 20, os.path.getsize(path)
    with open(path, "rb") as f:
        data = f.read(min(size, chunk))
        if size > chunk:
            f.seek(max(chunk, size - chunk))
            data += f.read(min(chunk, size - chunk))
    h, mask = 0xcbf29ce484222325, (1 << 64) - 1
    for b in data:  # 2 MiB at most: about 0.4 s here
        h = ((h ^ b) * 0x100000001b3) & mask
    return f"{h:016x}"


def identity_rows(a, rec):
    """The input's identity the result stored when it was written, and whether the file found
    now is still that one (its size and hash; a change between its first and last MiB alone
    goes unseen)."""
    stored, size = text(a.get("input_fnv1a64_ends", "")), a.get("input_size_bytes")
    rows = [("input identity (stored)", f"<code>{html.escape(stored)}</code> ({int(size)} bytes; FNV-1a 64 of its first "
             "and last MiB, taken when the result was written)" if stored else
             "none stored (a result written before results stored it, or from no file)")]
    if not rec:
        rows.append(("input found now", "no: the recording was not found (radar report --recording)"))
    elif not stored:
        rows.append(("input found now", "cannot be checked: the result stores no identity"))
    else:
        now, now_size = fnv1a64_ends(rec), os.path.getsize(rec)
        if now == stored and now_size == int(size):
            rows.append(("input found now", "matches: the same size and hash"))
        else:
            rows.append(("input found now", f"<strong>does not match</strong>: {now_size} bytes, hash <code>{now}</code>: "
                         "this file is not the one the result was made from"))
    return rows


def utc(seconds):
    return datetime.datetime.fromtimestamp(seconds, datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")


def plain(v):
    """An option's value as a reader wants it: yes/no, none, lists comma-separated."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v is None:
        return "none"
    if isinstance(v, list):
        return ", ".join(plain(x) for x in v) if v else "none"
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def flatten(options, prefix=""):
    """A nested JSON object as (dotted key, value) rows, sorted by key."""
    rows = []
    for k in sorted(options):
        v = options[k]
        if isinstance(v, dict) and v:
            rows += flatten(v, f"{prefix}{k}.")
        else:
            rows.append((prefix + k, plain(v)))
    return rows


def options_table(options_json, columns=3):
    """The options JSON as an HTML table of `columns` key-value pairs a row (the JSON itself
    when it does not parse: shown, not lost)."""
    try:
        options = json.loads(options_json or "{}")
    except ValueError:
        return f"<pre>{html.escape(options_json)}</pre>"
    if not isinstance(options, dict):
        return f"<pre>{html.escape(options_json)}</pre>"
    rows = flatten(options)
    if not rows:
        return "<p>none</p>"
    cells = [f'<th class="key">{html.escape(k)}</th><td>{html.escape(v)}</td>' for k, v in rows]
    cells += ["<td></td><td></td>"] * (-len(cells) % columns)
    body = "".join("<tr>" + "".join(cells[i:i + columns]) + "</tr>" for i in range(0, len(cells), columns))
    return f'<table class="options">{body}</table>'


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
            ("drag fit residual RMS", f"{1e6 * d['residual_rms_m']:.3g} µm over {int(d['points'])} points")]
    # The message's first part repeats the numbers above (with fewer digits): its warnings only.
    parts = [x for x in text(d.get("message", "")).split("; ") if x and not x.startswith("drag law:")]
    if parts:
        rows.append(("drag fit warnings", html.escape("; ".join(parts))))
    return rows


def number_rows(r):
    a, im, d = r["attrs"], r["impact"], r["drag"]
    rows = []
    if im.get("found"):
        rows += [("impact speed", pm(im["speed_mps"], im["speed_sigma_mps"], "m/s")),
                 ("Cram&eacute;r&ndash;Rao bound on its sigma", f"{1e6 * a.get('crb_speed_sigma_mps', 0):.2g} µm/s"),
                 ("impact time", f"{im['time_s']:.6f} s"), ("method", html.escape(text(im["method"])))]
        if im.get("fitted_gravity_mps2", 0) > 0:
            rows.append(("g from the fall", pm(im["fitted_gravity_mps2"], im["fitted_gravity_sigma_mps2"], "m/s²")))
    else:
        rows.append(("impact", "none: the projectile never reached the bed"))
    rows += [("motion model", html.escape(text(a.get("motion_model", "")))),
             ("path residual RMS", f"{1e6 * a.get('locate_residual_rms_m', 0):.3g} µm"),
             ("height bound per sample", f"{1e6 * a.get('crb_z_sigma_m', 0):.3g} µm")]
    if d is not None:
        rows += drag_rows(d)
    return rows


def analyses_section(r):
    """Every group an analysis added (ANALYSES; any other group with an options attribute is
    listed by its name): the command, and its options as a table."""
    if not r["analyses"]:
        return "<p>none: <code>radar analyze drag RESULT.h5</code> adds the drag law</p>"
    out = "<table><tr><th>group</th><th>added by</th><th>options</th></tr>"
    for name, options in r["analyses"]:
        command = ANALYSES.get(name, "(another tool)")
        out += f"<tr><td><code>/{html.escape(name)}</code></td><td><code>{command}</code></td><td>{options_table(options)}</td></tr>"
    return out + "</table>"


def iq_section(c):
    if c is None:
        return "<p>none estimated</p>"
    rows = ""
    for k in range(len(c["gain"])):
        rows += (f"<tr><td>{k}</td><td>{pm(c['gain'][k], c['gain_sigma'][k], '')}</td>"
                 f"<td>{pm(np.degrees(c['skew_rad'][k]), np.degrees(c['skew_sigma_rad'][k]), '°')}</td>"
                 f"<td>{c['arc_turns'][k]:.2f}</td><td>{1e3 * c['residual_rms_v'][k]:.3g} mV</td>"
                 f"<td>{html.escape(text(c['method'][k]))}</td></tr>")
    return ("<table><tr><th>receiver</th><th>gain</th><th>skew</th><th>arc [turns]</th><th>residual</th>"
            f"<th>method</th></tr>{rows}</table>")


def provenance_rows(r, result_path, made_by, now):
    a = r["attrs"]
    version, _, commit = text(a.get("toolkit_version", "")).partition("+")
    rec = r["input"]
    return [("result written", utc(os.path.getmtime(result_path)) + " (the file's modification time)"),
            ("this page made", f"{utc(now)} by {html.escape(made_by or 'result_figures.py')}"),
            ("toolkit", html.escape(version or "unknown")),
            ("commit", f"<code>{html.escape(commit or 'unknown')}</code>"),
            ("command", f"<code>{html.escape(text(a.get('command_line', '')))}</code>"),
            ("input", f"<code>{html.escape(text(a.get('input_file', '?')))}</code>"
             + (f" (read at <code>{html.escape(rec)}</code>)" if rec and rec != text(a.get("input_file", "")) else "")),
            *identity_rows(a, rec),
            ("input SHA-256", f"<code>{sha256(rec)}</code> ({os.path.getsize(rec)} bytes, as found when this page was made)"
             if rec else "the recording was not found (radar report --recording)"),
            ("result SHA-256", f"<code>{sha256(result_path)}</code>"),
            ("geometry", html.escape(text(a.get("geometry_source", "recording"))))]


def figures_html(figs, dpi):
    out = ""
    for name, (fig, caption) in figs.items():
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        out += (f'<figure><img alt="{name}" src="data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}">'
                f"<figcaption>{html.escape(caption)}</figcaption></figure>\n")
    return out


def table(rows):
    return "<table>" + "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows) + "</table>"


STYLE = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222} table{border-collapse:collapse}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:left;vertical-align:top} th.key{font-weight:normal;color:#555}
table.options td,table.options th{font-size:90%} img{max-width:100%} pre{background:#f4f4f4;padding:8px;overflow:auto}
figcaption{color:#555;font-size:90%}"""


def report(r, result_path, figs, dpi, made_by="", now=None):
    a = r["attrs"]
    now = datetime.datetime.now(datetime.timezone.utc).timestamp() if now is None else now
    diags = [x for x in text(a.get("diagnostics", "")).split("\n") if x]
    no_rec = ("" if r["recording"] else "<p>The input is no recording: no I/Q figure.</p>" if r["input"] else
              "<p>The recording was not found: no I/Q figure (radar report --recording).</p>")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>radar run report: {html.escape(os.path.basename(result_path))}</title>
<style>{STYLE}</style></head><body>
<h1>Run report</h1>
<p>Result <code>{html.escape(result_path)}</code> of recording <code>{html.escape(text(a.get("input_file", "?")))}</code>,
made {utc(now)}.</p>
<h2>Numbers</h2>{table(number_rows(r))}
<h2>Analyses</h2>{analyses_section(r)}
<h2>IQ correction</h2>{iq_section(r["iq"])}
<h2>Diagnostics</h2>{"<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in diags) + "</ul>" if diags else "<p>none</p>"}
<h2>Figures</h2>{figures_html(figs, dpi)}{no_rec}
<h2>Provenance</h2>{table(provenance_rows(r, result_path, made_by, now))}
<h3>Options of <code>radar process</code></h3>{options_table(text(a.get("options", "{}")))}
</body></html>
"""
