// `radar sim SCENE.json -o RECORDING.h5`: a synthetic drop with known truth (docs/scene.md);
// --release-point and --nominal-offset make the drops of a calibration set from a rig scene.
#include <fmt/format.h>

#include <cstdint>
#include <memory>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "libradar/files/scene_json.h"
#include "libradar/sim/sim_rig.h"
#include "libradar/sim/simulator.h"

namespace radar::app {

Command add_sim(CLI::App& root, const std::string& command_line) {
  struct Args {
    std::string scene, output, release_point;
    std::uint64_t seed = 0;
    bool force = false, int16 = false;
    SimRigOptions rig;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("sim", "Simulate a drop described by a scene file into a recording");
  app->add_option("scene", args->scene, "scene JSON (docs/scene.md)")->required();
  app->add_option("-o,--output", args->output, "recording to write (HDF5)")->required();
  CLI::Option* seed = app->add_option("--seed", args->seed, "noise seed, overrides the scene's");
  app->add_flag("--force", args->force, "overwrite an existing output file");
  app->add_flag("--int16", args->int16, "store int16 counts instead of float32");
  CLI::Option* release = app->add_option("--release-point", args->release_point,
                  "X,Y,Z [m]: release the sphere here instead of the scene's initial_position_m (calibration sets; "
                  "the scene's duration is kept)");
  CLI::Option* offset = app->add_option_function<double>(
      "--nominal-offset", [args](double s) { args->rig.nominal_offset_sigma_m = s; },
      "SIGMA [m]: the file carries the true geometry plus Gaussian offsets of SIGMA per antenna coordinate "
      "(excludes a scene's nominal_geometry)");
  app->add_option("--nominal-seed", args->rig.nominal_seed, "seed of the --nominal-offset offsets (default 1)")
      ->needs(offset);

  return {app, [args, seed, release, command_line] {
            refuse_outputs_over_inputs({args->scene}, {args->output});
            SimOptions opt = load_sim_scene(args->scene);
            if (seed->count()) opt.seed = args->seed;
            if (args->int16) opt.sample_type = SampleType::Int16;
            if (release->count()) args->rig.release_point_m = parse_point(args->release_point, "--release-point");
            apply_sim_rig(args->rig, opt);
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
