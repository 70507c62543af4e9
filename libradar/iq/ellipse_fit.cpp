#include "libradar/iq/ellipse_fit.h"

#include "libradar/iq/fit_common.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include <fmt/format.h>

#include "libradar/base/errors.h"
#include "libradar/base/simd.h"
#include "libradar/base/unwrap.h"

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
    r[0] = distance(T(i) - shape[0], T(q) - shape[1], shape, amp);
    return true;
  }
  // ic, qd: the sample less the centre.
  template <typename T>
  T distance(const T& ic, const T& qd, const T* shape, const T* amp) const {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T s = sin(shape[3]), c = cos(shape[3]);
    const T qc = (qd / shape[2] - ic * s) / c;
    const T rad = sqrt(ic * ic + qc * qc + T(1e-30));
    T a = amp[0];
    for (int k = 1; k < kMaxCoeffs; ++k) a += amp[k] * basis[k];
    const T ux = ic / rad, uy = qc / rad;
    const T mx = ux - s / c * uy, my = uy / (shape[2] * c);
    return (rad - a) / sqrt(mx * mx + my * my);
  }
};

// The same with the centre drifting: I0 + sum_j d_j T_j(tau), Q0 likewise (DcDrift).
constexpr int kMaxDrift = DcDrift::kMaxDegree;
struct GeometricDriftResidual : GeometricResidual {
  std::array<double, kMaxDrift> drift_basis;  // T_1 .. T_3 at the sample's own time on the drift's span
  template <typename T>
  bool operator()(const T* shape, const T* amp, const T* drift, T* r) const {
    T ci = shape[0], cq = shape[1];
    for (int j = 0; j < kMaxDrift; ++j) ci += drift[j] * drift_basis[j], cq += drift[kMaxDrift + j] * drift_basis[j];
    r[0] = distance(T(i) - ci, T(q) - cq, shape, amp);
    return true;
  }
};

std::vector<double> unwrapped_phase(const std::vector<double>& i, const std::vector<double>& q,
                                    const ReceiverCorrection& c) {
  IqCorrector corr(c);
  std::vector<double> ph(i.size());
  SummedTurns counter;  // the fits' form of the shared count: base/unwrap.h says why
  for (std::size_t n = 0; n < i.size(); ++n) ph[n] = counter.next(std::arg(corr(i[n], q[n])));
  return ph;
}

EllipseFitResult& short_arc(EllipseFitResult& res, const ReceiverCorrection& c, const EllipseFitOptions& opt) {
  res.correction = c;
  res.message = fmt::format("the I/Q trace covers {:.2f} turns, below iq.min_arc_turns = {}: gain and skew are "
                            "not determined", c.arc_turns, opt.min_arc_turns);
  return res;
}

}  // namespace

const std::vector<Field<EllipseFitOptions>>& EllipseFitOptions::fields() {
  using O = EllipseFitOptions;
  static const std::vector<Field<O>> f = {
      flag("geometric", &O::geometric, "refine the algebraic fit by a geometric Levenberg-Marquardt fit (Ceres)"),
      choice("algebraic", &O::algebraic, "the algebraic ellipse fit: alone, or the geometric fit's start"),
      number("hyper_iterations", &O::hyper_iterations, 1, 100, "", "reweighting passes of hyper (1 = HyperLS)"),
      number("amplitude_degree", &O::amplitude_degree, 0, kMaxCoeffs - 1, "",
             "Chebyshev degree of the amplitude's drift A(t) (lowered on short arcs)"),
      number("min_arc_turns", &O::min_arc_turns, 0.05, 5, "turns", "shorter arcs do not determine gain and skew"),
      number("dc_drift_degree", &O::dc_drift_degree, 0, DcDrift::kMaxDegree, "",
             "highest Chebyshev degree of the DC offsets' drift in time the geometric fit may choose (by the "
             "information criterion); 0 = constant offsets"),
      number("max_iterations", &O::max_iterations, 1, 1000, "", "Levenberg-Marquardt iterations"),
      number("max_gain", &O::max_gain, 1.1, 100, "", "a fitted gain outside [1/max_gain, max_gain] is no receiver's"),
      number("min_snr", &O::min_snr, 1, 1e6, "", "amplitude over residual RMS below this: the ellipse is noise")};
  return f;
}

