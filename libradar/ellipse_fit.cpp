#include "libradar/ellipse_fit.h"

#include "libradar/fit_common.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include <fmt/format.h>

#include "libradar/errors.h"

namespace radar {
namespace {

constexpr int kMaxCoeffs = fit::kMaxAmplitudeCoeffs;
using fit::chebyshev;

// Orthogonal distance of a sample to the model, to first order: the radial residual in
// the corrected (circle) space mapped back through the local metric of the correction.
struct GeometricResidual {
  double i, q;
  std::array<double, kMaxCoeffs> basis;

  template <typename T>
  bool operator()(const T* shape, const T* amp, T* r) const {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T ic = T(i) - shape[0];
    const T s = sin(shape[3]), c = cos(shape[3]);
    const T qc = ((T(q) - shape[1]) / shape[2] - ic * s) / c;
    const T rad = sqrt(ic * ic + qc * qc + T(1e-30));
    T a = amp[0];
    for (int k = 1; k < kMaxCoeffs; ++k) a += amp[k] * basis[k];
    const T ux = ic / rad, uy = qc / rad;
    const T mx = ux - s / c * uy, my = uy / (shape[2] * c);
    r[0] = (rad - a) / sqrt(mx * mx + my * my);
    return true;
  }
};

std::vector<double> unwrapped_phase(const std::vector<double>& i, const std::vector<double>& q,
                                    const ReceiverCorrection& c) {
  IqCorrector corr(c);
  std::vector<double> ph(i.size());
  double prev = 0, offset = 0;
  for (std::size_t n = 0; n < i.size(); ++n) {
    const double w = std::arg(corr(i[n], q[n]));
    if (n > 0) {
      const double d = w - prev;
      if (d > M_PI) offset -= 2 * M_PI;
      if (d < -M_PI) offset += 2 * M_PI;
    }
    prev = w;
    ph[n] = w + offset;
  }
  return ph;
}

EllipseFitResult& short_arc(EllipseFitResult& res, const ReceiverCorrection& c, const EllipseFitOptions& opt) {
  res.correction = c;
  res.message = fmt::format("the I/Q trace covers {:.2f} turns, below iq.min_arc_turns = {}: gain and skew are "
                            "not determined", c.arc_turns, opt.min_arc_turns);
  return res;
}

}  // namespace

void EllipseFitOptions::validate() const {
  require(amplitude_degree >= 0 && amplitude_degree < kMaxCoeffs, "iq.amplitude_degree", amplitude_degree, "in [0, 8]");
  require(min_arc_turns >= 0.05 && min_arc_turns <= 5, "iq.min_arc_turns", min_arc_turns, "in [0.05, 5] turns");
  require(max_iterations >= 1 && max_iterations <= 1000, "iq.max_iterations", max_iterations, "in [1, 1000]");
  require(max_gain >= 1.1 && max_gain <= 100, "iq.max_gain", max_gain, "in [1.1, 100]");
  require(min_snr >= 1 && min_snr <= 1e6, "iq.min_snr", min_snr, "in [1, 1e6]");
  if (constants) {
    require(constants->gain > 0 && constants->gain <= 10, "iq.constants.gain", constants->gain, "in (0, 10]");
    require(std::abs(constants->skew_rad) < M_PI / 4, "iq.constants.skew_rad", constants->skew_rad, "in (-pi/4, pi/4)");
  }
}

IqCorrector::IqCorrector(const ReceiverCorrection& c)
    : i0_(c.dc_i_v), q0_(c.dc_q_v), inv_g_(1.0 / c.gain), sin_psi_(std::sin(c.skew_rad)),
      inv_cos_psi_(1.0 / std::cos(c.skew_rad)) {}

bool fit_ellipse_direct(const std::vector<double>& iv, const std::vector<double>& qv, ReceiverCorrection& out) {
  const Eigen::Index n = static_cast<Eigen::Index>(iv.size());
  if (n < 6) return false;
  const Eigen::Map<const Eigen::VectorXd> I(iv.data(), n), Q(qv.data(), n);
  // Centre and scale so the design matrix is well conditioned whatever the volts.
  const double mi = I.mean(), mq = Q.mean();
  const double s = std::sqrt(((I.array() - mi).square() + (Q.array() - mq).square()).mean());
  if (!(s > 0)) return false;
  const Eigen::ArrayXd x = (I.array() - mi) / s, y = (Q.array() - mq) / s;
  Eigen::MatrixXd D1(n, 3), D2(n, 3);
  D1 << x.square(), x * y, y.square();
  D2 << x, y, Eigen::VectorXd::Ones(n);
  // T = -(D2^T D2)^-1 D2^T D1, solved by QR rather than by forming the normal matrix.
  const Eigen::Matrix3d T = -D2.colPivHouseholderQr().solve(D1);
  const Eigen::Matrix3d M = D1.transpose() * (D1 + D2 * T);
  Eigen::Matrix3d Mc;  // C1^-1 M with the ellipse constraint 4ac - b^2 = 1
  Mc.row(0) = M.row(2) / 2.0;
  Mc.row(1) = -M.row(1);
  Mc.row(2) = M.row(0) / 2.0;
  Eigen::EigenSolver<Eigen::Matrix3d> es(Mc);
  int best = -1;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d v = es.eigenvectors().col(k).real();
    if (4 * v[0] * v[2] - v[1] * v[1] > 0) best = k;
  }
  if (best < 0) return false;
  const Eigen::Vector3d a1 = es.eigenvectors().col(best).real();
  const Eigen::Vector3d a2 = T * a1;
  const double a = a1[0], b = a1[1], c = a1[2], d = a2[0], e = a2[1], f = a2[2];
  Eigen::Matrix2d C;
  C << a, b / 2, b / 2, c;
  const Eigen::Vector2d ctr = C.ldlt().solve(Eigen::Vector2d(-d / 2, -e / 2));
  const double fc = a * ctr[0] * ctr[0] + b * ctr[0] * ctr[1] + c * ctr[1] * ctr[1] + d * ctr[0] + e * ctr[1] + f;
  if (!(b * b - 4 * a * c < 0) || fc == 0) return false;
  const Eigen::Matrix2d S = (C / -fc).inverse();  // = A^2 [[1, g sin psi], [g sin psi, g^2]]
  if (!(S(0, 0) > 0 && S(1, 1) > 0)) return false;
  out.dc_i_v = mi + s * ctr[0];
  out.dc_q_v = mq + s * ctr[1];
  out.amplitude_v = s * std::sqrt(S(0, 0));
  out.gain = std::sqrt(S(1, 1) / S(0, 0));
  out.skew_rad = std::asin(std::clamp(S(0, 1) / std::sqrt(S(0, 0) * S(1, 1)), -1.0, 1.0));
  out.method = "algebraic";
  return std::isfinite(out.gain) && std::isfinite(out.skew_rad);
}

