#pragma once
// Scene JSON (docs/scene.md) beyond the parser declared in simulator.h: the effective options
// written back as JSON, for provenance. parse_sim_scene(to_scene_json(opt)) reproduces opt.
#include <string>

#include "libradar/simulator.h"

namespace radar {

std::string to_scene_json(const SimOptions& opt);

}  // namespace radar
