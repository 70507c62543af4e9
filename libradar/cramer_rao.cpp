#include "libradar/cramer_rao.h"

#include <Eigen/Dense>
#include <cmath>

namespace radar {

CramerRaoBound cramer_rao(const Geometry& g, const Vec3& p, const std::vector<double>& snr, double lambda) {
  CramerRaoBound b;
  const Eigen::Index R = Eigen::Index(g.rx.size());
  Eigen::MatrixXd Hw(R, 3);  // rows scaled by 1 / sigma_d: the Fisher information is Hw^T Hw
  const Vec3 ut = (p - g.tx).normalized();
  for (Eigen::Index k = 0; k < R; ++k) {
    const double sd = lambda / (2 * M_PI) / std::sqrt(2 * snr[k]);
    b.path_sigma_m.push_back(sd);
    Hw.row(k) = (ut + (p - g.rx[k]).normalized()).transpose() / sd;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Hw, Eigen::ComputeFullV);
  const auto& s = svd.singularValues();
  if (s.size() == 3 && s[2] > 1e-12 * s[0]) {  // (V S^-2 V^T), by SVD: no normal equations
    const Eigen::Matrix3d V = svd.matrixV();
    b.position_cov = V * s.cwiseInverse().cwiseAbs2().asDiagonal() * V.transpose();
    b.z_sigma_free_m = std::sqrt(b.position_cov(2, 2));
  }
  const double fz = Hw.col(2).squaredNorm();
  if (fz > 0) b.z_sigma_vertical_m = 1 / std::sqrt(fz);
  return b;
}

double impact_speed_bound(double sigma_z, double fs, double window_s, double v_end, double speed, double g) {
  const double n = std::floor(window_s * fs) + 1;
  if (!(n >= 2) || !(speed > 0) || !(sigma_z > 0)) return NAN;
  // Sums of tau^0, tau^1, tau^2 over tau = -j / fs, j = 0 .. n-1, in closed form.
  const double s1 = -(n - 1) * n / 2 / fs, s2 = (n - 1) * n * (2 * n - 1) / 6 / (fs * fs);
  Eigen::Matrix2d info;
  info << n, s1, s1, s2;
  const Eigen::Vector2d J(g / speed, v_end / speed);  // d speed / d(z, v) at t_end
  return sigma_z * std::sqrt(J.dot(info.ldlt().solve(J)));
}

}  // namespace radar
