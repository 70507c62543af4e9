#include "libradar/smoothing.h"

#include <Eigen/Dense>
#include <fftw3.h>

#include <cmath>
#include <complex>
#include <mutex>

#include "libradar/errors.h"
#include "libradar/iq_decimator.h"  // fftw_planner_mutex

namespace radar {
void SmoothingOptions::validate() const {
  require(window_s >= 0 && window_s <= 1, "smoothing.window_s", window_s, "in [0, 1] s");
  require(degree >= 1 && degree <= 6, "smoothing.degree", degree, "in [1, 6]");
}

// For samples at positions 0..len-1, rows w(at) such that sum_j w_j y_j is the fitted
// polynomial's deriv-th derivative at `at`: e(at) times the pseudo-inverse of the scaled
// Vandermonde matrix V = Q R (thin QR, computed once), i.e. w = Q R^-T e.
std::vector<std::vector<double>> SavitzkyGolay::weights(std::size_t len, const std::vector<double>& at, int degree,
                                                        int deriv) {
  const int p = std::min<int>(degree, int(len) - 1);
  const double c = 0.5 * (len - 1), s = std::max(1.0, c);
  Eigen::MatrixXd V(len, p + 1);
  for (std::size_t j = 0; j < len; ++j)
    for (int k = 0; k <= p; ++k) V(j, k) = std::pow((j - c) / s, k);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(V);
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(Eigen::Index(len), p + 1);
  const auto R = qr.matrixQR().topLeftCorner(p + 1, p + 1).triangularView<Eigen::Upper>();
  std::vector<std::vector<double>> rows;
  for (double a : at) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(p + 1);
    const double x = (a - c) / s;
    for (int k = deriv; k <= p; ++k) {
      double f = 1;
      for (int m = 0; m < deriv; ++m) f *= (k - m);
      e[k] = f * std::pow(x, k - deriv) / std::pow(s, deriv);
    }
    const Eigen::VectorXd w = Q * R.transpose().solve(e);
    rows.emplace_back(w.data(), w.data() + len);
  }
  return rows;
}

SavitzkyGolay::SavitzkyGolay(std::size_t half, int degree, int deriv) : half_(half), degree_(degree), deriv_(deriv) {
  std::vector<double> at(half + 1);
  for (std::size_t m = 0; m <= half; ++m) at[m] = double(m);
  edge_ = weights(2 * half + 1, at, degree, deriv);
  centre_ = edge_.back();
  edge_.pop_back();
}

double SavitzkyGolay::noise_gain() const {
  double s2 = 0;
  for (double w : centre_) s2 += w * w;
  return std::sqrt(s2);
}

void SavitzkyGolay::apply(const double* in, std::size_t count, std::size_t is, double* out, std::size_t os) const {
  const std::size_t len = 2 * half_ + 1;
  if (count < len) {  // too short for the window: one fit over everything
    std::vector<double> at(count);
    for (std::size_t n = 0; n < count; ++n) at[n] = double(n);
    const auto rows = weights(count, at, degree_, deriv_);
    for (std::size_t n = 0; n < count; ++n) {
      double acc = 0;
      for (std::size_t j = 0; j < count; ++j) acc += rows[n][j] * in[j * is];
      out[n * os] = acc;
    }
    return;
  }
  for (std::size_t n = 0; n < half_; ++n) {  // the ends: off-centre fits
    double a = 0, b = 0;
    for (std::size_t j = 0; j < len; ++j) {
      a += edge_[n][j] * in[j * is];
      b += edge_[n][j] * in[(count - 1 - j) * is];  // mirror; odd derivatives flip sign
    }
    out[n * os] = a;
    out[(count - 1 - n) * os] = (deriv_ % 2 ? -b : b);
  }
  centre_fft(in, count, is, out, os);
}

