// radar process RECORDING.h5 -o RESULT.h5 [--csv FILE] [--mode fast|accurate] ...
#include <fmt/format.h>

#include <chrono>
#include <iostream>

#include "apps/commands.h"
#include "apps/progress.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/geometry_file.h"
#include "libradar/files/result_file.h"
#include "libradar/files/scene_json.h"
#include "libradar/process/online_recording.h"
#include "libradar/process/pipeline.h"

namespace radar::app {
namespace {

struct ProcessArgs {
  std::string input, output, csv, mode = "fast", motion = "scene", joint = "auto", phase, algebraic = "hyper", constants, locate;
  std::string bed_index = "scene", drift = "scene", geometry;
  bool force = false, quiet = false, timings = false, online = false;
  std::string iq_from;  // --online: the tracker's initial IQ corrections
  ProcessOptions opt;
};

}  // namespace

Command add_process(CLI::App& root, const std::string& command_line) {
  auto args = std::make_shared<ProcessArgs>();
  auto* app = root.add_subcommand("process", "Recording in, trajectory and impact speed out");
  app->add_option("recording", args->input, "radar-iq v1 recording (HDF5)")->required();
  app->add_option("-o,--output", args->output, "result file (HDF5)")->required();
  app->add_option("--csv", args->csv, "also write the trajectory as CSV");
  app->add_option("--mode", args->mode,
                  "fast (per-sample Gauss-Newton), accurate (joint IQ fit, Ceres per sample), batch (joint IQ fit, "
                  "one Ceres fit of the whole trajectory with the free-fall model)")
      ->check(CLI::IsMember({"fast", "accurate", "batch"}));
  app->add_option("--locate", args->locate,
                  "per-sample locate, overriding the mode's: gauss-newton (fast), ceres (accurate), closed-form (no "
                  "iteration; ignores the bed)")
      ->check(CLI::IsMember({"gauss-newton", "ceres", "closed-form"}));
  app->add_option("--motion-model", args->motion,
                  "scene (what the recording declares, else auto), auto (vertical if the data agree), vertical (z alone), "
                  "planar (in a vertical plane: --plane-azimuth, else the scene's), free (3-D)")
      ->check(CLI::IsMember({"scene", "auto", "vertical", "planar", "free"}));
  app->add_option("--plane-azimuth", args->opt.plane_azimuth_deg,
                  "planar model: the plane's horizontal axis [deg from +x towards +y], overriding the scene's");
  app->add_option("--joint-fit", args->joint,
                  "joint vertical fit of all receivers: auto (accurate mode, or arcs too short), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}));
  app->add_option("--phase", args->phase,
                  "phase: atan2 (polynomial, unwrapped; accurate and batch), increments (conjugate products; fast), "
                  "doppler (aided unwrapping, low SNR)")
      ->check(CLI::IsMember({"atan2", "increments", "doppler"}));
  app->add_option("--iq-decimation", args->opt.iq_decimation, "low-pass and decimate the I/Q by this before unwrapping");
  app->add_option("--block", args->opt.block_s,
                  "block-mean length for motion detection and the IQ fits [s] (longer at low SNR: averaging scales "
                  "the ellipse, never its shape)");
  app->add_option("--smoothing-window", args->opt.smoothing.window_s, "path smoothing window [s], 0 = none");
  app->add_option("--output-decimation", args->opt.output_decimation, "keep every k-th trajectory sample");
  app->add_option("--bridge-non-finite", args->opt.max_bridged_samples,
                  "longest run of NaN/Inf samples bridged by interpolation (and reported) [samples]; 0 = refuse any")
      ->capture_default_str();
  CLI::Option* fit_points = app->add_option("--iq-fit-points", args->opt.max_fit_points,
                                            "block means given to each receiver's IQ fit (default 500 fast, 20000 otherwise)");
  CLI::Option* joint_points = app->add_option("--joint-fit-points", args->opt.vertical.max_points,
                                              "block means of the motion in the joint vertical fit (1000 fast, 3000 otherwise)");
  CLI::Option* constants =
      app->add_option("--receiver-constants", args->constants,
                      "JSON: per-receiver gain and skew_deg (calibration); overrides the scene's receiver_constants");
  app->add_option("--geometry", args->geometry,
                  "JSON (radar-geometry v1, as radar calibrate writes): antenna positions replacing the recording's, "
                  "and its calibrated receiver constants unless --receiver-constants or --estimate-iq");
  app->add_flag("--estimate-iq", [args](int) { args->opt.scene_receiver_constants = false; },
                "ignore the scene's receiver_constants: estimate every receiver's gain and skew")
      ->excludes(constants);
  app->add_flag("--algebraic-iq", [args](int) { args->opt.iq.geometric = false; },
                "IQ: the algebraic fit only, no geometric LM (fast; biased on drifting spirals)");
  app->add_option("--iq-algebraic", args->algebraic, "algebraic ellipse fit: hyper (default), taubin, direct")
      ->check(CLI::IsMember({"direct", "taubin", "hyper"}));
  CLI::Option* bed_index =
      app->add_option("--bed-index", args->bed_index,
                      "scene (the scene's bed_index_model), known (its bed_refractive_index), estimate (from the "
                      "receivers' disagreement, then locate with it)")
          ->check(CLI::IsMember({"scene", "known", "estimate"}));
  app->add_flag("--estimate-bed-index", [args](int) { args->bed_index = "estimate"; }, "the same as --bed-index estimate")
      ->excludes(bed_index);
  app->add_option("--lateral-drift", args->drift,
                  "scene (the scene's lateral_drift), on (vertical model with a constant lateral drift while moving, "
                  "estimated), off")
      ->check(CLI::IsMember({"scene", "on", "off"}));
  app->add_flag("--rts", args->opt.rts,
                "locate every sample unsmoothed, then a Rauch-Tung-Striebel smoother (white jerk) instead of Savitzky-Golay");
  app->add_option("--impact-window", args->opt.impact.max_window_s,
                  "fit at most this long before contact [s], 0 = the whole fall");
  app->add_flag("--free-g", [args](int) { args->opt.impact.gravity = ImpactFitOptions::Gravity::Free; },
                "impact: fit g too (4x the speed sigma; checks the free fall)");
  app->add_flag("--no-ideal-fallback", [args](int) { args->opt.ideal_fallback = false; },
                "fail when an arc is too short to fit, instead of assuming an ideal receiver");
  app->add_option("--threads", args->opt.num_threads, "threads, 0 = all cores (the results do not depend on it)");
  app->add_flag("--online", args->online,
                "the online tracker (radar watch's) over the recording block by block: every drop, the result a "
                "stream of it gives (docs/daq.md)");
  app->add_option("--iq-from", args->iq_from, "--online: a result of this setup whose IQ corrections the first drop reuses")
      ->needs("--online");
  app->add_flag("-f,--force", args->force, "overwrite an existing output");
  app->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  app->add_flag("--timings", args->timings, "print the wall time of each stage");
  return {app, [args, command_line, fit_points, joint_points]() {
            auto& a = *args;
            using Mode = ProcessOptions::Mode;
            const ProcessOptions preset =
                ProcessOptions::preset(a.mode == "fast" ? Mode::Fast : a.mode == "accurate" ? Mode::Accurate : Mode::Batch);
            a.opt.locate.mode = a.locate == "closed-form"    ? LocateOptions::Mode::ClosedForm
                                : a.locate == "gauss-newton" ? LocateOptions::Mode::Fast
                                : a.locate == "ceres"        ? LocateOptions::Mode::Accurate
                                                             : preset.locate.mode;
            a.opt.batch = preset.batch;
            if (!fit_points->count()) a.opt.max_fit_points = preset.max_fit_points;
            if (!joint_points->count()) a.opt.vertical.max_points = preset.vertical.max_points;
            using Motion = ProcessOptions::Motion;
            a.opt.motion_model = a.motion == "auto"       ? Motion::Auto
                               : a.motion == "vertical" ? Motion::Vertical
                               : a.motion == "planar"   ? Motion::Planar
                               : a.motion == "free"     ? Motion::Free
                                                        : Motion::Scene;
            a.opt.iq.algebraic = a.algebraic == "direct"   ? AlgebraicFit::Direct
                                 : a.algebraic == "taubin" ? AlgebraicFit::Taubin
                                                           : AlgebraicFit::Hyper;
            a.opt.phase.method = preset.phase.method;  // increments when fast, unless told
            if (a.phase == "atan2") a.opt.phase.method = PhaseOptions::Method::Atan2;
            if (a.phase == "increments") a.opt.phase.method = PhaseOptions::Method::Increments;
            a.opt.doppler = a.phase == "doppler";
            using Joint = ProcessOptions::JointFit;
            a.opt.joint_fit = a.joint == "auto" ? Joint::Auto : a.joint == "always" ? Joint::Always : Joint::Never;
            using Declared = ProcessOptions::Declared;
            a.opt.estimate_bed_index = a.bed_index == "known"      ? Declared::No
                                       : a.bed_index == "estimate" ? Declared::Yes
                                                                   : Declared::Scene;
            a.opt.lateral_drift = a.drift == "off" ? Declared::No : a.drift == "on" ? Declared::Yes : Declared::Scene;
            if (!a.constants.empty()) a.opt.receiver_constants = load_receiver_constants(a.constants);
            std::vector<std::string> notes;
            if (!a.geometry.empty()) {
              const CalibratedGeometry cal = read_geometry_file(a.geometry);
              a.opt.geometry = cal.geometry, a.opt.geometry_source = a.geometry;
              const bool use_receivers = a.constants.empty() && a.opt.scene_receiver_constants && !cal.receivers.empty();
              if (use_receivers) a.opt.receiver_constants = cal.receiver_constants();
              notes = undetermined_warnings(cal, a.geometry, use_receivers);
            }
            a.opt.validate();
            // Before the work, not after: a refused output must not cost a whole run.
            check_output_path(a.output, a.force, a.input);
            if (!a.csv.empty()) check_output_path(a.csv, a.force, a.input);
            Progress bar("radar process", !a.quiet);
            a.opt.progress = [&bar](double f) { bar.update(f); };
            OnlineTrackerOptions online;
            online.process = a.opt;
            if (!a.iq_from.empty()) online.initial_iq = read_iq_corrections(a.iq_from);
            ProcessResult r = a.online ? track_recording_online(a.input, online).result : process_recording(a.input, a.opt);
            bar.done();
            r.diagnostics.insert(r.diagnostics.begin(), notes.begin(), notes.end());  // in the result's too
            const Provenance prov = Provenance::current(command_line, a.opt.to_json());
            const auto write_start = std::chrono::steady_clock::now();
            write_result(a.output, r, prov, a.input, a.force);
            if (!a.csv.empty()) write_trajectory_csv(a.csv, r, a.input, a.force);
            r.stage_seconds.emplace_back(
                "write", std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count());
            if (a.timings)
              for (const auto& [stage, s] : r.stage_seconds) fmt::print(stderr, "{:>24}: {:8.2f} ms\n", stage, 1e3 * s);
            for (const auto& d : r.diagnostics) std::cerr << "radar: warning: " << d << "\n";
            if (!a.quiet) {
              if (r.impact.found)
                fmt::print("impact speed {:.5f} m/s +- {:.2g} m/s at t = {:.5f} s ({}){}\n", r.impact.speed_mps,
                           r.impact.speed_sigma_mps, r.impact.time_s, r.impact.method,
                           r.impact.fitted_gravity_mps2 > 0 ? fmt::format("; g = {:.4f} +- {:.2g} m/s^2",
                                                                          r.impact.fitted_gravity_mps2,
                                                                          r.impact.fitted_gravity_sigma_mps2)
                                                            : "");
              else
                fmt::print("no impact: the projectile never reached the bed\n");
            }
            return 0;
          }};
}

}  // namespace radar::app
