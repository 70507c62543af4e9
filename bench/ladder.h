#pragma once
// The estimator ladder, measured (`radar bench`, docs/benchmarks.md): synthetic scenes with
// known truth through every rung, error against truth, efficiency against the Cramer-Rao
// bound, throughput as a multiple of real time, peak memory.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "libradar/process/pipeline.h"
#include "libradar/base/memory.h"
#include "libradar/sim/score.h"
#include "libradar/sim/simulator.h"

namespace radar {

struct BenchScene {
  std::string name, what;  // short key; one line on what it tests
  SimOptions sim;
};

struct BenchRung {
  std::string name, when;  // short key; one line on when to use it
  ProcessOptions opt;
  bool known_constants = false;  // give the truth's gain and skew (calibrated receivers)
  bool per_sample = false;       // no smoothing, every sample: the per-sample path error
};

// The bundled sample's rig and drop (data-samples/drop_h20cm.json: tx and receivers 1.4 m
// to +x, a 0.2 m fall), 0.4 s: the scenes' starting point.
SimOptions nominal_scene();

// quick: few scenes, short recordings (the README's run, well under a minute).
std::vector<BenchScene> bench_scenes(bool quick);
std::vector<BenchRung> bench_rungs();

struct BenchRow {
  std::string scene, rung;
  std::size_t runs = 0, failed = 0;
  std::string failure;              // the first failure's message
  double speed_error_rms_mps = 0;   // impact speed against truth, RMS over the runs that worked
  double speed_error_rel = 0;       // the same relative to the true speed (0 for a release at the surface)
  double speed_sigma_mps = 0;       // mean reported 1-sigma
  double speed_bound_mps = 0;       // mean Cramer-Rao bound over the fit window
  double z_rmse_m = 0;              // height over the motion, RMS over runs
  double z_bound_m = 0;             // per-sample Cramer-Rao bound on z (model used)
  double path_rmse_m = 0;           // per-sample path error (per_sample rungs only)
  double path_bound_m = 0;          // per-sample bound lambda / (2 pi sqrt(2 SNR))
  double arc_turns_min = 0;         // shortest receiver arc of the scene
  double realtime = 0;              // recording seconds per wall second, one thread, whole process_recording
  double stream_realtime = 0;       // the same for the fast path alone (pass 2's IQ correction, phase,
                                    // smoothing, per-sample locate; not its reading, not the fixed-cost fits)
  double peak_mb = 0;               // peak resident memory of a run (where the OS tells)
  // efficiencies: bound / achieved error (1 = attains the bound; > 1 for z and speed when the
  // motion model beats the per-sample bound)
  double speed_efficiency() const { return speed_error_rms_mps > 0 ? speed_bound_mps / speed_error_rms_mps : 0; }
  double z_efficiency() const { return z_rmse_m > 0 ? z_bound_m / z_rmse_m : 0; }
  double path_efficiency() const { return path_rmse_m > 0 ? path_bound_m / path_rmse_m : 0; }
};

// Simulates the scene for each seed into `dir` (files removed afterwards) and runs the rung.
BenchRow bench_run(const BenchScene& scene, const BenchRung& rung, const std::vector<std::uint64_t>& seeds,
                   const std::string& dir);

std::string bench_markdown(const std::vector<BenchRow>& rows, const std::string& machine);
// The rung's wall time on each scene against the recording's length (one drop each, one
// thread, best of three; recordings simulated into `dir`), as a Markdown table with the cost
// per drop and the rate fitted as wall = per drop + length / rate.
std::string batch_by_length_markdown(const std::vector<BenchScene>& scenes, const BenchRung& rung,
                                     const std::vector<double>& lengths_s, const std::string& dir);
std::string bench_csv(const std::vector<BenchRow>& rows);

}  // namespace radar
