#include "python/convert.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "libradar/base/errors.h"
#include "libradar/files/scene_json.h"

namespace radar::python {
namespace {

// A set-up document (docs/scene.md) with `scene` in place: the set-up's parser reads it and
// names a bad key as a scene file would.
nlohmann::json scene_document(const Scene& scene) {
  Setup s;
  s.scene = scene;
  s.geometry.rx.assign(3, Vec3(1, 0, 1));  // the parser wants one; only the scene is used
  return nlohmann::json::parse(to_setup_json(s));
}

}  // namespace

Array rows_of_vec3(const std::vector<Vec3>& v) {
  Array a({v.size(), std::size_t(3)});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int c = 0; c < 3; ++c) m(i, c) = v[i][c];
  return a;
}

Array array2d(const std::vector<double>& v, std::size_t rows, std::size_t cols) {
  Array a({rows, cols});
  std::copy(v.begin(), v.begin() + long(rows * cols), a.mutable_data());
  return a;
}

Array array1d(const std::vector<double>& v) { return array2d(v, v.size(), 1).reshape({v.size()}); }

std::vector<Vec3> vec3_rows(const Array& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw ConfigError(fmt::format("{}: shape must be (M, 3), not {} dimensions", name, a.ndim()));
  std::vector<Vec3> v(a.shape(0));
  auto r = a.unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = Vec3(r(i, 0), r(i, 1), r(i, 2));
  return v;
}

Vec3 vec3(const Array& a, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != 3) throw ConfigError(fmt::format("{}: must be 3 numbers (x, y, z) [m]", name));
  return Vec3(a.at(0), a.at(1), a.at(2));
}

std::vector<double> vector1d(const Array& a, const char* name) {
  if (a.ndim() != 1) throw ConfigError(fmt::format("{}: must be one-dimensional, not {}", name, a.ndim()));
  return std::vector<double>(a.data(), a.data() + a.shape(0));
}

py::object json_to_python(const std::string& json_text) { return py::module_::import("json").attr("loads")(json_text); }

std::string python_to_json(const py::handle& obj) {
  return py::module_::import("json").attr("dumps")(obj).cast<std::string>();
}

Geometry geometry_from(const py::handle& tx, const py::handle& rx) {
  Geometry g;
  g.tx = vec3(tx.cast<Array>(), "tx");
  g.rx = vec3_rows(rx.cast<Array>(), "rx");
  g.validate();
  return g;
}

py::dict geometry_dict(const Geometry& g) {
  py::dict d;
  d["tx"] = array1d({g.tx.x(), g.tx.y(), g.tx.z()});
  d["rx"] = rows_of_vec3(g.rx);
  return d;
}

Scene scene_from(const py::object& scene) {
  if (scene.is_none()) return Scene{};
  nlohmann::json doc = scene_document(Scene{});
  const nlohmann::json given = nlohmann::json::parse(python_to_json(scene));  // kept alive: items() refers to it
  if (!given.is_object()) throw ConfigError("scene: must be a dict of docs/scene.md's scene keys");
  for (const auto& [key, value] : given.items()) doc["scene"][key] = value;
  return parse_setup(doc.dump(), "scene").scene;
}

py::dict scene_dict(const Scene& s) { return json_to_python(scene_document(s)["scene"].dump()); }

py::dict correction_dict(const ReceiverCorrection& c) {
  py::dict d;
  d["gain"] = c.gain, d["skew_rad"] = c.skew_rad, d["dc_i_v"] = c.dc_i_v, d["dc_q_v"] = c.dc_q_v;
  d["amplitude_v"] = c.amplitude_v, d["residual_rms_v"] = c.residual_rms_v, d["arc_turns"] = c.arc_turns;
  d["gain_sigma"] = c.gain_sigma, d["skew_sigma_rad"] = c.skew_sigma_rad;
  d["dc_i_sigma_v"] = c.dc_i_sigma_v, d["dc_q_sigma_v"] = c.dc_q_sigma_v, d["method"] = c.method;
  return d;
}

ReceiverCorrection correction_from(const py::dict& d) {
  ReceiverCorrection c;
  auto get = [&](const char* key, double& field) {
    if (!d.contains(key)) throw ConfigError(fmt::format("correction: key '{}' missing", key));
    field = d[key].cast<double>();
  };
  get("gain", c.gain), get("skew_rad", c.skew_rad), get("dc_i_v", c.dc_i_v), get("dc_q_v", c.dc_q_v);
  require(c.gain > 0 && std::isfinite(c.gain), "correction gain", c.gain, "finite and > 0");
  require(std::abs(c.skew_rad) < M_PI / 2, "correction skew_rad", c.skew_rad, "in (-pi/2, pi/2)");
  return c;
}

