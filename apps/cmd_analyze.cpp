// radar analyze drag RESULT.h5          the seed study's drag law for one run
// radar analyze campaign RUNS... -o DIR  many runs side by side, their table, laws and figures
// (docs/analysis.md)
#include <fmt/format.h>

#include <filesystem>
#include <memory>

#include "apps/campaign_runner.h"
#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/resources.h"
#include "apps/process_options.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/drag_io.h"
#include "libradar/fit/drag_fit.h"
#include "libradar/process/campaign.h"

namespace radar::app {
namespace {

struct CampaignArgs {
  std::vector<std::string> runs, merge;
  std::string dir, csv_scene, script;  // empty: the installed one
  int jobs = 0;
  bool redo = false, quiet = false, plots = true;
  ProcessOptionArgs process;  // every option of radar process; the mode accurate unless given
};

const char* const kCampaignFigures[] = {"trajectories.png", "drag_speed.png", "zmax_speed.png", "zmax_power.png"};

// Every file the campaign may write, for the check that none is an input.
std::vector<std::string> campaign_outputs(const CampaignArgs& a, const std::string& root) {
  namespace fs = std::filesystem;
  std::vector<std::string> out = {a.dir};
  for (const char* f : {"campaign.csv", "campaign-laws.txt"}) out.push_back((fs::path(a.dir) / f).string());
  for (const char* f : kCampaignFigures) out.push_back((fs::path(a.dir) / f).string());
  for (const std::string& in : a.runs) {
    const RunFiles f = run_files(in, a.dir, root);
    // A trajectory or a result given as a run writes its model only: the result stays as it is.
    if (fs::path(in).extension() == ".csv" || is_result_file(in)) out.push_back(f.model);
    else out.insert(out.end(), {f.result, f.model, f.identity});
  }
  return out;
}

int run_campaign(const CampaignArgs& given) {
  namespace fs = std::filesystem;
  CampaignArgs a = given;
  a.runs = campaign_inputs(given.runs);
  if (a.dir.empty()) throw ConfigError("analyze campaign: -o DIR is required");
  if (a.runs.empty() && a.merge.empty()) throw ConfigError("analyze campaign: give the runs (or --merge TABLE.csv ...)");
  std::vector<std::string> inputs = a.runs;
  inputs.insert(inputs.end(), a.merge.begin(), a.merge.end());
  inputs.insert(inputs.end(), {a.csv_scene, a.script});
  CampaignJob job;
  job.dir = a.dir, job.root = common_folder(a.runs), job.csv_scene = a.csv_scene;
  refuse_outputs_over_inputs(inputs, campaign_outputs(a, job.root));
  // Before any run is processed: a campaign must not spend hours to fail at its table.
  make_output_dir(a.dir);
  const std::string table = (fs::path(a.dir) / "campaign.csv").string(), laws = (fs::path(a.dir) / "campaign-laws.txt").string();
  check_output_path(table, true);
  std::vector<CampaignRow> rows;
  for (const std::string& t : a.merge)  // per-run tables of earlier jobs (a job array), merged
    for (CampaignRow& r : read_campaign_table(t)) {
      if (!r.trajectory_csv.empty())  // named relative to its table: now relative to the merged one
        r.trajectory_csv = fs::relative(fs::absolute(fs::path(t).parent_path() / r.trajectory_csv), fs::absolute(a.dir)).string();
      rows.push_back(std::move(r));
    }
  std::vector<std::string> notes;
  job.run.process = given_process_options(a.process, notes, ProcessOptions::Mode::Accurate);
  for (const std::string& n : notes) fmt::print(stderr, "radar: warning: {}\n", n);
  if (!a.process.given.at("threads")->count()) job.run.process.num_threads = 1;  // the runs are the parallelism
  job.run.redo = a.redo;
  std::vector<RunNotes> run_notes(a.runs.size());
  auto one = [&](std::size_t i) { return campaign_job(a.runs[i], job, run_notes[i]); };
  for (CampaignRow& r : run_parallel(a.runs.size(), a.jobs, one, !a.quiet)) rows.push_back(std::move(r));
  fmt::print(stderr, "{}", describe(run_notes, a.runs, a.quiet));
  write_campaign_table(table, rows, true);
  const std::string summary = campaign_summary(rows);
  write_text_atomically(laws, summary);
  if (a.plots) {
    const std::string script = a.script.empty() ? share_path("scripts/analysis_plots.py") : a.script;
    if (const int rc = run_python(script, {table, a.dir}, true); rc != 0)
      fmt::print(stderr, "radar: warning: the figures were not drawn ({} exited {})\n", script, rc);
  }
  if (!a.quiet) fmt::print("{}wrote {}\n", summary, table);
  std::size_t failed = 0, reused = 0;
  for (const auto& r : rows) failed += !r.ok(), reused += r.reused;
  if (reused && !a.quiet)
    fmt::print(stderr, "radar: {} of the runs done before: their results kept (--redo redoes them)\n", reused);
  return failed == rows.size() ? 1 : 0;  // some runs failing is the campaign's news, not its failure
}

}  // namespace

Command add_analyze(CLI::App& root, const std::string& /*command_line*/) {
  struct Args {
    std::string result, recording, csv_scene, model;
    bool force = false, quiet = false, fixed_impact = false;
    DragFitOptions opt;
  };
  auto args = std::make_shared<Args>();
  auto* app = root.add_subcommand("analyze", "Granular-impact analysis of processed runs");
  app->require_subcommand(1);
  auto* drag = app->add_subcommand("drag", "Fit the drag law (gamma, kappa) to one run's penetration; writes /drag into the result");
  drag->add_option("result", args->result,
                   "result of radar process (HDF5), updated in place (atomically); or an intruder trajectory (.csv)")
      ->required();
  drag->add_option("--csv-scene", args->csv_scene, "for a .csv trajectory: scene JSON with mass, g, lambda, contact height");
  drag->add_option("--model", args->model, "also write the data and the fitted law as CSV (for figures)");
  drag->add_option("--recording", args->recording, "the recording it came from (mass, g, lambda), if not where the result says");
  drag->add_flag("--fixed-impact", args->fixed_impact, "hold the impact speed and time at the free-fall fit's instead of refining them");
  drag->add_option("--step", args->opt.max_step_s, "RK4 step [s]");
  drag->add_flag("-f,--force", args->force, "replace an existing /drag");
  drag->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  auto c = std::make_shared<CampaignArgs>();
  auto* camp = app->add_subcommand("campaign", "Process and fit many runs side by side; the table, the laws across runs, the figures");
  camp->add_option("runs", c->runs,
                   "recordings (radar-iq v1), results (a radar dem run's RUN/result.h5 or RUN/), or intruder trajectories "
                   "(.csv, docs/analysis.md)");
  camp->add_option("-o,--output-dir", c->dir, "where the results, campaign.csv, campaign-laws.txt and the PNGs go")->required();
  camp->add_option("--jobs", c->jobs, "runs side by side, 0 = all cores");
  camp->add_flag("--redo", c->redo, "redo runs whose result already holds /drag (default: read them back)");
  camp->add_option("--merge", c->merge, "campaign.csv tables of earlier jobs to merge (a job array's), before the runs");
  camp->add_option("--csv-scene", c->csv_scene, "scene JSON for the .csv runs: mass, g, lambda and the contact height");
  camp->add_flag("!--no-plots", c->plots, "skip the figures");
  camp->add_option("--plot-script", c->script, "the matplotlib script that draws the figures");
  camp->add_flag("-q,--quiet", c->quiet, "no progress bar or summary");
  add_process_options(camp, c->process);  // for the recordings; --mode accurate unless given
  return {app, [args, c, camp]() {
            if (camp->parsed()) return run_campaign(*c);
            Args& a = *args;
            a.opt.refine_impact = !a.fixed_impact;
            a.opt.validate();
            const bool csv = std::filesystem::path(a.result).extension() == ".csv";
            refuse_outputs_over_inputs({a.result, a.recording, a.csv_scene}, {a.model});
            if (!a.model.empty()) check_output_path(a.model, a.force);
            const DragFitResult r = fit_drag(
                csv ? penetration_from_csv(a.result, a.csv_scene) : penetration_from_result(a.result, a.recording), a.opt);
            if (!csv)  // a CSV is someone else's file: the fit goes to stdout and --model only
              write_drag_group(a.result, r,
                               fmt::format("{{\"max_step_s\": {}, \"refine_impact\": {}}}", a.opt.max_step_s,
                                           a.opt.refine_impact),
                               a.force);
            if (!a.model.empty()) write_drag_model_csv(a.model, r);
            if (!a.quiet)
              fmt::print("gamma {:.5g} +- {:.2g} kg/m, kappa {:.5g} +- {:.2g} N/m, z_max {:.3f} +- {:.2g} mm, stop {}, "
                         "impact {:.5f} +- {:.2g} m/s{}; residual RMS {:.3g} um over {} points\n",
                         r.gamma_kg_per_m, r.gamma_sigma, r.kappa_n_per_m, r.kappa_sigma, 1e3 * r.z_max_m,
                         1e3 * r.z_max_sigma_m,
                         r.stop_time_s >= 0 ? fmt::format("{:.4f} s", r.stop_time_s) : std::string("beyond the data"),
                         r.impact_speed_mps, r.impact_speed_sigma_mps,
                         r.accelerating_phase ? "; accelerating at first (gravity above drag at contact)" : "",
                         1e6 * r.residual_rms_m, r.points);
            if (r.gamma_sigma > 0.3 * r.gamma_kg_per_m) fmt::print(stderr, "radar: warning: {}\n", r.message);
            return 0;
          }};
}

}  // namespace radar::app
