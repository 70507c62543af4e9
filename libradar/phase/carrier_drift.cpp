#include "libradar/phase/carrier_drift.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace radar {

const std::vector<Field<CarrierDriftOptions>>& CarrierDriftOptions::fields() {
  using O = CarrierDriftOptions;
  static const std::vector<Field<O>> f = {
      flag("model", &O::model, "fit the carrier's drift on the rests and take it off the paths where significant"),
      number("min_significance", &O::min_significance, 2, 100, "", "the drift's rate over its sigma that is modelled"),
      number("max_reduced_chi2", &O::max_reduced_chi2, 1, 1e6, "",
             "the receivers' path slopes at rest must agree as one rate's to this reduced chi-square"),
      number("rest_margin_s", &O::rest_margin_s, 0, 1, "s", "rest kept away from the motion's detected ends"),
      number("min_rest_s", &O::min_rest_s, 1e-3, 10, "s", "a shorter rest is not fitted"),
      number("stability_per_s", &O::stability_per_s, 0, 1e-3, "1/s",
             "the oscillator's drift rate to expect (1-sigma; 1e-6 = 1 ppm/s), carried in the sigmas where the rests "
             "do not measure it")};
  return f;
}
void CarrierDriftOptions::validate() const { validate_fields(*this, fields(), "carrier_drift"); }

namespace {

// One receiver's paths over one rest, every `step`-th sample: the least-squares slope [m/s],
// the mean path, the sum of squared time offsets and of squared residuals about the line.
struct RestLine {
  double slope = 0, mean_path = 0, stt = 0, sse = 0;
  std::size_t n = 0;
};

RestLine rest_line(const Trajectory& tr, std::size_t R, std::size_t k, std::size_t i0, std::size_t i1,
                   std::size_t step) {
  RestLine l;
  double st = 0, sp = 0;
  for (std::size_t i = i0; i < i1; i += step) st += tr.time_s[i], sp += tr.path_m[i * R + k], ++l.n;
  const double tm = st / double(l.n);
  l.mean_path = sp / double(l.n);
  double stp = 0;
  for (std::size_t i = i0; i < i1; i += step) {
    const double dt = tr.time_s[i] - tm;
    l.stt += dt * dt, stp += dt * (tr.path_m[i * R + k] - l.mean_path);
  }
  l.slope = stp / l.stt;
  for (std::size_t i = i0; i < i1; i += step) {
    const double e = tr.path_m[i * R + k] - l.mean_path - l.slope * (tr.time_s[i] - tm);
    l.sse += e * e;
  }
  return l;
}

}  // namespace

