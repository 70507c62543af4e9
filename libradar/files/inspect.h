#pragma once
// `radar info`: a human-readable description of a recording (radar-iq) or a result
// (radar-result) file, including a cheap completeness check and a per-receiver SNR estimate.
#include <string>

namespace radar {

// Detects the kind of file by its `format` attribute. DataError if it is neither, or if the
// file is unreadable. Reads a recording in bounded blocks (at most about 2^20 samples).
std::string describe_file(const std::string& path);

}  // namespace radar
