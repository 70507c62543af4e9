#pragma once
// `radar bench`'s calibration section (Markdown): a set of the rig simulated into `dir` (and
// removed), calibrated at several fit sizes, with and without the prior, timed, and judged;
// a sixth drop reprocessed with each result.
#include <string>

namespace radar {

std::string calibration_bench_markdown(const std::string& rig_scene, bool quick, const std::string& dir);

}  // namespace radar
