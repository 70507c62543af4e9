#pragma once
// `radar analyze drag`'s files: one run's penetration from a `radar process` result (its
// scene from the recording the result names), and the fit written back as its /drag group
// (docs/format.md).
#include <string>

#include "libradar/base/scene.h"
#include "libradar/fit/drag_fit.h"

namespace radar {

// The result's trajectory as depth below its impact position, the impact as start values, and
// mass, g and lambda from the recording's scene: `recording` if given, else the result's
// input_file (or a scene JSON there: a DEM run's, docs/dem.md); an input_file not found as
// named is looked for relative to the result's folder, then by its name beside the result.
// DataError naming the file; ProcessingError when the result found no impact.
PenetrationData penetration_from_result(const std::string& result_path, const std::string& recording = "");
// The scene penetration_from_result takes mass, g and lambda from (the same rules, the same errors).
Scene result_scene(const std::string& result_path, const std::string& recording = "");

// Whether `path` is a radar-result (its root `format`): false for a recording, and for a file
// HDF5 cannot open (its reader then says why).
bool is_result_file(const std::string& path);
// Where a result's trajectory came from: "dem" for a `radar dem run`'s (its /impact
// `speed_source` or its root `geometry_source` "dem"), else "radar". DataError naming the file.
std::string result_source(const std::string& result_path);

// Adds (or with overwrite replaces) /drag in the result, atomically: a copy is edited and
// renamed over it, so a crash leaves the old file whole. DataError if /drag exists and !overwrite.
void write_drag_group(const std::string& result_path, const DragFitResult& fit, const std::string& options_json,
                      bool overwrite);

// Whether the result holds /drag, and the fit read back from it (DataError naming the file).
bool has_drag_group(const std::string& result_path);
DragFitResult read_drag_group(const std::string& result_path);

}  // namespace radar