py::dict impact_dict(const ImpactResult& r) {
  py::dict d;
  d["found"] = r.found, d["speed_mps"] = r.speed_mps, d["speed_sigma_mps"] = r.speed_sigma_mps;
  d["time_s"] = r.time_s, d["position_m"] = array1d({r.position_m.x(), r.position_m.y(), r.position_m.z()});
  d["fit_start_s"] = r.fit_start_s, d["fit_end_s"] = r.fit_end_s, d["fit_samples"] = r.fit_samples;
  d["fit_residual_rms_m"] = r.fit_residual_rms_m, d["method"] = r.method;
  d["fitted_gravity_mps2"] = r.fitted_gravity_mps2, d["fitted_gravity_sigma_mps2"] = r.fitted_gravity_sigma_mps2;
  d["speed_source"] = r.speed_source, d["speed_sigma_from_height_mps"] = r.speed_sigma_from_height_mps;
  return d;
}

py::dict result_dict(const ProcessResult& r) {
  py::dict d;
  const Trajectory& t = r.trajectory;
  d["time_s"] = array1d(t.time_s);
  d["position_m"] = rows_of_vec3(t.position_m);
  d["velocity_mps"] = rows_of_vec3(t.velocity_mps);
  d["path_m"] = array2d(t.path_m, t.size(), r.num_receivers);
  d["impact"] = impact_dict(r.impact);
  py::list iq;
  for (const auto& c : r.iq) iq.append(correction_dict(c));
  d["iq"] = iq;
  d["motion"] = py::dict(py::arg("found") = r.motion.found, py::arg("start_time_s") = r.motion.start_time_s,
                         py::arg("stop_time_s") = r.motion.stop_time_s);
  d["motion_model"] = r.motion_model;
  d["sample_rate_hz"] = r.sample_rate_hz;
  d["locate_residual_rms_m"] = r.locate_residual_rms_m;
  d["crb_z_sigma_m"] = r.crb_z_sigma_m, d["crb_speed_sigma_mps"] = r.crb_speed_sigma_mps;
  d["depth_scale_sigma"] = r.depth_scale_sigma;
  d["carrier_drift"] = py::dict(py::arg("modelled") = r.carrier_drift, py::arg("rate_per_s") = r.carrier_drift_per_s,
                                py::arg("sigma_per_s") = r.carrier_drift_sigma_per_s);
  d["geometry_source"] = r.geometry_source;
  d["diagnostics"] = r.diagnostics;
  return d;
}

py::dict drag_dict(const DragFitResult& r) {
  py::dict d;
  d["ok"] = r.ok, d["message"] = r.message;
  d["gamma_kg_per_m"] = r.gamma_kg_per_m, d["gamma_sigma"] = r.gamma_sigma;
  d["kappa_n_per_m"] = r.kappa_n_per_m, d["kappa_sigma"] = r.kappa_sigma;
  d["z_max_m"] = r.z_max_m, d["z_max_sigma_m"] = r.z_max_sigma_m;
  d["stop_time_s"] = r.stop_time_s, d["stop_time_sigma_s"] = r.stop_time_sigma_s;
  d["impact_speed_mps"] = r.impact_speed_mps, d["impact_speed_sigma_mps"] = r.impact_speed_sigma_mps;
  d["impact_time_s"] = r.impact_time_s, d["impact_time_sigma_s"] = r.impact_time_sigma_s;
  d["residual_rms_m"] = r.residual_rms_m, d["points"] = r.points, d["accelerating_phase"] = r.accelerating_phase;
  d["time_s"] = array1d(r.time_s), d["depth_m"] = array1d(r.depth_m);
  d["model_depth_m"] = array1d(r.model_depth_m), d["model_speed_mps"] = array1d(r.model_speed_mps);
  return d;
}

py::object pop(py::kwargs& kw, const char* key) {
  if (!kw.contains(key)) return py::none();
  py::object v = kw[key];
  PyDict_DelItemString(kw.ptr(), key);
  return v;
}

void no_more_kwargs(const py::kwargs& kw, const char* function) {
  for (const auto& item : kw)
    throw py::type_error(fmt::format("{}() got an unexpected keyword argument '{}'", function, py::str(item.first).cast<std::string>()));
}

}  // namespace radar::python
