#pragma once
// Scene JSON (docs/scene.md) beyond the parser declared in simulator.h: the set-up's part of
// it, and the effective options written back as JSON, for provenance.
// parse_sim_scene(to_scene_json(opt)) reproduces opt, parse_setup(to_setup_json(s)) reproduces s.
#include <optional>
#include <string>
#include <vector>

#include "libradar/recording/setup.h"
#include "libradar/sim/simulator.h"

namespace radar {

// What a set-up document does with the keys a scene file has beyond the set-up's (duration_s,
// snr_db, seed, drag, receivers, nominal_geometry, ...: docs/scene.md).
enum class SimulationKeys {
  Refused,  // an error naming the key: a set-up file (an import's) holds the set-up alone
  Ignored,  // not read: where docs promise a whole scene file is accepted (the hello, a card's config)
};

// The set-up's keys of a scene file: sample_rate_hz, carrier_frequency_hz, sample_type,
// description, geometry (required), scene. DataError naming the source and the key path for
// syntax, unknown keys and wrong types, as parse_sim_scene; ranges are Setup::validate's.
Setup parse_setup(const std::string& json_text, const std::string& source_name,
                  SimulationKeys simulation_keys = SimulationKeys::Refused);
Setup load_setup(const std::string& path, SimulationKeys simulation_keys = SimulationKeys::Refused);

// Compact one-line JSON: the set-up's keys alone, or the whole scene file.
std::string to_setup_json(const Setup& setup);
std::string to_scene_json(const SimOptions& opt);

// The whole of a small text file (a scene, a set-up, a config); DataError naming the file.
std::string read_text_file(const std::string& path);

// A calibration file for `radar process --receiver-constants`: the JSON array of the scene's
// receiver_constants key (docs/scene.md). DataError naming the file and the entry.
std::vector<std::optional<ReceiverConstants>> load_receiver_constants(const std::string& path);

}  // namespace radar
