#include "libradar/files/drag_io.h"

#include <fmt/format.h>

#include <filesystem>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/result_file.h"
#include "libradar/files/scene_json.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"

namespace radar {
namespace {

// The /drag attributes (docs/format.md) and where each lives: one table for writer and reader.
const std::pair<const char*, double DragFitResult::*> kDragAttributes[] = {
    {"gamma_kg_per_m", &DragFitResult::gamma_kg_per_m},     {"gamma_sigma_kg_per_m", &DragFitResult::gamma_sigma},
    {"kappa_n_per_m", &DragFitResult::kappa_n_per_m},       {"kappa_sigma_n_per_m", &DragFitResult::kappa_sigma},
    {"z_max_m", &DragFitResult::z_max_m},                   {"z_max_sigma_m", &DragFitResult::z_max_sigma_m},
    {"stop_time_s", &DragFitResult::stop_time_s},           {"stop_time_sigma_s", &DragFitResult::stop_time_sigma_s},
    {"impact_speed_mps", &DragFitResult::impact_speed_mps}, {"impact_speed_sigma_mps", &DragFitResult::impact_speed_sigma_mps},
    {"impact_time_s", &DragFitResult::impact_time_s},       {"impact_time_sigma_s", &DragFitResult::impact_time_sigma_s},
    {"residual_rms_m", &DragFitResult::residual_rms_m}};

}  // namespace

Scene result_scene(const std::string& result_path, const std::string& recording) {
  std::string rec = recording;
  if (rec.empty()) {
    const h5::Node f = h5::open_file(result_path);
    rec = h5::read_string_attr(f, "input_file");
  }
  if (recording.empty() && !std::filesystem::exists(rec)) {
    // Named as it was given where the result was made: relative to another folder, or a run's
    // folder moved or copied since (a DEM run's scene lives beside its result.h5).
    namespace fs = std::filesystem;
    const fs::path here = fs::path(result_path).parent_path(), named(rec);
    for (const fs::path& p : {named.is_relative() ? here / named : named, here / named.filename()})
      if (fs::exists(p)) {
        rec = p.string();
        break;
      }
  }
  if (!std::filesystem::exists(rec))
    throw DataError(result_path, fmt::format("its recording '{}' (mass, g, lambda of the scene) is not there: give it "
                                             "with --recording",
                                             rec));
  // A DEM run's result names the scene it wrote beside it (radar dem run): no recording.
  return std::filesystem::path(rec).extension() == ".json" ? load_setup(rec, SimulationKeys::Ignored).scene
                                                            : RecordingReader(rec).info().scene;
}

bool is_result_file(const std::string& path) {
  try {
    const h5::Node f = h5::open_file(path);
    return h5::read_string_attr_or(f, "format", "") == "radar-result";
  } catch (const DataError&) {
    return false;
  }
}

std::string result_source(const std::string& result_path) {
  const h5::Node f = h5::open_file(result_path);
  // The root's geometry_source too: a DEM run that never touched the bed has no speed_source.
  if (h5::read_string_attr_or(f, "geometry_source", "") == "dem") return "dem";
  if (!h5::exists(f, "impact")) return "radar";
  return h5::read_string_attr_or(h5::open_group(f, "impact"), "speed_source", "") == "dem" ? "dem" : "radar";
}

PenetrationData penetration_from_result(const std::string& result_path, const std::string& recording) {
  const ProcessResult r = read_result(result_path);
  if (!r.impact.found) throw ProcessingError(result_path + ": no impact in this run: no penetration to fit");
  const Scene scene = result_scene(result_path, recording);
  PenetrationData d;
  d.source = result_path;
  d.time_s = r.trajectory.time_s;
  const double contact_z = r.impact.position_m.z();
  for (const Vec3& p : r.trajectory.position_m) d.depth_m.push_back(contact_z - p.z());
  for (const Vec3& s : r.trajectory.position_sigma_m) d.depth_sigma_m.push_back(s.z());
  d.depth_error_first = r.trajectory.z_error_first;
  d.depth_error_modes_m = r.trajectory.z_error_modes_m;  // a depth's error is minus its height's: the same covariance
  d.impact_time_s = r.impact.time_s;
  d.impact_speed_mps = r.impact.speed_mps;
  d.impact_speed_sigma_mps = r.impact.speed_sigma_mps;
  d.depth_scale_sigma = r.depth_scale_sigma;
  d.mass_kg = scene.mass_kg();
  d.gravity_mps2 = scene.gravity_mps2;
  d.drag_length_m = scene.drag_length_m;
  return d;
}

void write_drag_group(const std::string& result_path, const DragFitResult& fit, const std::string& options_json,
                      bool overwrite) {
  {
    const h5::Node f = h5::open_file(result_path);
    if (h5::exists(f, "drag") && !overwrite)
      throw DataError(result_path, "/drag exists (an earlier analysis): --force to replace it");
  }
  AtomicFile out(result_path, true);
  std::filesystem::copy_file(result_path, out.temp_path(), std::filesystem::copy_options::overwrite_existing);
  {
    h5::Node f = h5::open_file_for_update(out.temp_path());
    if (h5::exists(f, "drag") && H5Ldelete(f.id(), "drag", H5P_DEFAULT) < 0)
      throw DataError(result_path, "/drag: cannot replace: " + h5::hdf5_error());
    const h5::Node g = h5::create_group(f, "drag");
    for (const auto& [name, member] : kDragAttributes) h5::write_double_attr(g, name, fit.*member);
    h5::write_int_attr(g, "accelerating_phase", fit.accelerating_phase ? 1 : 0);
    h5::write_int_attr(g, "points", static_cast<long long>(fit.points));
    h5::write_string_attr(g, "message", fit.message);
    h5::write_string_attr(g, "options", options_json);
    const hsize_t n = fit.time_s.size();
    h5::write_doubles(g, "time_s", fit.time_s.data(), {n});
    h5::write_doubles(g, "depth_m", fit.depth_m.data(), {n});
    h5::write_doubles(g, "model_depth_m", fit.model_depth_m.data(), {n});
    h5::write_doubles(g, "model_speed_mps", fit.model_speed_mps.data(), {n});
    h5::close_file(f);
  }
  out.commit();
}

bool has_drag_group(const std::string& result_path) {
  const h5::Node f = h5::open_file(result_path);
  return h5::exists(f, "drag");
}

DragFitResult read_drag_group(const std::string& result_path) {
  const h5::Node f = h5::open_file(result_path);
  const h5::Node g = h5::open_group(f, "drag");
  DragFitResult r;
  for (const auto& [name, member] : kDragAttributes) r.*member = h5::read_double_attr(g, name);
  r.accelerating_phase = h5::read_int_attr(g, "accelerating_phase") != 0;
  r.points = std::size_t(h5::read_int_attr(g, "points"));
  r.message = h5::read_string_attr(g, "message");
  std::vector<hsize_t> dims;
  r.time_s = h5::read_doubles(g, "time_s", {h5::kAnyDim}, &dims);
  r.depth_m = h5::read_doubles(g, "depth_m", {dims[0]});
  r.model_depth_m = h5::read_doubles(g, "model_depth_m", {dims[0]});
  r.model_speed_mps = h5::read_doubles(g, "model_speed_mps", {dims[0]});
  r.ok = true;
  return r;
}

}  // namespace radar
