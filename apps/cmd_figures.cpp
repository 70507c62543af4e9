// radar plot RESULT.h5 [-o DIR]        a result's figures as PNG (docs/figures.md)
// radar report RESULT.h5 [-o PAGE.html] one self-contained HTML page: figures, numbers, provenance
// The result is read here first, so that a bad file is named as everywhere (exit 2); the
// drawing is matplotlib's, in apps/result_figures.py.
#include <fmt/format.h>

#include <filesystem>
#include <memory>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/resources.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/result_file.h"

namespace radar::app {
namespace {
namespace fs = std::filesystem;

const char* const kFigures[] = {"iq.png", "paths.png", "motion.png", "residuals.png"};
constexpr int kScriptSaidWhy = 4;

struct Args {
  std::string result, output, recording, script;  // empty: the installed one
  bool force = false;
};

// /usr/bin/python3 SCRIPT WHAT RESULT OUT [--recording REC] (resources.h: no shell, no quoting).
// The script's exit code: 0 drawn, 4 it failed, said why in one line and left no figure.
int draw(const Args& a, const char* what, const std::string& out) {
  std::vector<std::string> args = {what, a.result, out};
  if (!a.recording.empty()) args.insert(args.end(), {"--recording", a.recording});
  return run_python(a.script.empty() ? share_path("scripts/result_figures.py") : a.script, args);
}

// The command's exit code for the script's: its own line said why (4), or ours does.
int drawn(int rc, const Args& a) {
  if (rc == 0) return 0;
  if (rc == kScriptSaidWhy) return 1;
  throw ProcessingError(fmt::format("{}: the figures could not be drawn (/usr/bin/python3 exited {})", a.result, rc));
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
            std::vector<std::string> outputs = {dir};
            for (const char* f : kFigures) outputs.push_back((fs::path(dir) / f).string());
            refuse_outputs_over_inputs({a->result, a->recording, a->script}, outputs);
            const bool made = make_output_dir(dir);
            for (const char* f : kFigures) check_output_path((fs::path(dir) / f).string(), a->force, a->result);
            const int rc = draw(*a, "plot", dir);
            std::error_code ec;
            if (rc != 0 && made) fs::remove(dir, ec);  // the folder it made, if the failure left it empty
            return drawn(rc, *a);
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
            if (const int rc = drawn(draw(*a, "report", out.temp_path()), *a)) return rc;
            out.commit();
            fmt::print("{}\n", page);
            return 0;
          }};
}

}  // namespace radar::app
