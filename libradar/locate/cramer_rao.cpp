#include "libradar/locate/cramer_rao.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>

namespace radar {

CramerRaoBound cramer_rao(const Geometry& g, const Vec3& p, const std::vector<double>& snr, double lambda,
                          double plane_azimuth_rad, const BedModel& bed) {
  CramerRaoBound b;
  const Eigen::Index R = Eigen::Index(g.rx.size());
  Eigen::MatrixXd Hw(R, 3);  // rows scaled by 1 / sigma_d: the Fisher information is Hw^T Hw
  visit_paths(g, bed, p, [&](std::size_t k, double, const Vec3& grad, double) {
    const double sd = lambda / (2 * M_PI) / std::sqrt(2 * snr[k]);
    b.path_sigma_m.push_back(sd);
    Hw.row(Eigen::Index(k)) = grad.transpose() / sd;
  });
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Hw, Eigen::ComputeFullV);
  const auto& s = svd.singularValues();
  if (s.size() == 3 && s[2] > 1e-12 * s[0]) {  // (V S^-2 V^T), by SVD: no normal equations
    const Eigen::Matrix3d V = svd.matrixV();
    b.position_cov = V * s.cwiseInverse().cwiseAbs2().asDiagonal() * V.transpose();
    b.z_sigma_free_m = std::sqrt(b.position_cov(2, 2));
  }
  const double fz = Hw.col(2).squaredNorm();
  if (fz > 0) b.z_sigma_vertical_m = 1 / std::sqrt(fz);
  if (std::isfinite(plane_azimuth_rad)) {  // the plane's two columns, by SVD as above
    Eigen::MatrixXd Hp(R, 2);
    Hp.col(0) = Hw * Vec3(std::cos(plane_azimuth_rad), std::sin(plane_azimuth_rad), 0);
    Hp.col(1) = Hw.col(2);
    const Eigen::JacobiSVD<Eigen::MatrixXd> sp(Hp, Eigen::ComputeFullV);
    const auto& q = sp.singularValues();
    if (q[1] > 1e-12 * q[0]) {
      const Eigen::Matrix2d V = sp.matrixV();
      b.z_sigma_planar_m = std::sqrt((V * q.cwiseInverse().cwiseAbs2().asDiagonal() * V.transpose())(1, 1));
    }
  }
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

std::string poorly_determined(const Eigen::Matrix3d& cov, double scale, double max_ratio) {
  if (!cov.allFinite()) return "the geometry does not determine x, y, z at all (rank-deficient Jacobian)";
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d l = eig.eigenvalues().cwiseMax(0.0);  // ascending
  if (l[0] > 0 && std::sqrt(l[2] / l[0]) <= max_ratio) return "";
  Eigen::Vector3d w = eig.eigenvectors().col(2);
  Eigen::Index i;
  w.cwiseAbs().maxCoeff(&i);
  if (w[i] < 0) w = -w;  // the sign that makes the dominant axis positive
  return fmt::format("x is determined to {:.2g} mm, y to {:.2g} mm, z to {:.2g} mm; worst along "
                     "({:.2f}, {:.2f}, {:.2f}): {:.2g} mm",
                     1e3 * scale * std::sqrt(cov(0, 0)), 1e3 * scale * std::sqrt(cov(1, 1)),
                     1e3 * scale * std::sqrt(cov(2, 2)), w.x(), w.y(), w.z(), 1e3 * scale * std::sqrt(l[2]));
}

}  // namespace radar
