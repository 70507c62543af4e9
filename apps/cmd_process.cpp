// radar process RECORDING.h5 -o RESULT.h5 [--csv FILE] [every option of the process option table]
#include <fmt/format.h>

#include <chrono>
#include <iostream>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/process_options.h"
#include "apps/progress.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/result_file.h"
#include "libradar/process/online_recording.h"
#include "libradar/process/pipeline.h"

namespace radar::app {
namespace {

struct ProcessArgs {
  std::string input, output, csv;
  bool force = false, quiet = false, timings = false, online = false;
  std::string iq_from;  // --online: the tracker's initial IQ corrections
  ProcessOptionArgs options;
};

void print_impact(const ImpactResult& im) {
  if (!im.found) {
    fmt::print("no impact: the projectile never reached the bed\n");
    return;
  }
  fmt::print("impact speed {:.5f} m/s +- {:.2g} m/s at t = {:.5f} s ({}: {}){}\n", im.speed_mps, im.speed_sigma_mps,
             im.time_s, im.speed_source == "declared_height" ? "NOT MEASURED, from the declared height" : "measured",
             im.method,
             im.fitted_gravity_mps2 > 0
                 ? fmt::format("; g = {:.4f} +- {:.2g} m/s^2", im.fitted_gravity_mps2, im.fitted_gravity_sigma_mps2)
                 : "");
}

}  // namespace

Command add_process(CLI::App& root, const std::string& command_line) {
  auto args = std::make_shared<ProcessArgs>();
  auto* app = root.add_subcommand("process", "Recording in, trajectory and impact speed out");
  app->add_option("recording", args->input, "radar-iq v1 recording (HDF5)")->required();
  app->add_option("-o,--output", args->output, "result file (HDF5)")->required();
  app->add_option("--csv", args->csv, "also write the trajectory as CSV");
  add_process_options(app, args->options);
  app->add_flag("--online", args->online,
                "the online tracker (radar watch's) over the recording block by block: every drop, the result a "
                "stream of it gives (docs/daq.md)");
  app->add_option("--iq-from", args->iq_from, "--online: a result of this setup whose IQ corrections the first drop reuses")
      ->needs("--online");
  app->add_flag("-f,--force", args->force, "overwrite an existing output");
  app->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  app->add_flag("--timings", args->timings, "print the wall time of each stage");
  return {app, [args, command_line]() {
            auto& a = *args;
            std::vector<std::string> notes;
            ProcessOptions opt = given_process_options(a.options, notes);
            // Before the work, not after: a refused output must not cost a whole run.
            refuse_outputs_over_inputs({a.input, a.iq_from}, {a.output, a.csv});
            check_output_path(a.output, a.force, a.input);
            if (!a.csv.empty()) check_output_path(a.csv, a.force, a.input);
            Progress bar("radar process", !a.quiet);
            opt.progress = [&bar](double f) { bar.update(f); };
            OnlineTrackerOptions online;
            online.process = opt;
            if (!a.iq_from.empty()) online.initial_iq = read_iq_corrections(a.iq_from);
            ProcessResult r = a.online ? track_recording_online(a.input, online).result : process_recording(a.input, opt);
            bar.done();
            r.diagnostics.insert(r.diagnostics.begin(), notes.begin(), notes.end());  // in the result's too
            const Provenance prov = Provenance::current(command_line, opt.to_json());
            const auto write_start = std::chrono::steady_clock::now();
            write_result(a.output, r, prov, a.input, a.force);
            if (!a.csv.empty()) write_trajectory_csv(a.csv, r, a.input, a.force);
            r.stage_seconds.emplace_back(
                "write", std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count());
            if (a.timings)
              for (const auto& [stage, s] : r.stage_seconds) fmt::print(stderr, "{:>24}: {:8.2f} ms\n", stage, 1e3 * s);
            for (const auto& d : r.diagnostics) std::cerr << "radar: warning: " << d << "\n";
            if (!a.quiet) print_impact(r.impact);
            return 0;
          }};
}

}  // namespace radar::app