void EllipseFitOptions::validate() const {
  validate_fields(*this, fields(), "iq");
  if (constants) {
    require(constants->gain > 0 && constants->gain <= 10, "iq.constants.gain", constants->gain, "in (0, 10]");
    require(std::abs(constants->skew_rad) < M_PI / 4, "iq.constants.skew_rad", constants->skew_rad, "in (-pi/4, pi/4)");
  }
}

IqCorrector::IqCorrector(const ReceiverCorrection& c)
    : i0_(c.dc_i_v), q0_(c.dc_q_v), inv_g_(1.0 / c.gain), sin_psi_(std::sin(c.skew_rad)),
      inv_cos_psi_(1.0 / std::cos(c.skew_rad)) {}

namespace {
// The samples come interleaved and strided (all receivers of a sample side by side): each
// lane's I and Q are loaded alone, the arithmetic is done L at a time.
template <class V>
RADAR_LANES std::size_t correct_lanes(const double* c, const double* iq, std::size_t stride, std::size_t count,
                                      double* re, double* im) {
  using namespace simd;
  constexpr std::size_t L = lanes<V>();
  const V i0 = splat<V>(c[0]), q0 = splat<V>(c[1]), inv_g = splat<V>(c[2]), sin_psi = splat<V>(c[3]),
          inv_cos_psi = splat<V>(c[4]);
  std::size_t n = 0;
  for (; n + L <= count; n += L, iq += L * stride) {
    V i, q;
    for (std::size_t j = 0; j < L; ++j) i[j] = iq[j * stride], q[j] = iq[j * stride + 1];
    const V ic = i - i0;
    store(re + n, ic);
    store(im + n, ((q - q0) * inv_g - ic * sin_psi) * inv_cos_psi);
  }
  return n;
}
RADAR_AVX2 std::size_t correct_avx2(const double* c, const double* iq, std::size_t stride, std::size_t count,
                                    double* re, double* im) {
  return correct_lanes<simd::V4>(c, iq, stride, count, re, im);
}
}  // namespace

void IqCorrector::apply(const double* iq, std::size_t stride, std::size_t count, double* re, double* im) const {
  const double c[] = {i0_, q0_, inv_g_, sin_psi_, inv_cos_psi_};
  std::size_t n = simd::has_avx2() ? correct_avx2(c, iq, stride, count, re, im)
                                   : correct_lanes<simd::V2>(c, iq, stride, count, re, im);
  for (; n < count; ++n) {
    const std::complex<double> z = (*this)(iq[n * stride], iq[n * stride + 1]);
    re[n] = z.real(), im[n] = z.imag();
  }
}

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

double arc_turns(const std::vector<double>& i, const std::vector<double>& q, const ReceiverCorrection& c) {
  if (i.empty()) return 0.0;
  const auto ph = unwrapped_phase(i, q, c);
  const auto [lo, hi] = std::minmax_element(ph.begin(), ph.end());
  return (*hi - *lo) / (2 * M_PI);
}

