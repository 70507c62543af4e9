// radar calibrate CAL1.h5 CAL2.h5 ... -o GEOMETRY.json   (docs/calibration.md)
// radar calibrate --plan RIG.json --release-point X,Y,Z ...
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/resources.h"
#include "apps/progress.h"
#include "calibration/calibrate.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/geometry_file.h"
#include "libradar/files/scene_json.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/sim_rig.h"
#include "libradar/sim/simulator.h"

namespace radar::app {
namespace {

struct Args {
  std::vector<std::string> inputs, points, stages;
  std::string output, plan, report, plots, script;  // empty: the installed one
  bool force = false, quiet = false, fixed_receivers = false;
  calib::CalibrationOptions opt;
};

std::vector<Vec3> release_points(const std::vector<std::string>& texts) {
  std::vector<Vec3> out;
  for (const std::string& t : texts) out.push_back(parse_point(t, "--release-point"));
  return out;
}

int run_plan(const Args& a) {
  if (!a.inputs.empty()) throw ConfigError("--plan: give the rig's scene, not recordings");
  if (a.points.empty()) throw ConfigError("--plan: give the proposed release points (--release-point X,Y,Z, repeated)");
  const SimOptions rig = load_sim_scene(a.plan);
  const calib::CalibrationResult r = calib::predict(calib::plan_runs(rig, release_points(a.points), a.opt), a.opt);
  fmt::print("{}", r.report());
  return 0;
}

// The plots: residuals per receiver and run, drawn by matplotlib (no plotting library in C++).
void plot(const Args& a, const calib::CalibrationResult& r) {
  make_output_dir(a.plots);
  const std::string csv = (std::filesystem::path(a.plots) / "residuals.csv").string();
  const std::string png = (std::filesystem::path(a.plots) / "residuals.png").string();
  calib::write_residuals_csv(csv, r, a.force);
  const std::string script = a.script.empty() ? share_path("scripts/plot_residuals.py") : a.script;
  if (const int rc = run_python(script, {csv, png}); rc != 0)
    fmt::print(stderr, "radar: warning: the residual plot was not drawn ({} exited {}); the CSV is in {}\n", script, rc, csv);
}

}  // namespace

Command add_calibrate(CLI::App& root, const std::string& command_line) {
  auto args = std::make_shared<Args>();
  auto* app = root.add_subcommand("calibrate", "Antenna geometry and receiver IQ constants from drops of known release points");
  app->add_option("recordings", args->inputs, "calibration drops (radar-iq v1), each released from its scene's initial_position_m");
  app->add_option("-o,--output", args->output, "geometry file to write (JSON, docs/calibration.md)");
  app->add_option("--plan", args->plan, "predict, before measuring, the precision of the release points given for this rig (scene JSON)");
  app->add_option("--release-point", args->points, "a proposed release point X,Y,Z [m] for --plan (repeat)");
  app->add_option("--stage", args->stages,
                  "a stage run REC.h5,STAGE.csv: the target moved through the CSV's positions (t_s,x_m,y_m,z_m) (repeat)");
  app->add_option("--prior-sigma", args->opt.prior_sigma_m,
                  "1-sigma of the nominal antenna positions [m] (the tape measure's), 0 = the data alone");
  app->add_option("--poorly-determined", args->opt.poorly_determined_m,
                  "name the antennas' directions known worse than this 1-sigma [m] as poorly determined");
  app->add_flag("--fixed-receivers", args->fixed_receivers,
                "hold each receiver's gain and skew at the scene's receiver_constants (or its own fits) instead of fitting them");
  app->add_option("--points-per-run", args->opt.max_points_per_run, "block means of each drop in the joint fit");
  app->add_option("--block", args->opt.block_s, "block-mean length [s]");
  app->add_option("--huber", args->opt.huber_sigma, "robust loss threshold [noise sigmas], 0 = plain least squares");
  app->add_option("--report", args->report, "also write the readable report to this file");
  app->add_option("--plots", args->plots, "write residuals.csv and residuals.png (per receiver and run) into this directory");
  app->add_option("--plot-script", args->script, "the matplotlib script that draws the residuals");
  app->add_flag("-f,--force", args->force, "overwrite existing outputs");
  app->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  return {app, [args, command_line]() {
            Args& a = *args;
            a.opt.estimate_receivers = !a.fixed_receivers;
            a.opt.validate();
            if (!a.plan.empty()) return run_plan(a);
            if (a.inputs.empty() && a.stages.empty())
              throw ConfigError("calibrate: give the calibration recordings (or --plan RIG.json)");
            if (a.output.empty()) throw ConfigError("calibrate: -o GEOMETRY.json is required");
            std::vector<std::string> inputs = a.inputs, outputs = {a.output, a.report};
            for (const std::string& st : a.stages)  // REC.h5,STAGE.csv
              inputs.insert(inputs.end(), {st.substr(0, st.rfind(',')), st.substr(st.rfind(',') + 1)});
            for (const char* f : {"residuals.csv", "residuals.png"})
              if (!a.plots.empty()) outputs.push_back((std::filesystem::path(a.plots) / f).string());
            refuse_outputs_over_inputs(inputs, outputs);
            check_output_path(a.output, a.force);
            if (!a.report.empty()) check_output_path(a.report, a.force);
            if (!a.plots.empty()) make_output_dir(a.plots);  // refused now, not after the solve
            std::vector<calib::CalibrationRun> runs;
            Progress bar("radar calibrate", !a.quiet);  // the runs' reduction is the long part; the solve follows
            for (const std::string& in : a.inputs) {
              bar.update(0.9 * double(runs.size()) / double(a.inputs.size() + a.stages.size()), in);
              runs.push_back(calib::load_run(in, a.opt));
            }
            for (const std::string& st : a.stages) {
              const auto comma = st.rfind(',');
              if (comma == std::string::npos) throw ConfigError(fmt::format("--stage '{}': must be REC.h5,STAGE.csv", st));
              runs.push_back(
                  calib::load_stage_run(st.substr(0, comma), calib::read_stage_file(st.substr(comma + 1)), a.opt));
            }
            bar.update(0.9, "bundle adjustment");
            calib::CalibrationResult r = calib::calibrate(runs, a.opt);
            bar.done();
            r.geometry.fit_json = r.fit_json();
            const Provenance prov = Provenance::current(command_line, a.opt.to_json());
            r.geometry.provenance_json = nlohmann::json{{"toolkit_version", prov.toolkit_version},
                                                        {"command_line", prov.command_line},
                                                        {"options", nlohmann::json::parse(prov.options_json)}}
                                             .dump(2);
            write_geometry_file(a.output, r.geometry, a.force);
            if (!a.report.empty()) write_text_atomically(a.report, r.report(), a.force);
            if (!a.plots.empty()) plot(a, r);
            if (!a.quiet) fmt::print("{}\nwrote {}\n", r.report(), a.output);
            return 0;
          }};
}

}  // namespace radar::app
