// The algebraic conic fits of the receiver's ellipse (ellipse_fit.h): Direct (Halir-Flusser),
// Taubin and Hyper, on centred, scaled data.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "libradar/iq/ellipse_fit.h"

namespace radar {
namespace {

// Centres and scales (I, Q) so that the design matrices are well conditioned whatever the
// volts: x = (I - mi) / s, y = (Q - mq) / s with s the RMS distance to the mean.
bool centre_scale(const std::vector<double>& iv, const std::vector<double>& qv, double& mi, double& mq, double& s,
                  Eigen::ArrayXd& x, Eigen::ArrayXd& y) {
  const Eigen::Index n = static_cast<Eigen::Index>(iv.size());
  if (n < 6 || qv.size() != iv.size()) return false;
  const Eigen::Map<const Eigen::ArrayXd> I(iv.data(), n), Q(qv.data(), n);
  mi = I.mean();
  mq = Q.mean();
  s = std::sqrt(((I - mi).square() + (Q - mq).square()).mean());
  if (!(s > 0) || !std::isfinite(s)) return false;
  x = (I - mi) / s;
  y = (Q - mq) / s;
  return true;
}

// The conic a x^2 + b xy + c y^2 + d x + e y + f = 0 on the centred, scaled data as a
// receiver correction; false unless it is a real ellipse.
bool conic_to_correction(double a, double b, double c, double d, double e, double f, double mi, double mq, double s,
                         ReceiverCorrection& out) {
  if (!(b * b - 4 * a * c < 0)) return false;
  Eigen::Matrix2d C;
  C << a, b / 2, b / 2, c;
  const Eigen::Vector2d ctr = C.ldlt().solve(Eigen::Vector2d(-d / 2, -e / 2));
  const double fc = a * ctr[0] * ctr[0] + b * ctr[0] * ctr[1] + c * ctr[1] * ctr[1] + d * ctr[0] + e * ctr[1] + f;
  if (fc == 0) return false;
  const Eigen::Matrix2d S = (C / -fc).inverse();  // = A^2 [[1, g sin psi], [g sin psi, g^2]]
  if (!(S(0, 0) > 0 && S(1, 1) > 0)) return false;  // an imaginary ellipse
  out.dc_i_v = mi + s * ctr[0];
  out.dc_q_v = mq + s * ctr[1];
  out.amplitude_v = s * std::sqrt(S(0, 0));
  out.gain = std::sqrt(S(1, 1) / S(0, 0));
  out.skew_rad = std::asin(std::clamp(S(0, 1) / std::sqrt(S(0, 0) * S(1, 1)), -1.0, 1.0));
  return std::isfinite(out.gain) && std::isfinite(out.skew_rad) && std::isfinite(out.dc_i_v) &&
         std::isfinite(out.dc_q_v);
}

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// Kanatani's carrier xi = (x^2, 2xy, y^2, 2 f0 x, 2 f0 y, f0^2) with f0 = 1 (the data are
// scaled), and its normalised covariance V0 = Jx Jx^T + Jy Jy^T for isotropic noise on x, y.
Vec6 carrier(double x, double y) { return (Vec6() << x * x, 2 * x * y, y * y, 2 * x, 2 * y, 1).finished(); }
Mat6 carrier_cov(double x, double y) {
  const Vec6 jx = (Vec6() << 2 * x, 2 * y, 0, 2, 0, 0).finished();
  const Vec6 jy = (Vec6() << 0, 2 * x, 2 * y, 0, 2, 0).finished();
  return jx * jx.transpose() + jy * jy.transpose();
}

// The generalised eigenproblem N theta = mu M theta for the largest |mu| (Taubin and Hyper:
// M theta = lambda N theta with the smallest |lambda|), M = Z^T Z / n. M is never formed:
// Z = Q R (Householder), R = U S V^T, so L = R / sqrt(n) has M = L^T L and the pencil reduces
// to the symmetric L^-T N L^-1. m5pinv receives M's rank-5 pseudo-inverse. An exact conic
// (smallest singular value at rounding) is Z's null vector.
void solve_pencil(const Eigen::MatrixXd& Z, const Mat6& N, Vec6& theta, Mat6& m5pinv) {
  const double n = double(Z.rows());
  const Mat6 R = Eigen::HouseholderQR<Eigen::MatrixXd>(Z).matrixQR().topRows(6).triangularView<Eigen::Upper>();
  const Eigen::JacobiSVD<Mat6> svd(R / std::sqrt(n), Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec6 sv = svd.singularValues();
  Vec6 inv2 = Vec6::Zero();
  for (int k = 0; k < 5; ++k) inv2[k] = 1.0 / (sv[k] * sv[k]);
  m5pinv = svd.matrixV() * inv2.asDiagonal() * svd.matrixV().transpose();
  if (!(sv[5] > 1e-12 * sv[0])) {
    theta = svd.matrixV().col(5);
    return;
  }
  const Mat6 Linv = svd.matrixV() * sv.cwiseInverse().asDiagonal() * svd.matrixU().transpose();
  const Mat6 K = Linv.transpose() * N * Linv;
  const Eigen::SelfAdjointEigenSolver<Mat6> es(0.5 * (K + K.transpose()));
  const int pick = std::abs(es.eigenvalues()[5]) >= std::abs(es.eigenvalues()[0]) ? 5 : 0;
  theta = (Linv * es.eigenvectors().col(pick)).normalized();
}

// Taubin (one pass, no e-terms) or hyper-renormalisation (reweighted until theta settles).
// Returns the unit theta and the passes used.
int fit_taubin_hyper(const Eigen::ArrayXd& x, const Eigen::ArrayXd& y, bool hyper, int max_passes, Vec6& theta) {
  const Eigen::Index n = x.size();
  const Vec6 e = (Vec6() << 1, 0, 1, 0, 0, 0).finished();
  Eigen::VectorXd w = Eigen::VectorXd::Ones(n);
  Eigen::MatrixXd Z(n, 6);
  Mat6 m5;
  Vec6 prev = Vec6::Zero();
  int pass = 0;
  while (pass < (hyper ? max_passes : 1)) {
    ++pass;
    Mat6 N1 = Mat6::Zero();
    for (Eigen::Index k = 0; k < n; ++k) {
      const Vec6 xi = carrier(x[k], y[k]);
      Z.row(k) = std::sqrt(w[k]) * xi.transpose();
      N1 += w[k] * carrier_cov(x[k], y[k]);
      if (hyper) {
        const Mat6 xe = xi * e.transpose();
        N1 += w[k] * (xe + xe.transpose());
      }
    }
    Mat6 N = N1 / double(n);
    if (hyper) {  // the second-order terms need M's pseudo-inverse: one QR/SVD of Z first
      Vec6 unused;
      solve_pencil(Z, N, unused, m5);
      Mat6 N2 = Mat6::Zero();
      for (Eigen::Index k = 0; k < n; ++k) {
        const Vec6 xi = carrier(x[k], y[k]);
        const Mat6 v0 = carrier_cov(x[k], y[k]);
        const Vec6 mxi = m5 * xi;
        const Mat6 t = v0 * mxi * xi.transpose();
        N2 += w[k] * w[k] * (xi.dot(mxi) * v0 + t + t.transpose());
      }
      N -= N2 / (double(n) * double(n));
    }
    solve_pencil(Z, N, theta, m5);
    if (std::min((theta - prev).norm(), (theta + prev).norm()) < 1e-10) break;
    prev = theta;
    for (Eigen::Index k = 0; k < n; ++k) {
      const double v = theta.dot(carrier_cov(x[k], y[k]) * theta);
      w[k] = v > 0 ? 1.0 / v : 1.0;
    }
  }
  return pass;
}

}  // namespace

bool fit_ellipse_direct(const std::vector<double>& iv, const std::vector<double>& qv, ReceiverCorrection& out) {
  double mi, mq, s;
  Eigen::ArrayXd x, y;
  if (!centre_scale(iv, qv, mi, mq, s, x, y)) return false;
  const Eigen::Index n = x.size();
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
  if (!conic_to_correction(a1[0], a1[1], a1[2], a2[0], a2[1], a2[2], mi, mq, s, out)) return false;
  out.method = "algebraic";
  return true;
}

AlgebraicFitResult fit_ellipse_algebraic(const std::vector<double>& iv, const std::vector<double>& qv,
                                         AlgebraicFit method, ReceiverCorrection& out, int iterations) {
  require(iterations >= 1 && iterations <= 100, "iq.hyper_iterations", iterations, "in [1, 100]");
  AlgebraicFitResult r;
  r.iterations = 1;
  if (method == AlgebraicFit::Direct) {
    r.ok = fit_ellipse_direct(iv, qv, out);
    r.discriminant = r.ok ? -1.0 : 0.0;  // Direct's constraint: 4ac - b^2 = 1 (scaled)
    if (!r.ok) r.message = "the I/Q trace does not determine an ellipse (b^2 - 4ac >= 0)";
    return r;
  }
  const bool hyper = method == AlgebraicFit::Hyper;
  const char* name = hyper ? "hyper" : "taubin";
  double mi, mq, s;
  Eigen::ArrayXd x, y;
  if (!centre_scale(iv, qv, mi, mq, s, x, y)) {
    r.message = fmt::format("{} samples: too few (or all equal) to fit a conic", iv.size());
    return r;
  }
  Vec6 th;
  r.iterations = fit_taubin_hyper(x, y, hyper, iterations, th);
  // theta = (A, B, C, D, E, F) of A x^2 + 2B xy + C y^2 + 2D x + 2E y + F = 0.
  const double a = th[0], b = 2 * th[1], c = th[2];
  r.discriminant = (b * b - 4 * a * c) / (th.head<3>().squaredNorm());
  if (conic_to_correction(a, b, c, 2 * th[3], 2 * th[4], th[5], mi, mq, s, out)) {
    out.method = name;
    r.ok = true;
    return r;
  }
  r.fell_back = true;
  r.ok = fit_ellipse_direct(iv, qv, out);
  r.message = fmt::format("the {} conic is no ellipse (b^2 - 4ac = {:.3g} > 0, scaled data): {}", name,
                          r.discriminant, r.ok ? "fell back to the direct fit" : "nor does the direct fit give one");
  return r;
}

}  // namespace radar