namespace {

// The start: the algebraic fit's ellipse, or the known constants with the centre from the
// mean. false when there is no ellipse (res.message says why).
bool start_correction(const std::vector<double>& iv, const std::vector<double>& qv, const EllipseFitOptions& opt,
                      ReceiverCorrection& c, EllipseFitResult& res) {
  const std::size_t n = iv.size();
  c.gain = opt.constants ? opt.constants->gain : 1.0;
  c.skew_rad = opt.constants ? opt.constants->skew_rad : 0.0;
  if (!opt.constants) {
    const AlgebraicFitResult alg = fit_ellipse_algebraic(iv, qv, opt.algebraic, c, opt.hyper_iterations);
    res.message = alg.message;  // the fallback note, or why there is no ellipse
    if (!alg.ok) return false;
  }
  if (opt.constants) {  // centre from the mean is a fair start for the circle fit
    c.dc_i_v = std::accumulate(iv.begin(), iv.end(), 0.0) / n;
    c.dc_q_v = std::accumulate(qv.begin(), qv.end(), 0.0) / n;
    c.method = "constants";
  }
  return true;
}

// The amplitude A(t): its Chebyshev basis at each sample's time (t0 to t0 + span mapped to
// [-1, 1]) and its coefficients, started by least squares on the start's corrected radii.
struct Amplitude {
  std::vector<std::array<double, kMaxCoeffs>> basis;  // [n]
  std::array<double, kMaxCoeffs> coeffs{};            // the first nb used, the rest zero
  std::vector<std::array<double, kMaxDrift>> drift_basis;  // [n] T_1.. of the offsets' drift, set where one is tried
};

// The drift's basis at the samples' own times, on their span.
void drift_basis(const std::vector<double>& sample_t, double t0, double t1, Amplitude& a) {
  a.drift_basis.resize(sample_t.size());
  for (std::size_t k = 0; k < sample_t.size(); ++k) {
    std::array<double, kMaxDrift + 1> b{};
    chebyshev(2 * (sample_t[k] - t0) / std::max(t1 - t0, 1e-12) - 1, kMaxDrift + 1, b.data());
    std::copy(b.begin() + 1, b.end(), a.drift_basis[k].begin());
  }
}

Amplitude amplitude_start(const std::vector<double>& t, const std::vector<double>& iv, const std::vector<double>& qv,
                          const ReceiverCorrection& c, int nb, double t0, double span) {
  const std::size_t n = iv.size();
  Amplitude a{std::vector<std::array<double, kMaxCoeffs>>(n), {}};
  Eigen::MatrixXd B(n, nb);
  Eigen::VectorXd rad(n);
  IqCorrector corr0(c);
  for (std::size_t k = 0; k < n; ++k) {
    a.basis[k].fill(0.0);
    chebyshev(2 * (t[k] - t0) / span - 1, nb, a.basis[k].data());
    for (int j = 0; j < nb; ++j) B(k, j) = a.basis[k][j];
    rad[k] = std::abs(corr0(iv[k], qv[k]));
  }
  const Eigen::VectorXd coef0 = B.colPivHouseholderQr().solve(rad);
  for (int j = 0; j < nb; ++j) a.coeffs[j] = coef0[j];
  return a;
}

// The shape's sigmas (I0, Q0, g, psi) and the drift's (drift: its block, when modelled) from
// the Ceres covariance scaled by the residual variance s2; left as they are when the
// covariance cannot be computed.
void shape_sigmas(ceres::Problem& problem, const double* shape, const double* drift, double s2, ReceiverCorrection& c) {
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks = {{shape, shape}};
  if (drift) blocks.push_back({drift, drift});
  if (!cov.Compute(blocks, &problem)) return;
  double m[16];
  cov.GetCovarianceBlock(shape, shape, m);
  c.dc_i_sigma_v = std::sqrt(std::max(0.0, m[0] * s2));
  c.dc_q_sigma_v = std::sqrt(std::max(0.0, m[5] * s2));
  c.gain_sigma = std::sqrt(std::max(0.0, m[10] * s2));
  c.skew_sigma_rad = std::sqrt(std::max(0.0, m[15] * s2));
  if (!drift) return;
  constexpr int n = 2 * kMaxDrift;
  double d[n * n];
  cov.GetCovarianceBlock(drift, drift, d);
  for (int j = 0; j < c.dc_drift.degree; ++j) {
    c.dc_drift.i_sigma_v[j] = std::sqrt(std::max(0.0, d[j * n + j] * s2));
    c.dc_drift.q_sigma_v[j] = std::sqrt(std::max(0.0, d[(kMaxDrift + j) * n + kMaxDrift + j] * s2));
  }
}

// Levenberg-Marquardt on every sample's orthogonal distance, the shape and the amplitude at
// once (known constants: the centre and the amplitude only). false when it fails (res.message
// says why).
// drift_degree > 0: the offsets drift too (DcDrift), c.dc_drift its start and its result.
// solve false: no iteration, only the sigmas the geometric fit would have at c (the algebraic
// rungs' own estimate is no fit of these residuals, but lies where their Jacobian is nearly the
// optimum's: without them an algebraic run's IQ constants would count as exact).
bool refine_geometric(const std::vector<double>& iv, const std::vector<double>& qv, Amplitude& amp, int nb,
                      const EllipseFitOptions& opt, ReceiverCorrection& c, EllipseFitResult& res,
                      int drift_degree = 0, bool solve = true) {
  const std::size_t n = iv.size();
  std::array<double, 4> shape = {c.dc_i_v, c.dc_q_v, c.gain, c.skew_rad};
  std::array<double, 2 * kMaxDrift> drift{};
  for (int j = 0; j < c.dc_drift.degree; ++j) drift[j] = c.dc_drift.i_v[j], drift[kMaxDrift + j] = c.dc_drift.q_v[j];
  ceres::Problem problem;
  for (std::size_t k = 0; k < n; ++k) {
    if (drift_degree == 0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<GeometricResidual, 1, 4, kMaxCoeffs>(
                                   new GeometricResidual{iv[k], qv[k], amp.basis[k]}),
                               nullptr, shape.data(), amp.coeffs.data());
    } else {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<GeometricDriftResidual, 1, 4, kMaxCoeffs, 2 * kMaxDrift>(
                                   new GeometricDriftResidual{{iv[k], qv[k], amp.basis[k]}, amp.drift_basis[k]}),
                               nullptr, shape.data(), amp.coeffs.data(), drift.data());
    }
  }
  if (drift_degree > 0 && drift_degree < kMaxDrift) {
    std::vector<int> unused;
    for (int j = drift_degree; j < kMaxDrift; ++j) unused.push_back(j), unused.push_back(kMaxDrift + j);
    problem.SetManifold(drift.data(), new ceres::SubsetManifold(2 * kMaxDrift, unused));
  }
  if (opt.constants) problem.SetManifold(shape.data(), new ceres::SubsetManifold(4, {2, 3}));
  fit::bound_gain_skew(problem, shape.data(), 2, 3);
  fit::fix_unused_coeffs(problem, amp.coeffs.data(), nb);
  ceres::Solver::Options so = fit::solver_options(ceres::DENSE_QR, opt.max_iterations);
  fit::order_as_added(problem, so);
  double cost = 0;
  if (solve) {
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      res.message = "geometric IQ fit failed: " + summary.message;
      return false;
    }
    cost = summary.final_cost;
  } else if (!problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr)) {
    return false;
  }
  const double dof = std::max<double>(1.0, n - (opt.constants ? 2 : 4) - nb - 2 * drift_degree);
  const double s2 = 2 * cost / dof;
  if (!solve) {
    shape_sigmas(problem, shape.data(), nullptr, s2, c);
    return true;
  }
  c.residual_rms_v = std::sqrt(s2);
  c.dc_drift.degree = drift_degree;
  for (int j = 0; j < drift_degree; ++j) c.dc_drift.i_v[j] = drift[j], c.dc_drift.q_v[j] = drift[kMaxDrift + j];
  shape_sigmas(problem, shape.data(), drift_degree > 0 ? drift.data() : nullptr, s2, c);
  c.dc_i_v = shape[0];
  c.dc_q_v = shape[1];
  c.gain = shape[2];
  c.skew_rad = shape[3];
  if (!opt.constants) c.method = "geometric";
  return true;
}

