#include "libradar/iq/vertical_fit.h"

#include "libradar/iq/fit_common.h"
#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <tuple>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/base/unwrap.h"
#include "libradar/iq/ellipse_fit.h"

namespace radar {
namespace {

constexpr int kMaxCoeffs = fit::kMaxAmplitudeCoeffs;
using fit::chebyshev;

struct Receiver {
  const Vec3* tx;
  const Vec3* rx;
  BedModel bed;
  double x0, y0, z0, d0, spread0, k;  // k = 2 pi / lambda; spread0 = |p0 - tx| |p0 - rx|
};

template <typename T>
T path_at(const Receiver& r, const T& z, T& spread) {
  using std::sqrt;
  const T p[3] = {T(r.x0), T(r.y0), z};
  const T lt = sqrt(T(r.x0 - (*r.tx)[0]) * T(r.x0 - (*r.tx)[0]) + T(r.y0 - (*r.tx)[1]) * T(r.y0 - (*r.tx)[1]) +
                    (z - T((*r.tx)[2])) * (z - T((*r.tx)[2])));
  const T lr = sqrt(T(r.x0 - (*r.rx)[0]) * T(r.x0 - (*r.rx)[0]) + T(r.y0 - (*r.rx)[1]) * T(r.y0 - (*r.rx)[1]) +
                    (z - T((*r.rx)[2])) * (z - T((*r.rx)[2])));
  spread = T(r.spread0) / (lt * lr);
  return bistatic_path(p, *r.tx, *r.rx, r.bed);
}

double path_slope(const Receiver& r, double z) {  // d path / dz, central difference
  double sp;
  const double h = 1e-6;
  return (path_at(r, z + h, sp) - path_at(r, z - h, sp)) / (2 * h);
}

// One start of the joint fit: its parameters and the problem that refers to them (so it is
// created once and never moved).
struct Joint {
  Joint(std::size_t R, std::size_t n, double z0) : z(n), c(R), amp(R), z_rest(z0) {
    for (auto& a : amp) a.fill(0.0);
  }
  std::vector<double> z;                     // heights of the fitted blocks
  std::vector<std::array<double, 5>> c;      // per receiver: I0, Q0, g, psi, phi0
  std::vector<std::array<double, fit::kMaxAmplitudeCoeffs>> amp;  // per receiver: amplitude coefficients
  double z_rest;                             // the release height, held constant
  ceres::Problem problem;
  struct Term {
    const ceres::CostFunction* cost;  // owned by the problem
    double* z;                        // &z_rest (held constant) or an element of z
  };
  std::vector<Term> terms;            // in the order added: instant by instant, receivers 0 to R - 1
  std::size_t nres = 0;
  bool usable = false;
  bool converged = false;
  double cost = 0;
  double last_cost_change = 0;  // of the last iteration: still falling when not converged
  std::string why;
};

// Raw I and Q of one receiver at one instant, from the common height z.
struct JointResidual {
  const Receiver* rcv;
  double i, q;
  std::array<double, kMaxCoeffs> basis;
  template <typename T>
  bool operator()(const T* z, const T* c, const T* amp, T* r) const {
    using std::cos;
    using std::sin;
    T spread;
    const T phi = T(rcv->k) * (path_at(*rcv, z[0], spread) - T(rcv->d0)) + c[4];
    T a = amp[0];
    for (int j = 1; j < kMaxCoeffs; ++j) a += amp[j] * basis[j];
    a *= spread;
    r[0] = T(i) - (a * cos(phi) + c[0]);
    r[1] = T(q) - (c[2] * a * sin(phi + c[3]) + c[1]);
    return true;
  }
};

// With the heights given, each receiver's I and Q are linear in its constants:
//   I = s (a cos u + b sin u) + I0,  Q = s (c cos u + d sin u) + Q0,  u = k (d(z) - d0), s = spread
// with A = |(a, b)|, phi0 = atan2(-b, a), g A = |(c, d)|, phi0 + psi = atan2(c, d). One QR
// solve gives a start in the right basin even where the receiver's own ellipse fit failed.
std::pair<std::array<double, 5>, double> linear_start(const std::vector<double>& blocks, std::size_t R, std::size_t k, std::size_t nref,
                                   const std::vector<std::size_t>& used, const std::vector<double>& z,
                                   const Receiver& rcv, const ReceiverCorrection& fallback) {
  const std::size_t rstep = std::max<std::size_t>(1, nref / 200);
  const std::size_t n = used.size() + (nref + rstep - 1) / rstep;
  Eigen::MatrixXd A(n, 3);
  Eigen::MatrixXd y(n, 2);
  std::size_t row = 0;
  auto put = [&](std::size_t b, double zb) {
    double sp;
    const double u = rcv.k * (path_at(rcv, zb, sp) - rcv.d0);
    A.row(row) << sp * std::cos(u), sp * std::sin(u), 1.0;
    y.row(row) << blocks[(b * R + k) * 2], blocks[(b * R + k) * 2 + 1];
    ++row;
  };
  for (std::size_t b = 0; b < nref; b += rstep) put(b, rcv.z0);
  for (std::size_t j = 0; j < used.size(); ++j) put(used[j], z[j]);
  const Eigen::MatrixXd x = A.topRows(row).colPivHouseholderQr().solve(y.topRows(row));
  const double amp = std::hypot(x(0, 0), x(1, 0)), gamp = std::hypot(x(0, 1), x(1, 1));
  const double phi0 = std::atan2(-x(1, 0), x(0, 0));
  const double psi = std::remainder(std::atan2(x(0, 1), x(1, 1)) - phi0, 2 * M_PI);
  if (!(amp > 0) || !(gamp > 0) || std::abs(psi) > 1.2)
    return {{fallback.dc_i_v, fallback.dc_q_v, fallback.gain, fallback.skew_rad, 0.0}, fallback.amplitude_v};
  return {{x(2, 0), x(2, 1), gamp / amp, psi, phi0}, amp};
}

// The covariance (J^T J)^-1 of the receivers' constants and the variance of one height, by a
// QR that follows the Jacobian's structure: a height enters only its instant's 2R rows, so one
// Householder reflection per instant eliminates it and leaves 2R - 1 rows in the constants
// alone, whose dense QR (column-pivoted, for the rank) gives their covariance. The height's
// own row after its reflection, beta dz + w dc = noise, then gives var z = (1 + w C w^T) /
// beta^2. Ceres' sparse QR of the whole Jacobian gives the same at several times the cost.
// false when the constants are rank deficient.
struct JointCovariance {
  std::vector<Eigen::Matrix<double, 5, 5>> c;  // per receiver: I0, Q0, g, psi, phi0
  double z_var = 0;                            // of the height asked for
};

bool joint_covariance(const Joint& J, std::size_t R, int nbasis, const double* height, JointCovariance& out) {
  const Eigen::Index per = 5 + nbasis, F = Eigen::Index(R) * per, rows_per = Eigen::Index(2 * R);
  const std::size_t instants = J.terms.size() / R;
  Eigen::MatrixXd reduced(Eigen::Index(instants) * rows_per, F), A(rows_per, 1 + F);
  Eigen::VectorXd essential(rows_per - 1), work(F);
  Eigen::RowVectorXd w;  // the height's row after its reflection, and its beta
  double w_beta = 0;
  Eigen::Index rows = 0;
  for (std::size_t i = 0; i < instants; ++i) {
    A.setZero();
    for (std::size_t k = 0; k < R; ++k) {
      const Joint::Term& t = J.terms[i * R + k];
      double r[2], jz[2], jc[10], ja[2 * kMaxCoeffs];
      const double* params[3] = {t.z, J.c[k].data(), J.amp[k].data()};
      double* jac[3] = {jz, jc, ja};
      if (!t.cost->Evaluate(params, r, jac)) return false;
      for (Eigen::Index row = 0; row < 2; ++row) {
        const Eigen::Index a = Eigen::Index(2 * k) + row, col = 1 + Eigen::Index(k) * per;
        A(a, 0) = jz[row];
        for (Eigen::Index j = 0; j < 5; ++j) A(a, col + j) = jc[row * 5 + j];
        for (Eigen::Index j = 0; j < nbasis; ++j) A(a, col + 5 + j) = ja[row * kMaxCoeffs + j];
      }
    }
    const double* z = J.terms[i * R].z;
    if (z == &J.z_rest) {  // held constant (the gauge): no column to eliminate
      reduced.middleRows(rows, rows_per) = A.rightCols(F);
      rows += rows_per;
      continue;
    }
    double tau, beta;
    A.col(0).makeHouseholder(essential, tau, beta);
    A.rightCols(F).applyHouseholderOnTheLeft(essential, tau, work.data());
    if (z == height) w = A.row(0).tail(F), w_beta = beta;
    reduced.middleRows(rows, rows_per - 1) = A.bottomRightCorner(rows_per - 1, F);
    rows += rows_per - 1;
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(reduced.topRows(rows));
  if (qr.rank() < F) return false;
  const Eigen::MatrixXd Rinv =
      qr.matrixR().topLeftCorner(F, F).triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(F, F));
  const Eigen::MatrixXd cov = qr.colsPermutation() * (Rinv * Rinv.transpose()) * qr.colsPermutation().transpose();
  out.c.resize(R);
  for (std::size_t k = 0; k < R; ++k) out.c[k] = cov.block<5, 5>(Eigen::Index(k) * per, Eigen::Index(k) * per);
  out.z_var = w.size() ? (1 + w * cov * w.transpose()) / (w_beta * w_beta) : 0.0;
  return true;
}


// The receivers' paths as functions of the height alone, x and y held at the release point.
std::vector<Receiver> receivers_at_release(const Geometry& geom, const Scene& scene, double lambda) {
  const Vec3 p0 = scene.initial_position_m;
  const BedModel bed = BedModel::from_scene(scene);
  std::vector<Receiver> rcv(geom.rx.size());
  for (std::size_t k = 0; k < rcv.size(); ++k)
    rcv[k] = {&geom.tx, &geom.rx[k], bed, p0.x(), p0.y(), p0.z(), bistatic_path(p0, geom.tx, geom.rx[k], bed),
              (p0 - geom.tx).norm() * (p0 - geom.rx[k]).norm(), 2 * M_PI / lambda};
  return rcv;
}

// Each receiver's phase at every block through its own correction, unwrapped, and its mean
// over the rest: the phase that belongs to the release point.
struct BlockPhases {
  std::vector<double> unwrapped;  // [nb * R]
  std::vector<double> ref;        // [R]
  // Receiver k's path change at block b as its phase measures it.
  double path_change(const Receiver& r, std::size_t R, std::size_t b, std::size_t k) const {
    return (unwrapped[b * R + k] - ref[k]) / r.k;
  }
};

BlockPhases block_phases(const std::vector<double>& blocks, std::size_t R, std::size_t nref,
                         const std::vector<ReceiverCorrection>& initial) {
  const std::size_t nb = blocks.size() / (2 * R);
  BlockPhases ph{std::vector<double>(nb * R), std::vector<double>(R, 0.0)};
  for (std::size_t k = 0; k < R; ++k) {
    const IqCorrector corr(initial[k]);
    SummedTurns counter;  // the fits' form of the shared count: base/unwrap.h says why
    for (std::size_t b = 0; b < nb; ++b) {
      const double u = counter.next(std::arg(corr(blocks[(b * R + k) * 2], blocks[(b * R + k) * 2 + 1])));
      ph.unwrapped[b * R + k] = u;
      if (b < nref) ph.ref[k] += u / nref;
    }
  }
  return ph;
}

// What every start of the joint fit shares: the data, the receivers and the blocks fitted.
struct JointData {
  const std::vector<double>& blocks;  // block means [nb * R * 2]
  std::size_t R;
  const std::vector<Receiver>& rcv;
  std::size_t nref;                   // blocks at rest
  std::size_t rstep;                  // every rstep-th of them is fitted
  std::vector<std::size_t> used;      // the blocks of the motion fitted
  double block_s;
  double ts, te;                      // the motion's span: the amplitude polynomial's time axis
  int nbasis;                         // amplitude coefficients fitted
  int max_iterations;
};

JointData joint_data(const std::vector<double>& blocks, double block_s, const MotionDetection& det,
                     const std::vector<Receiver>& rcv, std::size_t nref, const VerticalFitOptions& opt) {
  const std::size_t R = rcv.size(), nb = blocks.size() / (2 * R);
  const std::size_t step = std::max<std::size_t>(1, (nb - nref + opt.max_points - 1) / opt.max_points);
  std::vector<std::size_t> used;
  for (std::size_t b = nref; b < nb; b += step) used.push_back(b);
  const double ts = det.start_block * block_s, te = std::max(det.stop_block * block_s, ts + block_s);
  const std::size_t rstep = std::max<std::size_t>(1, nref / std::max<std::size_t>(1, opt.max_points / 10));
  return {blocks, R, rcv, nref, rstep, std::move(used), block_s, ts, te, opt.amplitude_degree + 1, opt.max_iterations};
}

// One instant's terms, receivers 0 to R - 1: block b's raw I and Q at the height *zp.
void add_instant(const JointData& d, Joint& J, std::size_t b, double* zp) {
  const double t = std::clamp((b + 0.5) * d.block_s, d.ts, d.te);
  std::array<double, kMaxCoeffs> basis{};
  chebyshev(2 * (t - d.ts) / (d.te - d.ts) - 1, d.nbasis, basis.data());
  for (std::size_t k = 0; k < d.R; ++k) {
    auto* cost = new ceres::AutoDiffCostFunction<JointResidual, 2, 1, 5, kMaxCoeffs>(
        new JointResidual{&d.rcv[k], d.blocks[(b * d.R + k) * 2], d.blocks[(b * d.R + k) * 2 + 1], basis});
    J.problem.AddResidualBlock(cost, nullptr, zp, J.c[k].data(), J.amp[k].data());
    J.terms.push_back({cost, zp});
  }
}

void order_heights_first(std::size_t R, Joint& J, ceres::Solver::Options& so) {
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (auto& zj : J.z) ordering->AddElementToGroup(&zj, 0);
  // The heights are eliminated (group 0, one array: their order is fixed); the receivers'
  // blocks each in a group of its own, because Ceres orders a group's blocks by address.
  for (std::size_t k = 0; k < R; ++k) {
    ordering->AddElementToGroup(J.c[k].data(), int(1 + 2 * k));
    ordering->AddElementToGroup(J.amp[k].data(), int(2 + 2 * k));
  }
  so.linear_solver_ordering.reset(ordering);
}

// One start's problem, built and solved: the rest's instants at the release height, the
// motion's at heights of their own.
void solve_joint(const JointData& d, Joint& J) {
  for (std::size_t b = 0; b < d.nref; b += d.rstep, ++J.nres) add_instant(d, J, b, &J.z_rest);
  for (std::size_t j = 0; j < d.used.size(); ++j, ++J.nres) add_instant(d, J, d.used[j], &J.z[j]);
  J.problem.SetParameterBlockConstant(&J.z_rest);  // the gauge: at rest the sphere is at the release point
  for (std::size_t k = 0; k < d.R; ++k) {
    fit::bound_gain_skew(J.problem, J.c[k].data(), 2, 3);
    fit::fix_unused_coeffs(J.problem, J.amp[k].data(), d.nbasis);
  }
  ceres::Solver::Options so = fit::solver_options(ceres::DENSE_SCHUR, d.max_iterations);
  order_heights_first(d.R, J, so);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &J.problem, &summary);
  J.usable = summary.IsSolutionUsable();
  J.converged = summary.termination_type == ceres::CONVERGENCE;
  if (!summary.iterations.empty()) J.last_cost_change = summary.iterations.back().cost_change;
  J.cost = J.usable ? summary.final_cost : std::numeric_limits<double>::infinity();
  J.why = summary.message;
}

// The height at block b that all receivers' paths agree on best: Gauss-Newton from z.
double common_height(const JointData& d, const BlockPhases& ph, std::size_t b, double z) {
  for (int it = 0; it < 8; ++it) {
    double num = 0, den = 0;
    for (std::size_t k = 0; k < d.R; ++k) {
      const Receiver& r = d.rcv[k];
      const double meas = ph.path_change(r, d.R, b, k);
      const double slope = path_slope(r, z);
      double sp;
      num += slope * (meas - (path_at(r, z, sp) - r.d0));
      den += slope * slope;
    }
    z += num / den;
  }
  return z;
}

// The height one receiver's path change meas gives alone: Newton from z, 1 cm a step at most.
double receiver_height(const Receiver& r, double meas, double z) {
  for (int it = 0; it < 8; ++it) {
    double sp;
    const double slope = path_slope(r, z);
    if (std::abs(slope) < 1e-3) break;  // this receiver barely sees vertical motion here
    z += std::clamp((meas - (path_at(r, z, sp) - r.d0)) / slope, -0.01, 0.01);
  }
  return z;
}

// The two starts' heights (see best_start), each instant starting from the last one's.
void start_heights(const JointData& d, const BlockPhases& ph, double z0, Joint& a, Joint& b) {
  std::vector<double> zk(d.R), zcur(d.R, z0);
  double zls = z0;
  for (std::size_t j = 0; j < d.used.size(); ++j) {
    zls = common_height(d, ph, d.used[j], zls);
    a.z[j] = zls;
    for (std::size_t k = 0; k < d.R; ++k) {
      zcur[k] = receiver_height(d.rcv[k], ph.path_change(d.rcv[k], d.R, d.used[j], k), zcur[k]);
      zk[k] = zcur[k];
    }
    std::nth_element(zk.begin(), zk.begin() + d.R / 2, zk.end());
    b.z[j] = zk[d.R / 2];
  }
}

// The two starts' constants: (a) the receivers' own corrections, (b) the linear fit against
// b's heights.
void start_constants(const JointData& d, const BlockPhases& ph, const std::vector<ReceiverCorrection>& initial,
                     Joint& a, Joint& b) {
  for (std::size_t k = 0; k < d.R; ++k) {
    a.c[k] = {initial[k].dc_i_v, initial[k].dc_q_v, initial[k].gain, initial[k].skew_rad,
              std::remainder(ph.ref[k], 2 * M_PI)};
    a.amp[k][0] = initial[k].amplitude_v;
    std::tie(b.c[k], b.amp[k][0]) = linear_start(d.blocks, d.R, k, d.nref, d.used, b.z, d.rcv[k], initial[k]);
  }
}

// Two starts, the better kept. (a) Heights from all receivers' paths by least squares with
// the receivers' own corrections: right whenever those fits are sound. (b) Each receiver's
// own height history, their median at each instant, and constants from the linear fit
// against it: robust to a receiver whose ellipse fit went astray on a short arc. b is solved
// only when a leaves more than the noise. noise2: what the cost would be if only noise were
// left.
std::unique_ptr<Joint> best_start(const JointData& d, const BlockPhases& ph,
                                  const std::vector<ReceiverCorrection>& initial, const MotionDetection& det,
                                  double z0, double& noise2) {
  auto a = std::make_unique<Joint>(d.R, d.used.size(), z0);
  auto b = std::make_unique<Joint>(d.R, d.used.size(), z0);
  start_heights(d, ph, z0, *a, *b);
  start_constants(d, ph, initial, *a, *b);
  solve_joint(d, *a);
  noise2 = 0;
  for (std::size_t k = 0; k < d.R; ++k) noise2 += std::pow(det.noise_sigma_v[k], 2) * a->nres;
  if (!a->usable || a->cost > 1.1 * noise2) solve_joint(d, *b);  // 2 cost = sum of squares = 2 n sigma^2 per receiver
  return std::move(b->usable && b->cost < a->cost ? b : a);
}

// Each receiver's residual sum of squares over the instants fitted.
std::vector<double> receiver_rss(Joint& J, std::size_t R) {
  std::vector<double> rss(R, 0.0);
  ceres::Problem::EvaluateOptions eo;
  std::vector<double> residuals;
  J.problem.Evaluate(eo, nullptr, &residuals, nullptr, nullptr);
  for (std::size_t n = 0; n < J.nres; ++n)
    for (std::size_t k = 0; k < R; ++k)
      rss[k] += residuals[(n * R + k) * 2] * residuals[(n * R + k) * 2] +
                residuals[(n * R + k) * 2 + 1] * residuals[(n * R + k) * 2 + 1];
  return rss;
}

// The fitted constants into res.iq; chi2 and mis2, the mean squared path misfit beyond the
// noise, turned into path by lambda / (2 pi A).
void receiver_constants(const Joint& J, const std::vector<double>& rss, const MotionDetection& det, double lambda,
                        int nbasis, const std::vector<ReceiverCorrection>& initial, VerticalFitResult& res,
                        double& chi2, double& mis2) {
  const std::size_t R = rss.size(), nres = J.nres;
  chi2 = 0, mis2 = 0;
  res.iq = initial;
  for (std::size_t k = 0; k < R; ++k) {
    const double s2 = std::pow(det.noise_sigma_v[k], 2);
    chi2 += rss[k] / s2;
    // Excess variance beyond the noise, less twice what the noise estimate's own scatter and
    // the residual's sampling could produce by chance.
    const double slack = 2 * s2 * std::sqrt(2.0 / std::max<std::size_t>(det.noise_samples, 1) + 1.0 / nres);
    const double excess = std::max(0.0, rss[k] / (2.0 * nres) - s2 - slack);
    mis2 += excess * std::pow(lambda / (2 * M_PI * J.amp[k][0]), 2) / R;
    auto& q = res.iq[k];
    q.dc_i_v = J.c[k][0], q.dc_q_v = J.c[k][1], q.gain = J.c[k][2], q.skew_rad = J.c[k][3];
    q.amplitude_v = J.amp[k][0];
    for (int j = 1; j < nbasis; ++j) q.amplitude_v += J.amp[k][j] * (j % 2 ? -1.0 : 1.0);  // T_j(-1)
    q.residual_rms_v = std::sqrt(rss[k] / (2.0 * nres));
    q.method = "vertical joint";
  }
}

// The constants' sigmas and the deepest height's, from the residual scatter; left at zero
// when the constants are rank deficient.
void receiver_sigmas(const Joint& J, int nbasis, const std::vector<double>& rss, VerticalFitResult& res) {
  const std::size_t R = rss.size(), nres = J.nres;
  const std::size_t deep = std::size_t(std::min_element(J.z.begin(), J.z.end()) - J.z.begin());
  JointCovariance cov;
  if (!joint_covariance(J, R, nbasis, &J.z[deep], cov)) return;
  double s2 = 0;  // pooled residual variance: the heights draw on every receiver
  for (std::size_t k = 0; k < R; ++k) s2 += rss[k] / (2.0 * nres * R);
  res.deepest_sigma_m = std::sqrt(std::max(0.0, cov.z_var * s2));
  for (std::size_t k = 0; k < R; ++k) {
    const Eigen::Matrix<double, 5, 5>& m = cov.c[k];
    const double s2 = rss[k] / (2.0 * nres);  // residual variance of this receiver
    auto& q = res.iq[k];
    q.dc_i_sigma_v = std::sqrt(std::max(0.0, m(0, 0) * s2));
    q.dc_q_sigma_v = std::sqrt(std::max(0.0, m(1, 1) * s2));
    q.gain_sigma = std::sqrt(std::max(0.0, m(2, 2) * s2));
    q.skew_sigma_rad = std::sqrt(std::max(0.0, m(3, 3) * s2));
  }
}

// The verdict: chi-square, misfit, heights, and whether the fit converged.
void summarise(const Joint& J, const JointData& d, double chi2, double mis2, double noise2,
               const VerticalFitOptions& opt, VerticalFitResult& res) {
  const std::size_t R = d.R, nres = J.nres;
  const double dof = std::max(1.0, 2.0 * nres * R - double(d.used.size()) - R * (5.0 + d.nbasis));
  res.reduced_chi2 = chi2 / dof;
  res.misfit_m = std::sqrt(mis2);
  res.time_s.reserve(d.used.size());
  for (std::size_t j = 0; j < d.used.size(); ++j) res.time_s.push_back((d.used[j] + 0.5) * d.block_s);
  res.z_m = J.z;
  res.ok = true;
  res.vertical = res.misfit_m <= opt.max_misfit_m;
  res.message = fmt::format("vertical model: reduced chi-square {:.3g}, path misfit {:.3g} um: {}", res.reduced_chi2,
                            1e6 * res.misfit_m, res.vertical ? "adequate" : "the motion is not vertical");
  res.converged = J.converged;
  if (!res.converged)  // the chi-square's fall per iteration: 2 cost change / the receivers' mean noise variance
    res.convergence = fmt::format(
        "vertical model: the joint fit stopped at vertical.max_iterations = {} before converging, its chi-square still "
        "falling by {:.2g} per iteration (a long, flat valley, as short arcs make: the constants and heights are "
        "less certain than their sigmas say)",
        opt.max_iterations, 2 * J.last_cost_change * double(R * nres) / std::max(noise2, 1e-300));
}

}  // namespace

