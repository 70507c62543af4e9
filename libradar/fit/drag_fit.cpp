#include "libradar/fit/drag_fit.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/base/residuals.h"
#include "libradar/fit/impact_fit.h"

namespace radar {
namespace {

// The law along sorted times: depth and speed at each, and when the sphere stopped. p =
// (gamma, kappa, v0, tc). Before contact, free fall from rest at the release; the stop where v crosses zero within a
// step, located linearly in the step (its error is h^2-small at 50 us steps).
struct Law {
  double m, g, lam, h_max;
  template <typename T>
  T accel(const T* p, const T& z, const T& v) const {
    using std::exp;
    return T(g) - p[0] / T(m) * v * v - p[1] / T(m) * T(lam) * (T(1.0) - exp(-z / T(lam)));
  }
  template <typename T>
  void run(const T* p, const std::vector<double>& t, T* z_out, T* v_out, T* t_stop) const {
    T z(0.0), v = p[2], now = p[3];
    bool stopped = false;
    *t_stop = T(-1.0);
    for (std::size_t i = 0; i < t.size(); ++i) {
      T dt_c = T(t[i]) - p[3];
      if (dt_c < T(0.0)) {  // still falling freely, or at rest before the release (v0 / g before contact)
        if (dt_c < -p[2] / T(g)) dt_c = -p[2] / T(g);
        z_out[i] = p[2] * dt_c + T(0.5 * g) * dt_c * dt_c;
        v_out[i] = p[2] + T(g) * dt_c;
        continue;
      }
      if (!stopped) {
        const double span = t[i] - detail::to_double(now);
        const int n = span > 0 ? std::max(1, int(std::ceil(span / h_max))) : 0;
        const T hs = (T(t[i]) - now) / T(double(n));
        for (int s = 0; s < n && !stopped; ++s) {
          const T k1v = accel(p, z, v), k1z = v;
          const T k2v = accel(p, z + T(0.5) * hs * k1z, v + T(0.5) * hs * k1v), k2z = v + T(0.5) * hs * k1v;
          const T k3v = accel(p, z + T(0.5) * hs * k2z, v + T(0.5) * hs * k2v), k3z = v + T(0.5) * hs * k2v;
          const T k4v = accel(p, z + hs * k3z, v + hs * k3v), k4z = v + hs * k3v;
          const T zn = z + hs / T(6.0) * (k1z + T(2.0) * k2z + T(2.0) * k3z + k4z);
          const T vn = v + hs / T(6.0) * (k1v + T(2.0) * k2v + T(2.0) * k3v + k4v);
          if (vn <= T(0.0)) {  // stops within the step (v > 0 before it: v = 0 with a push down moves on)
            const T f = v > T(0.0) ? v / (v - vn) : T(0.0);
            z = z + f * (zn - z);
            *t_stop = now + f * hs;
            v = T(0.0);
            stopped = true;
          } else {
            z = zn, v = vn, now = now + hs;
          }
        }
        if (!stopped && n > 0) now = T(t[i]);  // n = 0: at the contact itself, whose time stays a parameter
      }
      z_out[i] = z;
      v_out[i] = v;
    }
  }
};

struct DragCost {
  const Law* law;
  const std::vector<double>* t;
  const std::vector<double>* depth;
  template <typename T>
  bool operator()(T const* const* params, T* r) const {
    const T* p = params[0];
    std::vector<T> z(t->size()), v(t->size());
    T stop;
    law->run(p, *t, z.data(), v.data(), &stop);
    for (std::size_t i = 0; i < t->size(); ++i) r[i] = z[i] - T((*depth)[i]);
    return true;
  }
};

double cost_at(const Law& law, const double* p, const std::vector<double>& t, const std::vector<double>& d) {
  std::vector<double> z(t.size()), v(t.size());
  double stop;
  law.run(p, t, z.data(), v.data(), &stop);
  double s = 0;
  for (std::size_t i = 0; i < t.size(); ++i) s += (z[i] - d[i]) * (z[i] - d[i]);
  return s;
}

// The run's checks, and its deepest point (ProcessingError or ConfigError naming the source).
std::size_t deepest_point(const PenetrationData& d, const DragFitOptions& opt) {
  if (d.time_s.size() != d.depth_m.size() || d.time_s.empty())
    throw ProcessingError(d.source + ": no trajectory to fit the drag law to");
  if (!(d.mass_kg > 0) || !(d.drag_length_m > 0) || !(d.gravity_mps2 > 0))
    throw ConfigError(fmt::format("{}: mass {} kg, drag length {} m, g {} m/s^2: must be > 0", d.source, d.mass_kg,
                                  d.drag_length_m, d.gravity_mps2));
  const auto deepest = std::max_element(d.depth_m.begin(), d.depth_m.end()) - d.depth_m.begin();
  if (d.depth_m[std::size_t(deepest)] < opt.min_depth_m)
    throw ProcessingError(fmt::format("{}: no penetration: the deepest point is {:.2f} mm below first contact", d.source,
                                      1e3 * d.depth_m[std::size_t(deepest)]));
  return std::size_t(deepest);
}

// The window into res.time_s and res.depth_m: some free fall before contact, the
// penetration, a little of the rest after; its first index into d.time_s. ProcessingError
// when the penetration is too short.
std::size_t take_window(const PenetrationData& d, const DragFitOptions& opt, std::size_t deepest, DragFitResult& res) {
  const double t_from = d.impact_time_s - opt.pre_contact_s, t_to = d.time_s[deepest] + opt.post_stop_s;
  std::size_t in_bed = 0, first = d.time_s.size();
  for (std::size_t i = 0; i < d.time_s.size(); ++i)
    if (d.time_s[i] >= t_from && d.time_s[i] <= t_to) {
      first = std::min(first, i);
      res.time_s.push_back(d.time_s[i]);
      res.depth_m.push_back(d.depth_m[i]);
      in_bed += d.time_s[i] >= d.impact_time_s;
    }
  if (in_bed < opt.min_points)
    throw ProcessingError(fmt::format("{}: too short: {} trajectory points in the penetration, at least {} needed",
                                      d.source, in_bed, opt.min_points));
  return first;
}

// The depths' noise: their variance at rest, from `rest_settle_s` after the deepest point to
// the end; -1 with fewer than `min_rest_points` there.
double rest_noise2(const PenetrationData& d, const DragFitOptions& opt, std::size_t deepest) {
  std::size_t from = deepest;
  while (from < d.time_s.size() && d.time_s[from] < d.time_s[deepest] + opt.rest_settle_s) ++from;
  const std::size_t n = d.time_s.size() - from;
  if (n < opt.min_rest_points) return -1;
  double mean = 0, noise2 = 0;
  for (std::size_t i = from; i < d.time_s.size(); ++i) mean += d.depth_m[i] / double(n);
  for (std::size_t i = from; i < d.time_s.size(); ++i) noise2 += std::pow(d.depth_m[i] - mean, 2) / double(n - 1);
  return noise2;
}

// The errors common to the run over the window's n depths from d's index `first`, each a
// pattern at 1 sigma that shifts the parameters by the fit's response to it: the known
// sources' (d.depth_error_modes_m), and what the depths' sigmas hold beyond them and the
// noise (which the residuals already carry: counted as common it made z_max's sigma twice
// its error in dropped runs), taken as one error of each point's size and one sign.
std::vector<Eigen::VectorXd> common_errors(const PenetrationData& d, const DragFitOptions& opt, std::size_t deepest,
                                           std::size_t first, std::size_t n) {
  std::vector<Eigen::VectorXd> out;
  Eigen::VectorXd modes2 = Eigen::VectorXd::Zero(Eigen::Index(n));
  for (const auto& mode : d.depth_error_modes_m) {
    Eigen::VectorXd m = Eigen::VectorXd::Zero(Eigen::Index(n));
    for (std::size_t j = 0; j < n; ++j)
      if (first + j >= d.depth_error_first && first + j - d.depth_error_first < mode.size())
        m[Eigen::Index(j)] = mode[first + j - d.depth_error_first];
    modes2 += m.cwiseAbs2();
    out.push_back(std::move(m));
  }
  if (d.depth_sigma_m.size() != d.time_s.size()) return out;
  const double noise2 = std::max(rest_noise2(d, opt, deepest), 0.0);  // no rest to tell it: the noise kept in
  Eigen::VectorXd rest = Eigen::VectorXd::Zero(Eigen::Index(n));
  for (std::size_t j = 0; j < n; ++j)
    rest[Eigen::Index(j)] = std::sqrt(std::max(0.0, std::pow(d.depth_sigma_m[first + j], 2) - noise2 - modes2[Eigen::Index(j)]));
  if (rest.any()) out.push_back(std::move(rest));
  return out;
}

// Start: the best of a coarse grid in (log gamma, log kappa), the impact as given. A release
// at the surface has no free fall to time its contact: the motion's detection is a few
// milliseconds late, so the contact time is searched too.
void grid_start(const Law& law, const PenetrationData& d, const DragFitResult& res, bool at_surface, double* p) {
  p[0] = 0.0, p[1] = 0.0, p[2] = at_surface ? 0.0 : d.impact_speed_mps, p[3] = d.impact_time_s;
  double best = std::numeric_limits<double>::infinity();
  for (double dt = at_surface ? -0.01 : 0.0; dt <= (at_surface ? 0.002 : 0.0) + 1e-9; dt += 0.001)
    for (double lg = -4; lg <= 0.01; lg += 0.5)
      for (double lk = -2; lk <= 2.01; lk += 0.5) {
        double q[4] = {std::pow(10.0, lg), std::pow(10.0, lk), p[2], d.impact_time_s + dt};
        const double c = cost_at(law, q, res.time_s, res.depth_m);
        if (c < best) best = c, p[0] = q[0], p[1] = q[1], p[3] = q[3];
      }
}

// Held: the impact when not refined; the speed of a release at the surface (0: its sign
// and the contact time would trade places).
struct Held {
  std::vector<int> held;    // the parameters held
  std::vector<int> column;  // each parameter's column in the Jacobian, -1 held
  int np;                   // parameters fitted
};

Held held_parameters(const DragFitOptions& opt, bool at_surface) {
  Held h;
  if (!opt.refine_impact || at_surface) h.held.push_back(2);
  if (!opt.refine_impact) h.held.push_back(3);
  h.column.assign(4, -1);
  for (int k = 0, c = 0; k < 4; ++k)
    if (std::find(h.held.begin(), h.held.end(), k) == h.held.end()) h.column[std::size_t(k)] = c++;
  h.np = 4 - int(h.held.size());
  return h;
}

// The window's depths, the law integrated inside the cost, in `problem` on p.
ceres::ResidualBlockId add_law(ceres::Problem& problem, const Law& law, const DragFitResult& res, const Held& h,
                               double* p) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<DragCost, 4>(
      new DragCost{&law, &res.time_s, &res.depth_m});
  cost->AddParameterBlock(4);
  cost->SetNumResiduals(int(res.time_s.size()));
  const ceres::ResidualBlockId id = problem.AddResidualBlock(cost, nullptr, p);
  if (!h.held.empty()) problem.SetManifold(p, new ceres::SubsetManifold(4, h.held));
  problem.SetParameterLowerBound(p, 0, 0.0);
  problem.SetParameterLowerBound(p, 1, 0.0);
  return id;
}

// LM from the parameters' start to the fit.
void solve_law(ceres::Problem& problem, const DragFitOptions& opt, const std::string& source) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = opt.max_iterations;
  so.function_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) throw ProcessingError(source + ": the drag fit failed: " + summary.message);
}

