#pragma once
// Scoring a result against a simulated recording's truth (the benchmark, the tests).
#include "libradar/base/process_result.h"
#include "libradar/recording/recording.h"

namespace radar {

// RMS height error over the motion (release to stop) against the truth, the trajectory
// interpolated linearly between its output samples: that adds at most a dt^2 / 8 (0.4 um at
// dt = 0.1 ms and the bed's ~300 m/s^2).
double height_rmse_m(const Trajectory& tr, const Truth& truth);

}  // namespace radar
