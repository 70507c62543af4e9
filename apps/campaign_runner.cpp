#include "apps/campaign_runner.h"

#include <fmt/format.h>
#include <sys/stat.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "apps/outputs.h"
#include "apps/progress.h"
#include "libradar/base/errors.h"
#include "libradar/files/drag_io.h"
#include "libradar/files/result_file.h"
#include "libradar/process/thread_pool.h"
#include "libradar/recording/hdf5_io.h"

namespace radar::app {
namespace {
namespace fs = std::filesystem;

std::optional<InputIdentity> read_identity(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(in).at("recording");
    InputIdentity id;
    id.path = j.at("path"), id.size_bytes = j.at("size_bytes"), id.mtime_ns = j.at("mtime_ns"), id.hash = j.at("fnv1a64_ends");
    return id;
  } catch (const std::exception&) {
    return std::nullopt;  // unreadable: no claim, the run is redone
  }
}

// Under "recording": the input's path and time are provenance, which the regression digests
// leave out (tests/regression/digest.py).
void write_identity(const std::string& path, const InputIdentity& id) {
  const nlohmann::json j = {{"path", id.path}, {"size_bytes", id.size_bytes}, {"mtime_ns", id.mtime_ns}, {"fnv1a64_ends", id.hash}};
  write_text_atomically(path, nlohmann::json{{"recording", j}}.dump(1) + "\n");
}

}  // namespace

std::string common_folder(const std::vector<std::string>& inputs) {
  fs::path root;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const fs::path parent = fs::path(canonical_path(inputs[i])).parent_path();
    if (i == 0) {
      root = parent;
      continue;
    }
    fs::path common;
    for (auto a = root.begin(), b = parent.begin(); a != root.end() && b != parent.end() && *a == *b; ++a, ++b) common /= *a;
    root = common;
  }
  return root.string();
}

RunFiles run_files(const std::string& input, const std::string& campaign_dir, const std::string& root) {
  RunFiles f;
  const fs::path folder = fs::path(canonical_path(input)).parent_path().lexically_relative(root);
  f.folder = folder == "." ? "" : folder.string();
  const fs::path base = fs::path(campaign_dir) / f.folder / fs::path(input).stem();
  f.result = base.string() + "-result.h5", f.model = base.string() + "-model.csv", f.identity = base.string() + "-input.json";
  return f;
}

std::vector<std::string> campaign_inputs(const std::vector<std::string>& runs) {
  std::vector<std::string> out;
  for (const std::string& r : runs) out.push_back(fs::is_directory(r) ? (fs::path(r) / "result.h5").string() : r);
  return out;
}

std::string InputIdentity::differences(const InputIdentity& s) const {
  std::vector<std::string> d;
  if (path != s.path) d.push_back(fmt::format("it was {}", s.path));
  if (size_bytes != s.size_bytes) d.push_back(fmt::format("{} bytes, were {}", size_bytes, s.size_bytes));
  if (mtime_ns != s.mtime_ns) d.push_back("modified since");
  if (hash != s.hash) d.push_back("its content differs");
  return fmt::format("{}", fmt::join(d, ", "));
}

InputIdentity input_identity(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw DataError(path, std::strerror(errno));
  const InputFingerprint fp = input_fingerprint(path);  // the hash a result stores of its input
  InputIdentity id;
  id.path = canonical_path(path);
  id.size_bytes = fp.size_bytes;
  id.mtime_ns = (long long)st.st_mtim.tv_sec * 1000000000LL + st.st_mtim.tv_nsec;
  id.hash = fp.fnv1a64_ends;
  return id;
}

CampaignRow campaign_job(const std::string& in, const CampaignJob& job, RunNotes& notes) {
  const RunFiles f = run_files(in, job.dir, job.root);
  const std::string dir = (fs::path(job.dir) / f.folder).string();
  CampaignRow row;
  try {
    make_output_dir(dir);
    DragFitResult fit;
    const bool csv = fs::path(in).extension() == ".csv";
    if (csv || is_result_file(in)) {
      row = csv ? campaign_row(penetration_from_csv(in, job.csv_scene), "csv", dir, job.run.drag, &fit)
                : campaign_result_run(in, dir, job.run.drag, &fit);
    } else {
      const InputIdentity now = input_identity(in);
      CampaignRunOptions opt = job.run;
      const std::optional<InputIdentity> stored = read_identity(f.identity);
      const std::string changed = stored ? now.differences(*stored) : "no input identity recorded beside it";
      if (!opt.redo && !changed.empty()) {
        opt.redo = true;
        if (fs::exists(f.result)) notes.redone = changed;
      }
      // Gone before the result is rewritten: a crash in between leaves no claim behind.
      if (opt.redo) fs::remove(f.identity);
      row = campaign_run(in, dir, opt);
      if (row.ok() && opt.redo) write_identity(f.identity, now);
      if (row.ok()) fit = read_drag_group(f.result);
    }
    if (row.ok()) notes.accelerating = fit.accelerating_phase, notes.still_moving = fit.stop_time_s < 0;
  } catch (const std::exception& e) {
    row.status = std::string("failed: ") + e.what();
  }
  row.run = in;
  if (!row.trajectory_csv.empty()) row.trajectory_csv = (fs::path(f.folder) / row.trajectory_csv).string();
  if (fs::path(in).extension() == ".csv") row.source = "csv";
  return row;
}

std::string describe(const std::vector<RunNotes>& notes, const std::vector<std::string>& runs, bool quiet) {
  std::string s;
  std::vector<std::string> moving;
  std::size_t accelerating = 0;
  for (std::size_t i = 0; i < notes.size(); ++i) {
    if (!notes[i].redone.empty()) s += fmt::format("radar: {}: its stored result was redone ({})\n", runs[i], notes[i].redone);
    if (notes[i].still_moving) moving.push_back(runs[i]);
    accelerating += notes[i].accelerating;
  }
  if (!moving.empty())
    s += fmt::format("radar: {} run(s) still moving at the end of their data, z_max the law's extrapolation: {}\n",
                     moving.size(), fmt::join(moving, ", "));
  if (accelerating && !quiet)
    s += fmt::format("radar: {} of the runs accelerate at first (gravity above the drag at contact)\n", accelerating);
  return s;
}

std::vector<CampaignRow> run_parallel(std::size_t count, int jobs, const std::function<CampaignRow(std::size_t)>& job,
                                      bool progress) {
  h5::open_library();
  std::vector<CampaignRow> rows(count);
  std::size_t done = 0;
  Progress bar("radar analyze campaign", progress);
  parallel_for(
      count, jobs > 0 ? unsigned(jobs) : 0, [&](std::size_t i) { rows[i] = job(i); },
      [&](std::size_t i) {
        if (!rows[i].ok()) {  // a failure is a line of its own, in a terminal or not
          bar.done();
          fmt::print(stderr, "radar: {}: {}\n", rows[i].run, rows[i].status);
        }
        ++done;
        bar.update(double(done) / double(count), fmt::format("{}/{} {}", done, count, rows[i].run));
      });
  return rows;
}

}  // namespace radar::app
