// radar analyze drag RESULT.h5   (docs/analysis.md): the seed study's drag law for one run.
#include <fmt/format.h>

#include <memory>

#include "apps/commands.h"
#include "libradar/drag_fit.h"
#include "libradar/drag_io.h"

namespace radar::app {

Command add_analyze(CLI::App& root, const std::string& /*command_line*/) {
  struct Args {
    std::string result, recording;
    bool force = false, quiet = false, fixed_impact = false;
    DragFitOptions opt;
  };
  auto args = std::make_shared<Args>();
  auto* app = root.add_subcommand("analyze", "Granular-impact analysis of processed runs");
  app->require_subcommand(1);
  auto* drag = app->add_subcommand("drag", "Fit the drag law (gamma, kappa) to one run's penetration; writes /drag into the result");
  drag->add_option("result", args->result, "result of radar process (HDF5), updated in place (atomically)")->required();
  drag->add_option("--recording", args->recording, "the recording it came from (mass, g, lambda), if not where the result says");
  drag->add_flag("--fixed-impact", args->fixed_impact, "hold the impact speed and time at the free-fall fit's instead of refining them");
  drag->add_option("--step", args->opt.max_step_s, "RK4 step [s]");
  drag->add_flag("-f,--force", args->force, "replace an existing /drag");
  drag->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  return {app, [args]() {
            Args& a = *args;
            a.opt.refine_impact = !a.fixed_impact;
            a.opt.validate();
            const DragFitResult r = fit_drag(penetration_from_result(a.result, a.recording), a.opt);
            write_drag_group(a.result, r,
                             fmt::format("{{\"max_step_s\": {}, \"refine_impact\": {}}}", a.opt.max_step_s,
                                         a.opt.refine_impact),
                             a.force);
            if (!a.quiet)
              fmt::print("gamma {:.5g} +- {:.2g} kg/m, kappa {:.5g} +- {:.2g} N/m, z_max {:.3f} +- {:.2g} mm, stop {}, "
                         "impact {:.5f} +- {:.2g} m/s{}; residual RMS {:.3g} um over {} points\n",
                         r.gamma_kg_per_m, r.gamma_sigma, r.kappa_n_per_m, r.kappa_sigma, 1e3 * r.z_max_m,
                         1e3 * r.z_max_sigma_m,
                         r.stop_time_s >= 0 ? fmt::format("{:.4f} s", r.stop_time_s) : std::string("beyond the data"),
                         r.impact_speed_mps, r.impact_speed_sigma_mps,
                         r.accelerating_phase ? "; accelerating at first (gravity above drag at contact)" : "",
                         1e6 * r.residual_rms_m, r.points);
            return 0;
          }};
}

}  // namespace radar::app
