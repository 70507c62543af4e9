#!/usr/bin/python3
"""reference: the sigmas cover the errors on the independent generator's bench (issue 19).

A small fixed-seed campaign of coverage.py (RUNS runs over the five rigs, heights 1-30 cm, SNR
12-40 dB, one bench effect in a third of the runs, drawn from the effects whose sigmas hold
today) through `radar process` in the default preset and in accurate mode. What it asserts
holds today; what does not (the DC drifts, the echo, the carrier drift, crosstalk, and the
speed target on short falls at low SNR) is measured by coverage.py and listed in
tests/reference/README.md, not asserted here.

Usage: test_coverage.py RADAR_BINARY SOURCE_DIR   (ctest passes both)

The bounds, if the reported sigmas were right (errors Gaussian of those sigmas):
- speed: each run's pull is N(0, 1), so the number of the n runs beyond t sigmas is
  Binomial(n, p_t), p_2 = 0.0455, p_3 = 0.0027. Each count is held to the smallest k with
  P(X > k) <= ALPHA = 1e-3: a toolkit whose sigmas are right fails one of these by chance
  on fewer than 1 in 1000 campaigns (a seed, or a change that moves the noise). n pull^2
  summed is chi-square(n): the pulls' RMS is held within its ALPHA/2 and 1 - ALPHA/2
  quantiles, a sigma too large (pulls RMS small) fails as a sigma too small does.
- heights: a run's pulls share its systematic part, so its mean square pull is a weighted
  sum of chi-square(1) variables with weights summing to 1 (one if fully shared, many small
  ones if independent). Its mean is 1, and for t^2 >= 1.54 its tail P(M >= t^2) is at most
  chi-square(1)'s (Szekely and Bakirov, 2003): the same binomial counts bound the runs whose
  heights' pull RMS reaches 2 and 3, and the runs' summed mean squares, of variance at most
  2 n, are held within the same chi-square(n) quantiles (the widest case, fully shared).
- the issue's heights target (0.2 mm RMS over the motion, 0.3 mm at 12 dB) on every
  nominal run: measured 0.12 mm at worst over the 127 nominal runs of the 200-run campaign
  (README), both modes.
"""
import math
import os
import statistics
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import coverage  # noqa: E402

RADAR = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("RADAR_BINARY")
SEED, RUNS = 19, 36
# Effects whose sigmas cover the errors over the 350-run effects campaign (README's table).
SOUND_EFFECTS = ("clutter", "iq skew", "dc drift walk")
ALPHA = 1e-3
P_BEYOND = {2: math.erfc(2 / math.sqrt(2)), 3: math.erfc(3 / math.sqrt(2))}


def allowed_beyond(n, t):
    """The smallest k with P(Binomial(n, p_t) > k) <= ALPHA."""
    p, tail, k = P_BEYOND[t], 1.0, -1
    while tail > ALPHA:
        k += 1
        tail -= math.comb(n, k) * p**k * (1 - p) ** (n - k)
    return k


def rms_bounds(n):
    """The pulls' RMS within the ALPHA/2 and 1 - ALPHA/2 quantiles of sqrt(chi-square(n) / n),
    by Wilson and Hilferty's cube-root normal approximation (within 1 % of the quantile for n >= 10)."""
    def quantile(q):
        z = statistics.NormalDist().inv_cdf(q)
        return n * (1 - 2 / (9 * n) + z * math.sqrt(2 / (9 * n))) ** 3
    return math.sqrt(quantile(ALPHA / 2) / n), math.sqrt(quantile(1 - ALPHA / 2) / n)


@unittest.skipUnless(RADAR, "needs RADAR_BINARY (argument 1)")
class Coverage(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        planned = [coverage.draw(SEED, i, coverage.RIGS, 1 / 3, SOUND_EFFECTS) for i in range(RUNS)]
        cls.rows = coverage.campaign(RADAR, planned, jobs=2)
        for mode in coverage.MODES:
            print(coverage.table(cls.rows, (mode,), "effect"), file=sys.stderr)
        print(coverage.outliers(cls.rows, coverage.MODES), file=sys.stderr)

    def done(self, mode):
        return [r["modes"][mode] for r in self.rows if r["modes"][mode]["exit"] == 0]

    def test_a_refusal_says_why(self):
        for r in self.rows:
            for mode, d in r["modes"].items():
                if d["exit"] != 0:
                    self.assertTrue(d["clear"], coverage.describe(r, mode))

    def check_pulls(self, mode, pulls, what):
        n = len(pulls)
        for t in (2, 3):
            beyond = sum(abs(p) >= t for p in pulls)
            self.assertLessEqual(beyond, allowed_beyond(n, t), f"{mode}: {beyond} of {n} {what} beyond {t} sigmas")
        lo, hi = rms_bounds(n)
        rms = math.sqrt(sum(p * p for p in pulls) / n)
        self.assertTrue(lo <= rms <= hi, f"{mode}: {what}' RMS {rms:.2f} outside [{lo:.2f}, {hi:.2f}] (n = {n})")

    def test_the_speed_sigmas_cover_the_errors(self):
        for mode in coverage.MODES:
            with self.subTest(mode=mode):
                self.check_pulls(mode, [d["pull"] for d in self.done(mode)], "speed pulls")

    def test_the_heights_sigmas_cover_the_errors(self):
        for mode in coverage.MODES:
            with self.subTest(mode=mode):
                self.check_pulls(mode, [d["height_pull_rms"] for d in self.done(mode)], "runs' heights pull RMS")

    def test_nominal_heights_within_the_target(self):
        for r in self.rows:
            for mode, d in r["modes"].items():
                if r["effect"] == "nominal" and d["exit"] == 0:
                    self.assertFalse(d["height_miss"], coverage.describe(r, mode))


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
