#pragma once
// The scripts and bundled data the command uses (figures, the bundled scene and rig, the
// numpy reference), found beside the executable as installed: <prefix>/bin/radar reads
// <prefix>/share/radar/ (the build tree has the same layout: build/apps/radar and
// build/share/radar). RADAR_DATA_DIR, if set, is used instead. docs/install.md.
#include <string>

namespace radar::app {

// The share directory's path of `relative` ("scripts/result_figures.py",
// "data-samples/drop_h20cm.json"); DataError naming it when it is not there.
std::string share_path(const std::string& relative);

}  // namespace radar::app
