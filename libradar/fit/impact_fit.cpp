#include "libradar/fit/impact_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "libradar/base/errors.h"
#include "libradar/base/residuals.h"

namespace radar {

const std::vector<Field<ImpactFitOptions>>& ImpactFitOptions::fields() {
  using O = ImpactFitOptions;
  static const std::vector<Field<O>> f = {
      choice("gravity", &O::gravity, "known: the scene's g; free: g fitted with the impact (4x the speed sigma)"),
      number("guard_s", &O::guard_s, 0, 0.1, "s", "left out of the fall's fit after the release and before contact"),
      number("max_window_s", &O::max_window_s, 0, 100, "s", "fit at most this long before contact, 0 = the whole fall"),
      number("min_window_s", &O::min_window_s, 1e-4, 1, "s", "shorter falls take the speed from the trajectory")};
  return f;
}

void ImpactFitOptions::validate() const { validate_fields(*this, fields(), "impact"); }

double declared_fall_m(const Scene& scene) {
  return std::max(scene.initial_position_m.z() - scene.contact_z_m(), 0.0);
}

// Half the width of the speed's interval over h -+ sigma_h (h >= 0: the sphere cannot start
// below contact, where it rests on the bed): g sigma_h / v where sigma_h << h, and
// sqrt(2 g sigma_h) for a release at the surface, where the first-order g sigma_h / v diverges.
double declared_speed_sigma(const Scene& scene) {
  const double h = declared_fall_m(scene), s = scene.initial_position_sigma_m, g = scene.gravity_mps2;
  const auto v = [g](double x) { return std::sqrt(2 * g * std::max(x, 0.0)); };
  return std::max(v(h + s) - v(h), v(h) - v(h - s));
}

std::string declared_speed_warning(const ImpactResult& r, const Scene& scene) {
  if (!r.found || r.speed_source != "declared_height") return "";
  return fmt::format(
      "impact: speed not measured, derived from the declared release height: sqrt(2 g h) with h = {:.4g} m +- "
      "{:.2g} m (scene.initial_position_sigma_m) gives {:.4g} +- {:.2g} m/s; {}",
      declared_fall_m(scene), scene.initial_position_sigma_m, r.speed_mps, r.speed_sigma_mps, r.method);
}

namespace {

std::size_t index_at(const std::vector<double>& t, double time) {
  return std::size_t(std::lower_bound(t.begin(), t.end(), time) - t.begin());
}

Vec3 interpolate(const Trajectory& tr, double time) {
  const std::size_t i = std::min(std::max<std::size_t>(index_at(tr.time_s, time), 1), tr.size() - 1);
  const double f = (time - tr.time_s[i - 1]) / (tr.time_s[i] - tr.time_s[i - 1]);
  return (1 - f) * tr.position_m[i - 1] + f * tr.position_m[i];
}

constexpr int kMaxPasses = 5;  // of the free-fall fit (see fit_impact)

// Falls too short to fit: the sphere was at rest at the release height and falls with g
// known, so it meets the bed at sqrt(2 g h) (0 for a release at the surface). Nothing of it
// is measured: its sigma is the declared height's. `why` says why no fit.
void from_release_height(const Trajectory& tr, std::size_t ic, double motion_start_s, const Scene& scene,
                         const std::string& why, ImpactResult& r) {
  const double h = declared_fall_m(scene);
  r.speed_mps = std::sqrt(2 * scene.gravity_mps2 * h);
  r.speed_sigma_mps = r.speed_sigma_from_height_mps = declared_speed_sigma(scene);
  r.speed_source = "declared_height";
  // Released at the surface, the centre sits at contact height from the start and noise takes
  // it below at once: the contact is the release, when the motion starts.
  r.time_s = h > 0 ? tr.time_s[ic] : motion_start_s;
  r.method = "from rest at the release height (fall too short to fit: " + why + ")";
}

// Variance of the smoothed height over the rest just before `until` (as long as the fit's
// window, and at least kSpan_s: some 25 smoothing windows): what each fit point's noise is at
// least (the same smoothing, the sphere still). Only the rest's end: a long rest also holds
// the slow drifts of the DC offsets, which are no noise of the fall. 0 when it holds fewer
// than kMinRest samples: no floor.
double rest_variance(const Trajectory& tr, double until, double span_s) {
  constexpr std::size_t kMinRest = 10;
  constexpr double kSpan_s = 0.05;
  const std::size_t b = std::min(index_at(tr.time_s, until), tr.size());
  const std::size_t a = index_at(tr.time_s, until - std::max(span_s, kSpan_s));
  if (b < a + kMinRest) return 0.0;
  const double n = double(b - a);
  double m = 0, s2 = 0;
  for (std::size_t i = a; i < b; ++i) m += tr.position_m[i].z() / n;
  for (std::size_t i = a; i < b; ++i) s2 += std::pow(tr.position_m[i].z() - m, 2) / (n - 1);
  return s2;
}

}  // namespace

namespace {

// The first output sample at or below the contact height; tr.size() if none.
std::size_t first_contact(const Trajectory& tr, double zc) {
  for (std::size_t i = 0; i < tr.size(); ++i)
    if (tr.position_m[i].z() <= zc) return i;
  return tr.size();
}

}  // namespace

ImpactResult fit_impact(const Trajectory& tr, double motion_start_s, const Scene& scene, std::size_t independent,
                        const ImpactFitOptions& opt) {
  opt.validate();
  ImpactResult r;
  if (tr.size() < 3) return r;
  const double zc = scene.contact_z_m();
  const bool free_g = opt.gravity == ImpactFitOptions::Gravity::Free;
  const Eigen::Index np = free_g ? 3 : 2;  // parameters (z0, v0[, g])
  const std::size_t ic = first_contact(tr, zc);
  if (ic == tr.size()) return r;  // never reached the bed
  r.found = true;
  r.position_m = tr.position_m[ic];
  r.position_m.z() = zc;
  double t_end = tr.time_s[ic] - opt.guard_s;
  double t_start = std::max(motion_start_s + opt.guard_s, opt.max_window_s > 0 ? t_end - opt.max_window_s : -1e300);
  if (t_end - t_start < opt.min_window_s) {
    const std::string why = fmt::format("{:.3g} ms between the guards after the motion start and before contact, "
                                        "under impact.min_window_s = {:.3g} ms",
                                        1e3 * std::max(t_end - t_start, 0.0), 1e3 * opt.min_window_s);
    from_release_height(tr, ic, motion_start_s, scene, why, r);
    return r;
  }
  const std::size_t step = std::max<std::size_t>(independent, 1);
  // Twice: the window's end follows the contact time the first fit finds; more while its start
  // moves after the release the fit finds.
  int passes = 2;
  for (int pass = 0; pass < passes; ++pass) {
    const std::size_t i0 = index_at(tr.time_s, t_start), i1 = index_at(tr.time_s, t_end);
    const Eigen::Index m = Eigen::Index((i1 - i0) / step);
    if (m < np + 1) {
      const std::string why = fmt::format("{} independent points in the window, {} parameters", m, np);
      from_release_height(tr, ic, motion_start_s, scene, why, r);
      return r;
    }
    const double g_known = scene.gravity_mps2;
    Eigen::MatrixXd A(m, np);
    Eigen::VectorXd y(m);
    for (Eigen::Index j = 0; j < m; ++j) {
      const std::size_t i = i0 + std::size_t(j) * step;
      const double tau = tr.time_s[i] - t_end;  // centred at the window's end: well conditioned
      A(j, 0) = 1.0;
      A(j, 1) = tau;
      if (free_g) A(j, 2) = -0.5 * tau * tau;
      y[j] = tr.position_m[i].z() + (free_g ? 0.0 : 0.5 * g_known * tau * tau);
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
    const Eigen::VectorXd x = qr.solve(y);
    const Eigen::VectorXd e = y - A * x;
    const double z0 = x[0], v0 = x[1], g = free_g ? x[2] : g_known;
    if (!(g > 0)) {  // a fitted g <= 0: the window holds no free fall (noise, or at rest)
      from_release_height(tr, ic, motion_start_s, scene, fmt::format("the g-free fit gave g = {:.3g} m/s^2", g), r);
      return r;
    }
    // The residuals' variance, but never below the rest's: with a few points (a short fall)
    // their few degrees of freedom can make it arbitrarily small. The rest ends a guard
    // before the release, the fitted parabola's vertex (from rest).
    const double s2_fit = e.squaredNorm() / double(std::max<Eigen::Index>(m - np, 1)) * correlation_inflation(e);
    const double s2 = std::max(s2_fit, rest_variance(tr, t_end + v0 / g - opt.guard_s, t_end - t_start));
    const Eigen::MatrixXd Rm = qr.matrixQR().topRows(np).triangularView<Eigen::Upper>();
    const Eigen::MatrixXd Rinv = Rm.inverse();
    const Eigen::MatrixXd cov = s2 * Rinv * Rinv.transpose();
    const double disc = v0 * v0 + 2 * g * (z0 - zc);
    const double speed = std::sqrt(std::max(disc, 0.0));
    const double tau_c = (v0 + speed) / g;
    // d speed / d (z0, v0, g) of speed = sqrt(v0^2 + 2 g (z0 - zc)).
    Eigen::RowVectorXd J = Eigen::RowVectorXd::Zero(np);
    if (speed > 0) {
      J[0] = g / speed;
      J[1] = v0 / speed;
      if (free_g) J[2] = (z0 - zc) / speed;
    }
    r.speed_mps = speed;
    r.speed_sigma_mps = std::sqrt(std::max(0.0, double(J * cov * J.transpose())));
    r.time_s = t_end + tau_c;
    r.fit_start_s = t_start;
    r.fit_end_s = t_end;
    r.fit_samples = std::size_t(m);
    r.fit_residual_rms_m = std::sqrt(s2_fit);  // the residuals' own, the floor aside
    r.fit_end_velocity_mps = v0;
    r.fit_end_velocity_sigma_mps = std::sqrt(std::max(0.0, cov(1, 1)));
    r.fitted_gravity_mps2 = free_g ? g : 0.0;
    r.fitted_gravity_sigma_mps2 = free_g ? std::sqrt(std::max(0.0, cov(2, 2))) : 0.0;
    r.method = free_g ? "free-fall fit (g free)" : "free-fall fit (g known)";
    r.speed_source = "fit";
    r.speed_sigma_from_height_mps = declared_speed_sigma(scene);
    // A motion detected before the release (a drifting DC moves the rest point) puts rest into
    // the window: the fall's vertex, where the fitted velocity is zero, is the release.
    const double after_release = t_end + v0 / g + opt.guard_s;
    t_end = std::max(t_start + opt.min_window_s, r.time_s - opt.guard_s);
    if (after_release > t_start + 1e-9 && after_release < t_end - opt.min_window_s && passes < kMaxPasses) {
      t_start = after_release;
      passes = std::max(passes, pass + 2);
    }
  }
  const Vec3 p = interpolate(tr, r.time_s);
  r.position_m = Vec3(p.x(), p.y(), zc);
  return r;
}

std::pair<std::size_t, std::size_t> fit_window(const Trajectory& tr, const ImpactResult& r) {
  return {index_at(tr.time_s, r.fit_start_s), index_at(tr.time_s, r.fit_end_s)};
}

double impact_speed_response(const Trajectory& tr, const ImpactResult& r, const Scene& scene, std::size_t independent,
                             const ImpactFitOptions& opt, const std::vector<double>& dz, std::size_t first) {
  if (!r.found || r.speed_source != "fit" || !(r.speed_mps > 0)) return 0.0;
  const bool free_g = opt.gravity == ImpactFitOptions::Gravity::Free;
  const Eigen::Index np = free_g ? 3 : 2;
  const std::size_t step = std::max<std::size_t>(independent, 1);
  const auto [i0, i1] = fit_window(tr, r);
  const Eigen::Index m = Eigen::Index((i1 - i0) / step);
  if (m < np + 1 || i0 < first || i1 > first + dz.size()) return 0.0;
  Eigen::MatrixXd A(m, np);
  Eigen::VectorXd y(m);
  for (Eigen::Index j = 0; j < m; ++j) {  // the fit's design (fit_impact), the heights' change as data
    const std::size_t i = i0 + std::size_t(j) * step;
    const double tau = tr.time_s[i] - r.fit_end_s;
    A(j, 0) = 1.0, A(j, 1) = tau;
    if (free_g) A(j, 2) = -0.5 * tau * tau;
    y[j] = dz[i - first];
  }
  const Eigen::VectorXd dx = A.householderQr().solve(y);
  const double g = free_g ? r.fitted_gravity_mps2 : scene.gravity_mps2, v = r.speed_mps, v0 = r.fit_end_velocity_mps;
  double dv = (g * dx[0] + v0 * dx[1]) / v;  // speed = sqrt(v0^2 + 2 g (z0 - zc))
  if (free_g) dv += (v * v - v0 * v0) / (2 * g) / v * dx[2];
  return dv;
}

}  // namespace radar
