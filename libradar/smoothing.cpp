#include "libradar/smoothing.h"

#include <Eigen/Dense>
#include <cmath>

#include "libradar/errors.h"

namespace radar {

void SmoothingOptions::validate() const {
  require(window_s >= 0 && window_s <= 1, "smoothing.window_s", window_s, "in [0, 1] s");
  require(degree >= 1 && degree <= 6, "smoothing.degree", degree, "in [1, 6]");
}

// For samples at positions 0..len-1, rows w(at) such that sum_j w_j y_j is the fitted
// polynomial's deriv-th derivative at `at`: e(at) times the pseudo-inverse of the scaled
// Vandermonde matrix (computed once, by QR).
std::vector<std::vector<double>> SavitzkyGolay::weights(std::size_t len, const std::vector<double>& at, int degree,
                                                        int deriv) {
  const int p = std::min<int>(degree, int(len) - 1);
  const double c = 0.5 * (len - 1), s = std::max(1.0, c);
  Eigen::MatrixXd V(len, p + 1);
  for (std::size_t j = 0; j < len; ++j)
    for (int k = 0; k <= p; ++k) V(j, k) = std::pow((j - c) / s, k);
  const Eigen::MatrixXd pinv = V.colPivHouseholderQr().solve(Eigen::MatrixXd::Identity(len, len));
  std::vector<std::vector<double>> rows;
  for (double a : at) {
    Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(p + 1);
    const double x = (a - c) / s;
    for (int k = deriv; k <= p; ++k) {
      double f = 1;
      for (int m = 0; m < deriv; ++m) f *= (k - m);
      e[k] = f * std::pow(x, k - deriv) / std::pow(s, deriv);
    }
    const Eigen::RowVectorXd w = e * pinv;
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
  for (std::size_t n = 0; n < count; ++n) {
    const double* w;
    const double* x;
    double sign = 1;
    bool reversed = false;
    if (n < half_) {
      w = edge_[n].data(), x = in;
    } else if (n + half_ >= count) {  // mirror of the leading edge; odd derivatives flip sign
      w = edge_[count - 1 - n].data(), x = in + (count - 1) * is, reversed = true;
      sign = (deriv_ % 2) ? -1 : 1;
    } else {
      w = centre_.data(), x = in + (n - half_) * is;
    }
    double acc = 0;
    if (!reversed)
      for (std::size_t j = 0; j < len; ++j) acc += w[j] * x[j * is];
    else
      for (std::size_t j = 0; j < len; ++j) acc += w[j] * *(x - j * is);
    out[n * os] = sign * acc;
  }
}

}  // namespace radar
