// `radar bench [--quick] [-o DIR]`: every rung of the estimator ladder on synthetic scenes
// (docs/benchmarks.md): a Markdown and a CSV table, and the Pareto front as a PNG. The
// measurements are bench/'s; this only parses, writes and plots.
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/progress.h"
#include "apps/resources.h"
#include "bench/report.h"
#include "libradar/base/atomic_file.h"

namespace radar::app {

Command add_bench(CLI::App& root, const std::string& /*command_line*/) {
  struct Args {
    bool quick = false, plot = true, robustness_only = false;
    std::string dir = "bench-results", script, reference;
    std::size_t seeds = 0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("bench", "Measure every rung of the estimator ladder on synthetic scenes");
  app->add_flag("--quick", args->quick, "four scenes, one seed (under a minute)");
  app->add_option("-o,--output-dir", args->dir, "where bench.md, bench.csv and pareto.png go");
  app->add_option("--seeds", args->seeds, "runs per scene and rung (default 1 quick, 3 full)");
  app->add_flag("!--no-plot", args->plot, "skip the Pareto PNG");
  app->add_flag("--robustness-only", args->robustness_only,
                "only the robustness table (each bench effect at three strengths): bench.md, no CSV or plot");
  app->add_option("--plot-script", args->script, "the matplotlib script that draws the Pareto front (default: the installed one)");
  app->add_option("--numpy-reference", args->reference, "the numpy/scipy pipeline timed side by side (default: the installed one)");
  return {app, [args] {
            const Args& a = *args;
            BenchConfig c;
            c.quick = a.quick, c.seeds = a.seeds, c.robustness_only = a.robustness_only;
            make_output_dir(a.dir);  // before the hour of measuring, not after it
            check_output_path((std::filesystem::path(a.dir) / "bench.md").string(), true);
            c.work_dir = (std::filesystem::path(a.dir) / "recordings").string();
            c.radar_binary = std::filesystem::read_symlink("/proc/self/exe").string();
            c.numpy_reference = a.reference.empty() ? share_path("scripts/numpy_pipeline.py") : a.reference;
            c.run_quietly = [](const std::vector<std::string>& argv) { return run_program(argv, RunOptions{"", "/dev/null", true, {}}); };
            c.bundled_scene = share_path("data-samples/drop_h20cm.json");
            c.rig_scene = share_path("data-samples/rig.json");
            Progress bar("radar bench");  // in a terminal; the rows' lines are for logs
            c.progress = [&bar](double done, const std::string& row, double realtime) {
              if (!::isatty(2)) fmt::print(stderr, "bench: {}: {:.1f} x real time\n", row, realtime);
              bar.update(done, row);
            };
            const BenchReport report = run_bench(c);
            bar.done();
            std::filesystem::remove_all(c.work_dir);
            const std::string csv = (std::filesystem::path(a.dir) / "bench.csv").string();
            write_text_atomically((std::filesystem::path(a.dir) / "bench.md").string(), report.markdown);
            if (!a.robustness_only) write_text_atomically(csv, report.csv);
            fmt::print("{}", report.markdown);
            if (a.plot && !a.robustness_only) {
              const std::string png = (std::filesystem::path(a.dir) / "pareto.png").string();
              const std::string script = a.script.empty() ? share_path("scripts/pareto_plot.py") : a.script;
              if (const int rc = run_python(script, {csv, png}); rc != 0)
                fmt::print(stderr, "radar: warning: no Pareto plot ({} exited {}: needs python3-matplotlib)\n", script, rc);
            }
            return 0;
          }};
}

}  // namespace radar::app
