#include "libradar/phase/smoothing.h"

#include <Eigen/Dense>
#include <fftw3.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>

#include "libradar/base/errors.h"
#include "libradar/base/fftw.h"
#include "libradar/base/simd.h"

namespace radar {
namespace {
// Up to this window the centred part is summed directly: cheaper than planning and running
// the FFTs (the velocity's 21-output window; the paths' 401-sample one goes by FFT).
constexpr std::size_t kDirectMaxLen = 64;
// Block moments per sample at most (the filter's degree + 1): the moments kernel is
// compiled for each count up to it.
constexpr std::size_t kMaxMoments = 7;
}  // namespace

const std::vector<Field<SmoothingOptions>>& SmoothingOptions::fields() {
  using O = SmoothingOptions;
  static const std::vector<Field<O>> f = {
      number("window_s", &O::window_s, 0, 1, "s", "path smoothing window (Savitzky-Golay), 0 = none"),
      number("degree", &O::degree, 1, 6, "", "the smoothing polynomial's degree")};
  return f;
}

void SmoothingOptions::validate() const { validate_fields(*this, fields(), "smoothing"); }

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
  if (len > kDirectMaxLen) return centre_fft(in, count, is, out, os);
  for (std::size_t n = half_; n + half_ < count; ++n) {  // short windows: summed directly, no plans
    double acc = 0;
    for (std::size_t j = 0; j < len; ++j) acc += centre_[j] * in[(n - half_ + j) * is];
    out[n * os] = acc;
  }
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
    const auto lock = fftw_planner_lock();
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
    const auto lock = fftw_planner_lock();
    fftw_destroy_plan(fwd);
    fftw_destroy_plan(inv);
  }
  fftw_free(x);
  fftw_free(X);
}

DecimatingSmoother::DecimatingSmoother(std::size_t half, int degree, std::size_t decimation, std::size_t max_block)
    : DecimatingSmoother(SavitzkyGolay(half, degree), decimation, max_block) {}

DecimatingSmoother::DecimatingSmoother(const SavitzkyGolay& sg, std::size_t decimation, std::size_t max_block)
    : sg_(sg), dec_(decimation), max_block_(max_block) {
  if (decimation < 1) throw ConfigError("smoothing decimation = 0: must be >= 1");
  assert(sg.deriv_ == 0);  // the end's mirrored fits would need the derivative's sign flip
  const std::size_t len = 2 * sg.half_ + 1, D = decimation, p1 = std::size_t(sg.degree_) + 1;
  buf_.assign(len + max_block, 0.0);
  if (D < 2 * p1 || len < D || p1 > kMaxMoments) return;  // the moments would cost more than they save
  Eigen::MatrixXd P(D, p1);
  for (std::size_t u = 0; u < D; ++u)
    for (std::size_t i = 0; i < p1; ++i) P(Eigen::Index(u), Eigen::Index(i)) = std::pow(double(u) / double(D), double(i));
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(P);
  const std::size_t blocks = len / D;
  double worst = 0, scale = 0;
  for (std::size_t b = 0; b < blocks; ++b) {
    const Eigen::Map<const Eigen::VectorXd> w(&sg_.centre_[b * D], Eigen::Index(D));
    const Eigen::VectorXd beta = qr.solve(w);
    worst = std::max(worst, (P * beta - w).cwiseAbs().maxCoeff());
    scale = std::max(scale, w.cwiseAbs().maxCoeff());
    beta_.insert(beta_.end(), beta.data(), beta.data() + p1);
  }
  // The weights are a degree-p polynomial, so the fit is exact to rounding; if it were not,
  // the moments would change the filter: keep the direct sums.
  if (worst > 1e-10 * scale) {
    beta_.clear();
    return;
  }
  p1_ = p1, blocks_ = blocks, shift_ = sg.half_ % D;
  powers_.assign(P.data(), P.data() + P.size());  // column-major: each power contiguous
  moments_.reserve((len + max_block) / D * p1 + p1);
  reset();
}

void DecimatingSmoother::reset() {
  held_ = base_ = next_ = 0;
  moments_.clear();
  mbase_ = mnext_ = shift_ > 0;  // block 0 would start before the stream
}