const std::vector<Field<VerticalFitOptions>>& VerticalFitOptions::fields() {
  using O = VerticalFitOptions;
  static const std::vector<Field<O>> f = {
      number("max_points", &O::max_points, 50, 1e6, "", "block means of the motion in the joint vertical fit"),
      number("max_iterations", &O::max_iterations, 1, 1000, "", "the joint vertical fit's Levenberg-Marquardt iterations"),
      number("amplitude_degree", &O::amplitude_degree, 0, kMaxCoeffs - 1, "",
             "Chebyshev degree of the amplitude beyond 1/(r_tx r_rx)"),
      number("max_misfit_m", &O::max_misfit_m, 0, 0.01, "m", "path misfit beyond the noise that still counts as vertical",
             Bounds::OpenLow),
      number("max_reduced_chi2", &O::max_reduced_chi2, 1, 1e6, "",
             "without the joint fit: a z-only solve's reduced chi-square that counts as vertical"),
      number("warn_depth_sigma_m", &O::warn_depth_sigma_m, 0, 1, "m", "warn when the lowest point is known worse than this",
             Bounds::OpenLow)};
  return f;
}

void VerticalFitOptions::validate() const { validate_fields(*this, fields(), "vertical"); }

VerticalFitResult fit_vertical(const std::vector<double>& blocks, double block_s, const MotionDetection& det,
                               const Geometry& geom, const Scene& scene, double lambda,
                               const std::vector<ReceiverCorrection>& initial, const VerticalFitOptions& opt) {
  opt.validate();
  VerticalFitResult res;
  const std::vector<Receiver> rcv = receivers_at_release(geom, scene, lambda);
  const std::size_t R = rcv.size(), nb = blocks.size() / (2 * R);
  const std::size_t nref = std::max<std::size_t>(det.reference_blocks, 1);
  if (nb < nref + 10) {
    res.message = "vertical model: too few samples after the rest";
    return res;
  }
  // Start: heights from the per-receiver corrections, unwrapped block by block.
  const BlockPhases ph = block_phases(blocks, R, nref, initial);
  const JointData d = joint_data(blocks, block_s, det, rcv, nref, opt);
  double noise2;
  const std::unique_ptr<Joint> best = best_start(d, ph, initial, det, scene.initial_position_m.z(), noise2);
  if (!best->usable) {
    res.message = "vertical model: the joint fit failed: " + best->why;
    return res;
  }
  const std::vector<double> rss = receiver_rss(*best, R);
  double chi2, mis2;
  receiver_constants(*best, rss, det, lambda, d.nbasis, initial, res, chi2, mis2);
  receiver_sigmas(*best, d.nbasis, rss, res);
  summarise(*best, d, chi2, mis2, noise2, opt, res);
  return res;
}

}  // namespace radar