// The free-fall fit's impact speed as a prior on the refined one: the whole fall knows it ten
// times better than the 10 ms before contact (measured: 5e-6 against 5e-5 to 1e-4 m/s at
// 38 dB), and a speed refined on those alone moved gamma and kappa by up to 4 of their
// sigmas. The residual (v0 - v) sqrt(s2) / sigma is in the depths' units: s2 the depths'
// variance (correlation-inflated), so the cost is chi-square in both.
struct SpeedPrior {
  double v, weight;
  template <typename T>
  bool operator()(const T* p, T* r) const {
    r[0] = (p[2] - T(v)) * T(weight);
    return true;
  }
};

struct LawCovariance {
  Eigen::MatrixXd cov;  // of the fitted parameters, in their Jacobian columns
  double rms;           // of the residuals [m]
  Eigen::Index n;       // residuals
};

// The depths' Jacobian (np fitted columns) and residuals at p.
void law_jacobian(ceres::Problem& problem, ceres::ResidualBlockId data, int np, Eigen::MatrixXd& J,
                  Eigen::VectorXd& e) {
  std::vector<double> r;
  ceres::CRSMatrix crs;
  ceres::Problem::EvaluateOptions eo;
  eo.residual_blocks = {data};
  problem.Evaluate(eo, nullptr, &r, nullptr, &crs);
  const Eigen::Index n = Eigen::Index(r.size());
  J = Eigen::MatrixXd::Zero(n, np);
  for (int i = 0; i < crs.num_rows; ++i)
    for (int k = crs.rows[std::size_t(i)]; k < crs.rows[std::size_t(i) + 1]; ++k)
      J(i, crs.cols[std::size_t(k)]) = crs.values[std::size_t(k)];
  e = Eigen::Map<const Eigen::VectorXd>(r.data(), n);
}

