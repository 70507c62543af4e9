#pragma once
// The acquisition path in `radar bench`: how many times real time the server sustains on
// loopback with a recorder attached (and with a slow client beside it).
#include <string>

namespace radar {

// Streams `seconds` of the bundled scene's samples (3 receivers, 200 kHz) through a server to
// a recorder writing into `dir`, as fast as they go; a Markdown paragraph with the numbers.
std::string stream_bench_markdown(const std::string& scene_path, double seconds, const std::string& dir);

}  // namespace radar
