#pragma once
// Calibration of the antenna geometry and of each receiver's IQ hardware (docs/calibration.md).
// Drops from known release points, free fall with g known: every receiver's raw I/Q is a known
// function of the antenna positions, its gain and skew (shared by all runs), and each run's
// release time, DC offsets, phase and amplitude drift. A Ceres bundle adjustment with a robust
// loss fits them all at once, starting from the nominal geometry the files carry:
//   stage 1: the unwrapped paths of each receiver's own IQ fit (no cycle ambiguity) give
//            the antennas and release times;
//   stage 2: the raw I/Q of all runs jointly give everything, with the receivers' constants.
// The gauge is fixed by the data themselves: the release points and the direction of g
// define the lab frame. What the data cannot determine is found from the SVD of the scaled
// Jacobian and reported, never solved to a confident number.
#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/base/scene.h"
#include "libradar/files/geometry_file.h"
#include "libradar/iq/motion_detect.h"

namespace radar {
struct SimOptions;
}

namespace radar::calib {

struct CalibrationOptions {
  double block_s = 50e-6;              // block-mean length [s], [5e-6, 1e-3]: the phase turns < 0.02 per block at 2.5 m/s
  std::size_t max_points_per_run = 1500;  // block means of each run's fall in the joint fit, [100, 10^6]
  double rest_s = 0.01;                // rest before the release in the fit [s], [0.001, 1]
  double contact_margin_s = 0.002;     // the fall fitted ends this long before first contact [s], [0, 0.1]
  int amplitude_degree = 2;            // Chebyshev degree of each run's amplitude drift beyond 1/(r_tx r_rx), [0, 4]
  double huber_sigma = 4.0;            // robust loss: residuals beyond this many noise sigmas weigh less, [0, 100]; 0 = none
  bool estimate_receivers = true;      // fit each receiver's gain and skew (shared by the runs); false: the scene's, else ideal
  // The nominal geometry as a prior, 1-sigma per coordinate [m], [0, 1]; 0 = none. A field of
  // view of a few centimetres seen from a metre and more leaves each antenna's range and the
  // split of the bisectors between tx and rx determined only to centimetres by the data (the
  // report gives both): the tape measure's own precision then decides them.
  double prior_sigma_m = 0.01;
  // Singular value of the Jacobian with its columns scaled by the unknowns' physical scales
  // (observability.h), relative to the largest, below which a direction counts as
  // numerically undetermined, (0, 0.01]. The data alone also leave undetermined what they fix
  // to no better than one physical scale (an antenna to no better than its distance).
  double rank_tolerance = 1e-7;
  // Directions of the antenna coordinates whose posterior 1-sigma exceeds this are named as
  // poorly determined, in the report, the geometry file and the plan, (0, 1] m.
  double poorly_determined_m = 1e-3;
  int max_iterations = 100;            // per stage, [1, 1000]
  MotionDetectOptions motion;
  void validate() const;               // ConfigError naming the field
  std::string to_json() const;         // the effective options, for provenance
};

// A target moved through known positions (a linear or rotary stage): its positions with times
// on the recording's clock, up to a constant offset that the fit estimates. Between rows the
// position is interpolated linearly (log the stage densely: 1 ms rows leave 0.2 um of chord
// error on a 5 cm circle at 0.3 m/s); before the first row and after the last it rests there.
struct StagePath {
  std::vector<double> time_s;     // [m], strictly increasing
  std::vector<Vec3> position_m;   // [m], the target's centre in the lab frame
  Vec3 at(double t) const;
};

// CSV with a header line and columns t_s, x_m, y_m, z_m; DataError naming the file and line.
StagePath read_stage_file(const std::string& path);

// One drop (or stage run) of a calibration set, reduced to what the fit uses.
struct CalibrationRun {
  std::string name;                   // the file it came from (or "plan point k")
  double wavelength_m = 0.03;
  Geometry nominal;                   // as the file carries it
  Scene scene;                        // release point (initial_position_m), g, bed
  std::vector<double> time_s;         // [n] block centres fitted: the rest, then the free fall
  std::vector<double> iq;             // [n * R * 2] block means [V]
  std::vector<double> noise_sigma_v;  // [R] per component of one block mean
  double release_time_s = 0;          // start value
  double contact_time_s = 0;          // first contact predicted from the release point and g
  std::vector<ReceiverCorrection> iq_start;  // each receiver's own fit on this run
  // A stage run: the target follows this path (release_time_s is then the clock offset's start
  // value, contact_time_s the path's end), instead of falling from scene.initial_position_m.
  std::optional<StagePath> stage;
  std::size_t num_receivers() const { return nominal.rx.size(); }
  double motion_start_s() const { return stage ? stage->time_s.front() + release_time_s : release_time_s; }
};

// Reads a recording's block means around its drop; DataError naming the file, ProcessingError
// when no drop is found or it has no free fall before contact.
CalibrationRun load_run(const std::string& path, const CalibrationOptions& opt);
// A stage run: the recording and its stage path (its scene's initial_position_m is ignored).
CalibrationRun load_stage_run(const std::string& path, const StagePath& stage, const CalibrationOptions& opt);

struct RunStats {
  std::string name;
  double release_time_s = 0, release_time_sigma_s = 0;
  std::vector<double> residual_rms_sigma;  // [R] RMS residual in noise sigmas (1 = noise alone)
  std::size_t points = 0, outliers = 0;    // block means fitted; beyond the robust threshold
};

// What the data say about one antenna: its 1-sigma along the line of sight from the field
// (the mean release point) and across it, in words.
struct AntennaPrecision {
  std::string name;                 // "tx", "rx[1]"
  double along_sight_m = 0;         // NaN: undetermined
  double across_min_m = 0, across_max_m = 0;
  Vec3 worst_direction = Vec3::Zero();
  std::string text;
  std::string data_text;            // the same from the data alone (no prior)
};

struct CalibrationResult {
  bool ok = false;
  bool predicted = false;           // a plan (predict): the Jacobian at the nominal geometry, no data
  std::string message;
  CalibratedGeometry geometry;      // the estimate (undetermined quantities keep the nominal value, sigma NaN)
  Geometry nominal;
  std::vector<RunStats> runs;
  std::vector<double> receiver_rms_sigma;  // [R] over all runs
  double reduced_chi2 = 0;
  std::size_t parameters = 0, rank = 0;    // of the data alone (without a prior)
  std::vector<std::string> undetermined;   // the null directions, in words
  // The antennas' directions known worse than poorly_determined_m (with the prior), in words
  // with their sigma and the runs' alone, worst first.
  std::vector<std::string> poorly_determined;
  double poorly_determined_m = 0;
  std::vector<AntennaPrecision> precision;
  std::vector<std::string> diagnostics;
  int iterations = 0;
  double seconds = 0;
  // Normalised residuals for the plots: per run, per receiver, [t, r_I, r_Q] rows.
  std::vector<std::vector<std::vector<std::array<double, 3>>>> residuals;
  std::string fit_json() const;     // the fit statistics for the geometry file
  std::string report() const;       // the readable report
};

CalibrationResult calibrate(const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt);

// The normalised residuals as CSV (run, recording, receiver, t_s, r_i, r_q), for the plots;
// written atomically, DataError if it exists and !overwrite.
void write_residuals_csv(const std::string& path, const CalibrationResult& r, bool overwrite);

// The runs a rig (a scene, its geometry taken as nominal) would give from these release
// points: noise-free block means at the scene's timing, the scene's noise level.
std::vector<CalibrationRun> plan_runs(const SimOptions& rig, const std::vector<Vec3>& release_points,
                                      const CalibrationOptions& opt);

// Plan before measuring: the precision a set of release points would give, predicted from the
// Jacobian at the nominal geometry with the scene's noise (no data): `runs` come from plan_runs.
CalibrationResult predict(const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt);

// What processing needs of a geometry: each receiver's path change along a vertical drop from
// its own release point. The worst error of `g` against `truth` over drops across the field
// (+-5 cm around the z axis, from 0.205 m down to z = 0) [m].
double worst_drop_path_error_m(const Geometry& g, const Geometry& truth);

}  // namespace radar::calib
