#include "libradar/locate/slip_detect.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "libradar/base/errors.h"

namespace radar {
namespace {

constexpr std::size_t kMaxRx = 16;
using Jac = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxRx, 3>;
using SqMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxRx, kMaxRx>;
using Pinv = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxRx>;

// c with Q(c) = 0.5 erfc(c / sqrt 2) = q, by bisection (Q is monotone; 60 halvings of [0, 40]).
double upper_quantile(double q) {
  double lo = 0, hi = 40;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

LocateOptions locate_options(const SlipDetectOptions& o) {
  LocateOptions lo;
  lo.max_iterations = o.max_iterations;
  return lo;
}

// The options valid and 4 to 16 receivers, before the locator is built.
const Geometry& checked(const Geometry& g, const SlipDetectOptions& o) {
  o.validate();
  if (g.rx.size() < 4)
    throw ConfigError(fmt::format("slip detection needs at least 4 receivers (R - 3 redundant paths); the geometry has "
                                  "{}: cycle slips cannot be detected",
                                  g.rx.size()));
  if (g.rx.size() > kMaxRx)
    throw ConfigError(fmt::format("slip detection: at most {} receivers, the geometry has {}", kMaxRx, g.rx.size()));
  return g;
}

}  // namespace

void SlipDetectOptions::validate() const {
  require(wavelength_m > 0 && wavelength_m <= 1, "slip.wavelength_m", wavelength_m, "in (0, 1] m");
  require(noise_sigma_m > 0 && noise_sigma_m <= wavelength_m / 20, "slip.noise_sigma_m", noise_sigma_m,
          fmt::format("in (0, wavelength_m / 20 = {:.4g}] m", wavelength_m / 20));
  require(window >= 2 && window <= 4096, "slip.window", window, "in [2, 4096] samples");
  require(false_alarm_per_sample >= 1e-15 && false_alarm_per_sample <= 1e-3, "slip.false_alarm_per_sample",
          false_alarm_per_sample, "in [1e-15, 1e-3]");
  require(min_redundancy > 0 && min_redundancy < 1, "slip.min_redundancy", min_redundancy, "in (0, 1)");
  require(max_iterations >= 1 && max_iterations <= 200, "slip.max_iterations", max_iterations, "in [1, 200]");
}

std::string SlipSummary::brief() const {
  std::string s = fmt::format("{} samples, {} slips corrected, {} unidentified (threshold {:.2f} sigma)", samples,
                              corrected, unidentified, threshold_sigma);
  for (const auto& e : slips)
    s += e.corrected ? fmt::format("; sample {}: receiver {} {:+d} cycle", e.sample, e.receiver, e.cycles)
                     : fmt::format("; sample {}: {}", e.sample, e.note);
  if (!undetectable_receivers.empty()) {
    std::string list;
    for (int k : undetectable_receivers) list += (list.empty() ? "" : ", ") + std::to_string(k);
    s += fmt::format("; receiver(s) {} not redundant at the start (P_kk below slip.min_redundancy): their slips "
                     "move the position, not the residual, and cannot be detected",
                     list);
  }
  return s;
}

SlipDetector::SlipDetector(const Geometry& g, const BedModel& bed, const SlipDetectOptions& opt)
    : geom_(checked(g, opt)), bed_(bed), opt_(opt), locator_(g, bed, locate_options(opt)) {
  r_ = g.rx.size();
  w_ = std::size_t(opt.window);
  cap_ = 4 * w_ + 2;
  path_.assign(cap_ * r_, 0.0);
  res_.assign(cap_ * r_, 0.0);
  z_.assign(cap_, 0.0);
  pos_.assign(cap_, Vec3::Zero());
  offset_.assign(r_, 0.0);
  scratch_.assign(r_ * r_ + r_, 0.0);
  sums_.assign(cap_ * r_, 0.0);
  lin_P_.assign(r_ * r_, 0.0);
  lin_pinv_.assign(3 * r_, 0.0);
  threshold_ = upper_quantile(opt.false_alarm_per_sample / (2.0 * double(r_)));
  sigma_delta_ = opt.noise_sigma_m * std::sqrt(2.0 / double(w_));
  reset(Vec3::Zero());
}

void SlipDetector::reset(const Vec3& start) {
  start_ = start;
  next_ = emitted_ = last_slip_ = quiet_until_ = 0;
  any_slip_ = false;
  res2_sum_ = 0;
  std::fill(offset_.begin(), offset_.end(), 0.0);
  sum_ = SlipSummary{};
  have_lin_ = false;
  std::fill_n(sums_.begin(), r_, 0.0);  // the sum before sample 0
  sum_.threshold_sigma = threshold_;
  linearise(start);
  for (std::size_t k = 0; k < r_; ++k)
    if (lin_P_[k * r_ + k] < opt_.min_redundancy) sum_.undetectable_receivers.push_back(int(k));
  sum_.message = sum_.brief();
}

// P changes with the position by |dp| / (the legs' length, >= 0.5 m): within
// kLinearisationReuse_m of where it was last computed it is right to 1 %, which moves z by 1 %
// of itself (the threshold is 6 sigma and more). The per-sample positions scatter by
// millimetres across the line of sight (the GDOP), so a tighter radius would recompute it
// every sample.
constexpr double kLinearisationReuse_m = 5e-3;  // 1 % of 0.5 m

void SlipDetector::linearise(const Vec3& p) const {
  if (have_lin_ && (p - lin_at_).norm() <= kLinearisationReuse_m) return;
  const std::size_t R = r_;
  Jac H(R, 3);
  visit_paths(geom_, bed_, p, [&](std::size_t k, double, const Vec3& grad, double) {
    H.row(Eigen::Index(k)) = grad.transpose();
  });
  const Eigen::ColPivHouseholderQR<Jac> qr(H);
  SqMat Q = qr.householderQ();
  const Eigen::Index rank = qr.rank();
  Eigen::Map<SqMat>(lin_P_.data(), R, R) = SqMat::Identity(R, R) - Q.leftCols(rank) * Q.leftCols(rank).transpose();
  lin_full_rank_ = rank == 3;
  if (lin_full_rank_) Eigen::Map<Pinv>(lin_pinv_.data(), 3, R) = qr.solve(SqMat::Identity(R, R));
  lin_at_ = p, have_lin_ = true;
}

// Error of the chord step, with kappa = 1/r_tx + 1/r_rx the legs' curvature, G = H^+ and
// rho <= 5 mm the distance to the linearisation: the step leaves the position off the
// least-squares one by |G| rho kappa |dp|, and P removes that to first order, leaving
// |P r - r*| <= (rho kappa)^2 |G| |dp|. For 1.4 m legs and a 1 mm step that is 0.1 um; for
// 0.45 m legs at most 5 um, a seventh of the statistic's sigma (35 um at 100 um of noise, W = 16).
bool SlipDetector::chord_step(const double* d, Vec3& p, double* r) const {
  constexpr double kMaxStep_m = 5e-3;  // beyond: a slip or a new start, solved in full
  // The error bound above is the legs' curvature in air: near the surface the bed's chords curve
  // far more, and kink where a leg crosses the rim or the point the surface.
  if (bed_.excess_index != 0.0) return false;
  linearise(p);
  if (!lin_full_rank_) return false;
  const std::size_t R = r_;
  double model[kMaxRx], e[kMaxRx];
  model_paths(geom_, bed_, p, model);
  for (std::size_t k = 0; k < R; ++k) e[k] = d[k] - model[k];
  const Vec3 dp = Eigen::Map<const Pinv>(lin_pinv_.data(), 3, R) * Eigen::Map<const Eigen::VectorXd>(e, Eigen::Index(R));
  if (!(dp.norm() <= kMaxStep_m)) return false;
  p += dp;
  model_paths(geom_, bed_, p, model);
  for (std::size_t k = 0; k < R; ++k) e[k] = d[k] - model[k];
  for (std::size_t k = 0; k < R; ++k) {
    double pe = 0;
    for (std::size_t l = 0; l < R; ++l) pe += lin_P_[k * R + l] * e[l];
    r[k] = pe;
  }
  return true;
}

void SlipDetector::locate(std::size_t j, Vec3& p) {
  const std::size_t s = slot(j), R = r_;
  const double* d = &path_[s * R];
  double* r = &res_[s * R];
  if (!chord_step(d, p, r)) {
    double res2, model[kMaxRx];
    int iterations;
    locator_.solve(d, p, res2, iterations);
    model_paths(geom_, bed_, p, model);
    for (std::size_t k = 0; k < R; ++k) r[k] = d[k] - model[k];
  }
  pos_[s] = p;
  const double* before = &sums_[s * R];
  double* after = &sums_[slot(j + 1) * R];
  for (std::size_t k = 0; k < R; ++k) after[k] = before[k] + r[k];
}

double SlipDetector::statistic(std::size_t c, double* delta, double* P) const {
  const std::size_t R = r_;
  const double *before = &sums_[slot(c - w_) * R], *mid = &sums_[slot(c) * R], *after = &sums_[slot(c + w_) * R];
  for (std::size_t k = 0; k < R; ++k) delta[k] = (after[k] - mid[k]) - (mid[k] - before[k]);
  for (std::size_t k = 0; k < R; ++k) delta[k] /= double(w_);
  linearise(pos_[slot(c - 1)]);
  std::copy_n(lin_P_.data(), R * R, P);
  double zmax = 0;
  for (std::size_t k = 0; k < R; ++k) {
    const double pkk = P[k * R + k];
    if (pkk < opt_.min_redundancy) continue;
    double pd = 0;
    for (std::size_t l = 0; l < R; ++l) pd += P[k * R + l] * delta[l];
    zmax = std::max(zmax, std::abs(pd) / (std::sqrt(pkk) * sigma_delta_));
  }
  return zmax;
}

void SlipDetector::hypotheses(std::size_t c, std::size_t m, const double* P, double& d1, int& k1, int& s1,
                              double& d2, int& k2, int& s2) const {
  const std::size_t R = r_;
  const double lam = opt_.wavelength_m, sigma_m = opt_.noise_sigma_m * std::sqrt(2.0 / double(m));
  double before[kMaxRx] = {0}, d[kMaxRx], model[kMaxRx];
  for (std::size_t j = c - m; j < c; ++j)
    for (std::size_t l = 0; l < R; ++l) before[l] += res_[slot(j) * R + l] / double(m);
  d1 = d2 = 1e300;
  k1 = k2 = -1;
  s1 = s2 = 0;
  for (std::size_t k = 0; k < R; ++k) {
    if (P[k * R + k] < opt_.min_redundancy) continue;
    for (int s : {1, -1}) {
      double after[kMaxRx] = {0};
      Vec3 p = pos_[slot(c - 1)];
      for (std::size_t j = c; j < c + m; ++j) {
        std::copy_n(&path_[slot(j) * R], R, d);
        d[k] -= s * lam;
        double res2;
        int iterations;
        locator_.solve(d, p, res2, iterations);
        model_paths(geom_, bed_, p, model);
        for (std::size_t l = 0; l < R; ++l) after[l] += (d[l] - model[l]) / double(m);
      }
      double dist = 0;
      for (std::size_t l = 0; l < R; ++l) dist += (after[l] - before[l]) * (after[l] - before[l]);
      dist = std::sqrt(dist) / sigma_m;
      if (dist < d1) {
        d2 = d1, k2 = k1, s2 = s1;
        d1 = dist, k1 = int(k), s1 = s;
      } else if (dist < d2) {
        d2 = dist, k2 = int(k), s2 = s;
      }
    }
  }
}

void SlipDetector::finalise(std::size_t c) {
  if (c < w_ || c + w_ > next_) return;  // no full window on one side: not testable
  const double zc = z_[slot(c)];
  if (!(zc > threshold_) || (any_slip_ && c <= quiet_until_)) return;
  // Non-maximum suppression within W either side, among candidates after the last slip.
  const std::size_t lo = std::max({c - std::min(c, w_), w_, any_slip_ ? last_slip_ + 1 : 0});
  for (std::size_t cc = lo; cc < c; ++cc)
    if (z_[slot(cc)] >= zc) return;
  for (std::size_t cc = c + 1; cc <= std::min(c + w_, next_ - w_); ++cc)
    if (z_[slot(cc)] > zc) return;

  const std::size_t R = r_;
  double* P = scratch_.data();
  double* delta = P + R * R;
  statistic(c, delta, P);
  SlipEvent ev;
  ev.sample = c;
  ev.statistic = zc;
  last_slip_ = c;
  any_slip_ = true;
  // Each hypothesis (k, s) is undone on the m samples after c, which are located again, and
  // the step left against the m before is measured. The true one leaves noise only
  // (|step| / sigma_m chi-distributed with R - 3 degrees of freedom) whatever the position's
  // jump; the others leave about lambda |P (e_k s - e_k' s')|. A second slip inside the
  // window matches no hypothesis: the windows are halved until one does (or m = 1).
  const double consistent = threshold_ + std::sqrt(double(R) - 3.0);
  int k1 = -1, s1 = 0, k2 = -1, s2 = 0;
  double d1 = 1e300, d2 = 1e300;
  for (std::size_t m = w_;; m /= 2) {
    hypotheses(c, m, P, d1, k1, s1, d2, k2, s2);
    if (k1 >= 0 && d1 <= consistent) break;
    if (m == 1) break;
  }
  double dnorm = 0;
  for (std::size_t l = 0; l < R; ++l) dnorm += delta[l] * delta[l];
  if (k1 < 0 || d1 > consistent) {
    ev.note = fmt::format("a step of {:.3g} m in the locate residual that no single slip explains", std::sqrt(dnorm));
  } else if (k2 >= 0 && d2 <= consistent) {
    ev.note = fmt::format("a slip, but receiver {} ({:+d}) and receiver {} ({:+d}) explain it equally in this "
                          "geometry: not identified",
                          k1, s1, k2, s2);
  } else {
    ev.receiver = k1;
    ev.cycles = s1;
    ev.corrected = true;
  }
  if (!ev.corrected) {  // the step stays in the residual: no new decision while it is in a window
    quiet_until_ = c + w_;
    ++sum_.unidentified;
    sum_.ok = false;
    sum_.slips.push_back(ev);
    return;
  }
  // Correct from c on, then locate the buffered samples again and recompute their z.
  const double fix = -s1 * opt_.wavelength_m;
  offset_[std::size_t(k1)] += fix;
  Vec3 p = pos_[slot(c - 1)];
  for (std::size_t j = c; j < next_; ++j) {
    path_[slot(j) * R + std::size_t(k1)] += fix;
    locate(j, p);
  }
  for (std::size_t cc = c + 1; cc + w_ <= next_; ++cc) z_[slot(cc)] = statistic(cc, delta, P);
  ++sum_.corrected;
  sum_.slips.push_back(ev);
}

void SlipDetector::emit(std::size_t j, double* out) {
  const double* d = &path_[slot(j) * r_];
  const double* r = &res_[slot(j) * r_];
  for (std::size_t k = 0; k < r_; ++k) {
    out[k] = d[k];
    res2_sum_ += r[k] * r[k];
  }
  ++emitted_;
  sum_.samples = emitted_;
  sum_.residual_rms_m = std::sqrt(res2_sum_ / double(emitted_ * r_));
}

std::size_t SlipDetector::process(const double* paths, std::size_t n, double* out) {
  std::size_t written = 0;
  double* P = scratch_.data();
  double* delta = P + r_ * r_;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = next_, s = slot(j);
    for (std::size_t k = 0; k < r_; ++k) path_[s * r_ + k] = paths[i * r_ + k] + offset_[k];
    Vec3 p = j ? pos_[slot(j - 1)] : start_;
    locate(j, p);
    ++next_;
    if (next_ >= 2 * w_) {
      const std::size_t cnew = next_ - w_;  // its after-window just completed
      z_[slot(cnew)] = statistic(cnew, delta, P);
      const std::size_t cf = next_ - 2 * w_;  // z known W either side of it
      finalise(cf);
      emit(cf, out + written * r_);
      ++written;
    }
  }
  sum_.message = sum_.brief();
  return written;
}

std::size_t SlipDetector::flush(double* out) {
  std::size_t written = 0;
  while (emitted_ < next_) {
    finalise(emitted_);
    emit(emitted_, out + written * r_);
    ++written;
  }
  sum_.message = sum_.brief();
  return written;
}

SlipSummary correct_slips(const Geometry& g, const BedModel& bed, const Vec3& start, double* paths, std::size_t n,
                          const SlipDetectOptions& opt) {
  SlipDetector det(g, bed, opt);
  det.reset(start);
  const std::size_t w = det.process(paths, n, paths);
  det.flush(paths + w * g.rx.size());
  return det.summary();
}

}  // namespace radar
