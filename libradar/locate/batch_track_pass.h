#pragma once
// One pass of the batch track (batch_track.cpp's): the Ceres problem of the path
// observations and the smoothness prior, built, solved, and the flight's covariance
// (batch_track_pass.cpp). For the batch track's sources only: it includes Ceres.
#include <Eigen/Core>
#include <chrono>
#include <cstddef>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"
#include "libradar/locate/batch_track.h"
#include "libradar/locate/batch_track_model.h"

namespace radar::batch {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Setup {
  const Geometry* g;
  BedModel bed;
  const Scene* scene;
  const BatchTrackInput* in;
  BatchTrackOptions opt;
  std::size_t R, N;
  double fs;
};

template <int D>
struct PassOutcome {
  ceres::Solver::Summary summary;
  bool cov_ok = false;
  // Of (p_r, v_r) in fitted coordinates, then g (its row and column zero when not fitted).
  Eigen::Matrix<double, 2 * D + 1, 2 * D + 1> cov = Eigen::Matrix<double, 2 * D + 1, 2 * D + 1>::Zero();
  std::size_t blocks = 0, parameters = 0, nonzeros = 0;
  double solve_s = 0, cov_s = 0;
};

// One Ceres solve: the flight's observations alone (full = false, to place the indices cheaply)
// or the whole model. Instantiated for D = 1 and 3 in batch_track_pass.cpp.
template <int D>
PassOutcome<D> solve_pass(const Setup& s, Model<D>& m, bool fit_flight, bool full);

}  // namespace radar::batch