namespace {
// The blocks' moments and the windows' sums with SIMD lanes (simd.h): the same results with
// AVX2 or without, bit for bit. The moments of a block in one pass over its samples, for a
// moment count P fixed at compile time.
template <class V, std::size_t P = 1>
RADAR_LANES void moments_lanes(const double* x, std::size_t blocks, std::size_t D, std::size_t p1,
                               const double* powers, double* out) {
  if constexpr (P < kMaxMoments)
    if (p1 != P) return moments_lanes<V, P + 1>(x, blocks, D, p1, powers, out);
  for (std::size_t b = 0; b < blocks; ++b) simd::dots<V, P>(powers, D, x + b * D, D, out + b * P);
}
RADAR_AVX2 void moments_avx2(const double* x, std::size_t blocks, std::size_t D, std::size_t p1, const double* powers,
                             double* out) {
  moments_lanes<simd::V4>(x, blocks, D, p1, powers, out);
}
// Outputs one block apart, so each window's moments start p1 further on and its last,
// partial block's samples D further (weights `tail`, n_tail of them).
template <class V>
RADAR_LANES void window_sums(const double* beta, const double* moments, std::size_t n_beta, std::size_t p1,
                             const double* tail, std::size_t n_tail, const double* x, std::size_t D, std::size_t count,
                             double* out) {
  for (std::size_t o = 0; o < count; ++o, moments += p1, x += D) {
    double y = simd::dot<V>(beta, moments, n_beta);
    for (std::size_t t = 0; t < n_tail; ++t) y += tail[t] * x[t];
    out[o] = y;
  }
}
RADAR_AVX2 void window_sums_avx2(const double* beta, const double* moments, std::size_t n_beta, std::size_t p1,
                                 const double* tail, std::size_t n_tail, const double* x, std::size_t D,
                                 std::size_t count, double* out) {
  window_sums<simd::V4>(beta, moments, n_beta, p1, tail, n_tail, x, D, count, out);
}
}  // namespace

void DecimatingSmoother::add_moments(std::size_t total) {
  const std::size_t D = dec_, end = (total + shift_) / D;  // blocks before `end` are complete
  if (end <= mnext_) return;
  const double* x = &buf_[mnext_ * D - shift_ - base_];
  const std::size_t nb = end - mnext_, have = moments_.size();
  moments_.resize(have + nb * p1_);
  if (simd::has_avx2())
    moments_avx2(x, nb, D, p1_, powers_.data(), &moments_[have]);
  else
    moments_lanes<simd::V2>(x, nb, D, p1_, powers_.data(), &moments_[have]);
  mnext_ = end;
}

std::size_t DecimatingSmoother::centred(std::size_t total, double* out) {
  const std::size_t h = sg_.half_, len = 2 * h + 1;
  const std::size_t count = next_ + h < total ? (total - h - next_ + dec_ - 1) / dec_ : 0;
  if (!p1_) {
    for (std::size_t o = 0; o < count; ++o) out[o] = dot(sg_.centre_, next_ + o * dec_ - h);
  } else if (count) {
    const std::size_t first = next_ - h, k0 = (first + shift_) / dec_, whole = blocks_ * dec_;
    const double* m = &moments_[(k0 - mbase_) * p1_];
    const double* x = &buf_[first + whole - base_];
    (simd::has_avx2() ? window_sums_avx2 : window_sums<simd::V2>)(beta_.data(), m, blocks_ * p1_, p1_,
                                                                   &sg_.centre_[whole], len - whole, x, dec_, count, out);
  }
  next_ += count * dec_;
  return count;
}

double DecimatingSmoother::dot(const std::vector<double>& w, std::size_t first) const {
  const Eigen::Index n = Eigen::Index(w.size());  // Eigen's dot is vectorised (several partial sums)
  return Eigen::Map<const Eigen::VectorXd>(w.data(), n).dot(Eigen::Map<const Eigen::VectorXd>(&buf_[first - base_], n));
}

std::size_t DecimatingSmoother::process(const double* in, std::size_t count, std::size_t is, double* out) {
  double* x = input(count);
  for (std::size_t n = 0; n < count; ++n) x[n] = in[n * is];
  return commit(count, out);
}

double* DecimatingSmoother::input(std::size_t count) {
  if (count > max_block_) throw ConfigError("smoothing block of " + std::to_string(count) + " samples: above max_block");
  return buf_.data() + held_;
}

std::size_t DecimatingSmoother::commit(std::size_t count, double* out) {
  const std::size_t h = sg_.half_, len = 2 * h + 1;
  held_ += count;
  assert(held_ <= buf_.size());  // count <= max_block, and at most a window is held between blocks
  const std::size_t total = base_ + held_;
  if (p1_) add_moments(total);
  std::size_t m = 0;
  if (total < len) return 0;  // the start's off-centre fits need a whole window
  for (; next_ < h; next_ += dec_) out[m++] = dot(sg_.edge_[next_], 0);
  m += centred(total, out + m);
  // Keep what later outputs need: the last window (the next centred output and the end's fits lie in it).
  const std::size_t keep_from = total - len;
  if (keep_from > base_) {
    const std::size_t drop = keep_from - base_;
    std::copy(buf_.begin() + std::ptrdiff_t(drop), buf_.begin() + std::ptrdiff_t(held_), buf_.begin());
    held_ -= drop, base_ = keep_from;
  }
  const std::size_t first_needed = (keep_from + shift_ + dec_ - 1) / dec_;  // first block starting in the buffer
  if (p1_ && first_needed > mbase_) {
    const std::size_t drop = std::min(first_needed, mnext_) - mbase_;
    moments_.erase(moments_.begin(), moments_.begin() + std::ptrdiff_t(drop * p1_));
    mbase_ += drop;
  }
  return m;
}

std::size_t DecimatingSmoother::finish(double* out) {
  const std::size_t h = sg_.half_, len = 2 * h + 1, total = base_ + held_;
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
