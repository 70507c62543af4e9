#pragma once
// The options of `radar process` (pipeline.h) and of every workflow built on its stages (the
// online tracker, the campaign): each stage's options, and the choices between stages.
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "libradar/base/option_fields.h"
#include "libradar/base/process_result.h"
#include "libradar/fit/impact_fit.h"
#include "libradar/iq/ellipse_fit.h"
#include "libradar/iq/motion_detect.h"
#include "libradar/iq/vertical_fit.h"
#include "libradar/locate/lateral_drift.h"
#include "libradar/phase/carrier_drift.h"
#include "libradar/locate/locate.h"
#include "libradar/phase/phase_tracker.h"
#include "libradar/phase/smoothing.h"
#include "libradar/recording/recording.h"

namespace radar {

struct ProcessOptions {
  // free: 3-D per sample; vertical: z alone after a joint IQ fit of all receivers; auto:
  // vertical when that fit leaves no misfit beyond vertical.max_misfit_m, else free.
  // Scene: what the recording's scene declares (scene.motion_model), auto when it declares nothing.
  // Planar: in the vertical plane through the release point at plane_azimuth_deg (fast mode).
  enum class Motion { Auto, Vertical, Free, Scene, Planar };
  Motion motion_model = Motion::Scene;
  // planar, [-180, 180]; NaN = the scene's. Given with another model, process_recording refuses it (ConfigError).
  double plane_azimuth_deg = std::numeric_limits<double>::quiet_NaN();
  // The joint vertical fit of all receivers' raw I/Q: auto runs it in accurate mode, and in
  // fast mode only when an arc is too short for a receiver's own fit (fast mode otherwise
  // judges the vertical model by the residuals of the z-only solve).
  enum class JointFit { Auto, Always, Never };
  JointFit joint_fit = JointFit::Auto;
  // Auto also runs it when a receiver's arc covers fewer turns than this: a release at or near
  // the surface, whose receivers' own IQ fits leave gamma 2 % high; [0, 100] turns, 0 = never.
  double joint_fit_below_turns = 1.5;
  double block_s = 50e-6;             // block-mean length for detection and the IQ fit, [0, 0.01] s (0 = one sample)
  std::size_t max_fit_points = 20000; // block means given to each IQ fit, [100, 10^7]
  // What every `radar process --mode` gives each receiver's own fit: a tenth of the time, the
  // trade measured in docs/benchmarks.md. In accurate and batch modes the joint fit that
  // follows refines the constants, so more points buy nothing there (heights 1.2-1.5 um and
  // impact speeds within 5e-6 m/s with 500 or 20000 on the nominal drop).
  static constexpr std::size_t kFastFitPoints = 500;
  std::size_t read_samples = 16384;   // samples per read, [256, 10^7]: bounds the reader's memory
  // Runs of non-finite samples of at most this many samples are bridged by interpolation and
  // reported (non_finite.h: 64 = 0.32 ms at 200 kHz keeps the phase error below 1e-3 rad);
  // longer ones are a DataError. [0, 10^6]; 0 = refuse any non-finite sample.
  std::size_t max_bridged_samples = 64;
  // Int16 recordings: a receiver with more than this fraction of the motion's blocks holding
  // samples at the ADC's rails is refused (ProcessingError); fewer are left out of its IQ fit
  // and reported. [0, 1]
  double max_clipped_fraction = 0.05;
  // Recordings longer than this find the motion from coarse block means first and keep the
  // fine ones around it only (pass 1's memory then follows the motion, not the recording),
  // [0, 2^40] samples; the default keeps at most ~40 MB of block means for 3 receivers.
  std::size_t fine_means_max_samples = std::size_t(1) << 23;
  // Full-rate samples per output sample, [0, 10^6]; 0 = auto: kOutputsPerWindow per smoothing
  // window (the smoothed trajectory holds nothing faster), 1 without smoothing.
  std::size_t output_decimation = 0;
  static constexpr double kOutputsPerWindow = 20;
  bool ideal_fallback = true;         // arc too short and no constants: assume g = 1, psi = 0
  // [R] or empty; given, they override the scene's receiver_constants.
  std::vector<std::optional<ReceiverConstants>> receiver_constants;
  std::string receiver_constants_source;  // the file they came from, for provenance; empty = not from a file
  // With receiver_constants empty, take the scene's (a circle fit for each receiver it
  // calibrates); false: estimate every receiver's gain and skew.
  bool scene_receiver_constants = true;
  PhaseOptions phase = fast_phase();  // polynomial atan2 (|error| <= 1e-11 rad): exact for all purposes
  std::size_t iq_decimation = 1;  // low-pass and decimate the corrected I/Q by this before unwrapping, [1, 1000]
  bool batch = false;             // batch trajectory solve (batch_track.h) after the per-sample one
  // What a scene declares and the options may override: Scene = as the recording's scene says.
  enum class Declared { Scene, No, Yes };
  // Yes: estimate the bed's index from the receivers' disagreement (bed_index.h); No: the
  // scene's bed_refractive_index as given; Scene: as its bed_index_model says.
  Declared estimate_bed_index = Declared::Scene;
  // Yes: the vertical model with a lateral drift, estimated (lateral_drift.h); Scene: as
  // scene.lateral_drift says. Moot with motion_model free, which solves x and y anyway.
  Declared lateral_drift = Declared::Scene;
  bool rts = false;               // RTS smoother (rts_smoother.h) over unsmoothed per-sample positions
  bool doppler = false;           // Doppler-aided unwrapping (low SNR), the run in pieces (memory bounded)
  // Threads, [0, 64]; 0 = all cores. The results do not depend on it: a second thread reads
  // the file one block ahead, and the receivers' IQ fits run side by side.
  unsigned num_threads = 0;
  unsigned threads() const;  // num_threads, resolved
  // Replaces the recording's geometry, e.g. a calibration's (geometry_file.h), in every stage;
  // validated against the recording's receiver count. geometry_source names where it came
  // from (its file) in errors and in the result; empty = "options".
  std::optional<Geometry> geometry;
  std::string geometry_source;
  std::string geometry_origin() const;  // "recording" without a geometry, else geometry_source or "options"
  // Called now and then with the fraction of the recording's reading done, [0, 1] (the first
  // pass's reading counts for 0.4, the second's for the rest); for a progress display, no
  // effect on the result. Empty = not called.
  std::function<void(double)> progress;
  MotionDetectOptions motion;
  EllipseFitOptions iq;
  SmoothingOptions smoothing;
  LocateOptions locate;
  ImpactFitOptions impact;
  VerticalFitOptions vertical;
  LateralDriftOptions drift;
  CarrierDriftOptions carrier;
  static PhaseOptions fast_phase() {
    PhaseOptions p;
    p.arctan = PhaseOptions::Arctan::Polynomial;
    return p;
  }
  // The modes of `radar process --mode`: fast (per-receiver fits on kFastFitPoints, phase by
  // increments, per-sample Gauss-Newton; the joint fit only for arcs too short, on fewer
  // points), accurate (joint
  // fit, Ceres polish per sample), batch (joint fit, batch trajectory solve).
  enum class Mode { Fast, Accurate, Batch };
  static ProcessOptions preset(Mode mode);
  // The fields of its own (not its stages'), each with its range, unit and help.
  static const std::vector<Field<ProcessOptions>>& fields();
  void validate() const;
  std::size_t decimation(double sample_rate_hz) const;  // output_decimation, resolved
  std::string to_json() const;        // the effective options, for provenance (option_table.h)
};

template <>
struct EnumNames<ProcessOptions::Motion> {
  static constexpr const char* names[] = {"auto", "vertical", "free", "scene", "planar"};
};
template <>
struct EnumNames<ProcessOptions::JointFit> {
  static constexpr const char* names[] = {"auto", "always", "never"};
};
template <>
struct EnumNames<ProcessOptions::Mode> {
  static constexpr const char* names[] = {"fast", "accurate", "batch"};
};

// The recording's info with opt.geometry in place of its own, if given. ConfigError naming both
// receiver counts when they differ (`recording` names the recording).
RecordingInfo effective_info(const RecordingInfo& info, const ProcessOptions& opt, const std::string& recording);

}  // namespace radar
