#pragma once
// What every subcommand does with its outputs (docs/reliability.md, "Offline"): one check of
// its file arguments before it writes anything (no output is one of its inputs, whatever
// --force says; no two outputs are one file: paths compared canonically, links and ../
// resolved, and where both exist by device and inode, for hard links and bind mounts); its
// folders made or refused in one line; text written atomically.
#include <string>
#include <vector>

namespace radar::app {

// DataError naming both paths when an output is an input or two outputs are one file.
// Empty paths (an option not given) are skipped.
void refuse_outputs_over_inputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs);

// The absolute path with links, ./ and ../ resolved as far as it exists (an output often does not).
std::string canonical_path(const std::string& path);

// Creates `dir` and its parents; DataError naming it (not a filesystem exception) when it
// cannot be made. Returns whether it was created (false: it existed).
bool make_output_dir(const std::string& dir);

// `text` into `path` through a temporary in the same folder renamed over it (AtomicFile):
// the file holds the old text or the new, never a part. DataError naming it.
void write_text_atomically(const std::string& path, const std::string& text, bool overwrite = true);

}  // namespace radar::app