// The offsets' drift, its degree chosen by the Bayesian information criterion
// n ln(RSS / n) + p ln n: each degree adds two parameters (I and Q), kept only when they
// explain more of the residual than ln n each. Capped by the arc: a drift and the ellipse's
// shape trade off unless the phase turns at least twice per degree.
void choose_dc_drift(const std::vector<double>& sample_t, const std::vector<double>& iv, const std::vector<double>& qv,
                     Amplitude& amp, int nb, const EllipseFitOptions& opt, ReceiverCorrection& c, EllipseFitResult& res) {
  const int max_degree = std::min(opt.dc_drift_degree, static_cast<int>(std::floor(c.arc_turns / 2)));
  if (max_degree == 0) return;
  c.dc_drift.t0_s = *std::min_element(sample_t.begin(), sample_t.end());
  c.dc_drift.t1_s = *std::max_element(sample_t.begin(), sample_t.end());
  drift_basis(sample_t, c.dc_drift.t0_s, c.dc_drift.t1_s, amp);
  const double n = double(iv.size());
  const int fixed = (opt.constants ? 2 : 4) + nb;
  auto bic = [&](const ReceiverCorrection& x) {
    const double p = fixed + 2 * x.dc_drift.degree;
    const double rss = x.residual_rms_v * x.residual_rms_v * std::max(1.0, n - p);
    return n * std::log(std::max(rss, 1e-300) / n) + p * std::log(n);
  };
  const double constant = bic(c);
  double best = constant;
  ReceiverCorrection start = c;
  const Amplitude amp0 = amp;
  for (int degree = 1; degree <= max_degree; ++degree) {
    // Each from the constant offsets' fit: a quadratic drift need not improve on a line first.
    ReceiverCorrection trial = start;
    Amplitude trial_amp = amp0;
    EllipseFitResult scratch;
    if (!refine_geometric(iv, qv, trial_amp, nb, opt, trial, scratch, degree)) continue;
    const double b = bic(trial);
    if (b >= best) continue;
    best = b, c = trial, amp = trial_amp;
  }
  if (c.dc_drift.degree > 0)
    res.message = fmt::format("the DC offsets drift: degree {} (information criterion {:.1f} below the constant "
                              "offsets')", c.dc_drift.degree, constant - best);
}

