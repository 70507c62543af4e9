#pragma once
// Scene JSON (docs/scene.md) beyond the parser declared in simulator.h: the effective options
// written back as JSON, for provenance. parse_sim_scene(to_scene_json(opt)) reproduces opt.
#include <optional>
#include <string>
#include <vector>

#include "libradar/sim/simulator.h"

namespace radar {

std::string to_scene_json(const SimOptions& opt);

// The whole of a small text file (a scene, a set-up, a config); DataError naming the file.
std::string read_text_file(const std::string& path);

// A calibration file for `radar process --receiver-constants`: the JSON array of the scene's
// receiver_constants key (docs/scene.md). DataError naming the file and the entry.
std::vector<std::optional<ReceiverConstants>> load_receiver_constants(const std::string& path);

}  // namespace radar
