#pragma once
// What a least-squares problem's data determine: rank, covariance and null directions from
// the SVD of the column-scaled Jacobian (the SVD of R from a QR, never the normal equations).
// Each column is scaled by its parameter's physical scale (an antenna's distance from the
// field, a gain's 1, a run's fall time), so that metres, radians and volts compare and a
// singular value says how many noise sigmas a change of one physical scale moves the data.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "libradar/base/scene.h"

namespace radar::calib {

struct Observability {
  std::size_t parameters = 0, rank = 0;
  Eigen::VectorXd singular_values;   // of the scaled Jacobian, descending
  // (J^T J)^+ over the determined directions, in the parameters' units; rows and columns of
  // parameters that take part in an undetermined direction are NaN.
  Eigen::MatrixXd covariance;
  std::vector<Eigen::VectorXd> null_directions;  // unit vectors in the scaled parameters
};

// A Jacobian in compressed rows (Ceres' CRSMatrix layout), residuals x parameters, already
// divided by the noise sigma.
struct SparseRows {
  int num_rows = 0, num_cols = 0;
  std::vector<int> rows, cols;
  std::vector<double> values;
};

// The R factor of J with its columns divided by `scale` (a zero scale counts as 1), stacked
// under `above` (an earlier R, or empty), accumulated a chunk of rows at a time: the dense
// Jacobian of 10^5 residuals would take hundreds of megabytes, R takes n^2.
Eigen::MatrixXd scaled_triangle(const SparseRows& J, const Eigen::VectorXd& scale, const Eigen::MatrixXd& above);

// From that R: a singular value below tolerance * the largest, or below `floor` (1: the data
// fix the direction to no better than one physical scale; 0: no floor), or a column of zeros
// (scale 0), is an undetermined direction.
Observability assess(const Eigen::MatrixXd& R, const Eigen::VectorXd& scale, double tolerance, double floor = 0);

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

// The directions of the antenna coordinates' posterior covariance `cov` (metres^2, NaN rows:
// undetermined, left out) whose 1-sigma exceeds `length_m`, worst first, each in words with
// its sigma and the data alone's along it (`data_cov`, NaN: the runs alone do not fix it):
// "tx.y +0.99, rx[2].y +0.12: 10 mm (the runs alone: undetermined)".
std::vector<std::string> poorly_determined(const Eigen::MatrixXd& cov, const Eigen::MatrixXd& data_cov,
                                           const std::vector<std::string>& names, double length_m);

}  // namespace radar::calib
