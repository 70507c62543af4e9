// `radar sim SCENE.json -o RECORDING.h5`: a synthetic drop with known truth (docs/scene.md).
#include <fmt/format.h>

#include <cstdint>
#include <memory>

#include "apps/commands.h"
#include "libradar/scene_json.h"
#include "libradar/simulator.h"

namespace radar::app {

Command add_sim(CLI::App& root, const std::string& command_line) {
  struct Args {
    std::string scene, output;
    std::uint64_t seed = 0;
    bool force = false, int16 = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("sim", "Simulate a drop described by a scene file into a recording");
  app->add_option("scene", args->scene, "scene JSON (docs/scene.md)")->required();
  app->add_option("-o,--output", args->output, "recording to write (HDF5)")->required();
  CLI::Option* seed = app->add_option("--seed", args->seed, "noise seed, overrides the scene's");
  app->add_flag("--force", args->force, "overwrite an existing output file");
  app->add_flag("--int16", args->int16, "store int16 counts instead of float32");

  return {app, [args, seed, command_line] {
            SimOptions opt = load_sim_scene(args->scene);
            if (seed->count()) opt.seed = args->seed;
            if (args->int16) opt.sample_type = SampleType::Int16;
            opt.validate();
            simulate_to_file(opt, args->output, Provenance::current(command_line, to_scene_json(opt)), args->force);
            // Recomputed (milliseconds) rather than widening the simulator's interface.
            const MotionModel motion(opt);
            const auto samples = static_cast<long long>(std::llround(opt.duration_s * opt.sample_rate_hz));
            fmt::print("{}: {} samples, {} receivers; truth: impact {:.4f} m/s, z_max {:.4f} m, stop {}\n",
                       args->output, samples, opt.geometry.rx.size(), motion.impact_speed_mps(), motion.z_max_m(),
                       motion.stop_time_s() >= 0 ? fmt::format("{:.4f} s", motion.stop_time_s())
                                                 : std::string("none (still moving)"));
            return 0;
          }};
}

}  // namespace radar::app