// The centred part as one convolution by overlap-save (FFTW): O(log len) per sample instead
// of O(len). A constant is taken out of each block first, so the FFT's rounding is relative
// to the signal's variation (micrometres of path), not its size (metres).
void SavitzkyGolay::centre_fft(const double* in, std::size_t count, std::size_t is, double* out,
                               std::size_t os) const {
  const std::size_t len = 2 * half_ + 1;
  std::size_t L = 256;
  while (L < 4 * len) L *= 2;
  const std::size_t step = L - len + 1, nc = L / 2 + 1;
  double* x = fftw_alloc_real(L);
  fftw_complex* X = fftw_alloc_complex(nc);
  fftw_plan fwd, inv;
  {
    const std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    fwd = fftw_plan_dft_r2c_1d(int(L), x, X, FFTW_ESTIMATE);
    inv = fftw_plan_dft_c2r_1d(int(L), X, x, FFTW_ESTIMATE);
  }
  std::vector<std::complex<double>> K(nc);  // spectrum of the flipped weights, scaled by 1/L
  std::fill(x, x + L, 0.0);
  for (std::size_t j = 0; j < len; ++j) x[j] = centre_[len - 1 - j] / double(L);
  fftw_execute(fwd);
  for (std::size_t k = 0; k < nc; ++k) K[k] = {X[k][0], X[k][1]};
  double wsum = 0;
  for (double w : centre_) wsum += w;
  // Output n (half <= n < count - half) is full-convolution index n + half; block b covers
  // input [s, s + L) with s = b * step and yields indices s + len - 1 ... s + L - 1.
  for (std::size_t s = 0; s + len <= count; s += step) {
    const double c = in[s * is];
    const std::size_t avail = std::min(L, count - s);
    for (std::size_t j = 0; j < L; ++j) x[j] = j < avail ? in[(s + j) * is] - c : 0.0;
    fftw_execute(fwd);
    for (std::size_t k = 0; k < nc; ++k) {
      const std::complex<double> v = std::complex<double>(X[k][0], X[k][1]) * K[k];
      X[k][0] = v.real(), X[k][1] = v.imag();
    }
    fftw_execute(inv);
    for (std::size_t m = len - 1; m < avail; ++m) out[(s + m - half_) * os] = x[m] + c * wsum;
  }
  {
    const std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    fftw_destroy_plan(fwd);
    fftw_destroy_plan(inv);
  }
  fftw_free(x);
  fftw_free(X);
}

DecimatingSmoother::DecimatingSmoother(std::size_t half, int degree, std::size_t decimation, std::size_t max_block)
    : sg_(half, degree), dec_(decimation), max_block_(max_block) {
  if (decimation < 1) throw ConfigError("smoothing decimation = 0: must be >= 1");
  buf_.reserve(2 * half + 1 + max_block);
}

void DecimatingSmoother::reset() {
  buf_.clear();
  base_ = next_ = 0;
}

double DecimatingSmoother::dot(const std::vector<double>& w, std::size_t first) const {
  const Eigen::Index n = Eigen::Index(w.size());  // Eigen's dot is vectorised (several partial sums)
  return Eigen::Map<const Eigen::VectorXd>(w.data(), n).dot(Eigen::Map<const Eigen::VectorXd>(&buf_[first - base_], n));
}

std::size_t DecimatingSmoother::process(const double* in, std::size_t count, std::size_t is, double* out) {
  if (count > max_block_) throw ConfigError("smoothing block of " + std::to_string(count) + " samples: above max_block");
  const std::size_t h = sg_.half_, len = 2 * h + 1;
  for (std::size_t n = 0; n < count; ++n) buf_.push_back(in[n * is]);
  const std::size_t total = base_ + buf_.size();
  std::size_t m = 0;
  if (total < len) return 0;  // the start's off-centre fits need a whole window
  for (; next_ < h; next_ += dec_) out[m++] = dot(sg_.edge_[next_], 0);
  for (; next_ + h < total; next_ += dec_) out[m++] = dot(sg_.centre_, next_ - h);
  // Keep what later outputs need: the last window (the next centred output and the end's fits lie in it).
  const std::size_t keep_from = total >= len ? total - len : 0;
  if (keep_from > base_) {
    buf_.erase(buf_.begin(), buf_.begin() + std::ptrdiff_t(keep_from - base_));
    base_ = keep_from;
  }
  return m;
}

std::size_t DecimatingSmoother::finish(double* out) {
  const std::size_t h = sg_.half_, len = 2 * h + 1, total = base_ + buf_.size();
  std::size_t m = 0;
  if (total == 0) return 0;
  if (total < len) {  // the whole stream is shorter than one window: one fit over all of it
    std::vector<double> at;
    for (; next_ < total; next_ += dec_) at.push_back(double(next_));
    for (const auto& w : SavitzkyGolay::weights(total, at, sg_.degree_, 0)) out[m++] = dot(w, 0);
    return m;
  }
  for (; next_ < total; next_ += dec_) {  // the end's off-centre fits, mirrored
    const auto& w = sg_.edge_[total - 1 - next_];
    const double* x = buf_.data() + (total - 1 - base_);
    double acc = 0;
    for (std::size_t j = 0; j < len; ++j) acc += w[j] * x[-std::ptrdiff_t(j)];
    out[m++] = acc;
  }
  return m;
}

}  // namespace radar