double residual_variance(const Eigen::VectorXd& e, int np) {
  return e.squaredNorm() / double(std::max<Eigen::Index>(e.size() - np, 1)) * correlation_inflation(e);
}

// Covariance by QR of the depths' Jacobian over their sigma (the residual scatter inflated for
// its correlation: the trajectory is smoothed, so neighbouring residuals are not independent),
// with the speed prior's row when there is one (speed_column >= 0).
LawCovariance law_covariance(ceres::Problem& problem, ceres::ResidualBlockId data, const Held& h,
                             const PenetrationData& d, const DragFitResult& res, const std::vector<Eigen::VectorXd>& common,
                             int speed_column, const double* p) {
  const int np = h.np;
  Eigen::MatrixXd J;
  Eigen::VectorXd e;
  law_jacobian(problem, data, np, J, e);
  const Eigen::Index n = e.size();
  const double s2 = residual_variance(e, np), sd = std::sqrt(s2);
  const Eigen::Index rows = n + (speed_column >= 0 ? 1 : 0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, np);
  A.topRows(n) = J / sd;
  if (speed_column >= 0) A(n, speed_column) = 1 / d.impact_speed_sigma_mps;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::MatrixXd Rt = qr.matrixQR().topRows(np).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd Rinv = Rt.inverse();
  Eigen::MatrixXd cov = Rinv * Rinv.transpose();
  // An error common to all heights shifts the parameters by A^+ (its pattern): a systematic
  // part the residuals cannot show (they are as small with it).
  const auto add_shift = [&](const Eigen::VectorXd& dz) {
    Eigen::VectorXd b = Eigen::VectorXd::Zero(rows);
    b.head(n) = dz / sd;
    const Eigen::VectorXd shift = qr.solve(b);
    cov += shift * shift.transpose();
  };
  // The trajectory's own systematic errors (docs/reliability.md, "Honest numbers").
  for (const Eigen::VectorXd& dz : common) add_shift(dz);
  // A scale error (the joint fit's depth scale) likewise, unless the modes hold the IQ
  // constants' errors: heights are scaled about the release point, h = v0^2 / 2g above the contact.
  if (d.depth_scale_sigma > 0 && d.depth_error_modes_m.empty()) {
    const double h0 = p[2] * p[2] / (2 * d.gravity_mps2);
    add_shift((Eigen::Map<const Eigen::VectorXd>(res.depth_m.data(), n).array() + h0).matrix() * d.depth_scale_sigma);
  }
  return {cov, std::sqrt(e.squaredNorm() / double(n)), n};
}

