#!/usr/bin/env bash
# figure_files.value_sigma, the one "value ± sigma" of the report and every figure: sigma
# rounded to 2 significant digits, the value to the same decimal (half up, as written), a
# shared power of ten outside 0.01 to 99999, the value alone without a usable sigma.
# Usage: value_sigma.sh RADAR_BINARY SOURCE_DIR
source "$(dirname "$0")/common.bash"
/usr/bin/python3 - "$src/apps" <<'PY' || fail "value_sigma"
import math, sys
sys.path.insert(0, sys.argv[1])
from figure_files import value_sigma as vs
cases = [
    ((1.9808952025112492, 8.417527950987203e-06, "m/s"), "1.9808952 ± 0.0000084 m/s"),  # the sample's impact
    ((1.9809, 4.7e-06), "1.9809000 ± 0.0000047"),      # the value padded to sigma's decimal
    ((0.5, 0.000998), "0.5000 ± 0.0010"),              # sigma rounds up a decade: one decimal fewer
    ((2.445, 0.15), "2.45 ± 0.15"),                    # half up as written (the float is 2.44499...)
    ((2.435, 0.15), "2.44 ± 0.15"),
    ((1234, 150), "1230 ± 150"),                       # sigma above 10: the value to the tens
    ((3, 47), "3 ± 47"),
    ((-0.00001, 0.03), "0.000 ± 0.030"),               # no "-0"
    ((-1.25, 0.5), "-1.25 ± 0.50"),
    ((5.998904802230434e-3, 2.598e-6, "kg/m"), "(5.9989 ± 0.0026) × 10⁻³ kg/m"),  # below 0.01: a shared power
    ((123456.7, 2.3), "(1.234567 ± 0.000023) × 10⁵"),  # from 10^5 on
    ((2.99992, 0.00028310281816384416, "N/m"), "2.99992 ± 0.00028 N/m"),
    ((0.42, 0.026), "0.420 ± 0.026"),
    ((1.98, 0.0, "m/s"), "1.98 m/s"),                  # no sigma: the value alone
    ((1.98, float("nan")), "1.98"),
    ((1.98, -1.0), "1.98"),
    ((0.123456789, None), "0.123457"),
]
bad = [(args, vs(*args), want) for args, want in cases if vs(*args) != want]
assert not bad, bad
# Three significant digits on request; inf and NaN values pass through.
assert vs(9.87654, 0.012345, digits=3) == "9.8765 ± 0.0123", vs(9.87654, 0.012345, digits=3)
assert vs(math.inf, 1.0, "m") == "inf m" and vs(math.nan, 1.0) == "nan"
# Property: over many magnitudes, sigma keeps 2 significant digits and both carry one decimal count.
import random
random.seed(21)
for _ in range(2000):
    v, s = random.uniform(-1, 1) * 10 ** random.uniform(-1.9, 4.5), 10 ** random.uniform(-8, 3)
    text = vs(v, s)
    if "×" in text:
        continue
    a, b = text.split(" ± ")
    unit = 10 ** (math.floor(math.log10(float(b))) - 1)  # sigma's second significant digit
    assert round(float(b) / unit) in range(10, 100), (v, s, text)
    assert abs(float(b) - s) <= 0.5 * unit * (1 + 1e-9), (v, s, text)
    assert len(a.partition(".")[2]) == len(b.partition(".")[2]), (v, s, text)
    assert abs(float(a) - v) <= 0.5 * unit * (1 + 1e-9), (v, s, text)
PY
echo "value_sigma.sh: all checks passed"
