// The regression outputs (tests/regression/README.md): every scene of the benchmark
// simulated with a fixed seed, and processed by every rung of the estimator ladder, each
// result written as `radar process` writes it. digest.py reduces them to one hash per
// dataset and attribute; a refactoring must leave every hash as it was.
// Usage: regression_outputs DIR
#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <filesystem>

#include "libradar/base/errors.h"
#include "bench/ladder.h"
#include "libradar/files/result_file.h"
#include "libradar/process/pipeline.h"
#include "libradar/sim/simulator.h"

int main(int argc, char** argv) {
  using namespace radar;
  if (argc != 2) {
    std::fprintf(stderr, "usage: regression_outputs DIR\n");
    return 2;
  }
  std::filesystem::create_directories(argv[1]);
  std::filesystem::current_path(argv[1]);  // names relative to it: messages that name a file do not name DIR
  const Provenance prov = Provenance::current("regression_outputs");
  for (const BenchScene& scene : bench_scenes(false)) {
    SimOptions sim = scene.sim;
    sim.seed = 1000;
    const std::string recording = scene.name + ".h5";
    simulate_to_file(sim, recording, prov, true);
    const Truth truth = RecordingReader(recording).read_truth();
    for (const BenchRung& rung : bench_rungs()) {
      ProcessOptions opt = rung.opt;
      if (rung.known_constants)
        for (std::size_t k = 0; k < truth.gain.size(); ++k)
          opt.receiver_constants.push_back(ReceiverConstants{truth.gain[k], truth.skew_rad[k]});
      const std::string result = fmt::format("{}--{}.h5", scene.name, rung.name);
      try {
        write_result(result, process_recording(recording, opt), prov, recording, true);
      } catch (const ProcessingError& e) {  // a rung that fails on a scene: its message is its output
        std::FILE* f = std::fopen((result + ".failed").c_str(), "w");
        std::fprintf(f, "%s\n", e.what());
        std::fclose(f);
      }
    }
  }
  return 0;
}