// z_max and the stop time, and their sigmas by the delta method through the integration.
void depth_and_stop(const Law& law, const double* p, const Eigen::MatrixXd& cov, const Held& h, DragFitResult& res) {
  using Jet = ceres::Jet<double, 4>;
  Jet pj[4];
  for (int k = 0; k < 4; ++k) pj[k] = Jet(p[k], k);
  std::vector<Jet> zj(res.time_s.size() + 1), vj(res.time_s.size() + 1);
  std::vector<double> t_ext = res.time_s;
  t_ext.push_back(res.time_s.back() + 10.0);  // far beyond: the model's own end (stopped, or not)
  Jet stop;
  law.run(pj, t_ext, zj.data(), vj.data(), &stop);
  const Jet zmax = zj.back();
  auto sigma_of = [&](const Jet& x) {
    Eigen::VectorXd g(h.np);
    for (int k = 0; k < 4; ++k)
      if (h.column[std::size_t(k)] >= 0) g(h.column[std::size_t(k)]) = x.v(k);
    return std::sqrt(std::max(0.0, g.dot(cov * g)));
  };
  res.z_max_m = zmax.a, res.z_max_sigma_m = sigma_of(zmax);
  res.stop_time_s = stop.a;
  if (stop.a >= 0) res.stop_time_sigma_s = sigma_of(stop);
}