double arc_turns(const std::vector<double>& i, const std::vector<double>& q, const ReceiverCorrection& c) {
  if (i.empty()) return 0.0;
  const auto ph = unwrapped_phase(i, q, c);
  const auto [lo, hi] = std::minmax_element(ph.begin(), ph.end());
  return (*hi - *lo) / (2 * M_PI);
}

EllipseFitResult fit_iq_ellipse(const std::vector<double>& t, const std::vector<double>& iv,
                                const std::vector<double>& qv, const EllipseFitOptions& opt) {
  opt.validate();
  EllipseFitResult res;
  const std::size_t n = iv.size();
  if (n < 10 || t.size() != n || qv.size() != n) {
    res.message = fmt::format("{} samples: too few to fit the receiver model", n);
    return res;
  }
  ReceiverCorrection c;
  c.gain = opt.constants ? opt.constants->gain : 1.0;
  c.skew_rad = opt.constants ? opt.constants->skew_rad : 0.0;
  const bool algebraic = !opt.constants && fit_ellipse_direct(iv, qv, c);
  if (!opt.constants && !algebraic) {
    res.message = "the I/Q trace does not determine an ellipse (b^2 - 4ac >= 0)";
    return res;
  }
  if (opt.constants) {  // centre from the mean is a fair start for the circle fit
    c.dc_i_v = std::accumulate(iv.begin(), iv.end(), 0.0) / n;
    c.dc_q_v = std::accumulate(qv.begin(), qv.end(), 0.0) / n;
    c.method = "constants";
  }
  c.arc_turns = arc_turns(iv, qv, c);
  if (!opt.constants && c.arc_turns < opt.min_arc_turns) {
    return short_arc(res, c, opt);
  }
  // A drifting amplitude and the ellipse shape trade off on short arcs: fewer turns, fewer
  // amplitude terms.
  const int degree = std::min(opt.amplitude_degree, std::max(0, static_cast<int>(std::floor(c.arc_turns))));
  const int nb = degree + 1;
  res.t0 = *std::min_element(t.begin(), t.end());
  res.t1 = *std::max_element(t.begin(), t.end());
  const double span = std::max(res.t1 - res.t0, 1e-12);

  std::vector<std::array<double, kMaxCoeffs>> basis(n);
  Eigen::MatrixXd B(n, nb);
  Eigen::VectorXd rad(n);
  IqCorrector corr0(c);
  for (std::size_t k = 0; k < n; ++k) {
    basis[k].fill(0.0);
    chebyshev(2 * (t[k] - res.t0) / span - 1, nb, basis[k].data());
    for (int j = 0; j < nb; ++j) B(k, j) = basis[k][j];
    rad[k] = std::abs(corr0(iv[k], qv[k]));
  }
  const Eigen::VectorXd coef0 = B.colPivHouseholderQr().solve(rad);
  std::array<double, 4> shape = {c.dc_i_v, c.dc_q_v, c.gain, c.skew_rad};
  std::array<double, kMaxCoeffs> amp{};
  for (int j = 0; j < nb; ++j) amp[j] = coef0[j];

  if (opt.geometric || opt.constants) {
    ceres::Problem problem;
    for (std::size_t k = 0; k < n; ++k)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<GeometricResidual, 1, 4, kMaxCoeffs>(
                                   new GeometricResidual{iv[k], qv[k], basis[k]}),
                               nullptr, shape.data(), amp.data());
    if (opt.constants) problem.SetManifold(shape.data(), new ceres::SubsetManifold(4, {2, 3}));
    fit::bound_gain_skew(problem, shape.data(), 2, 3);
    fit::fix_unused_coeffs(problem, amp.data(), nb);
    const ceres::Solver::Options so = fit::solver_options(ceres::DENSE_QR, opt.max_iterations);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      res.message = "geometric IQ fit failed: " + summary.message;
      return res;
    }
    const double dof = std::max<double>(1.0, n - (opt.constants ? 2 : 4) - nb);
    const double s2 = 2 * summary.final_cost / dof;
    c.residual_rms_v = std::sqrt(s2);
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{shape.data(), shape.data()}};
    if (cov.Compute(blocks, &problem)) {
      double m[16];
      cov.GetCovarianceBlock(shape.data(), shape.data(), m);
      c.dc_i_sigma_v = std::sqrt(std::max(0.0, m[0] * s2));
      c.dc_q_sigma_v = std::sqrt(std::max(0.0, m[5] * s2));
      c.gain_sigma = std::sqrt(std::max(0.0, m[10] * s2));
      c.skew_sigma_rad = std::sqrt(std::max(0.0, m[15] * s2));
    }
    c.dc_i_v = shape[0];
    c.dc_q_v = shape[1];
    c.gain = shape[2];
    c.skew_rad = shape[3];
    if (!opt.constants) c.method = "geometric";
  }
  double a_rest = amp[0];  // amplitude at the first sample's time
  std::array<double, kMaxCoeffs> b0{};
  chebyshev(2 * (t[0] - res.t0) / span - 1, nb, b0.data());
  for (int j = 1; j < nb; ++j) a_rest += amp[j] * b0[j];
  c.amplitude_v = a_rest;
  c.arc_turns = arc_turns(iv, qv, c);
  res.correction = c;
  // The algebraic start can overstate a short arc: judge it again with the final fit.
  if (!opt.constants && c.arc_turns < opt.min_arc_turns) return short_arc(res, c, opt);
  res.amplitude_coeffs.assign(amp.begin(), amp.begin() + nb);
  // A short arc plus noise can be fitted by an absurd ellipse (tiny, or with a gain of 10)
  // around which the noise wraps: refuse what no receiver looks like.
  if (!opt.constants && (c.gain > opt.max_gain || c.gain < 1 / opt.max_gain)) {
    res.message = fmt::format("implausible fit (gain {:.3g}, outside iq.max_gain = {}): the arc is too short", c.gain,
                              opt.max_gain);
    return res;
  }
  if (c.residual_rms_v > 0 && c.amplitude_v < opt.min_snr * c.residual_rms_v) {
    res.message = fmt::format("implausible fit (amplitude {:.3g} V, only {:.3g} times the residual): the arc is too short",
                              c.amplitude_v, c.amplitude_v / c.residual_rms_v);
    return res;
  }
  res.ok = true;
  return res;
}

}  // namespace radar
