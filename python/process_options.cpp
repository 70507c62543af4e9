// radar.process's keyword arguments -> ProcessOptions, as `radar process` maps its options.
#include <fmt/format.h>

#include <initializer_list>

#include "libradar/base/errors.h"
#include "libradar/files/geometry_file.h"
#include "libradar/process/pipeline.h"
#include "python/convert.h"

namespace radar::python {
namespace {

// The index of `value` among `names` (the keyword's allowed strings), else ConfigError.
int choice(const py::object& value, const char* key, std::initializer_list<const char*> names) {
  const std::string v = value.cast<std::string>();
  int i = 0;
  for (const char* n : names) {
    if (v == n) return i;
    ++i;
  }
  std::string all;
  for (const char* n : names) all += (all.empty() ? "" : ", ") + std::string(n);
  throw ConfigError(fmt::format("{} = \"{}\": must be one of {}", key, v, all));
}

}  // namespace

ProcessOptions process_options(py::kwargs& kw, bool& online) {
  using Mode = ProcessOptions::Mode;
  const py::object mode = pop(kw, "mode");
  const Mode m = mode.is_none() ? Mode::Fast : Mode(choice(mode, "mode", {"fast", "accurate", "batch"}));
  ProcessOptions o = ProcessOptions::preset(m);
  if (py::object v = pop(kw, "motion_model"); !v.is_none()) {
    using Motion = ProcessOptions::Motion;
    const Motion models[] = {Motion::Scene, Motion::Auto, Motion::Vertical, Motion::Planar, Motion::Free};
    o.motion_model = models[choice(v, "motion_model", {"scene", "auto", "vertical", "planar", "free"})];
  }
  if (py::object v = pop(kw, "phase"); !v.is_none()) {
    const int p = choice(v, "phase", {"atan2", "increments", "doppler"});
    if (p < 2) o.phase.method = p == 0 ? PhaseOptions::Method::Atan2 : PhaseOptions::Method::Increments;
    o.doppler = p == 2;
  }
  if (py::object v = pop(kw, "locate"); !v.is_none()) {
    using L = LocateOptions::Mode;
    const L modes[] = {L::ClosedForm, L::Fast, L::Accurate};
    o.locate.mode = modes[choice(v, "locate", {"closed-form", "gauss-newton", "ceres"})];
  }
  if (py::object v = pop(kw, "free_g"); !v.is_none() && v.cast<bool>()) o.impact.gravity = ImpactFitOptions::Gravity::Free;
  if (py::object v = pop(kw, "impact_window_s"); !v.is_none()) o.impact.max_window_s = v.cast<double>();
  if (py::object v = pop(kw, "smoothing_window_s"); !v.is_none()) o.smoothing.window_s = v.cast<double>();
  if (py::object v = pop(kw, "block_s"); !v.is_none()) o.block_s = v.cast<double>();
  if (py::object v = pop(kw, "iq_fit_points"); !v.is_none()) o.max_fit_points = v.cast<std::size_t>();
  if (py::object v = pop(kw, "iq_decimation"); !v.is_none()) o.iq_decimation = v.cast<std::size_t>();
  if (py::object v = pop(kw, "rts"); !v.is_none()) o.rts = v.cast<bool>();
  if (py::object v = pop(kw, "bridge_non_finite"); !v.is_none()) o.max_bridged_samples = v.cast<std::size_t>();
  if (py::object v = pop(kw, "threads"); !v.is_none()) o.num_threads = v.cast<unsigned>();
  if (py::object v = pop(kw, "geometry"); !v.is_none()) {
    const std::string path = v.cast<std::string>();
    const CalibratedGeometry cal = read_geometry_file(path);
    o.geometry = cal.geometry, o.geometry_source = path;
    if (o.scene_receiver_constants && !cal.receivers.empty()) o.receiver_constants = cal.receiver_constants();
  }
  const py::object on = pop(kw, "online");
  online = !on.is_none() && on.cast<bool>();
  o.validate();
  return o;
}

}  // namespace radar::python
