#include "libradar/process/uncertainty.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "libradar/base/optics.h"
#include "libradar/iq/ellipse_fit.h"
#include "libradar/iq/phase_sigma.h"

namespace radar {

namespace {

// The error sources of one receiver: its IQ constants, the rest mean's noise, the model's
// misfit, and the drifting offsets' coefficients. A phase distortion the model does not
// describe (an echo, crosstalk, offsets that drift or IQ constants biased beyond their sigmas)
// is there at the rest phase too, and moves every path referred to it by as much as the
// misfit it leaves.
constexpr std::size_t kNoise = kIqConstants, kMisfit = kIqConstants + 1, kDrift = kIqConstants + 2;
constexpr std::size_t kSources = kDrift + 2 * DcDrift::kMaxDegree;
constexpr std::size_t kDriftLine = 0, kCarrier = 2, kCommon = 3;  // the sources common to the receivers, after theirs
constexpr std::size_t kMaxReceivers = 64;
using Jacobian = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxReceivers, 3>;

// One receiver's phase errors along the run: d path / d source at a sample's phase, less the
// same at the rest phase (every path is referred to it), each source scaled by its sigma.
class ReceiverErrors {
 public:
  // The misfit's error is per unit of misfit (1 m): scaled once the misfit beyond what the
  // other sources leave is known.
  ReceiverErrors(const ReceiverCorrection& c, std::complex<double> rest_iq, double rest_time_s, double rest_noise_rad,
                 double lambda, double rest_range2)
      : c_(c), sigma_(constant_sigmas(c)), k_(lambda / (2 * M_PI)), range2_(rest_range2), noise_(rest_noise_rad) {
    const std::complex<double> z = IqCorrector(c)(rest_iq.real(), rest_iq.imag());
    theta_r_ = std::arg(z), amplitude_r_ = std::abs(z);
    grad_r_ = corrected_phase_gradient(c, rest_iq.real(), rest_iq.imag());
    drift_r_ = drift_terms(grad_r_, rest_time_s);
  }
  // 1-sigma of the rest's absolute path [m], with a misfit of misfit_m [m].
  double rest_sigma_m(double misfit_m) const {
    double v = noise_ * noise_ + std::pow(misfit_m / k_, 2);
    for (std::size_t q = 0; q < kIqConstants; ++q) v += std::pow(grad_r_[q] * sigma_[q], 2);
    for (double d : drift_r_) v += d * d;
    return k_ * std::sqrt(v);
  }
  // Each source's path error [m] at 1 sigma at time t, at the sample whose path is
  // path_change away from the rest's, its amplitude the rest's times rest_range2 / range2
  // (1 / (r_tx r_rx)). A phase within kSame of the last one's reuses its gradient: the rests
  // before and after the fall cost nothing.
  const std::array<double, kSources>& at(double t, double path_change, double range2) {
    const double theta = theta_r_ + path_change / k_, amplitude = amplitude_r_ * range2_ / range2;
    constexpr double kSame = 1e-3;  // rad: the gradient changes by that fraction of itself
    if (std::abs(theta - last_theta_) > kSame || std::abs(amplitude / last_amplitude_ - 1) > kSame) {
      const std::complex<double> raw = raw_sample(c_, amplitude, theta);
      grad_ = corrected_phase_gradient(c_, raw.real(), raw.imag());
      last_theta_ = theta, last_amplitude_ = amplitude;
    }
    for (std::size_t q = 0; q < kIqConstants; ++q) err_[q] = k_ * (grad_[q] - grad_r_[q]) * sigma_[q];
    err_[kNoise] = -k_ * noise_;
    err_[kMisfit] = 1.0;
    const auto drift = drift_terms(grad_, t);
    for (std::size_t j = 0; j < drift.size(); ++j) err_[kDrift + j] = k_ * (drift[j] - drift_r_[j]);
    return err_;
  }

