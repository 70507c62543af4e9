#include "libradar/dem/cavity.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/fit/power_law.h"

namespace radar {
namespace {

// Where the row's packing fraction first reaches `edge` going out from the axis, linear
// between nodes; NaN if the axis is not void, or if the row is no part of the bed: its densest
// node below 1.5 edge (3/4 of phi_RCP), as at the floor and the free surface, where the
// kernel's fall-off leaves phi near the edge everywhere and noise would cross it anywhere.
double void_radius(const double* phi, const std::vector<double>& rho, double edge) {
  if (!(phi[0] < edge) || *std::max_element(phi, phi + rho.size()) < 1.5 * edge) return NAN;
  for (std::size_t j = 1; j < rho.size(); ++j)
    if (phi[j] >= edge) return rho[j - 1] + (edge - phi[j - 1]) / (phi[j] - phi[j - 1]) * (rho[j] - rho[j - 1]);
  return NAN;
}

}  // namespace

double free_surface_z(const FieldsFile& f) {
  const std::size_t nr = f.rho_m.size(), nz = f.z_m.size();
  const double rmax = f.rho_m.back();
  std::vector<double> row(nz, 0.0);
  for (std::size_t k = 0; k < nz; ++k) {
    double s = 0, w = 0;
    for (std::size_t j = 0; j < nr; ++j)
      if (f.rho_m[j] >= rmax / 4 && f.rho_m[j] <= 3 * rmax / 4) s += f.rho_m[j] * f.packing_fraction[f.at(0, k, j)], w += f.rho_m[j];
    row[k] = w > 0 ? s / w : 0;
  }
  const double half = 0.5 * *std::max_element(row.begin(), row.end());
  for (std::size_t k = nz - 1; k > 0; --k)
    if (row[k - 1] >= half && row[k] < half)
      return f.z_m[k - 1] + (row[k - 1] - half) / (row[k - 1] - row[k]) * (f.z_m[k] - f.z_m[k - 1]);
  return NAN;
}

namespace {

// The first frame with a pinch-off: a band of rows open in the frame before, shut now, with
// open rows right above and right below it (a void cut in two, not the edge of one), and its
// narrowest row of the frame before still shut in the next frame (not noise's flicker):
// {frame, that row}, or {0, 0} if none.
std::pair<std::size_t, std::size_t> pinch_off(const std::vector<double>& profile, std::size_t frames, std::size_t nz) {
  const auto open = [&](std::size_t t, std::size_t k) { return !std::isnan(profile[t * nz + k]); };
  for (std::size_t t = 1; t < frames; ++t) {
    std::size_t best = nz;
    for (std::size_t k1 = 1; k1 + 1 < nz; ++k1) {
      if (open(t, k1) || !open(t, k1 - 1)) continue;
      std::size_t k2 = k1, narrowest = k1;
      bool was_open = true;
      for (; k2 + 1 < nz && !open(t, k2); ++k2) {
        was_open = was_open && open(t - 1, k2);
        if (was_open && profile[(t - 1) * nz + k2] < profile[(t - 1) * nz + narrowest]) narrowest = k2;
      }
      const bool stays = t + 1 == frames || !open(t + 1, narrowest);
      if (was_open && open(t, k2) && stays &&
          (best == nz || profile[(t - 1) * nz + narrowest] < profile[(t - 1) * nz + best]))
        best = narrowest;
      k1 = k2;
    }
    if (best < nz) return {t, best};
  }
  return {0, 0};
}

struct CollapseFit {
  double ln_a = 0, alpha = 0, tc = 0;
};

// The neck's radius is read where the ring's azimuthal mean of phi crosses the edge: a ring
// of circumference 2 pi h averages ~h particles' noise, so sigma_h ~ h^-1/2 and sigma(ln h) =
// sigma_h / h ~ h^-3/2 (up to the scale, which does not move the fit).
double log_sigma(double h) { return std::pow(h, -1.5); }

// ln h = ln A + alpha ln(t_c - t), weighted by log_sigma, for one t_c.
WeightedLsq fit_at(const std::vector<double>& t, const std::vector<double>& h, double tc) {
  const Eigen::Index n = Eigen::Index(t.size());
  Eigen::MatrixXd x(n, 2);
  Eigen::VectorXd y(n), sigma(n);
  for (Eigen::Index i = 0; i < n; ++i) x(i, 0) = 1, x(i, 1) = std::log(tc - t[i]), y(i) = std::log(h[i]), sigma(i) = log_sigma(h[i]);
  return solve_weighted_lsq(x, y, sigma, "the cavity's collapse");
}

// t_c searched on (t_last, t_last + 2 span]: a log-spaced scan (chi2 need not be unimodal),
// then golden sections about the best.
CollapseFit fit_collapse(const std::vector<double>& t, const std::vector<double>& h) {
  const double last = t.back(), span = t.back() - t.front();
  const auto chi2 = [&](double off) { return fit_at(t, h, last + off).chi2; };
  const double lo = span * 1e-4, hi = 2 * span, step = std::pow(hi / lo, 1.0 / 200);
  double best = lo, best_chi2 = INFINITY;
  for (double off = lo; off <= hi * (1 + 1e-12); off *= step)
    if (const double c = chi2(off); c < best_chi2) best_chi2 = c, best = off;
  double a = best / step, b = best * step;
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int i = 0; i < 80; ++i) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (chi2(c) < chi2(d))
      b = d;
    else
      a = c;
  }
  const double tc = last + 0.5 * (a + b);
  const WeightedLsq lin = fit_at(t, h, tc);
  return {lin.params(0), lin.params(1), tc};
}

