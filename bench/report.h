#pragma once
// `radar bench` (docs/benchmarks.md): every rung of the estimator ladder on the synthetic
// scenes (ladder.h), the throughput on a long recording and on all cores, the batch rung
// against the recording's length, `radar process` against a numpy pipeline side by side, the
// acquisition path (stream.h), the calibration (calibration.h) and the DEM coarse-graining
// (dem.h), as one Markdown report and the ladder's CSV. apps/cmd_bench.cpp only parses its
// options and writes the files.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace radar {

struct BenchConfig {
  bool quick = false;             // four scenes, one seed, shorter recordings (under a minute)
  std::size_t seeds = 0;          // runs per scene and rung; 0 = 1 quick, 3 full
  bool robustness_only = false;   // the robustness table alone (robustness.h)
  std::string work_dir;           // scratch recordings (made and removed)
  std::string radar_binary;       // this `radar`, timed whole against numpy
  std::string numpy_reference;    // the numpy/scipy pipeline's script
  // Runs a program (argv[0] a path) with its output discarded, as an argument vector (no
  // shell: a quote in a path is a character of it); its exit code. Empty: nothing timed.
  std::function<int(const std::vector<std::string>&)> run_quietly;
  std::string bundled_scene;      // the acquisition path's scene (data-samples/drop_h20cm.json)
  std::string rig_scene;          // the calibration's rig (data-samples/rig.json)
  // Called after each ladder row with the fraction done and the row's name; may be empty.
  std::function<void(double, const std::string&, double realtime)> progress;
};

struct BenchReport {
  std::string markdown;  // bench.md
  std::string csv;       // bench.csv: the ladder's rows (the Pareto plot's input)
};

BenchReport run_bench(const BenchConfig& config);

}  // namespace radar
