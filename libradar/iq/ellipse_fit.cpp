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

// The amplitude: its Chebyshev basis at each sample's place along the arc (its unwrapped
// phase, t0 to t0 + span mapped to [-1, 1]) and its coefficients, started by least squares on
// the start's corrected radii.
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

// The amplitude along the arc under correction c: its basis on the unwrapped phase, whose
// span goes into res.
Amplitude amplitude_along(const std::vector<double>& iv, const std::vector<double>& qv, const ReceiverCorrection& c,
                          int nb, EllipseFitResult& res) {
  const std::vector<double> along = unwrapped_phase(iv, qv, c);
  const auto [lo, hi] = std::minmax_element(along.begin(), along.end());
  res.phase0_rad = *lo, res.phase1_rad = std::max(*hi, *lo + 1e-12);
  return amplitude_start(along, iv, qv, c, nb, res.phase0_rad, res.phase1_rad - res.phase0_rad);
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

// The amplitude at the first sample, on its basis.
double first_amplitude(const Amplitude& amp, int nb) {
  double a = amp.coeffs[0];
  for (int j = 1; j < nb; ++j) a += amp.coeffs[j] * amp.basis.front()[j];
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
                                const std::vector<double>& qv, const EllipseFitOptions& opt) {
  opt.validate();
  EllipseFitResult res;
  const std::size_t n = iv.size();
  if (n < 10 || t.size() != n || qv.size() != n) {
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
  // amplitude terms (counted again on the first fit's trace: a circle's start overstates them).
  const auto terms = [&] { return std::min(opt.amplitude_degree, std::max(0, int(std::floor(c.arc_turns)))) + 1; };
  int nb = terms();
  // The amplitude follows where the sphere is (1 / (r_tx r_rx)), not when: a polynomial along
  // the unwrapped phase is flat at rest and smooth through the contact's sudden deceleration,
  // which one in time is not (its misfit went into the drifting offsets: 1 mV, 4 sigma, on the
  // bundled drop). The phase is taken under a first fit in time: no start moves it (a
  // circle's start on a short arc is far off), and its constants are close enough for it.
  const bool geometric = opt.geometric || opt.constants;
  Amplitude amp;
  if (geometric) {
    const auto [t0, t1] = std::minmax_element(t.begin(), t.end());
    amp = amplitude_start(t, iv, qv, c, nb, *t0, std::max(*t1 - *t0, 1e-12));
    if (!refine_geometric(iv, qv, amp, nb, opt, c, res)) return res;
    c.arc_turns = arc_turns(iv, qv, c);
    nb = std::min(nb, terms());
  }
  amp = amplitude_along(iv, qv, c, nb, res);
  if (geometric && !refine_geometric(iv, qv, amp, nb, opt, c, res)) return res;
  if (!geometric) refine_geometric(iv, qv, amp, nb, opt, c, res, 0, false);
  if (geometric) choose_dc_drift(t, iv, qv, amp, nb, opt, c, res);
  c.amplitude_v = first_amplitude(amp, nb);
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
