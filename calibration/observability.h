#pragma once
// What a least-squares problem's data determine: rank, covariance and null directions from
// the SVD of the column-scaled Jacobian (scaling first, so that metres, radians and volts
// compare; the SVD of R from a QR, never the normal equations).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "libradar/scene.h"

namespace radar::calib {

struct Observability {
  std::size_t parameters = 0, rank = 0;
  Eigen::VectorXd singular_values;   // of the scaled Jacobian, descending
  // (J^T J)^+ over the determined directions, in the parameters' units; rows and columns of
  // parameters that take part in an undetermined direction are NaN.
  Eigen::MatrixXd covariance;
  std::vector<Eigen::VectorXd> null_directions;  // unit vectors in the scaled parameters
};

// J: residuals x parameters (already divided by the noise sigma). A column of zeros, or a
// singular value below tolerance * the largest, is an undetermined direction.
Observability assess(const Eigen::MatrixXd& jacobian, double tolerance);

// One antenna's covariance in words: its sigma along the line of sight from `field` and the
// two principal sigmas across it, and the direction of the worst.
struct AntennaWords {
  double along_m = 0, across_min_m = 0, across_max_m = 0;
  Vec3 worst = Vec3::Zero();
  std::string text;
};
AntennaWords describe_antenna(const std::string& name, const Eigen::Matrix3d& cov, const Vec3& antenna,
                              const Vec3& field);

// A null direction named by the parameters that move in it ("tx.z +0.71, rx[0].z +0.71").
std::string describe_null(const Eigen::VectorXd& direction, const std::vector<std::string>& names);

}  // namespace radar::calib
