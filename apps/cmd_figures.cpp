// radar plot RESULT.h5 [-o DIR]        a result's figures as PNG (docs/figures.md)
// radar report RESULT.h5 [-o PAGE.html] one self-contained HTML page: figures, numbers, provenance
// radar dem plot FIELDS.h5 [-o DIR]     the study's figures of a DEM run's fields (docs/dem.md)
// The input is read here first, so that a bad file is named as everywhere (exit 2); the
// drawing is matplotlib's, in apps/result_figures.py and apps/dem_figures.py.
#include <fmt/format.h>

#include <filesystem>
#include <functional>
#include <iterator>
#include <memory>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/resources.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/base/version.h"
#include "libradar/dem/fields_file.h"
#include "libradar/files/result_file.h"

namespace radar::app {
namespace {
namespace fs = std::filesystem;

const char* const kFigures[] = {"iq.png", "paths.png", "motion.png", "residuals.png"};
// dem_figures.py's: the maps always, cavity and pressure_profile when their groups exist.
const char* const kDemFigures[] = {"packing_fraction.png", "velocity_z.png",  "velocity_rho.png",
                                   "kinetic_pressure.png", "cavity.png",      "pressure_profile.png"};
constexpr int kScriptSaidWhy = 4;

struct Args {
  std::string result, output, recording, script;  // empty: the installed one
  bool force = false;
};

// /usr/bin/python3 SCRIPT WHAT RESULT OUT [--recording REC] --made-by "radar VERSION+COMMIT"
// (resources.h: no shell, no quoting); the figures and the page name the toolkit that drew them.
// The script's exit code: 0 drawn, 4 it failed, said why in one line and left no figure.
int draw(const Args& a, const char* what, const std::string& out) {
  std::vector<std::string> args = {what, a.result, out, "--made-by", "radar " + toolkit_version_with_commit()};
  if (!a.recording.empty()) args.insert(args.end(), {"--recording", a.recording});
  return run_python(a.script.empty() ? share_path("scripts/result_figures.py") : a.script, args);
}

// The command's exit code for the script's: its own line said why (4), or ours does.
int drawn(int rc, const std::string& input) {
  if (rc == 0) return 0;
  if (rc == kScriptSaidWhy) return 1;
  throw ProcessingError(fmt::format("{}: the figures could not be drawn (/usr/bin/python3 exited {})", input, rc));
}

// Makes DIR (or finds it), refuses figures that exist without --force, and runs the script:
// the command's exit code. A failure removes the folder it made, if the failure left it empty.
int draw_into(const std::string& dir, const char* const* names, std::size_t count, const std::vector<std::string>& inputs,
              bool force, const std::function<int()>& script) {
  std::vector<std::string> outputs = {dir};
  for (std::size_t i = 0; i < count; ++i) outputs.push_back((fs::path(dir) / names[i]).string());
  refuse_outputs_over_inputs(inputs, outputs);
  const bool made = make_output_dir(dir);
  for (std::size_t i = 1; i < outputs.size(); ++i) check_output_path(outputs[i], force, inputs[0]);
  const int rc = script();
  std::error_code ec;
  if (rc != 0 && made) fs::remove(dir, ec);
  return drawn(rc, inputs[0]);
}

// --times T1,T2,...: each within the run's frames (half a frame's step beyond its ends).
void check_times(const std::vector<double>& times, const FieldsFile& f, const std::string& path) {
  if (f.time_s.empty()) throw DataError(path, "no frames to draw");
  const double half = f.time_s.size() > 1 ? 0.5 * (f.time_s.back() - f.time_s.front()) / double(f.time_s.size() - 1) : 0;
  for (double t : times)
    if (!(t >= f.time_s.front() - half && t <= f.time_s.back() + half))
      throw ConfigError(fmt::format("--times {}: outside the run's frames, {} to {} s ({})", t, f.time_s.front(),
                                    f.time_s.back(), path));
}

void add_common(CLI::App* app, Args& a, const char* output_help) {
  app->add_option("result", a.result, "radar-result v1 file (radar process)")->required();
  app->add_option("-o,--output", a.output, output_help);
  app->add_option("--recording", a.recording, "the recording, when the result's input_file is not where it was");
  app->add_flag("-f,--force", a.force, "overwrite existing figures or page");
  app->add_option("--script", a.script, "the matplotlib script that draws them");
}

}  // namespace

Command add_plot(CLI::App& root, const std::string& /*command_line*/) {
  auto a = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("plot", "a result's figures as PNG: I/Q, paths, z(t) and v(t), residuals");
  add_common(app, *a, "folder of the figures (default: RESULT's name without .h5, beside it)");
  return {app, [a]() {
            read_result(a->result);  // a bad file: DataError naming it, before anything is drawn
            const std::string dir = a->output.empty() ? fs::path(a->result).replace_extension("").string() : a->output;
            return draw_into(dir, kFigures, std::size(kFigures), {a->result, a->recording, a->script}, a->force,
                             [&] { return draw(*a, "plot", dir); });
          }};
}

Command add_report(CLI::App& root, const std::string& /*command_line*/) {
  auto a = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("report", "one self-contained HTML page of a result: figures, numbers, provenance");
  add_common(app, *a, "the page (default: RESULT's name with .html)");
  return {app, [a]() {
            read_result(a->result);
            const std::string page = a->output.empty() ? fs::path(a->result).replace_extension(".html").string() : a->output;
            refuse_outputs_over_inputs({a->result, a->recording, a->script}, {page});
            AtomicFile out(page, a->force, a->result);  // a page appears complete or not at all
            if (const int rc = drawn(draw(*a, "report", out.temp_path()), a->result)) return rc;
            out.commit();
            fmt::print("{}\n", page);
            return 0;
          }};
}

Command add_dem_plot(CLI::App& dem, const std::string& /*command_line*/) {
  struct DemArgs {
    std::string fields, output, script;
    std::vector<double> times;
    bool force = false, quiet = false;
  };
  auto a = std::make_shared<DemArgs>();
  CLI::App* app = dem.add_subcommand("plot", "The study's figures: phi, v_z, v_rho, p_k maps in (rho, z), the cavity's "
                                             "collapse, the kinetic pressure's decay (PNG)");
  app->add_option("fields", a->fields, "FIELDS.h5 of radar dem fields (with /cavity, /pressure_profile if made)")->required();
  app->add_option("-o,--output", a->output, "folder of the figures (default: FIELDS's name without .h5, beside it)");
  app->add_option("--times", a->times, "the maps' times T1,T2,... [s]: the frames nearest them (default: four spread "
                                       "over the run)")->delimiter(',');
  app->add_flag("-f,--force", a->force, "overwrite existing figures");
  app->add_flag("-q,--quiet", a->quiet, "no list of the figures on stdout (skipped figures are still named)");
  app->add_option("--script", a->script, "the matplotlib script that draws them");
  return {app, [a]() {
            check_times(a->times, read_fields_file(a->fields), a->fields);  // a bad file: DataError, exit 2
            const std::string dir = a->output.empty() ? fs::path(a->fields).replace_extension("").string() : a->output;
            std::string times;
            for (double t : a->times) times += fmt::format("{}{:.17g}", times.empty() ? "" : ",", t);
            return draw_into(dir, kDemFigures, std::size(kDemFigures), {a->fields, a->script}, a->force, [&] {
              return run_python(a->script.empty() ? share_path("scripts/dem_figures.py") : a->script,
                                {a->fields, dir, "--times", times, "--made-by", "radar " + toolkit_version_with_commit()},
                                a->quiet);
            });
          }};
}

}  // namespace radar::app