// The sigmas of alpha and t_c by the jackknife over the frames: robust where the linearised
// covariance is not (alpha and t_c are strongly correlated, the chi-square surface curved;
// over 16 synthetic collapses the covariance's sigma came out 1.4 x too small, the
// jackknife's pulls had an RMS of 1.18).
std::pair<double, double> jackknife(const std::vector<double>& t, const std::vector<double>& h) {
  const std::size_t n = t.size();
  double a1 = 0, a2 = 0, c1 = 0, c2 = 0;
  std::vector<double> ts, hs;
  for (std::size_t i = 0; i < n; ++i) {
    ts.clear(), hs.clear();
    for (std::size_t j = 0; j < n; ++j)
      if (j != i) ts.push_back(t[j]), hs.push_back(h[j]);
    const CollapseFit f = fit_collapse(ts, hs);
    a1 += f.alpha, a2 += f.alpha * f.alpha, c1 += f.tc, c2 += f.tc * f.tc;
  }
  const double k = (double(n) - 1) / double(n);
  return {std::sqrt(std::max(0.0, k * (a2 - a1 * a1 / double(n)))), std::sqrt(std::max(0.0, k * (c2 - c1 * c1 / double(n))))};
}

}  // namespace

const std::vector<Field<CavityOptions>>& CavityOptions::fields() {
  using O = CavityOptions;
  static const std::vector<Field<O>> f = {
      number("threshold", &O::threshold, 0, 1, "", "phi_RCP: the void's edge is where phi reaches half of it", Bounds::OpenLow),
      number("min_radius_w", &O::min_radius_w, 0, 100, "w", "the fit's smallest neck radius, in kernel widths")};
  return f;
}

void CavityOptions::validate() const { validate_fields(*this, fields(), "cavity"); }