// The parameters and their sigmas, and the fitted model at the window's times.
void law_result(const Law& law, const PenetrationData& d, const double* p, const LawCovariance& fit, const Held& h,
                DragFitResult& res) {
  const Eigen::MatrixXd& cov = fit.cov;
  res.gamma_kg_per_m = p[0], res.gamma_sigma = std::sqrt(cov(0, 0));
  res.kappa_n_per_m = p[1], res.kappa_sigma = std::sqrt(cov(1, 1));
  res.impact_speed_mps = p[2], res.impact_time_s = p[3];
  if (h.column[2] >= 0) res.impact_speed_sigma_mps = std::sqrt(cov(h.column[2], h.column[2]));
  if (h.column[3] >= 0) res.impact_time_sigma_s = std::sqrt(cov(h.column[3], h.column[3]));
  depth_and_stop(law, p, cov, h, res);
  res.residual_rms_m = fit.rms;
  res.accelerating_phase = d.mass_kg * d.gravity_mps2 > p[0] * p[2] * p[2];
  res.points = std::size_t(fit.n);
  res.model_depth_m.assign(res.time_s.size(), 0.0);
  res.model_speed_mps.assign(res.time_s.size(), 0.0);
  double st;
  law.run(p, res.time_s, res.model_depth_m.data(), res.model_speed_mps.data(), &st);
}

// The message, with what to distrust: an extrapolated z_max, a poorly determined gamma.
void describe(const PenetrationData& d, bool moving, DragFitResult& res) {
  res.message = fmt::format("drag law: gamma {:.4g} +- {:.2g} kg/m, kappa {:.4g} +- {:.2g} N/m, z_max {:.2f} +- {:.2g} mm, "
                            "residual RMS {:.3g} um",
                            res.gamma_kg_per_m, res.gamma_sigma, res.kappa_n_per_m, res.kappa_sigma, 1e3 * res.z_max_m,
                            1e3 * res.z_max_sigma_m, 1e6 * res.residual_rms_m);
  if (moving) res.message += "; still moving at the end of the data: z_max is the law's extrapolation";
  if (res.gamma_sigma > 0.3 * res.gamma_kg_per_m)
    res.message += d.depth_scale_sigma > 0 ? "; gamma is poorly determined: the depth scale is uncertain (short I/Q arcs; "
                                             "calibrated receiver constants would fix it)"
                                           : "; gamma is poorly determined by this penetration (too slow for v^2 to tell)";
}

}  // namespace