// A(tau), tau in [-1, 1] on the fit's time span.
double amplitude_at(const Amplitude& amp, int nb, double tau) {
  double a = amp.coeffs[0];
  std::array<double, kMaxCoeffs> b0{};
  chebyshev(tau, nb, b0.data());
  for (int j = 1; j < nb; ++j) a += amp.coeffs[j] * b0[j];
  return a;
}

// A short arc plus noise can be fitted by an absurd ellipse (tiny, or with a gain of 10)
// around which the noise wraps: refuse what no receiver looks like (res.message says why).
bool plausible(const ReceiverCorrection& c, const EllipseFitOptions& opt, EllipseFitResult& res) {
  if (!opt.constants && (c.gain > opt.max_gain || c.gain < 1 / opt.max_gain)) {
    res.message = fmt::format("implausible fit (gain {:.3g}, outside iq.max_gain = {}): the arc is too short", c.gain,
                              opt.max_gain);
    return false;
  }
  if (c.residual_rms_v > 0 && c.amplitude_v < opt.min_snr * c.residual_rms_v) {
    res.message = fmt::format("implausible fit (amplitude {:.3g} V, only {:.3g} times the residual): the arc is too short or the SNR too low",
                              c.amplitude_v, c.amplitude_v / c.residual_rms_v);
    return false;
  }
  return true;
}

}  // namespace

EllipseFitResult fit_iq_ellipse(const std::vector<double>& t, const std::vector<double>& iv,
                                const std::vector<double>& qv, const EllipseFitOptions& opt,
                                const std::vector<double>& sample_t) {
  opt.validate();
  EllipseFitResult res;
  const std::size_t n = iv.size();
  if (n < 10 || t.size() != n || qv.size() != n || (!sample_t.empty() && sample_t.size() != n)) {
    res.message = fmt::format("{} samples: too few to fit the receiver model", n);
    return res;
  }
  ReceiverCorrection c;
  if (!start_correction(iv, qv, opt, c, res)) return res;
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
  Amplitude amp = amplitude_start(t, iv, qv, c, nb, res.t0, span);
  if ((opt.geometric || opt.constants) && !refine_geometric(iv, qv, amp, nb, opt, c, res)) return res;
  if (!opt.geometric && !opt.constants) refine_geometric(iv, qv, amp, nb, opt, c, res, 0, false);
  if (opt.geometric || opt.constants) choose_dc_drift(sample_t.empty() ? t : sample_t, iv, qv, amp, nb, opt, c, res);
  c.amplitude_v = amplitude_at(amp, nb, 2 * (t[0] - res.t0) / span - 1);  // at the first sample's time
  c.arc_turns = arc_turns(iv, qv, c);
  res.correction = c;
  // The algebraic start can overstate a short arc: judge it again with the final fit.
  if (!opt.constants && c.arc_turns < opt.min_arc_turns) return short_arc(res, c, opt);
  res.amplitude_coeffs.assign(amp.coeffs.begin(), amp.coeffs.begin() + nb);
  if (!plausible(c, opt, res)) return res;
  res.ok = true;
  return res;
}

}  // namespace radar
