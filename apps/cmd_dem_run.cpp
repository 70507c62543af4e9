// radar dem run SCENE.json -o RUN/ [--np N]   a LIGGGHTS run of a DEM scene: the bed settled,
// then the sphere's impact, written as dumps and as a radar result (docs/dem.md)
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "apps/progress.h"
#include "apps/resources.h"
#include "libradar/base/errors.h"
#include "libradar/dem/deck.h"
#include "libradar/dem/dem_scene.h"
#include "libradar/files/result_file.h"
#include "libradar/files/scene_json.h"

namespace radar::app {
namespace {

namespace fs = std::filesystem;

struct RunArgs {
  std::string scene, output, engine = "/usr/bin/liggghts", mpirun = "/usr/bin/mpirun";
  int np = 1;
  bool force = false, quiet = false;
};

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  if (!f.flush()) throw DataError(path.string(), "cannot write");
}

// The last line of `path` that holds "ERROR", else its last non-blank line ("" if none).
std::string last_error_line(const fs::path& path) {
  std::ifstream f(path);
  std::string line, error, last;
  while (std::getline(f, line)) {
    if (line.find("ERROR") != std::string::npos) error = line;
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  }
  return error.empty() ? last : error;
}

// The step of the last thermo row in the log's tail (rows start with the step number), -1 if none.
long long last_thermo_step(const fs::path& log) {
  std::ifstream f(log, std::ios::ate);
  if (!f) return -1;
  const std::streamoff size = f.tellg();
  f.seekg(std::max<std::streamoff>(0, size - 4096));
  std::string line;
  long long step = -1;
  while (std::getline(f, line)) {
    long long s = 0;
    char rest = 0;
    // "   12000     2100  7.66e-09": an integer, then at least one more column.
    if (std::sscanf(line.c_str(), " %lld %c", &s, &rest) == 2 && line.find_first_of("0123456789") == line.find_first_not_of(' '))
      step = s;
  }
  return step;
}

// Runs one deck in the run's directory; ProcessingError with the engine's last error line
// when it fails. The engine's stdout goes to NAME.out (line-buffered: LIGGGHTS loses its
// error message on an abort without a terminal otherwise), its log to NAME.log.
void run_engine(const RunArgs& a, const fs::path& dir, const std::string& name, long long steps) {
  std::vector<std::string> argv;
  if (a.np > 1) {
    argv = {a.mpirun, "-np", std::to_string(a.np)};
    if (::geteuid() == 0) argv.insert(argv.begin() + 1, "--allow-run-as-root");  // Open MPI refuses root otherwise
  }
  for (const char* s : {"/usr/bin/stdbuf", "-oL"}) argv.push_back(s);
  for (const std::string& s : {a.engine, std::string("-in"), name + ".liggghts", std::string("-log"), name + ".log"})
    argv.push_back(s);
  const fs::path log = dir / (name + ".log"), out = dir / (name + ".out");
  Progress bar(fmt::format("radar dem run: {}", name), !a.quiet);
  RunOptions opt;
  opt.directory = dir.string(), opt.stdout_path = out.string();
  opt.poll = [&] {
    const long long s = last_thermo_step(log);
    if (s >= 0) bar.update(std::min(1.0, double(s) / double(steps)), fmt::format("step {} of {}", s, steps));
  };
  const int rc = run_program(argv, opt);
  bar.done();
  // 127: stdbuf (or mpirun) could not start the engine, or could not be started itself.
  if (rc == 127) throw DataError(a.engine, "cannot run it (install Debian's liggghts and openmpi-bin)");
  if (rc != 0) {
    std::string why = last_error_line(out);
    if (why.empty()) why = last_error_line(log);
    throw ProcessingError(fmt::format("the {} run failed (exit {}; {}): {}", name, rc, out.string(),
                                      why.empty() ? "no output" : why));
  }
}

DumpFrame read_one_frame(const fs::path& path, double dt) {
  DumpReaderOptions o;
  o.timestep_s = dt;
  DumpReader r(path.string(), o);
  DumpFrame f;
  if (!r.next(f)) throw ProcessingError(path.string() + ": the engine wrote no frame");
  return f;
}

int run_dem(const RunArgs& a, const std::string& command_line) {
  const DemScene s = load_dem_scene(a.scene);
  require(a.np >= 1 && a.np <= 4096, "--np", a.np, "in [1, 4096]");
  const fs::path dir(a.output);
  if (fs::exists(dir) && !fs::is_empty(dir) && !a.force)
    throw DataError(a.output, "exists and is not empty: -f to run into it");
  fs::create_directories(dir);
  const double dt = s.step_s();
  write_text(dir / "scene.json", to_json(s));
  write_text(dir / "settle.liggghts", settle_deck(s));
  if (!a.quiet)
    fmt::print("radar dem run: settling {} beads for {:.4g} s at {:.3g} s steps ({} steps)\n", s.bead_count(),
               s.settle_time_s, dt, steps_for(s.settle_time_s, dt));
  std::fflush(stdout);
  run_engine(a, dir, "settle", steps_for(s.settle_time_s, dt));
  const DumpFrame bed = read_one_frame(dir / "settle.dump", dt);
  const SphereStart start = sphere_start(s, bed);
  write_text(dir / "impact.liggghts", impact_deck(s, start));
  if (!a.quiet)
    fmt::print("radar dem run: {} beads settled, top {:.2f} mm under the axis; the sphere in at {:.4g} m/s for {:.4g} s\n",
               bed.size(), 1e3 * (start.contact_z_m - s.sphere_radius_m), s.contact_speed_mps(), s.impact_time_s);
  std::fflush(stdout);
  run_engine(a, dir, "impact", steps_for(s.impact_time_s, dt));
  Trajectory t = read_sphere_dump((dir / "sphere.dump").string(), dt);
  // The bed's top where the sphere really is (the engine placed it within the jitter).
  const double contact_z = contact_height(bed, t.position_m[0].x(), t.position_m[0].y(), s.sphere_radius_m);
  write_text(dir / "drag_scene.json", to_setup_json(run_setup(s, contact_z)) + "\n");
  write_text(dir / "trajectory.csv", trajectory_csv(t, contact_z));
  const ProcessResult r = run_result(s, std::move(t), contact_z);
  nlohmann::json options = nlohmann::json::parse(to_json(s));
  // Its input named absolutely: the result is read from anywhere, not only from where the run
  // was launched.
  write_result((dir / "result.h5").string(), r, Provenance::current(command_line, options.dump()),
               canonical_path((dir / "drag_scene.json").string()), true);
  if (!a.quiet)
    fmt::print("radar dem run: {} sphere samples, {}; wrote {}\n", r.trajectory.size(),
               r.impact.found ? fmt::format("first contact at {:.4f} s, {:.4f} m/s", r.impact.time_s, r.impact.speed_mps)
                              : std::string("no contact with the bed"),
               (dir / "result.h5").string());
  return 0;
}

}  // namespace

Command add_dem_run(CLI::App& dem, const std::string& command_line) {
  auto a = std::make_shared<RunArgs>();
  auto* app = dem.add_subcommand("run", "Run a DEM scene with LIGGGHTS: settle the bed, then the impact; dumps and a radar result");
  app->add_option("scene", a->scene, "the DEM scene (JSON, docs/dem.md)")->required()->check(CLI::ExistingFile);
  app->add_option("-o,--output", a->output, "the run's directory (decks, logs, dumps, result.h5)")->required();
  app->add_option("--np", a->np, "MPI processes (mpirun -np N beyond 1)");
  app->add_option("--engine", a->engine, "the LIGGGHTS executable (a path)");
  app->add_flag("-f,--force", a->force, "run into a directory that is not empty (its files replaced)");
  app->add_flag("-q,--quiet", a->quiet, "no progress or summary");
  return {app, [a, command_line]() { return run_dem(*a, command_line); }};
}

}  // namespace radar::app
