#pragma once
// The robustness table of `radar bench` (docs/benchmarks.md): each bench effect the simulator
// can add (docs/scene.md, `bench`) at three strengths on the bundled rig, through the rungs a
// user runs by default: the impact speed's error and pull, the heights' RMS error, the model
// the run chose and the diagnosis it printed. A run that is wrong must say so: the pull
// column is where a confident wrong number shows.
#include <string>

namespace radar {

// quick: the fast rung, one seed; else fast and accurate, two seeds. Recordings made in and
// removed from work_dir.
std::string robustness_markdown(bool quick, const std::string& work_dir);

}  // namespace radar