 private:
  // The phase change [rad] each drift coefficient at 1 sigma makes at time t (the offsets'
  // gradients times the Chebyshev term), I's then Q's.
  std::array<double, 2 * DcDrift::kMaxDegree> drift_terms(const std::array<double, kIqConstants>& g, double t) const {
    std::array<double, 2 * DcDrift::kMaxDegree> d{};
    double T[DcDrift::kMaxDegree] = {0, 0, 0};
    c_.dc_drift.basis(t, T);
    for (int j = 0; j < c_.dc_drift.degree; ++j) {
      d[std::size_t(j)] = g[0] * T[j] * c_.dc_drift.i_sigma_v[j];
      d[std::size_t(DcDrift::kMaxDegree + j)] = g[1] * T[j] * c_.dc_drift.q_sigma_v[j];
    }
    return d;
  }
  ReceiverCorrection c_;
  std::array<double, kIqConstants> sigma_, grad_r_{}, grad_{};
  std::array<double, 2 * DcDrift::kMaxDegree> drift_r_{};
  double k_, range2_, noise_, theta_r_ = 0, amplitude_r_ = 0;
  double last_theta_ = std::numeric_limits<double>::infinity(), last_amplitude_ = 1;
  std::array<double, kSources> err_{};
};

// Row k of the paths' Jacobian at p, the model's path and the product of the two legs' lengths
// (the amplitude's 1 / (r_tx r_rx)).
void jacobian(const Geometry& g, const BedModel& bed, const Vec3& p, Jacobian& H, std::vector<double>& path,
              std::vector<double>& range2) {
  visit_paths(g, bed, p, [&](std::size_t k, double d, const Vec3& grad, double) {
    H.row(Eigen::Index(k)) = grad.transpose();
    path[k] = d;
    range2[k] = (p - g.tx).norm() * (p - g.rx[k]).norm();
  });
}

// What the located model leaves in the paths beyond their noise, locally: the residuals'
// mean square over a window of +-half samples less the noise's, >= 0 [m^2]; r2[j] the mean
// square residual of sample j over the receivers, noise2 what the noise alone leaves there.
std::vector<double> local_misfit2(const std::vector<double>& r2, const std::vector<double>& noise2, std::size_t half) {
  const std::size_t M = r2.size();
  std::vector<double> out(M), cum(M + 1, 0.0), cum_noise(M + 1, 0.0);
  for (std::size_t j = 0; j < M; ++j) cum[j + 1] = cum[j] + r2[j], cum_noise[j + 1] = cum_noise[j] + noise2[j];
  for (std::size_t j = 0; j < M; ++j) {
    const std::size_t a = j > half ? j - half : 0, b = std::min(M, j + half + 1);
    out[j] = std::max(0.0, (cum[b] - cum[a] - cum_noise[b] + cum_noise[a]) / double(b - a));
  }
  return out;
}

// What the located model leaves in the paths (residual2: their mean square per path) beyond
// the noise's share (noise2) and the budget's sources' (explained2: the part of their path
// errors the locate does not absorb), less twice the standard error of a mean square of this
// much noise (sqrt(2 / dof) of it, dof independent residuals), so that the noise's own scatter
// adds nothing: a distortion no source describes (an echo, wandering offsets, what a drift
// model leaves), carried as a shift of each receiver's rest path [m^2].
double unexplained_misfit2(double residual2, double explained2, double noise2, double dof) {
  const double scatter = dof > 0 ? noise2 * std::sqrt(2 / dof) : 0.0;
  return std::max(0.0, residual2 - noise2 - explained2 - 2 * scatter);
}

// The locate's response to the paths: z alone (3 x R, rows x and y zero) or all three.
Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxReceivers> response(const Jacobian& H, bool z_only) {
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxReceivers> G(3, H.rows());
  G.setZero();
  if (z_only) {
    const double n2 = H.col(2).squaredNorm();
    if (n2 > 0) G.row(2) = H.col(2).transpose() / n2;
    return G;
  }
  const Eigen::ColPivHouseholderQR<Jacobian> qr(H);
  if (qr.rank() < 3) return G;  // the locate said so; no sigma from a rank-deficient geometry
  for (Eigen::Index k = 0; k < H.rows(); ++k) {
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxReceivers, 1> e = Eigen::VectorXd::Unit(H.rows(), k);
    G.col(k) = qr.solve(e);
  }
  return G;
}

// The position error when the carrier's relative frequency is off by eps: every path (model:
// their lengths) reads long by its length times eps, through the locate's response G.
Vec3 carrier_error(const Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxReceivers>& G, const std::vector<double>& model,
                   double eps) {
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxReceivers, 1> e{static_cast<Eigen::Index>(model.size())};
  for (std::size_t k = 0; k < model.size(); ++k) e[Eigen::Index(k)] = model[k] * eps;
  return G * e;
}

// The output samples [first, last) whose height errors are kept: the impact fit's window and
// the penetration after the contact (the drag fit's window: kBeforeContact before it, at most
// kAfterContact after it), so that memory follows the impact, not the recording.
constexpr double kBeforeContact_s = 0.02, kAfterContact_s = 1.0;
std::pair<std::size_t, std::size_t> pattern_span(const Trajectory& tr, const ImpactResult& im, bool fitted) {
  std::pair<std::size_t, std::size_t> span{0, 0};
  if (im.found) {
    const auto at = [&](double t) { return std::size_t(std::lower_bound(tr.time_s.begin(), tr.time_s.end(), t) - tr.time_s.begin()); };
    span = {at(im.time_s - kBeforeContact_s), at(im.time_s + kAfterContact_s)};
  }
  if (fitted) {
    const auto [w0, w1] = fit_window(tr, im);
    span = span.second > span.first ? std::pair{std::min(span.first, w0), std::max(span.second, w1)} : std::pair{w0, w1};
  }
  return span;
}

// The principal components of the sources' height patterns (columns of dz): as many as hold
// all but kModeTail of their summed variance. A source's error is one unknown of its own, so
// the patterns' covariance is sum_s dz_s dz_s^T = U S^2 U^T, and U S carries it in fewer rows.
constexpr double kModeTail = 1e-4;
std::vector<std::vector<double>> principal_modes(const std::vector<std::vector<double>>& dz) {
  std::vector<const std::vector<double>*> used;
  for (const auto& d : dz)
    if (!d.empty() && std::any_of(d.begin(), d.end(), [](double v) { return v != 0; })) used.push_back(&d);
  if (used.empty()) return {};
  const Eigen::Index n = Eigen::Index(used.front()->size());
  Eigen::MatrixXd P(n, Eigen::Index(used.size()));
  for (std::size_t c = 0; c < used.size(); ++c) P.col(Eigen::Index(c)) = Eigen::Map<const Eigen::VectorXd>(used[c]->data(), n);
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(P, Eigen::ComputeThinU);
  const Eigen::VectorXd s2 = svd.singularValues().array().square();
  double tail = s2.sum();
  std::vector<std::vector<double>> modes;
  for (Eigen::Index j = 0; j < s2.size() && tail > kModeTail * s2.sum(); ++j) {
    const Eigen::VectorXd m = svd.matrixU().col(j) * std::sqrt(s2[j]);
    modes.emplace_back(m.data(), m.data() + n);
    tail -= s2[j];
  }
  return modes;
}

}  // namespace

void add_uncertainty(const RecordingInfo& info, const UncertaintyInput& in, ProcessResult& res) {
  const std::size_t R = info.num_receivers();
  Trajectory& tr = res.trajectory;
  const std::size_t M = tr.size();
  if (res.iq.size() != R || in.rest_iq.size() != R || R > kMaxReceivers || M == 0) return;
  Scene scene = info.scene;
  if (res.bed_index > 0) scene.bed_refractive_index = res.bed_index * scene.refractive_index;
  const BedModel bed = BedModel::from_scene(scene);
  const double lambda = wavelength_m(info.carrier_frequency_hz, info.scene);
  const Vec3 r0 = info.scene.initial_position_m;
  std::vector<ReceiverErrors> rx;
  std::vector<double> rest_path(R), rest_range2(R);
  for (std::size_t k = 0; k < R; ++k) {
    const double noise = 1 / std::sqrt(2 * in.snr[k] * double(std::max<std::size_t>(in.rest_samples, 1)));
    rest_range2[k] = (r0 - info.geometry.tx).norm() * (r0 - info.geometry.rx[k]).norm();
    rx.emplace_back(res.iq[k], in.rest_iq[k], in.rest_time_s, noise, lambda, rest_range2[k]);
    rest_path[k] = bistatic_path(r0, info.geometry.tx, info.geometry.rx[k], bed);
  }
  // Each source's height error over the impact fit's window and the penetration, for the
  // fits' responses.
  const bool fitted = res.impact.speed_source == "fit";
  const auto [w0, w1] = pattern_span(tr, res.impact, fitted);
  std::vector<std::vector<double>> dz(R * kSources + kCommon, std::vector<double>(w1 - w0));
  tr.position_sigma_m.assign(M, Vec3::Zero());
  Jacobian H(Eigen::Index(R), 3);
  Eigen::Matrix<double, Eigen::Dynamic, kSources, 0, kMaxReceivers, kSources> E(Eigen::Index(R), kSources);
  std::vector<double> range2(R), model(R), r2(M), noise2(M);
  // What the residuals hold, what the noise and the sources leave in them, summed over the samples [m^2 per path].
  double residual2 = 0, explained2 = 0, noise_only2 = 0;
  std::vector<Vec3> gain2(M);  // sum over the receivers of G_k^2: a path error common to all in position
  const double unknowns = in.z_only ? 1.0 : 3.0;
  for (std::size_t j = 0; j < M; ++j) {
    jacobian(info.geometry, bed, tr.position_m[j], H, model, range2);
    const auto G = response(H, in.z_only);
    Vec3 var = Vec3::Zero();
    gain2[j].setZero();
    r2[j] = noise2[j] = 0;
    for (std::size_t k = 0; k < R; ++k) {
      const Vec3 gk = G.col(Eigen::Index(k));
      gain2[j] += gk.cwiseAbs2();
      // The noise is the rest's; the signal falls as 1 / (r_tx r_rx) away from the antennas.
      const double noise = in.path_sigma_m[k] * range2[k] / rest_range2[k];
      var += gk.cwiseAbs2() * noise * noise;
      r2[j] += std::pow(tr.path_m[j * R + k] - model[k], 2) / double(R);
      noise2[j] += noise * noise * (double(R) - unknowns) / double(R) / double(R);
      const auto& e = rx[k].at(tr.time_s[j], tr.path_m[j * R + k] - rest_path[k], range2[k]);
      for (std::size_t s = 0; s < kSources; ++s) {
        if (s != kMisfit) var += gk.cwiseAbs2() * e[s] * e[s];
        if (j >= w0 && j < w1) dz[k * kSources + s][j - w0] = gk.z() * e[s];
        E(Eigen::Index(k), Eigen::Index(s)) = e[s];
      }
    }
    // What the sources leave in the residuals (the part of each the locate does not absorb):
    // the misfit they explain, counted with the noise's.
    E.col(kNoise).setZero(), E.col(kMisfit).setZero();
    const double left2 = ((E - H * (G * E)).colwise().squaredNorm()).sum() / double(R);
    residual2 += r2[j], noise_only2 += noise2[j];
    noise2[j] += left2, explained2 += left2;
    if (in.drift) {  // x, y off by the line's velocity error at 1 sigma: z takes what the paths then say
      const double n2 = H.col(2).squaredNorm(), t = std::clamp(tr.time_s[j], in.drift->start_s, in.drift->stop_s);
      for (int a = 0; a < 2; ++a) {
        const double e = n2 > 0 ? -H.col(2).dot(H.col(a)) / n2 * in.drift->sigma_mps[a] * (t - in.drift->start_s) : 0.0;
        var.z() += e * e;
        if (j >= w0 && j < w1) dz[R * kSources + kDriftLine + std::size_t(a)][j - w0] = e;
      }
    }
    const Vec3 dp = carrier_error(G, model, in.carrier_sigma_per_s * (tr.time_s[j] - in.carrier_ref_time_s));
    var += dp.cwiseAbs2();
    if (j >= w0 && j < w1) dz[R * kSources + kCarrier][j - w0] = dp.z();
    tr.position_sigma_m[j] = var;
  }
  // A distortion the model does not describe (an echo, crosstalk, wandering offsets) shows in
  // the residuals only in part: of an error of s per path, R - unknowns parts in R are left in
  // the residuals, the rest moved the position; so each sample's position takes the local
  // misfit times R / (R - unknowns) per path. Over a window of the smoothing's length x 5.
  const std::vector<double> m2 = local_misfit2(r2, noise2, 5 * in.independent);
  const double excess2 = unexplained_misfit2(residual2 / double(M), explained2 / double(M), noise_only2 / double(M),
                                             double(M) / double(in.independent) * (double(R) - unknowns));
  for (std::size_t k = 0; k < R; ++k) {
    res.iq[k].rest_path_sigma_m = rx[k].rest_sigma_m(std::sqrt(excess2));
    for (std::size_t j = 0; j < w1 - w0; ++j) dz[k * kSources + kMisfit][j] *= std::sqrt(excess2);
  }
  for (std::size_t j = 0; j < M; ++j) {
    Vec3& v = tr.position_sigma_m[j];
    v += gain2[j] * excess2;
    if (double(R) > unknowns) v += gain2[j] * m2[j] * double(R) / (double(R) - unknowns);
    v = v.cwiseSqrt();
    if (in.z_only) v.head<2>().setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  tr.z_error_first = w0;
  tr.z_error_modes_m = principal_modes(dz);
  ImpactResult& im = res.impact;
  if (!fitted) return;
  double v2 = 0;
  for (const auto& d : dz) v2 += std::pow(impact_speed_response(tr, im, info.scene, in.independent, in.impact, d, w0), 2);
  im.speed_sigma_fit_mps = im.speed_sigma_mps;
  im.speed_sigma_from_rest_mps = std::sqrt(v2);
  im.speed_sigma_mps = std::hypot(im.speed_sigma_fit_mps, im.speed_sigma_from_rest_mps);
}

}  // namespace radar