void DragFitOptions::validate() const {
  require(max_step_s >= 1e-6 && max_step_s <= 1e-3, "drag.max_step_s", max_step_s, "in [1e-6, 1e-3] s");
  require(pre_contact_s >= 0 && pre_contact_s <= 0.1, "drag.pre_contact_s", pre_contact_s, "in [0, 0.1] s");
  require(post_stop_s >= 0 && post_stop_s <= 1, "drag.post_stop_s", post_stop_s, "in [0, 1] s");
  require(min_depth_m > 0 && min_depth_m <= 1, "drag.min_depth_m", min_depth_m, "in (0, 1] m");
  require(min_points >= 5 && min_points <= 1000000, "drag.min_points", double(min_points), "in [5, 1e6]");
  require(rest_settle_s >= 0 && rest_settle_s <= 1, "drag.rest_settle_s", rest_settle_s, "in [0, 1] s");
  require(min_rest_points >= 2 && min_rest_points <= 1000000, "drag.min_rest_points", double(min_rest_points),
          "in [2, 1e6]");
  require(max_iterations >= 1 && max_iterations <= 1000, "drag.max_iterations", max_iterations, "in [1, 1000]");
  require(max_residual_rms_m > 0 && max_residual_rms_m <= 0.1, "drag.max_residual_rms_m", max_residual_rms_m,
          "in (0, 0.1] m");
}

DragFitResult fit_drag(const PenetrationData& d, const DragFitOptions& opt) {
  opt.validate();
  const std::size_t deepest = deepest_point(d, opt);
  DragFitResult res;
  const std::size_t first = take_window(d, opt, deepest, res);
  const std::vector<Eigen::VectorXd> common = common_errors(d, opt, deepest, first, res.time_s.size());
  const Law law{d.mass_kg, d.gravity_mps2, d.drag_length_m, opt.max_step_s};
  const bool at_surface = d.impact_speed_mps < 0.01;
  double p[4];
  grid_start(law, d, res, at_surface, p);
  const Held h = held_parameters(opt, at_surface);
  ceres::Problem problem;
  const ceres::ResidualBlockId data = add_law(problem, law, res, h, p);
  solve_law(problem, opt, d.source);
  // With the free-fall fit's speed known (and refined), its prior and the fit once more.
  const int speed_column = d.impact_speed_sigma_mps > 0 ? h.column[2] : -1;
  if (speed_column >= 0) {
    Eigen::MatrixXd J;
    Eigen::VectorXd e;
    law_jacobian(problem, data, h.np, J, e);
    const double weight = std::sqrt(residual_variance(e, h.np)) / d.impact_speed_sigma_mps;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SpeedPrior, 1, 4>(new SpeedPrior{d.impact_speed_mps, weight}),
                             nullptr, p);
    solve_law(problem, opt, d.source);
  }
  const LawCovariance fit = law_covariance(problem, data, h, d, res, common, speed_column, p);
  if (!(fit.rms <= opt.max_residual_rms_m))
    throw ProcessingError(fmt::format("{}: the drag law does not fit this run: {:.3g} mm RMS left (at most {:.3g} mm "
                                      "expected); is the impact time right?",
                                      d.source, 1e3 * fit.rms, 1e3 * opt.max_residual_rms_m));
  if (!fit.cov.allFinite())
    throw ProcessingError(d.source + ": the penetration does not determine gamma and kappa (a rank-deficient fit)");
  law_result(law, d, p, fit, h, res);
  const bool moving = res.stop_time_s < 0 || res.stop_time_s > res.time_s.back();
  if (moving) res.stop_time_s = -1, res.stop_time_sigma_s = 0;
  res.ok = true;
  describe(d, moving, res);
  return res;
}

}  // namespace radar
