#include "libradar/locate/slip_repair.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"

namespace radar {
namespace {

// Receiver k's path against its prediction from the others: e[n] and the prediction pred[n].
void prediction_error(const Geometry& g, const BedModel& bed, const LocateOptions& locate, const Vec3& start,
                      std::size_t M, const double* paths, std::size_t k, std::vector<double>& e,
                      std::vector<double>& pred) {
  const std::size_t R = g.rx.size();
  Geometry others{g.tx, {}};
  for (std::size_t j = 0; j < R; ++j)
    if (j != k) others.rx.push_back(g.rx[j]);
  std::vector<double> sub(M * (R - 1));
  for (std::size_t n = 0; n < M; ++n)
    for (std::size_t j = 0, i = 0; j < R; ++j)
      if (j != k) sub[n * (R - 1) + i++] = paths[n * R + j];
  LocateOptions lo = locate;
  lo.vertical = true;
  lo.mode = LocateOptions::Mode::Fast;  // the prediction needs microns, not the Ceres polish
  std::vector<Vec3> pos(M);
  Locator(others, bed, lo).locate_all(sub.data(), M, start, pos.data());
  e.resize(M), pred.resize(M);
  for (std::size_t n = 0; n < M; ++n) {
    pred[n] = bistatic_path(pos[n], g.tx, g.rx[k], bed);
    e[n] = paths[n * R + k] - pred[n];
  }
}

// The paths' misfit to the vertical model located on all receivers: what a repair must lower.
double misfit(const Geometry& g, const BedModel& bed, const LocateOptions& locate, const Vec3& start, std::size_t M,
              const double* paths) {
  LocateOptions lo = locate;
  lo.vertical = true;
  lo.mode = LocateOptions::Mode::Fast;
  std::vector<Vec3> pos(M);
  const LocateSummary s = Locator(g, bed, lo).locate_all(paths, M, start, pos.data());
  return s.residual_rms_m;
}

struct Step {
  bool found = false, whole = false;  // a step; of whole turns within max_step_samples
  std::size_t before = 0, after = 0;  // the last sample at the old level, the first at the new
  int turns = 0;
};

// The noise of e from its first differences (their median absolute value, robust to steps).
double noise_sigma(const std::vector<double>& e) {
  std::vector<double> d;
  for (std::size_t n = 1; n < e.size(); ++n) d.push_back(std::abs(e[n] - e[n - 1]));
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
  return d[d.size() / 2] / (0.6745 * std::sqrt(2.0));
}

// e stays at m whole turns for the step's span after n (or to the end): a ramp through
// several turns passes each on its way.
bool settles(const std::vector<double>& e, std::size_t n, long m, const SlipRepairOptions& opt) {
  for (std::size_t j = n; j < std::min(e.size(), n + opt.max_step_samples + 1); ++j)
    if (std::abs(e[j] / opt.wavelength_m - double(m)) >= opt.integer_tolerance) return false;
  return true;
}

// The first step of e away from the whole turns it starts at.
Step first_step(const std::vector<double>& e, const SlipRepairOptions& opt) {
  const double lambda = opt.wavelength_m;
  Step s;
  const long level = std::lround(e[0] / lambda);
  std::size_t last = 0;
  for (std::size_t n = 1; n < e.size(); ++n) {
    const double f = e[n] / lambda;
    const long m = std::lround(f);
    const bool whole = std::abs(f - double(m)) < opt.integer_tolerance;
    if (whole && m == level) {
      last = n;
      continue;
    }
    if (whole && settles(e, n, m, opt)) return {true, n - last - 1 <= opt.max_step_samples, last, n, int(m - level)};
    if (std::abs(f - double(level)) > 0.25) s = {true, false, last, n, 0};  // a quarter turn off and no integer: keep looking for one
  }
  return s;
}

}  // namespace

void SlipRepairOptions::validate() const {
  require(wavelength_m > 0 && wavelength_m <= 1, "slip_repair.wavelength_m", wavelength_m, "in (0, 1] m");
  require(integer_tolerance > 0 && integer_tolerance <= 0.25, "slip_repair.integer_tolerance", integer_tolerance,
          "in (0, 0.25] wavelengths");
  require(max_step_samples >= 1, "slip_repair.max_step_samples", double(max_step_samples), ">= 1");
}

SlipRepairResult repair_vertical_slips(const Geometry& g, const BedModel& bed, const LocateOptions& locate,
                                       const Vec3& start, const double* time_s, std::size_t M, double* paths,
                                       const SlipRepairOptions& opt) {
  opt.validate();
  SlipRepairResult out;
  const std::size_t R = g.rx.size();
  if (R < 3 || M < 2) return out;
  std::vector<double> e, pred;
  // Paths as noisy as a fifth of the tolerance (unsmoothed ones at low SNR) cannot tell a
  // turn from the noise this way: nothing is done.
  for (std::size_t k = 0; k < R; ++k) {
    prediction_error(g, bed, locate, start, M, paths, k, e, pred);
    if (noise_sigma(e) > opt.integer_tolerance * opt.wavelength_m / 5) {
      out.notes.push_back(fmt::format("not looked for: receiver {}'s path is too noisy ({:.2g} mm against the others) "
                                      "to tell a turn from the noise", k, 1e3 * noise_sigma(e)));
      return out;
    }
  }
  // One slip per round, the earliest whole-turn step of any receiver; a bounded number of rounds.
  for (std::size_t round = 0; round < 4 * R; ++round) {
    std::size_t k_best = R;
    Step best;
    std::vector<double> best_pred;
    for (std::size_t k = 0; k < R; ++k) {
      prediction_error(g, bed, locate, start, M, paths, k, e, pred);
      const Step s = first_step(e, opt);
      if (s.found && s.whole && (k_best == R || s.after < best.after)) k_best = k, best = s, best_pred = pred;
    }
    if (k_best == R) break;
    // Kept only if the receivers then agree better: with slips in several receivers at once a
    // prediction can itself be off by whole turns.
    const std::vector<double> kept(paths + best.before * R, paths + M * R);
    const double before = misfit(g, bed, locate, start, M, paths);
    for (std::size_t n = best.before + 1; n < best.after; ++n) paths[n * R + k_best] = best_pred[n];
    for (std::size_t n = best.after; n < M; ++n) paths[n * R + k_best] -= best.turns * opt.wavelength_m;
    if (!(misfit(g, bed, locate, start, M, paths) < 0.5 * before)) {
      std::copy(kept.begin(), kept.end(), paths + best.before * R);
      out.notes.push_back(fmt::format("receiver {}: a step of {:+d} turns at t = {:.4f} s that undone leaves the "
                                      "receivers no closer: not repaired (slips in several receivers at once?)",
                                      k_best, best.turns, time_s[best.after]));
      out.unrepaired = true;
      return out;
    }
    ++out.repaired;
    out.spoiled_samples += best.after - best.before - 1;
    out.notes.push_back(fmt::format(
        "receiver {}: a cycle slip of {:+d} turn{} at t = {:.4f} s (its path stepped by whole wavelengths against "
        "the other receivers): repaired; {} sample{} inside the step taken from the others",
        k_best, best.turns, std::abs(best.turns) == 1 ? "" : "s", time_s[best.after], best.after - best.before - 1,
        best.after - best.before - 1 == 1 ? "" : "s"));
  }
  for (std::size_t k = 0; k < R; ++k) {
    prediction_error(g, bed, locate, start, M, paths, k, e, pred);
    const Step s = first_step(e, opt);
    if (!s.found) continue;
    out.unrepaired = true;
    out.notes.push_back(fmt::format(
        "receiver {}: its path departs from the other receivers' by a quarter turn or more from t = {:.4f} s, and not "
        "by whole turns{}: not a cycle slip, not repaired",
        k, time_s[s.after], s.whole ? " within the smoothing's span" : ""));
  }
  return out;
}

}  // namespace radar
