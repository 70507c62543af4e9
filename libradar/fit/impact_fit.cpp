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
// known, so it meets the bed at sqrt(2 g h) (0 for a release at the surface). The sigma is
// the scatter of the trajectory's vertical velocity over the rest, which bounds what the
// data could say about any departure from that.
void from_release_height(const Trajectory& tr, std::size_t ic, double motion_start_s, const Scene& scene,
                         ImpactResult& r) {
  const double h = scene.initial_position_m.z() - scene.contact_z_m();
  r.speed_mps = std::sqrt(2 * scene.gravity_mps2 * std::max(h, 0.0));
  const std::size_t n = std::max<std::size_t>(std::min(index_at(tr.time_s, motion_start_s), tr.size()), 2);
  double m = 0, s2 = 0;
  for (std::size_t i = 0; i < n; ++i) m += tr.velocity_mps[i].z() / n;
  for (std::size_t i = 0; i < n; ++i) s2 += std::pow(tr.velocity_mps[i].z() - m, 2) / (n - 1);
  r.speed_sigma_mps = std::sqrt(s2);
  // Released at the surface, the centre sits at contact height from the start and noise takes
  // it below at once: the contact is the release, when the motion starts.
  r.time_s = h > 0 ? tr.time_s[ic] : motion_start_s;
  r.method = "from rest at the release height (fall too short to fit)";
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
  std::size_t ic = tr.size();
  for (std::size_t i = 0; i < tr.size(); ++i)
    if (tr.position_m[i].z() <= zc) {
      ic = i;
      break;
    }
  if (ic == tr.size()) return r;  // never reached the bed
  r.found = true;
  r.position_m = tr.position_m[ic];
  r.position_m.z() = zc;
  double t_end = tr.time_s[ic] - opt.guard_s;
  double t_start = std::max(motion_start_s + opt.guard_s, opt.max_window_s > 0 ? t_end - opt.max_window_s : -1e300);
  if (t_end - t_start < opt.min_window_s) {
    from_release_height(tr, ic, motion_start_s, scene, r);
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
      from_release_height(tr, ic, motion_start_s, scene, r);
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
    const double s2 = e.squaredNorm() / double(std::max<Eigen::Index>(m - np, 1)) * correlation_inflation(e);
    const Eigen::MatrixXd Rm = qr.matrixQR().topRows(np).triangularView<Eigen::Upper>();
    const Eigen::MatrixXd Rinv = Rm.inverse();
    const Eigen::MatrixXd cov = s2 * Rinv * Rinv.transpose();
    const double z0 = x[0], v0 = x[1], g = free_g ? x[2] : g_known;
    if (!(g > 0)) {  // a fitted g <= 0: the window holds no free fall (noise, or at rest)
      from_release_height(tr, ic, motion_start_s, scene, r);
      r.method += fmt::format("; the g-free fit gave g = {:.3g} m/s^2", g);
      return r;
    }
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
    r.fit_residual_rms_m = std::sqrt(s2);
    r.fit_end_velocity_mps = v0;
    r.fit_end_velocity_sigma_mps = std::sqrt(std::max(0.0, cov(1, 1)));
    r.fitted_gravity_mps2 = free_g ? g : 0.0;
    r.fitted_gravity_sigma_mps2 = free_g ? std::sqrt(std::max(0.0, cov(2, 2))) : 0.0;
    r.method = free_g ? "free-fall fit (g free)" : "free-fall fit (g known)";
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

}  // namespace radar
