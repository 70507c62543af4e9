// The stages one by one (radar.fit_iq, correct_iq, unwrap, locate, model_paths, fit_impact,
// fit_drag), each with its options as keywords.
#include <fmt/format.h>

#include <complex>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/files/drag_io.h"
#include "libradar/fit/drag_fit.h"
#include "libradar/fit/impact_fit.h"
#include "libradar/iq/ellipse_fit.h"
#include "libradar/locate/locate.h"
#include "libradar/phase/phase_tracker.h"
#include "python/convert.h"

namespace radar::python {
namespace {

using Complex = py::array_t<std::complex<double>, py::array::c_style | py::array::forcecast>;

void same_length(std::size_t a, std::size_t b, const char* what) {
  if (a != b) throw ConfigError(fmt::format("{}: lengths differ ({} and {})", what, a, b));
}

py::dict fit_iq(const Array& i, const Array& q, const py::object& t, bool geometric, const std::string& algebraic,
                int amplitude_degree, const py::object& gain, const py::object& skew_rad) {
  std::vector<double> vi = vector1d(i, "i"), vq = vector1d(q, "q"), vt;
  same_length(vi.size(), vq.size(), "i and q");
  if (t.is_none()) {
    for (std::size_t n = 0; n < vi.size(); ++n) vt.push_back(double(n));
  } else {
    vt = vector1d(t.cast<Array>(), "t");
    same_length(vt.size(), vi.size(), "t and i");
  }
  EllipseFitOptions o;
  o.geometric = geometric;
  if (algebraic != "direct" && algebraic != "taubin" && algebraic != "hyper")
    throw ConfigError(fmt::format("algebraic = \"{}\": must be direct, taubin or hyper", algebraic));
  o.algebraic = algebraic == "direct" ? AlgebraicFit::Direct : algebraic == "taubin" ? AlgebraicFit::Taubin : AlgebraicFit::Hyper;
  o.amplitude_degree = amplitude_degree;
  if (gain.is_none() != skew_rad.is_none()) throw ConfigError("gain and skew_rad: give both (known constants) or neither");
  if (!gain.is_none()) o.constants = ReceiverConstants{gain.cast<double>(), skew_rad.cast<double>()};
  o.validate();
  EllipseFitResult r;
  {
    py::gil_scoped_release unlocked;
    r = fit_iq_ellipse(vt, vi, vq, o);
  }
  py::dict d;
  d["ok"] = r.ok, d["message"] = r.message, d["correction"] = correction_dict(r.correction);
  d["amplitude_coeffs"] = array1d(r.amplitude_coeffs), d["phase0_rad"] = r.phase0_rad, d["phase1_rad"] = r.phase1_rad;
  return d;
}

Complex correct_iq(const Array& i, const Array& q, const py::dict& correction) {
  const std::vector<double> vi = vector1d(i, "i"), vq = vector1d(q, "q");
  same_length(vi.size(), vq.size(), "i and q");
  const IqCorrector c(correction_from(correction));
  Complex z(vi.size());
  std::complex<double>* out = z.mutable_data();
  for (std::size_t n = 0; n < vi.size(); ++n) out[n] = c(vi[n], vq[n]);
  return z;
}

Array unwrap(const Complex& z, const std::string& method, const std::string& arctan) {
  if (z.ndim() != 1) throw ConfigError("z: must be one-dimensional");
  PhaseOptions o;
  if (method != "atan2" && method != "increments")
    throw ConfigError(fmt::format("method = \"{}\": must be atan2 or increments", method));
  if (arctan != "std" && arctan != "polynomial")
    throw ConfigError(fmt::format("arctan = \"{}\": must be std or polynomial", arctan));
  o.method = method == "atan2" ? PhaseOptions::Method::Atan2 : PhaseOptions::Method::Increments;
  o.arctan = arctan == "std" ? PhaseOptions::Arctan::Std : PhaseOptions::Arctan::Polynomial;
  PhaseTracker tracker(o);
  Array phase(z.shape(0));
  tracker.process(z.data(), z.shape(0), 1, phase.mutable_data(), 1);
  return phase;
}

LocateOptions::Mode locate_mode(const std::string& mode) {
  if (mode == "gauss-newton") return LocateOptions::Mode::Fast;
  if (mode == "ceres") return LocateOptions::Mode::Accurate;
  if (mode == "closed-form") return LocateOptions::Mode::ClosedForm;
  throw ConfigError(fmt::format("mode = \"{}\": must be gauss-newton, ceres or closed-form", mode));
}

py::tuple locate(const Array& paths, const py::dict& geometry, const Array& start, const std::string& mode,
                 bool vertical, const py::object& scene) {
  const Geometry g = geometry_from(geometry["tx"], geometry["rx"]);
  const std::size_t R = g.rx.size();
  if (paths.ndim() != 2 || std::size_t(paths.shape(1)) != R)
    throw ConfigError(fmt::format("paths: shape must be (M, {}) for {} receivers", R, R));
  LocateOptions o;
  o.mode = locate_mode(mode);
  o.vertical = vertical;
  o.validate();
  const Locator loc(g, BedModel::from_scene(scene_from(scene)), o);
  std::vector<Vec3> p(paths.shape(0));
  LocateSummary s;
  {
    py::gil_scoped_release unlocked;
    s = loc.locate_all(paths.data(), p.size(), vec3(start, "start"), p.data());
  }
  py::dict d;
  d["samples"] = s.samples, d["not_converged"] = s.not_converged, d["rank_deficient"] = s.rank_deficient;
  d["residual_rms_m"] = s.residual_rms_m, d["max_residual_m"] = s.max_residual_m;
  return py::make_tuple(rows_of_vec3(p), d);
}

Array model_paths_py(const Array& position, const py::dict& geometry, const py::object& scene) {
  const Geometry g = geometry_from(geometry["tx"], geometry["rx"]);
  std::vector<double> out(g.rx.size());
  model_paths(g, BedModel::from_scene(scene_from(scene)), vec3(position, "position"), out.data());
  return array1d(out);
}

py::dict fit_impact_py(const Array& time_s, const Array& position_m, const Array& velocity_mps, double motion_start_s,
                       const py::object& scene, bool free_g, double guard_s, double max_window_s, std::size_t independent) {
  Trajectory t;
  t.time_s = vector1d(time_s, "time_s");
  t.position_m = vec3_rows(position_m, "position_m");
  t.velocity_mps = vec3_rows(velocity_mps, "velocity_mps");
  same_length(t.time_s.size(), t.position_m.size(), "time_s and position_m");
  same_length(t.time_s.size(), t.velocity_mps.size(), "time_s and velocity_mps");
  ImpactFitOptions o;
  o.gravity = free_g ? ImpactFitOptions::Gravity::Free : ImpactFitOptions::Gravity::Known;
  o.guard_s = guard_s, o.max_window_s = max_window_s;
  o.validate();
  require(independent >= 1, "independent", double(independent), ">= 1 samples");
  return impact_dict(fit_impact(t, motion_start_s, scene_from(scene), independent, o));
}

py::dict fit_drag_py(const py::object& result, const py::object& recording, bool refine_impact, double max_step_s) {
  DragFitOptions o;
  o.refine_impact = refine_impact, o.max_step_s = max_step_s;
  o.validate();
  const PenetrationData data =
      penetration_from_result(result.cast<std::string>(), recording.is_none() ? "" : recording.cast<std::string>());
  DragFitResult r;
  {
    py::gil_scoped_release unlocked;
    r = fit_drag(data, o);
  }
  return drag_dict(r);
}

}  // namespace

void bind_stages(py::module_& m) {
  m.def("fit_iq", &fit_iq, py::arg("i"), py::arg("q"), py::arg("t") = py::none(), py::arg("geometric") = true,
        py::arg("algebraic") = "hyper", py::arg("amplitude_degree") = 4, py::arg("gain") = py::none(),
        py::arg("skew_rad") = py::none(),
        R"(Fits the receiver model I = A(t) cos(phi) + I0, Q = g A(t) sin(phi + psi) + Q0 to samples [V].

t: sample times [s] (None: their indices). algebraic: "direct" (Halir-Flusser), "taubin" or
"hyper" (the default, bias-corrected); geometric: refine by Levenberg-Marquardt with the
amplitude a Chebyshev polynomial of amplitude_degree along the arc (the unwrapped phase; t runs the offsets' drift). gain and skew_rad [rad] known (from
a calibration): fit the circle only, far better on short arcs. Returns {ok, message,
correction: {gain, skew_rad, dc_i_v, dc_q_v, amplitude_v, residual_rms_v, arc_turns, sigmas},
amplitude_coeffs, phase0_rad, phase1_rad}: the amplitude's Chebyshev coefficients along the unwrapped phase.)");
  m.def("correct_iq", &correct_iq, py::arg("i"), py::arg("q"), py::arg("correction"),
        R"(The corrected complex signal z = A exp(j phi) [V] of samples i, q under a fit's correction dict.)");
  m.def("unwrap", &unwrap, py::arg("z"), py::arg("method") = "atan2", py::arg("arctan") = "std",
        R"(The unwrapped phase [rad] of the corrected signal z (complex array).

method: "atan2" (per sample) or "increments" (conjugate products, the fast path); arctan:
"std" or "polynomial" (|error| <= 1e-11 rad). The path grows with the phase: path change [m]
= wavelength / (2 pi) * (phase - phase[0]).)");
  m.def("locate", &locate, py::arg("paths"), py::arg("geometry"), py::arg("start"), py::arg("mode") = "gauss-newton",
        py::arg("vertical") = false, py::arg("scene") = py::none(),
        R"(Positions [M, 3] (m) from absolute optical bistatic paths [M, R] (m), each sample warm-started from the last.

geometry {tx, rx}; start: the first guess [3]; mode "gauss-newton", "ceres" or "closed-form";
vertical: solve z alone (x, y held at start); scene: its bed refraction, if any. Returns
(positions, summary {samples, not_converged, rank_deficient, residual_rms_m, max_residual_m}).)");
  m.def("model_paths", &model_paths_py, py::arg("position"), py::arg("geometry"), py::arg("scene") = py::none(),
        R"(The optical bistatic path [m] of each receiver for a target at position [3] (m).)");
  m.def("fit_impact", &fit_impact_py, py::arg("time_s"), py::arg("position_m"), py::arg("velocity_mps"),
        py::arg("motion_start_s"), py::arg("scene") = py::none(), py::arg("free_g") = false, py::arg("guard_s") = 2e-3,
        py::arg("max_window_s") = 0.0, py::arg("independent") = 1,
        R"(The impact speed [m/s] from a trajectory: a parabola fitted to the free fall (g the scene's, or free).

time_s [M], position_m and velocity_mps [M, 3]; motion_start_s: the release; guard_s left out
after it and before contact; max_window_s: fit at most this long before contact (0 = all);
independent: samples apart the positions' noise is independent (the smoothing window). Returns
{found, speed_mps, speed_sigma_mps, time_s, position_m, fit_start_s, fit_end_s, method, ...}.)");
  m.def("fit_drag", &fit_drag_py, py::arg("result"), py::arg("recording") = py::none(), py::arg("refine_impact") = true,
        py::arg("max_step_s") = 50e-6,
        R"(The drag law m dv/dt = m g - gamma v^2 - kappa lam (1 - exp(-z/lam)) fitted to a result file's penetration.

recording: the recording for the scene (mass, g, lambda) when the result does not name it.
Returns {ok, message, gamma_kg_per_m, kappa_n_per_m, z_max_m, stop_time_s (-1: still moving at
the end of the data), impact_speed_mps, impact_time_s, their sigmas, residual_rms_m,
accelerating_phase (gravity above the drag at contact: it first speeds up), points, time_s,
depth_m, model_depth_m, model_speed_mps}: the keys of read_result's "drag".)");
}

}  // namespace radar::python