CarrierDrift fit_carrier_drift(const Trajectory& tr, std::size_t R, const MotionSummary& motion, double ref_time_s,
                               std::size_t independent, const CarrierDriftOptions& opt) {
  opt.validate();
  CarrierDrift d;
  d.ref_time_s = ref_time_s;
  const std::size_t n = tr.size(), step = std::max<std::size_t>(1, independent);
  if (!opt.model || n == 0 || R == 0) return d;
  const double end = tr.time_s.back();
  const double a0 = motion.found ? motion.start_time_s - opt.rest_margin_s : end;
  const double b0 = motion.found ? motion.stop_time_s + opt.rest_margin_s : end;
  std::vector<std::pair<std::size_t, std::size_t>> rests;  // output sample ranges [i0, i1)
  auto index = [&](double t) { return std::size_t(std::lower_bound(tr.time_s.begin(), tr.time_s.end(), t) - tr.time_s.begin()); };
  bool after = false;  // the rest after the stop is there
  for (const auto& [from, to] : {std::pair{tr.time_s.front(), a0}, std::pair{b0, end}}) {
    const std::size_t i0 = index(from), i1 = index(to);
    if (to - from < opt.min_rest_s || i1 < i0 + 3 * step) continue;
    rests.push_back({i0, i1});
    after = from == b0 && motion.found;
  }
  if (!after && motion.found)
    d.message = fmt::format(
        "no rest of {:.0f} ms after the motion: the carrier's drift is not measured, and the sigmas assume the "
        "oscillator's declared stability ({:.2g} ppm/s, --carrier-stability); record past the stop to measure it",
        1e3 * (opt.min_rest_s + opt.rest_margin_s), 1e6 * opt.stability_per_s);
  if (rests.empty()) return d;
  // Each receiver's scatter about its lines (pooled over the rests), then its slopes' weights.
  std::vector<RestLine> lines;
  std::vector<double> var(R);
  for (std::size_t k = 0; k < R; ++k) {
    double sse = 0;
    std::size_t dof = 0;
    for (const auto& [i0, i1] : rests) {
      lines.push_back(rest_line(tr, R, k, i0, i1, step));
      sse += lines.back().sse, dof += lines.back().n - 2;
    }
    var[k] = std::max(sse / double(dof), 1e-30);
  }
  // slope_ks = D_ks rate: weighted least squares for the one rate, chi-square about it.
  double sxx = 0, sxy = 0;
  for (std::size_t j = 0; j < lines.size(); ++j) {
    const RestLine& l = lines[j];
    const double w = l.stt / var[j / rests.size()];
    sxx += w * l.mean_path * l.mean_path, sxy += w * l.mean_path * l.slope;
    d.samples += l.n;
  }
  d.rate_per_s = sxy / sxx, d.sigma_per_s = 1 / std::sqrt(sxx);
  double chi2 = 0;
  for (std::size_t j = 0; j < lines.size(); ++j) {
    const RestLine& l = lines[j];
    chi2 += l.stt / var[j / rests.size()] * std::pow(l.slope - l.mean_path * d.rate_per_s, 2);
  }
  d.reduced_chi2 = lines.size() > 1 ? chi2 / double(lines.size() - 1) : 0.0;
  d.fitted = true;
  const double significance = std::abs(d.rate_per_s) / d.sigma_per_s;
  const bool agree = lines.size() > 1 && d.reduced_chi2 <= opt.max_reduced_chi2;
  d.applied = significance >= opt.min_significance && agree;
  if (d.applied)
    d.message = fmt::format(
        "the carrier drifts: its frequency moves by {:.2f} +- {:.2f} ppm/s (every path at rest moves as its length "
        "times one rate, reduced chi-square {:.2f} over {} rest slopes): modelled, the paths read on the drifting "
        "wavelength",
        1e6 * d.rate_per_s, 1e6 * d.sigma_per_s, d.reduced_chi2, lines.size());
  else if (significance >= opt.min_significance)
    d.message = fmt::format(
        "the paths move while the sphere rests, but not as one carrier drift would move them (reduced chi-square "
        "{:.1f} over {} rest slopes, the best rate {:.2f} ppm/s): not modelled as one",
        d.reduced_chi2, lines.size(), 1e6 * d.rate_per_s);
  return d;
}

double carrier_rate_sigma(const CarrierDrift& d, const CarrierDriftOptions& opt) {
  if (d.applied) return d.sigma_per_s;
  if (!d.fitted || opt.stability_per_s == 0) return opt.stability_per_s;
  return opt.stability_per_s * d.sigma_per_s / std::hypot(opt.stability_per_s, d.sigma_per_s);
}

void remove_carrier_drift(const CarrierDrift& d, std::size_t R, Trajectory& tr, std::vector<double>& raw,
                          std::size_t raw_first, double raw_rate_hz) {
  if (!d.applied) return;
  for (std::size_t i = 0; i < tr.size(); ++i) {
    const double scale = 1 / (1 + d.rate_per_s * (tr.time_s[i] - d.ref_time_s));
    for (std::size_t k = 0; k < R; ++k) tr.path_m[i * R + k] *= scale;
  }
  for (std::size_t i = 0; i < raw.size() / R; ++i) {
    const double t = double(raw_first + i) / raw_rate_hz;
    const double scale = 1 / (1 + d.rate_per_s * (t - d.ref_time_s));
    for (std::size_t k = 0; k < R; ++k) raw[i * R + k] *= scale;
  }
}

}  // namespace radar