CavityResult analyse_cavity(const FieldsFile& f, const CavityOptions& opt) {
  opt.validate();
  const std::size_t frames = f.frames(), nz = f.z_m.size(), nr = f.rho_m.size();
  CavityResult r;
  r.threshold = opt.threshold;
  r.profile_m.resize(frames * nz);
  bool any = false;
  for (std::size_t t = 0; t < frames; ++t)
    for (std::size_t k = 0; k < nz; ++k) {
      r.profile_m[t * nz + k] = void_radius(&f.packing_fraction[f.at(t, k, 0)], f.rho_m, opt.threshold / 2);
      any = any || !std::isnan(r.profile_m[t * nz + k]);
    }
  if (!any || nr < 2) throw ProcessingError("no void on the axis in any frame (is the axis where the intruder went?)");
  const auto [closing, neck] = pinch_off(r.profile_m, frames, nz);
  if (closing == 0) throw ProcessingError("the cavity never pinches off: no row shuts while the void stays open above and below");
  r.closing_frame = closing, r.collapse_z_m = f.z_m[neck];
  for (std::size_t t = 0; t < frames; ++t) r.neck_radius_m.push_back(r.profile_m[t * nz + neck]);
  // The collapse: from the neck's widest frame to the last before it shuts with h >= min radius.
  std::size_t peak = closing - 1;
  for (std::size_t t = 0; t < closing; ++t)
    if (r.neck_radius_m[t] > r.neck_radius_m[peak]) peak = t;  // NaN (shut) compares false
  std::vector<double> ts, hs;
  for (std::size_t t = peak; t < closing; ++t)
    if (r.neck_radius_m[t] >= opt.min_radius_w * f.width_m) ts.push_back(f.time_s[t]), hs.push_back(r.neck_radius_m[t]);
  if (!hs.empty() && hs.back() > hs.front() * 2 / 3)
    throw ProcessingError(fmt::format("the neck does not collapse: {:.3g} mm at its widest, {:.3g} mm at t = {:.5g} s, "
                                      "its last frame of at least {} w before it shuts",
                                      1e3 * hs.front(), 1e3 * hs.back(), ts.back(), opt.min_radius_w));
  if (ts.size() < 5)
    throw ProcessingError(fmt::format("the collapse spans {} frames with a neck of at least {} w (5 needed): dump more often",
                                      ts.size(), opt.min_radius_w));
  const CollapseFit c = fit_collapse(ts, hs);
  r.collapse_time_s = c.tc, r.alpha = c.alpha, r.amplitude = std::exp(c.ln_a);
  std::tie(r.alpha_sigma, r.collapse_time_sigma_s) = jackknife(ts, hs);
  r.fit_start_s = ts.front(), r.fit_end_s = ts.back(), r.fit_points = ts.size();
  double ss = 0;
  for (std::size_t i = 0; i < ts.size(); ++i) ss += std::pow(hs[i] - r.amplitude * std::pow(c.tc - ts[i], c.alpha), 2);
  r.residual_rms_m = std::sqrt(ss / double(ts.size()));
  r.surface_z_m = free_surface_z(f);
  r.collapse_depth_m = r.surface_z_m - r.collapse_z_m;
  return r;
}

void write_cavity_group(const std::string& path, const CavityResult& r, const std::string& options_json, bool overwrite) {
  const hsize_t frames = r.neck_radius_m.size(), nz = frames ? r.profile_m.size() / frames : 0;
  add_fields_group(path, "cavity", overwrite, [&](const h5::Node& g) {
    h5::write_doubles(g, "profile_m", r.profile_m.data(), {frames, nz});
    h5::write_doubles(g, "neck_radius_m", r.neck_radius_m.data(), {frames});
    const std::pair<const char*, double> attrs[] = {
        {"collapse_time_s", r.collapse_time_s}, {"collapse_time_sigma_s", r.collapse_time_sigma_s},
        {"collapse_z_m", r.collapse_z_m},       {"collapse_depth_m", r.collapse_depth_m},
        {"surface_z_m", r.surface_z_m},         {"alpha", r.alpha},
        {"alpha_sigma", r.alpha_sigma},         {"amplitude", r.amplitude},
        {"threshold", r.threshold},             {"fit_start_s", r.fit_start_s},
        {"fit_end_s", r.fit_end_s},             {"residual_rms_m", r.residual_rms_m}};
    for (const auto& [name, v] : attrs) h5::write_double_attr(g, name, v);
    h5::write_int_attr(g, "fit_points", static_cast<long long>(r.fit_points));
    h5::write_int_attr(g, "closing_frame", static_cast<long long>(r.closing_frame));
    h5::write_string_attr(g, "options", options_json);
  });
}

}  // namespace radar
