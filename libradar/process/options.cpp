// ProcessOptions (options.h): validation, the mode presets, provenance.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/process/options.h"
#include "libradar/process/option_table.h"
#include "libradar/process/thread_pool.h"

namespace radar {

const std::vector<Field<ProcessOptions>>& ProcessOptions::fields() {
  using O = ProcessOptions;
  static const std::vector<Field<O>> f = {
      choice("motion_model", &O::motion_model,
             "scene (what the recording declares, else auto), auto (vertical if the data agree), vertical (z alone), "
             "planar (in a vertical plane), free (3-D)"),
      number("plane_azimuth_deg", &O::plane_azimuth_deg, -180, 180, "deg",
             "planar model: the plane's horizontal axis from +x towards +y (NaN: the scene's)", Bounds::Closed, true),
      choice("joint_fit", &O::joint_fit,
             "joint vertical fit of all receivers: auto (accurate mode, or arcs too short), always, never"),
      number("joint_fit_below_turns", &O::joint_fit_below_turns, 0, 100, "turns",
             "auto: the joint fit also where a receiver's arc covers fewer turns (a release near the surface; 0 = never)",
             Bounds::Closed),
      number("block_s", &O::block_s, 0, 0.01, "s",
             "block-mean length for motion detection and the IQ fits (longer at low SNR: averaging scales the "
             "ellipse, never its shape)"),
      number("max_fit_points", &O::max_fit_points, 100, 1e7, "", "block means given to each receiver's own IQ fit"),
      number("read_samples", &O::read_samples, 256, 1e7, "samples", "samples per read: bounds the reader's memory"),
      number("max_bridged_samples", &O::max_bridged_samples, 0, 1e6, "samples",
             "longest run of NaN/Inf samples bridged by interpolation (and reported); 0 = refuse any"),
      number("max_clipped_fraction", &O::max_clipped_fraction, 0, 1, "",
             "int16: a receiver with more of the motion's blocks at the ADC's rails is refused"),
      number("fine_means_max_samples", &O::fine_means_max_samples, 0, double(std::size_t(1) << 40), "samples",
             "longer recordings find the motion from coarse block means first (memory follows the motion)"),
      number("output_decimation", &O::output_decimation, 0, 1e6, "",
             "full-rate samples per trajectory sample; 0 = 20 per smoothing window"),
      flag("ideal_fallback", &O::ideal_fallback, "an arc too short to fit and no constants: assume an ideal receiver"),
      flag("scene_receiver_constants", &O::scene_receiver_constants,
           "take the scene's receiver_constants (a circle fit for each receiver it calibrates)"),
      number("iq_decimation", &O::iq_decimation, 1, 1000, "", "low-pass and decimate the I/Q by this before unwrapping"),
      flag("batch", &O::batch, "after the per-sample solve, one Ceres fit of the whole trajectory (--mode batch)"),
      choice("estimate_bed_index", &O::estimate_bed_index,
             "scene (the scene's bed_index_model), known (its bed_refractive_index), estimate (from the receivers' "
             "disagreement, then locate with it)",
             {"scene", "known", "estimate"}),
      choice("lateral_drift", &O::lateral_drift,
             "scene (the scene's lateral_drift), on (the vertical model with a constant lateral drift while moving, "
             "estimated), off",
             {"scene", "off", "on"}),
      flag("rts", &O::rts,
           "locate every sample unsmoothed, then a Rauch-Tung-Striebel smoother (white jerk) instead of Savitzky-Golay"),
      flag("doppler", &O::doppler, "Doppler-aided unwrapping (low SNR), the run in pieces"),
      number("num_threads", &O::num_threads, 0, 64, "", "threads, 0 = all cores (the results do not depend on it)")};
  return f;
}

void ProcessOptions::validate() const {
  validate_fields(*this, fields(), "");
  phase.validate();
  motion.validate();
  iq.validate();
  smoothing.validate();
  locate.validate();
  impact.validate();
  vertical.validate();
  drift.validate();
  carrier.validate();
  if (geometry) geometry->validate();
}

std::string ProcessOptions::geometry_origin() const {
  return !geometry ? "recording" : geometry_source.empty() ? "options" : geometry_source;
}

RecordingInfo effective_info(const RecordingInfo& info, const ProcessOptions& opt, const std::string& recording) {
  RecordingInfo out = info;
  if (!opt.geometry) return out;
  if (opt.geometry->num_receivers() != info.num_receivers())
    throw ConfigError(fmt::format("geometry ({}): {} receivers, but the recording {} has {}", opt.geometry_origin(),
                                  opt.geometry->num_receivers(), recording, info.num_receivers()));
  out.geometry = *opt.geometry;
  return out;
}

ProcessOptions ProcessOptions::preset(Mode mode) {
  ProcessOptions o;
  o.max_fit_points = kFastFitPoints, o.vertical.max_points = 1000;
  if (mode == Mode::Fast)
    o.phase.method = PhaseOptions::Method::Increments;  // no arctangent per sample; 1e-5 rad at most between anchors
  if (mode == Mode::Accurate) o.locate.mode = LocateOptions::Mode::Accurate;
  o.batch = mode == Mode::Batch;
  return o;
}

std::size_t ProcessOptions::decimation(double sample_rate_hz) const {
  if (output_decimation) return output_decimation;
  const double window = std::round(smoothing.window_s * sample_rate_hz / 2) * 2 + 1;
  return std::max<std::size_t>(1, std::size_t(window / kOutputsPerWindow));
}

unsigned ProcessOptions::threads() const {
  return num_threads ? num_threads : hardware_threads();
}

std::string ProcessOptions::to_json() const { return process_options_json(*this); }

}  // namespace radar
