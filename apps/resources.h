#pragma once
// The scripts and bundled data the command uses (figures, the bundled scene and rig, the
// numpy reference), found beside the executable as installed: <prefix>/bin/radar reads
// <prefix>/share/radar/ (the build tree has the same layout: build/apps/radar and
// build/share/radar). RADAR_DATA_DIR, if set, is used instead. docs/install.md. And how
// they are run: as an argument vector, never through a shell.
#include <functional>
#include <string>
#include <vector>

namespace radar::app {

// The share directory's path of `relative` ("scripts/result_figures.py",
// "data-samples/drop_h20cm.json"); DataError naming it when it is not there.
std::string share_path(const std::string& relative);

// Runs argv[0] (a path, not looked up in PATH) with the arguments argv[1..] as they are: no
// shell sees them, so quotes, `;` or `$(...)` in a path are only characters of that path.
// Its stdout goes to /dev/null when quiet_stdout; stderr is ours. Returns its exit code, 127
// when it could not be started, 128 + the signal when one ended it.
int run_program(const std::vector<std::string>& argv, bool quiet_stdout = false);

// The same with more: the child's working directory, its stdout and stderr into a file
// (truncated: the file then holds its messages in their order), and
// `poll` called about every 0.2 s while it runs (a progress line read from its log).
struct RunOptions {
  std::string directory;        // "": ours
  std::string stdout_path;      // "": ours (or /dev/null with quiet_stdout); else stderr too
  bool quiet_stdout = false;
  std::function<void()> poll;   // may be empty
};
int run_program(const std::vector<std::string>& argv, const RunOptions& opt);

// "/usr/bin/python3 SCRIPT" and the arguments: the scripts' interpreter (Debian's, with numpy,
// h5py and matplotlib; the python3 first on PATH may be another).
int run_python(const std::string& script, const std::vector<std::string>& args, bool quiet_stdout = false);

}  // namespace radar::app
