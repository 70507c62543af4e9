"""What the figure scripts (result_figures.py, dem_figures.py, analysis_plots.py, pareto_plot.py)
share: their figures written under temporary names beside their own and renamed into place
once every one is written, so that a failure leaves the old figures as they were and no part
of the new ones; a failure said in one line with an exit code of its own, never a traceback
(docs/reliability.md); numbers written with the digits their sigma supports (value_sigma);
and the lab book's styles: data light and small, models drawn over them."""
import math
import os
import sys
from decimal import ROUND_HALF_UP, Decimal

DRAWING_FAILED = 4  # the exit code radar reads as "the script said why" (apps/cmd_figures.cpp)

# Data as small light markers under the model, the model a line on top (a lab book wants to
# see the model through the data, not hidden behind thousands of markers).
DATA = dict(marker=".", ms=2, ls="none", alpha=0.45, zorder=2)
MODEL = dict(lw=1.6, zorder=5)

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decimal(x):
    return Decimal(repr(float(x)))  # the shortest repr: 2.445 rounds as written, up


def _fixed(x, decimals):
    """x rounded half up to `decimals` places (negative: tens, hundreds...), as text; no '-0'."""
    q = _decimal(x).quantize(Decimal(1).scaleb(-decimals), rounding=ROUND_HALF_UP)
    if q == 0:
        q = abs(q)
    return f"{q:f}"


def value_sigma(value, sigma, unit="", digits=2):
    """'value ± sigma unit', sigma rounded to `digits` significant digits and the value to
    the same decimal: value_sigma(1.98089520, 8.4175e-06, 'm/s') == '1.9808952 ± 0.0000084 m/s'.
    Values below 0.01 or from 10^5 on share a power of ten: '(5.9989 ± 0.0026) × 10⁻³ kg/m'.
    Without a usable sigma (0, negative, NaN, inf, None) the value alone, 6 significant digits."""
    tail = f" {unit}" if unit else ""
    if value is None or not math.isfinite(value):
        return f"{value}{tail}"
    if sigma is None or not math.isfinite(sigma) or sigma <= 0:
        return f"{value:.6g}{tail}"
    e = math.floor(math.log10(sigma))
    decimals = digits - 1 - e
    if float(_fixed(sigma, decimals)) >= 10.0 ** (e + 1):  # 0.00998 -> 0.010: one digit fewer
        decimals -= 1
    s = float(_fixed(sigma, decimals))
    m = math.floor(math.log10(max(abs(value), s)))
    if -2 <= m <= 4:
        return f"{_fixed(value, decimals)} ± {_fixed(s, decimals)}{tail}"
    scale = 10.0 ** m  # the shared power of ten; the mantissas keep the digits sigma supports
    d = decimals + m
    power = f"10{str(m).translate(_SUPERSCRIPT)}"
    return f"({_fixed(value / scale, d)} ± {_fixed(s / scale, d)}) × {power}{tail}"


def save_all(figures, dpi):
    """figures: (matplotlib figure, final path) pairs, or triples with a dict of PNG text
    chunks (Title, Description, Source...) for that figure, written as PNG."""
    temps = []
    try:
        for fig, path, *meta in figures:
            if os.path.isdir(path):  # found now, not after the other figures were renamed
                raise IsADirectoryError(f"{path} is a folder")
            folder, name = os.path.split(path)
            temps.append(os.path.join(folder, f".{name}.tmp-{os.getpid()}"))
            try:
                fig.savefig(temps[-1], dpi=dpi, format="png", metadata=meta[0] if meta else None)
            except OSError as e:  # named by the figure's own name, not the temporary's
                raise OSError(f"{path}: cannot write: {e.strerror or e}") from None
        for tmp, (_, path, *_) in zip(temps, figures):
            os.replace(tmp, path)
    finally:
        for tmp in temps:
            if os.path.exists(tmp):
                os.remove(tmp)


def run(main, name):
    """Exits with main()'s code; an exception is one line on stderr and DRAWING_FAILED."""
    try:
        code = main()
    except Exception as e:  # noqa: BLE001 - every failure is one line, whatever raised it
        reason = str(e) or type(e).__name__
        print(f"{name}: the figures could not be drawn: {reason}".splitlines()[0], file=sys.stderr)
        code = DRAWING_FAILED
    sys.exit(code)
