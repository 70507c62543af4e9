#include "bench/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "bench/calibration.h"
#include "bench/dem.h"
#include "bench/ladder.h"
#include "bench/robustness.h"
#include "bench/stream.h"
#include "libradar/base/errors.h"
#include "libradar/process/pipeline.h"
#include "libradar/process/thread_pool.h"
#include "libradar/recording/recording.h"

namespace radar {
namespace {


std::string machine() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return fmt::format("{}, {} hardware threads", model, hardware_threads());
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
  const unsigned n = std::max(2u, hardware_threads());
  const std::string file = (std::filesystem::path(dir) / "all-cores.h5").string();
  simulate_to_file(scene.sim, file, Provenance::current("radar bench"), true);
  ProcessOptions opt = rung.opt;
  opt.num_threads = 1;  // one recording per thread
  auto t0 = std::chrono::steady_clock::now();
  const ProcessResult one = process_recording(file, opt);
  const double single = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<ProcessResult> results(n);
  t0 = std::chrono::steady_clock::now();
  parallel_for(n, n, [&](std::size_t i) { results[i] = process_recording(file, opt); });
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
  const unsigned all = std::max(2u, hardware_threads());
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
std::string against_numpy(const std::string& dir, const BenchConfig& c) {
  if (!c.run_quietly) return "Side by side with numpy: not run.\n";
  BenchScene s = bench_scenes(true)[0];
  s.sim.duration_s = 2.5;
  const std::string rec = (std::filesystem::path(dir) / "numpy-2.5s.h5").string();
  const std::string out = (std::filesystem::path(dir) / "numpy-2.5s-result.h5").string();
  simulate_to_file(s.sim, rec, Provenance::current("radar bench"), true);
  auto best = [&](const std::vector<std::string>& argv, int runs) {
    double b = 1e300;
    for (int i = 0; i < runs; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      if (c.run_quietly(argv) != 0) return -1.0;
      b = std::min(b, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return b;
  };
  const double ours = best({c.radar_binary, "process", rec, "-o", out, "--force", "--mode", "fast"}, 3);
  const double ref = best({"/usr/bin/python3", c.numpy_reference, rec}, 1);
  if (ours <= 0 || ref <= 0) return "Side by side with numpy: not run (radar or /usr/bin/python3 with numpy, scipy, h5py failed).\n";
  return fmt::format("Side by side on one 2.5 s, 3-receiver recording (whole process, radar best of 3): `radar process "
                     "--mode fast` {:.3f} s ({:.0f} × real time), the numpy/scipy reference {:.2f} s: **{:.0f} × "
                     "faster**.\n",
                     ours, 2.5 / ours, ref, ref / ours);
}


// The ladder: every scene through every rung, each row reported as it is done.
std::vector<BenchRow> ladder(const BenchConfig& c, const std::vector<std::uint64_t>& seeds) {
  const auto scenes = bench_scenes(c.quick);
  const auto rungs = bench_rungs();
  std::vector<BenchRow> rows;
  bench_run(scenes[0], rungs[0], {seeds[0]}, c.work_dir);  // warm-up: the first run pays the process's first touches
  for (const auto& s : scenes)
    for (const auto& r : rungs) {
      rows.push_back(bench_run(s, r, seeds, c.work_dir));
      if (c.progress)
        c.progress(double(rows.size()) / double(scenes.size() * rungs.size()), s.name + " " + r.name,
                   rows.back().realtime);
    }
  return rows;
}

std::string legend(const std::vector<BenchScene>& scenes, const std::vector<BenchRung>& rungs) {
  std::string md = "# Estimator ladder\n\n";
  for (const auto& r : rungs) md += fmt::format("- `{}`: {}\n", r.name, r.when);
  md += "\n";
  for (const auto& s : scenes) md += fmt::format("- scene `{}`: {}\n", s.name, s.what);
  return md;
}

}  // namespace

BenchReport run_bench(const BenchConfig& c) {
  std::filesystem::create_directories(c.work_dir);
  if (c.robustness_only) return {robustness_markdown(c.quick, c.work_dir), ""};
  std::vector<std::uint64_t> seeds;
  for (std::size_t i = 0; i < (c.seeds ? c.seeds : c.quick ? 1 : 3); ++i) seeds.push_back(1000 + i);
  const auto scenes = bench_scenes(c.quick);
  const auto rungs = bench_rungs();
  const std::vector<BenchRow> rows = ladder(c, seeds);
  std::vector<BenchRung> streaming;
  for (const auto& r : rungs)
    if (r.name == "fast" || (r.name == "batch" && !c.quick)) streaming.push_back(r);
  const std::string& work = c.work_dir;
  BenchReport out;
  out.markdown = legend(scenes, rungs) + "\n" + bench_markdown(rows, machine()) + "\n" +
                 all_cores(scenes[0], rungs[0], work) + "\n" +
                 long_recording(scenes[0], streaming, c.quick ? 2.5 : 10.0, work) + "\n" +
                 batch_by_length_markdown({scenes[0], named(scenes, "4rx")}, named(rungs, "batch"),
                                          c.quick ? std::vector<double>{0.5, 2.5} : std::vector<double>{0.5, 2.5, 10.0},
                                          work) +
                 "\n" + against_numpy(work, c) + "\n" +
                 stream_bench_markdown(c.bundled_scene, c.quick ? 10.0 : 60.0, work) + "\n" +
                 calibration_bench_markdown(c.rig_scene, c.quick, work) + "\n" + robustness_markdown(c.quick, work) + "\n" +
                 dem_bench_markdown(c.quick);
  out.csv = bench_csv(rows);
  return out;
}

}  // namespace radar
