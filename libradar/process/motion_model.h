#pragma once
// The motion model of a run (docs/processing.md, "The motion model: model only what the scene
// requires"). The candidates the options and the scene allow — vertical (z alone, after the
// joint fit of all receivers or judged by the z-only solve), planar, free 3-D — are located on
// the smoothed paths of one streaming pass and tested, each by what it leaves beyond the noise
// or by whether its trajectory can be the sphere's; the first that passes is chosen and every
// candidate's test and outcome is stated. Pass 2 reads the file once: when the fall-back to
// the joint fit's IQ corrections may be needed, its paths come from the same pass.
#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/base/stage_timer.h"
#include "libradar/iq/motion_detect.h"
#include "libradar/process/block_means.h"
#include "libradar/process/options.h"
#include "libradar/process/stream_track.h"
#include "libradar/recording/recording.h"

namespace radar {

// What the options and the scene ask of the model.
struct ModelRequest {
  ProcessOptions::Motion motion = ProcessOptions::Motion::Auto;  // resolved: never Scene
  bool planar = false;    // the plane of opt.locate.plane_azimuth_rad
  bool drifting = false;  // the vertical model with a lateral drift (fitted later, on the free solve)
};

struct ModelCandidate {
  std::string model;    // "vertical (joint fit)", "vertical (z-only solve)", "planar", "free 3-D"
  std::string test;     // what judged it
  std::string outcome;  // "chosen", or why not
};

struct ModelDecision {
  bool vertical = false;
  Tracked tracked;                     // the chosen model's trajectory, located
  std::vector<double> snr;             // each receiver's per-sample SNR (the noise model of every later stage)
  std::vector<ModelCandidate> candidates;  // in the order they were tried
  std::string implausible;             // why the chosen trajectory cannot be the sphere's; "" if it can
  // Lateral motion explains the vertical misfit: the constant drift fitted, `tracked` located on it.
  std::optional<LateralDrift> lateral_drift;
};

// Runs the joint vertical fit where it applies, streams pass 2 (with `stream_opt`: the RTS
// rung's unsmoothed paths) and chooses the model. Writes into res what it finds: the IQ
// corrections used (res.iq, the joint fit's when it is vertical), the vertical fit's
// statistics and depth scale, and the diagnostics of each rejected candidate, in order.
ModelDecision decide_motion_model(RecordingReader& rd, const RecordingInfo& info, const BlockMeans& bm,
                                  const MotionDetection& det, bool short_arcs, const ModelRequest& request,
                                  const ProcessOptions& opt, const ProcessOptions& stream_opt, ProcessResult& res,
                                  Laps& lap);

// The 3-D solve's lateral positions against a sphere's flight (a line in time, each of x and y,
// from t0 until the track first reaches contact_z_m or t1): no lateral force acts on a falling
// sphere, so one that drifts sideways does so at a constant velocity, while an echo, crosstalk or
// drifting offsets make the lateral solution wander with the phase.
// A warning when either wanders by more than kMaxWander sigmas of the solve's own lateral noise
// (cov: one sample's position covariance, scaled by the smoothing's noise gain) and by at least
// kMinWander_m (below it, a tenth of the heights' target on a real bench, nothing a user would act
// on: at 60 dB the IQ fits' last errors make the lateral solution wander by 5 um); "" otherwise.
inline constexpr double kMaxWander = 5.0, kMinWander_m = 20e-6;
std::string lateral_wander(const Trajectory& tr, double t0, double t1, double contact_z_m, const Eigen::Matrix3d& cov,
                           double gain);

// Why a trajectory cannot be the sphere's ("" if it can): a solve that did not converge, or a
// path that leaves the space between the release point and the container.
std::string implausible(const Tracked& t, const Scene& sc);

}  // namespace radar
