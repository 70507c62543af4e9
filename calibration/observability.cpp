#include "calibration/observability.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace radar::calib {

Eigen::MatrixXd scaled_triangle(const SparseRows& J, const Eigen::VectorXd& scale, const Eigen::MatrixXd& above) {
  constexpr int kChunk = 4096;
  const Eigen::Index n = J.num_cols;
  // 0 x n when there is nothing above: an empty `above` is 0 x 0, whose assignment to M's top
  // rows Eigen's size assertion refuses (seen in the sanitizer build, which keeps asserts).
  Eigen::MatrixXd R = above.size() ? above : Eigen::MatrixXd(0, n);
  for (int first = 0; first < J.num_rows; first += kChunk) {
    const int count = std::min(kChunk, J.num_rows - first);
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(R.rows() + count, n);
    M.topRows(R.rows()) = R;
    for (int i = 0; i < count; ++i)
      for (int p = J.rows[std::size_t(first + i)]; p < J.rows[std::size_t(first + i) + 1]; ++p) {
        const int c = J.cols[std::size_t(p)];
        M(R.rows() + i, c) = J.values[std::size_t(p)] / (scale(c) > 0 ? scale(c) : 1.0);
      }
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(M);
    const Eigen::Index k = std::min(M.rows(), n);
    R = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
  }
  return R;
}

Observability assess(const Eigen::MatrixXd& Rm, const Eigen::VectorXd& scale, double tolerance, double floor) {
  Observability o;
  const Eigen::Index n = scale.size();
  o.parameters = std::size_t(n);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Rm, Eigen::ComputeFullV);
  o.singular_values = svd.singularValues();
  const Eigen::MatrixXd& V = svd.matrixV();
  const double smax = o.singular_values.size() ? o.singular_values(0) : 0.0;
  Eigen::MatrixXd cov_s = Eigen::MatrixXd::Zero(n, n);
  std::vector<bool> touched(std::size_t(n), false);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double s = i < o.singular_values.size() ? o.singular_values(i) : 0.0;
    if (s > tolerance * smax && s > floor && s > 0) {
      ++o.rank;
      cov_s += V.col(i) * V.col(i).transpose() / (s * s);
    } else {
      o.null_directions.push_back(V.col(i));
      for (Eigen::Index j = 0; j < n; ++j)
        if (std::abs(V(j, i)) > 1e-3) touched[std::size_t(j)] = true;
    }
  }
  for (Eigen::Index j = 0; j < n; ++j)
    if (!(scale(j) > 0)) touched[std::size_t(j)] = true;
  o.covariance.resize(n, n);
  // Back to the parameters' units; an unscaled (zero) column is already marked undetermined.
  const Eigen::VectorXd unit = scale.unaryExpr([](double v) { return v > 0 ? v : 1.0; });
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b)
      o.covariance(a, b) = touched[std::size_t(a)] || touched[std::size_t(b)] ? nan : cov_s(a, b) / (unit(a) * unit(b));
  return o;
}

namespace {
std::string mm(double m) { return std::isfinite(m) ? fmt::format("{:.2g} mm", 1e3 * m) : "undetermined"; }
std::string length(double m) { return m < 1 ? fmt::format("{:.2g} mm", 1e3 * m) : fmt::format("{:.3g} m", m); }
}  // namespace

AntennaWords describe_antenna(const std::string& name, const Eigen::Matrix3d& cov, const Vec3& antenna,
                              const Vec3& field) {
  AntennaWords w;
  if (!cov.allFinite()) {
    w.along_m = w.across_min_m = w.across_max_m = std::numeric_limits<double>::quiet_NaN();
    w.text = name + ": not determined by these runs";
    return w;
  }
  const Vec3 los = (antenna - field).normalized();
  w.along_m = std::sqrt(std::max(0.0, los.dot(cov * los)));
  // Across: the covariance projected on the plane normal to the line of sight.
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - los * los.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(P * cov * P);
  // Eigenvalues ascending: [0] is the line of sight itself (projected out).
  w.across_min_m = std::sqrt(std::max(0.0, es.eigenvalues()(1)));
  w.across_max_m = std::sqrt(std::max(0.0, es.eigenvalues()(2)));
  w.worst = es.eigenvectors().col(2);
  Eigen::Index imax;
  w.worst.cwiseAbs().maxCoeff(&imax);
  if (w.worst(imax) < 0) w.worst = -w.worst;  // an axis has no sign: show its largest component positive
  w.text = fmt::format("{}: along the line of sight known to {}, across it to {} and {} (the worst along ({:.2f}, {:.2f}, {:.2f}))",
                       name, mm(w.along_m), mm(w.across_min_m), mm(w.across_max_m), w.worst.x(), w.worst.y(),
                       w.worst.z());
  return w;
}

std::string describe_null(const Eigen::VectorXd& d, const std::vector<std::string>& names) {
  std::vector<std::pair<double, std::size_t>> parts;
  for (Eigen::Index j = 0; j < d.size(); ++j)
    if (std::abs(d(j)) > 0.1) parts.emplace_back(-std::abs(d(j)), std::size_t(j));
  std::sort(parts.begin(), parts.end());
  std::string s;
  for (std::size_t i = 0; i < parts.size() && i < 6; ++i)
    s += fmt::format("{}{} {:+.2f}", i ? ", " : "", names[parts[i].second], d(Eigen::Index(parts[i].second)));
  if (parts.size() > 6) s += fmt::format(", and {} more", parts.size() - 6);
  return s.empty() ? "(spread over many parameters)" : s;
}

std::vector<std::string> poorly_determined(const Eigen::MatrixXd& cov, const Eigen::MatrixXd& data_cov,
                                           const std::vector<std::string>& names, double length_m) {
  std::vector<Eigen::Index> finite;  // the coordinates with a sigma (an undetermined one is named elsewhere)
  for (Eigen::Index j = 0; j < cov.rows(); ++j)
    if (cov.row(j).allFinite()) finite.push_back(j);
  const Eigen::Index n = Eigen::Index(finite.size());
  if (n == 0) return {};
  Eigen::MatrixXd c(n, n);
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b) c(a, b) = cov(finite[std::size_t(a)], finite[std::size_t(b)]);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(c);
  std::vector<std::string> out;
  for (Eigen::Index i = n - 1; i >= 0; --i) {  // eigenvalues ascending: the worst last
    const double sigma = std::sqrt(std::max(0.0, es.eigenvalues()(i)));
    if (!(sigma > length_m)) break;
    Eigen::VectorXd v = Eigen::VectorXd::Zero(cov.rows());
    for (Eigen::Index a = 0; a < n; ++a) v(finite[std::size_t(a)]) = es.eigenvectors()(a, i);
    Eigen::Index big;
    v.cwiseAbs().maxCoeff(&big);
    if (v(big) < 0) v = -v;  // a direction has no sign: its largest part positive
    double data = 0;  // NaN where v takes part in a direction the runs alone leave undetermined
    for (Eigen::Index a = 0; a < v.size(); ++a)
      for (Eigen::Index b = 0; b < v.size(); ++b)
        if (v(a) != 0 && v(b) != 0) data += v(a) * data_cov(a, b) * v(b);
    out.push_back(fmt::format("{}: {} (the runs alone: {})", describe_null(v, names), length(sigma),
                              std::isfinite(data) ? length(std::sqrt(std::max(0.0, data))) : "undetermined"));
  }
  return out;
}

}  // namespace radar::calib
