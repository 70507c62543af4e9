// `radar bench [--quick] [-o DIR]`: every rung of the estimator ladder on synthetic scenes
// (docs/benchmarks.md): a Markdown and a CSV table, and the Pareto front as a PNG.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "apps/commands.h"
#include "apps/progress.h"
#include "calibration/calibrate.h"
#include "daq/stream_bench.h"
#include "libradar/base/errors.h"
#include "libradar/bench/bench.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"

namespace radar::app {
namespace {

std::string machine() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return fmt::format("{}, {} hardware threads", model, std::thread::hardware_concurrency());
}

// The scene or rung of that name (bench_scenes and bench_rungs have each of those used here).
template <typename T>
const T& named(const std::vector<T>& all, const std::string& name) {
  const auto it = std::find_if(all.begin(), all.end(), [&](const T& x) { return x.name == name; });
  if (it == all.end()) throw std::logic_error("radar bench: no scene or rung named " + name);
  return *it;
}

// Independent recordings processed at once, one per thread: the aggregate throughput, and
// whether every thread got exactly the one-thread result (no shared state in libradar).
std::string all_cores(const BenchScene& scene, const BenchRung& rung, const std::string& dir) {
  const unsigned n = std::max(2u, std::thread::hardware_concurrency());
  const std::string file = (std::filesystem::path(dir) / "all-cores.h5").string();
  simulate_to_file(scene.sim, file, Provenance::current("radar bench"), true);
  ProcessOptions opt = rung.opt;
  opt.num_threads = 1;  // one recording per thread
  auto t0 = std::chrono::steady_clock::now();
  const ProcessResult one = process_recording(file, opt);
  const double single = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<ProcessResult> results(n);
  std::vector<std::thread> pool;
  t0 = std::chrono::steady_clock::now();
  for (unsigned i = 0; i < n; ++i) pool.emplace_back([&, i] { results[i] = process_recording(file, opt); });
  for (auto& t : pool) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bool same = true;
  for (const auto& r : results) {
    same = same && r.impact.speed_mps == one.impact.speed_mps && r.trajectory.size() == one.trajectory.size();
    for (std::size_t i = 0; same && i < r.trajectory.size(); ++i)
      same = r.trajectory.position_m[i] == one.trajectory.position_m[i];
  }
  return fmt::format("All cores: {} `{}` runs of `{}` at once, {:.1f} × real time in aggregate ({:.1f} on one "
                     "thread); every thread's trajectory and impact {} the one-thread run's, bit for bit.\n",
                     n, rung.name, scene.name, n * scene.sim.duration_s / wall, scene.sim.duration_s / single,
                     same ? "equal" : "DIFFER FROM");
}

// The streaming path on a long recording, where the fixed-cost fits no longer dominate: whole
// process, pass 2 with its reading, and the fast path alone (IQ correction, phase,
// smoothing, per-sample locate) as multiples of real time, on one thread and with all cores
// (the file read ahead, the receivers' fits side by side).
std::string long_recording(const BenchScene& scene, const std::vector<BenchRung>& rungs, double duration_s,
                           const std::string& dir) {
  BenchScene s = scene;
  s.sim.duration_s = duration_s;
  const std::string file = (std::filesystem::path(dir) / "long.h5").string();
  simulate_to_file(s.sim, file, Provenance::current("radar bench"), true);
  const unsigned all = std::max(2u, std::thread::hardware_concurrency());
  std::string md = fmt::format("Throughput on one {:.1f} s recording of scene `{}` (3 receivers at 200 kHz), best of "
                               "three:\n\n| rung | threads | × real time | pass 2 with the read × real time | fast path × real time | "
                               "speed error [mm/s] |\n|---|---|---|---|---|---|\n",
                               duration_s, scene.name);
  const Truth truth = RecordingReader(file).read_truth();
  for (const auto& r : rungs)
    for (unsigned threads : {1u, all}) {
      ProcessOptions opt = r.opt;
      opt.num_threads = threads;
      double whole = 1e300, stream = 1e300, kernel = 1e300;
      ProcessResult res;
      for (int i = 0; i < 3; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        res = process_recording(file, opt);
        whole = std::min(whole, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        double k = 0, read = 0;
        for (const auto& [stage, sec] : res.stage_seconds) {
          if (stage == "phase and smoothing" || stage == "locate") k += sec;
          if (stage == "pass 2 read") read += sec;
        }
        kernel = std::min(kernel, k), stream = std::min(stream, k + read);
      }
      md += fmt::format("| {} | {} | {:.0f} | {:.0f} | {:.0f} | {:.3g} |\n", r.name, threads, duration_s / whole,
                        duration_s / stream, duration_s / kernel,
                        1e3 * std::abs(res.impact.speed_mps - truth.impact_speed_mps));
    }
  return md;
}

// Whole-process wall time of `radar process --mode fast` and of the numpy/scipy reference
// (tests/reference/numpy_pipeline.py) on one 2.5 s recording, side by side, best of three.
std::string against_numpy(const std::string& dir, const std::string& script) {
  BenchScene s = bench_scenes(true)[0];
  s.sim.duration_s = 2.5;
  const std::string rec = (std::filesystem::path(dir) / "numpy-2.5s.h5").string();
  const std::string out = (std::filesystem::path(dir) / "numpy-2.5s-result.h5").string();
  simulate_to_file(s.sim, rec, Provenance::current("radar bench"), true);
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  auto best = [](const std::string& cmd, int runs) {
    double b = 1e300;
    for (int i = 0; i < runs; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      if (std::system((cmd + " > /dev/null 2>&1").c_str()) != 0) return -1.0;
      b = std::min(b, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return b;
  };
  const double ours = best(fmt::format("'{}' process '{}' -o '{}' --force --mode fast", self, rec, out), 3);
  const double ref = best(fmt::format("/usr/bin/python3 '{}' '{}'", script, rec), 1);
  if (ours <= 0 || ref <= 0) return "Side by side with numpy: not run (radar or /usr/bin/python3 with numpy, scipy, h5py failed).\n";
  return fmt::format("Side by side on one 2.5 s, 3-receiver recording (whole process, radar best of 3): `radar process "
                     "--mode fast` {:.3f} s ({:.0f} × real time), the numpy/scipy reference {:.2f} s: **{:.0f} × "
                     "faster**.\n",
                     ours, 2.5 / ours, ref, ref / ours);
}

}  // namespace

Command add_bench(CLI::App& root, const std::string& /*command_line*/) {
  struct Args {
    bool quick = false, plot = true;
    std::string dir = "bench-results", script = std::string(RADAR_SOURCE_DIR) + "/apps/pareto_plot.py";
    std::string reference = std::string(RADAR_SOURCE_DIR) + "/tests/reference/numpy_pipeline.py";
    std::size_t seeds = 0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("bench", "Measure every rung of the estimator ladder on synthetic scenes");
  app->add_flag("--quick", args->quick, "four scenes, one seed (under a minute)");
  app->add_option("-o,--output-dir", args->dir, "where bench.md, bench.csv and pareto.png go");
  app->add_option("--seeds", args->seeds, "runs per scene and rung (default 1 quick, 3 full)");
  app->add_flag("!--no-plot", args->plot, "skip the Pareto PNG");
  app->add_option("--plot-script", args->script, "the matplotlib script that draws the Pareto front");
  app->add_option("--numpy-reference", args->reference, "the numpy/scipy pipeline timed side by side");
  return {app, [args] {
            const Args& a = *args;
            std::filesystem::create_directories(a.dir);
            const std::string work = (std::filesystem::path(a.dir) / "recordings").string();
            std::filesystem::create_directories(work);
            std::vector<std::uint64_t> seeds;
            for (std::size_t i = 0; i < (a.seeds ? a.seeds : a.quick ? 1 : 3); ++i) seeds.push_back(1000 + i);
            const auto scenes = bench_scenes(a.quick);
            const auto rungs = bench_rungs();
            std::vector<BenchRow> rows;
            bench_run(scenes[0], rungs[0], {seeds[0]}, work);  // warm-up: the first run pays the process's first touches
            Progress bar("radar bench");  // in a terminal; the rows' lines are for logs
            for (const auto& s : scenes)
              for (const auto& r : rungs) {
                rows.push_back(bench_run(s, r, seeds, work));
                if (!::isatty(2))
                  fmt::print(stderr, "bench: {:>10} {:>15}: {:.1f} x real time\n", s.name, r.name, rows.back().realtime);
                bar.update(double(rows.size()) / double(scenes.size() * rungs.size()), s.name + " " + r.name);
              }
            bar.done();
            std::string md = "# Estimator ladder\n\n";
            for (const auto& r : rungs) md += fmt::format("- `{}`: {}\n", r.name, r.when);
            md += "\n";
            for (const auto& s : scenes) md += fmt::format("- scene `{}`: {}\n", s.name, s.what);
            std::vector<BenchRung> streaming;
            for (const auto& r : rungs)
              if (r.name == "fast" || (r.name == "batch" && !a.quick)) streaming.push_back(r);
            md += "\n" + bench_markdown(rows, machine()) + "\n" + all_cores(scenes[0], rungs[0], work) + "\n" +
                  long_recording(scenes[0], streaming, a.quick ? 2.5 : 10.0, work) + "\n" +
                  batch_by_length_markdown({scenes[0], named(scenes, "4rx")}, named(rungs, "batch"),
                                  a.quick ? std::vector<double>{0.5, 2.5} : std::vector<double>{0.5, 2.5, 10.0}, work) +
                  "\n" +
                  against_numpy(work, a.reference) + "\n" +
                  daq::stream_bench_markdown(std::string(RADAR_SOURCE_DIR) + "/data-samples/drop_h20cm.json",
                                             a.quick ? 10.0 : 60.0, work) +
                  "\n" + calib::bench_markdown(std::string(RADAR_SOURCE_DIR) + "/data-samples/rig.json", a.quick, work);
            std::filesystem::remove_all(work);
            const std::string csv = (std::filesystem::path(a.dir) / "bench.csv").string();
            std::ofstream(std::filesystem::path(a.dir) / "bench.md") << md;
            std::ofstream(csv) << bench_csv(rows);
            fmt::print("{}", md);
            if (a.plot) {
              const std::string png = (std::filesystem::path(a.dir) / "pareto.png").string();
              const std::string cmd = fmt::format("/usr/bin/python3 '{}' '{}' '{}'", a.script, csv, png);
              if (std::system(cmd.c_str()) != 0)
                fmt::print(stderr, "radar: warning: no Pareto plot ({} failed: needs python3-matplotlib)\n", cmd);
            }
            return 0;
          }};
}

}  // namespace radar::app
