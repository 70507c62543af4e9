// ProcessOptions (options.h): validation, the mode presets, provenance.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <thread>

#include "libradar/base/errors.h"
#include "libradar/process/options.h"

namespace radar {

void ProcessOptions::validate() const {
  require(block_s >= 0 && block_s <= 0.01, "block_s", block_s, "in [0, 0.01] s");
  require(max_fit_points >= 100 && max_fit_points <= 10000000, "max_fit_points", double(max_fit_points), "in [100, 1e7]");
  require(max_bridged_samples <= 1000000, "max_bridged_samples", double(max_bridged_samples), "in [0, 1e6]");
  require(max_clipped_fraction >= 0 && max_clipped_fraction <= 1, "max_clipped_fraction", max_clipped_fraction, "in [0, 1]");
  require(read_samples >= 256 && read_samples <= 10000000, "read_samples", double(read_samples), "in [256, 1e7]");
  require(fine_means_max_samples <= (std::size_t(1) << 40), "fine_means_max_samples", double(fine_means_max_samples),
          "in [0, 2^40]");
  require(std::isnan(plane_azimuth_deg) || (plane_azimuth_deg >= -180 && plane_azimuth_deg <= 180), "plane_azimuth_deg",
          plane_azimuth_deg, "NaN (the scene's) or in [-180, 180] deg");
  require(num_threads <= 64, "num_threads", double(num_threads), "in [0, 64]");
  require(iq_decimation >= 1 && iq_decimation <= 1000, "iq_decimation", double(iq_decimation), "in [1, 1000]");
  phase.validate();
  require(output_decimation <= 1000000, "output_decimation", double(output_decimation), "in [0, 1e6]");
  motion.validate();
  iq.validate();
  smoothing.validate();
  locate.validate();
  impact.validate();
  vertical.validate();
  drift.validate();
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
  return num_threads ? num_threads : std::max(1u, std::thread::hardware_concurrency());
}

std::string ProcessOptions::to_json() const {
  const char* models[] = {"auto", "vertical", "free", "scene", "planar"};
  nlohmann::json j = {
      {"motion_model", models[int(motion_model)]}, {"plane_azimuth_deg", plane_azimuth_deg},
      {"phase", {{"method", phase.method == PhaseOptions::Method::Atan2 ? "atan2" : "increments"},
                 {"arctan", phase.arctan == PhaseOptions::Arctan::Std ? "std" : "polynomial"},
                 {"anchor_interval", phase.anchor_interval}, {"iq_decimation", iq_decimation}, {"doppler", doppler}}},
      {"batch", batch}, {"rts", rts},
      {"bed_index", std::array<const char*, 3>{"scene", "known", "estimate"}[int(estimate_bed_index)]},
      {"lateral_drift", std::array<const char*, 3>{"scene", "off", "on"}[int(lateral_drift)]},
      {"drift", {{"min_motion_s", drift.min_motion_s}, {"min_samples", drift.min_samples}}},
      {"scene_receiver_constants", scene_receiver_constants},
      {"joint_fit", std::array<const char*, 3>{"auto", "always", "never"}[int(joint_fit)]},
      {"vertical", {{"max_points", vertical.max_points}, {"max_iterations", vertical.max_iterations},
                    {"amplitude_degree", vertical.amplitude_degree}, {"max_misfit_m", vertical.max_misfit_m},
                    {"max_reduced_chi2", vertical.max_reduced_chi2},
                    {"warn_depth_sigma_m", vertical.warn_depth_sigma_m}}},
      {"block_s", block_s}, {"max_fit_points", max_fit_points}, {"read_samples", read_samples},
      {"max_bridged_samples", max_bridged_samples}, {"max_clipped_fraction", max_clipped_fraction},
      {"fine_means_max_samples", fine_means_max_samples},
      {"output_decimation", output_decimation}, {"ideal_fallback", ideal_fallback},
      {"motion", {{"noise_window_s", motion.noise_window_s}, {"threshold_sigma", motion.threshold_sigma},
                  {"average_s", motion.average_s}, {"reference_fraction", motion.reference_fraction}}},
      {"iq", {{"geometric", iq.geometric},
              {"algebraic", std::array<const char*, 3>{"direct", "taubin", "hyper"}[int(iq.algebraic)]},
              {"hyper_iterations", iq.hyper_iterations}, {"amplitude_degree", iq.amplitude_degree},
              {"min_arc_turns", iq.min_arc_turns}, {"max_iterations", iq.max_iterations},
              {"max_gain", iq.max_gain}, {"min_snr", iq.min_snr}}},
      {"smoothing", {{"window_s", smoothing.window_s}, {"degree", smoothing.degree}}},
      {"locate", {{"mode", std::array<const char*, 3>{"gauss-newton", "ceres", "closed-form"}[int(locate.mode)]},
                  {"max_iterations", locate.max_iterations}, {"tolerance_m", locate.tolerance_m}}},
      {"impact", {{"gravity", impact.gravity == ImpactFitOptions::Gravity::Known ? "known" : "free"},
                  {"guard_s", impact.guard_s}, {"max_window_s", impact.max_window_s},
                  {"min_window_s", impact.min_window_s}}}};
  nlohmann::json rc = nlohmann::json::array();
  for (const auto& c : receiver_constants)
    rc.push_back(c ? nlohmann::json{{"gain", c->gain}, {"skew_rad", c->skew_rad}} : nlohmann::json());
  j["receiver_constants"] = rc;
  nlohmann::json geom;  // null: the recording's
  if (geometry) {
    nlohmann::json rx = nlohmann::json::array();
    for (const Vec3& r : geometry->rx) rx.push_back({r.x(), r.y(), r.z()});
    geom = {{"tx", {geometry->tx.x(), geometry->tx.y(), geometry->tx.z()}}, {"rx", rx}};
  }
  j["geometry"] = geom;
  j["geometry_source"] = geometry_origin();
  return j.dump();
}

}  // namespace radar
