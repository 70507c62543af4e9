#pragma once
// Runs a campaign's runs side by side (`radar analyze campaign`) on the toolkit's thread pool
// (process/thread_pool.h), a progress line on stderr, every run's fault kept in its row; where
// each run's outputs go, and when a stored one may be reused (docs/analysis.md).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "libradar/process/campaign.h"

namespace radar::app {

// A run's outputs: below the campaign's folder, in the folder that mirrors the input's below
// the runs' common folder (runs/day1/drop-001.h5 and runs/day2/drop-001.h5 give
// day1/drop-001-result.h5 and day2/drop-001-result.h5; runs of one folder, none), so that two
// runs of one name never share a result and the same runs find their results again.
struct RunFiles {
  std::string folder;                   // relative to the campaign's folder ("" for none)
  std::string result, model, identity;  // full paths: <stem>-result.h5, <stem>-model.csv, <stem>-input.json
};
RunFiles run_files(const std::string& input, const std::string& campaign_dir, const std::string& common_folder);

// The runs as given, a DEM run's folder (radar dem run -o RUN/) taken as its RUN/result.h5.
std::vector<std::string> campaign_inputs(const std::vector<std::string>& runs);

// The deepest folder holding every input (links and ../ resolved).
std::string common_folder(const std::vector<std::string>& inputs);

// What a stored result came from: the input's canonical path, size, modification time and a
// 64-bit FNV-1a hash of its first and last MiB (the whole file when it is under 2 MiB).
// DataError naming the file when it cannot be read.
struct InputIdentity {
  std::string path;
  std::uintmax_t size_bytes = 0;
  long long mtime_ns = 0;
  std::string hash;  // 16 hex digits
  // What differs from `stored`, in words ("" when nothing does).
  std::string differences(const InputIdentity& stored) const;
};
InputIdentity input_identity(const std::string& path);

struct CampaignJob {
  std::string dir;        // the campaign's folder
  std::string root;       // the runs' common folder (common_folder)
  std::string csv_scene;  // the .csv runs' scene JSON
  CampaignRunOptions run;
};

// What a run's /drag says beyond its row, and why a stored result was not reused.
struct RunNotes {
  std::string redone;         // "" when not
  bool accelerating = false;  // gravity above the drag at contact: it first speeds up
  bool still_moving = false;  // at the end of its data: z_max is the law's extrapolation
};

// One run into its RunFiles: a recording processed and fitted (campaign_run), its stored
// result reused only when the identity recorded beside it matches the input's now, its /drag
// read back for the notes; a result file (a DEM run's) or a trajectory CSV fitted (always: it
// is quick), only its model CSV written, its fit for the notes.
CampaignRow campaign_job(const std::string& input, const CampaignJob& job, RunNotes& notes);

// The notes of a campaign's runs as lines for stderr (each ending in a newline; "" for none);
// quiet: the warnings only (redone, still moving), not how many accelerate at first.
std::string describe(const std::vector<RunNotes>& notes, const std::vector<std::string>& runs, bool quiet);

// job(i) makes row i; jobs <= 0 = all cores. The rows come back in the inputs' order.
std::vector<CampaignRow> run_parallel(std::size_t count, int jobs, const std::function<CampaignRow(std::size_t)>& job,
                                      bool progress);

}  // namespace radar::app
