// The Python module `radar` (docs/python.md): recordings and results as numpy arrays, the
// whole process with its options as keyword arguments, and the stages (stages.cpp). Errors
// are raised as radar.DataError, radar.ConfigError and radar.ProcessingError with the
// messages the command line prints.
#include <fmt/format.h>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/drag_io.h"
#include "libradar/files/result_file.h"
#include "libradar/files/scene_json.h"
#include "libradar/process/online_recording.h"
#include "libradar/process/option_table.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "python/convert.h"
#include "libradar/base/version.h"

namespace radar::python {

void bind_stages(py::module_& m);
ProcessOptions process_options(py::kwargs& kw, std::vector<std::string>& notes);  // process_options.cpp
std::string process_options_doc();

namespace {

Provenance python_provenance(const char* call, const std::string& options_json = "") {
  return Provenance::current(std::string("python: radar.") + call, options_json);
}

py::dict read_recording(const std::string& path, std::size_t first, const py::object& count_obj) {
  RecordingReader rd(path);
  const RecordingInfo& info = rd.info();
  const std::size_t N = info.num_samples, R = info.num_receivers();
  if (first > N) throw ConfigError(fmt::format("first = {}: beyond the recording's {} samples", first, N));
  const std::size_t count = count_obj.is_none() ? N - first : std::min(count_obj.cast<std::size_t>(), N - first);
  Array iq({count, R, std::size_t(2)});
  {
    py::gil_scoped_release unlocked;
    rd.read(first, count, iq.mutable_data());
  }
  py::dict d;
  d["iq"] = iq;
  d["first"] = first;
  d["num_samples"] = N;
  d["sample_rate_hz"] = info.sample_rate_hz;
  d["carrier_frequency_hz"] = info.carrier_frequency_hz;
  d["sample_type"] = info.sample_type == SampleType::Int16 ? "int16" : "float32";
  d["scale"] = info.scale;
  d["start_time"] = info.start_time;
  d["description"] = info.description;
  d["complete"] = info.complete;
  d["geometry"] = geometry_dict(info.geometry);
  d["scene"] = scene_dict(info.scene);
  if (info.has_truth) {
    const Truth t = rd.read_truth();
    py::dict truth;
    truth["time_s"] = array1d(t.time_s);
    truth["position_m"] = rows_of_vec3(t.position_m);
    truth["velocity_mps"] = rows_of_vec3(t.velocity_mps);
    truth["path_m"] = array2d(t.path_m, t.time_s.size(), R);
    truth["release_time_s"] = t.release_time_s, truth["contact_time_s"] = t.contact_time_s;
    truth["impact_speed_mps"] = t.impact_speed_mps, truth["z_max_m"] = t.z_max_m;
    d["truth"] = truth;
  } else {
    d["truth"] = py::none();
  }
  return d;
}

void write_recording(const std::string& path, const Array& iq, double sample_rate_hz, const py::dict& geometry,
                     const py::object& scene, double carrier_frequency_hz, const std::string& sample_type, double scale,
                     const std::string& start_time, const std::string& description, bool force) {
  if (iq.ndim() != 3 || iq.shape(2) != 2) throw ConfigError("iq: shape must be (N, R, 2): sample, receiver, I/Q [V]");
  RecordingInfo info;
  info.sample_rate_hz = sample_rate_hz;
  info.carrier_frequency_hz = carrier_frequency_hz;
  info.start_time = start_time;
  info.description = description;
  info.num_samples = iq.shape(0);
  if (sample_type != "float32" && sample_type != "int16")
    throw ConfigError(fmt::format("sample_type = \"{}\": must be \"float32\" or \"int16\"", sample_type));
  info.sample_type = sample_type == "int16" ? SampleType::Int16 : SampleType::Float32;
  info.scale = scale;
  info.geometry = geometry_from(geometry["tx"], geometry["rx"]);
  info.scene = scene_from(scene);
  if (std::size_t(iq.shape(1)) != info.num_receivers())
    throw ConfigError(fmt::format("iq: {} receivers, but geometry rx has {}", iq.shape(1), info.num_receivers()));
  info.validate();
  RecordingWriter w(path, info, python_provenance("write_recording"), force);
  w.append(iq.data(), info.num_samples);
  w.commit();
}

py::dict process(const std::string& path, const py::object& output, const py::object& csv, bool force, py::kwargs kw) {
  const py::object iq_from = pop(kw, "iq_from"), online_kw = pop(kw, "online");
  const bool online = !online_kw.is_none() && online_kw.cast<bool>();
  std::vector<std::string> notes;
  const ProcessOptions opt = process_options(kw, notes);
  no_more_kwargs(kw, "process");
  if (!iq_from.is_none() && !online) throw ConfigError("iq_from: for the online tracker's first drop; needs online=True");
  const std::string iq_path = iq_from.is_none() ? "" : iq_from.cast<std::string>();  // with the GIL held
  ProcessResult r;
  {
    py::gil_scoped_release unlocked;
    if (!output.is_none()) check_output_path(output.cast<std::string>(), force, path);
    OnlineTrackerOptions o;
    o.process = opt;
    if (!iq_path.empty()) o.initial_iq = read_iq_corrections(iq_path);
    r = online ? track_recording_online(path, o).result : process_recording(path, opt);
  }
  r.diagnostics.insert(r.diagnostics.begin(), notes.begin(), notes.end());  // as the command line's
  if (!output.is_none()) write_result(output.cast<std::string>(), r, python_provenance("process", opt.to_json()), path, force);
  if (!csv.is_none()) write_trajectory_csv(csv.cast<std::string>(), r, path, force);
  return result_dict(r);
}

void simulate(const py::object& scene, const std::string& path, bool force) {
  const SimOptions opt = py::isinstance<py::str>(scene) ? load_sim_scene(scene.cast<std::string>())
                                                        : parse_sim_scene(python_to_json(scene), "scene");
  py::gil_scoped_release unlocked;
  simulate_to_file(opt, path, python_provenance("simulate", to_scene_json(opt)), force);
}

py::dict read_result_py(const std::string& path) {
  py::dict d = result_dict(read_result(path));
  d["drag"] = has_drag_group(path) ? py::object(drag_dict(read_drag_group(path))) : py::object(py::none());
  return d;
}

}  // namespace

PYBIND11_MODULE(radar, m) {
  m.doc() = "The radar tracking toolkit from Python: recordings and results as numpy arrays (SI units: V, s, m, "
            "m/s), the whole process and each stage. See docs/python.md.";
  m.attr("__version__") = kToolkitVersion;
  m.attr("__commit__") = kToolkitCommit;  // the commit the module was built from
  static py::exception<std::exception> base(m, "Error");
  static py::exception<DataError> data_error(m, "DataError", base.ptr());
  static py::exception<ConfigError> config_error(m, "ConfigError", base.ptr());
  static py::exception<ProcessingError> processing_error(m, "ProcessingError", base.ptr());
  data_error.doc() = "Bad input: a file or value that breaks its format (the command line's exit code 2).";
  config_error.doc() = "Bad options: a value out of its range, named (exit code 2).";
  processing_error.doc() = "Valid input that cannot be processed (exit code 1).";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const DataError& e) {
      data_error(e.what());
    } catch (const ConfigError& e) {
      config_error(e.what());
    } catch (const ProcessingError& e) {
      processing_error(e.what());
    }
  });

  m.def("read_recording", &read_recording, py::arg("path"), py::arg("first") = 0, py::arg("count") = py::none(),
        R"(Reads a radar-iq v1 recording (HDF5).

Returns a dict: iq (float64 array [n, R, 2] of samples first..first+n: receiver, I/Q, in volts),
sample_rate_hz, carrier_frequency_hz, num_samples (N of the whole file), sample_type, scale
(V per count, int16), start_time, description, complete (False for an interrupted recording),
geometry {tx [3], rx [R, 3]} in metres, scene (docs/scene.md's keys), truth (simulated files:
time_s, position_m, velocity_mps, path_m, release_time_s, contact_time_s, impact_speed_mps,
z_max_m; else None). count = None reads to the end. Raises DataError naming the file.)");
  m.def("write_recording", &write_recording, py::arg("path"), py::arg("iq"), py::arg("sample_rate_hz"),
        py::arg("geometry"), py::arg("scene") = py::none(), py::arg("carrier_frequency_hz") = 10e9,
        py::arg("sample_type") = "float32", py::arg("scale") = 1.0, py::arg("start_time") = "1970-01-01T00:00:00Z",
        py::arg("description") = "", py::arg("force") = false,
        R"(Writes iq (array [N, R, 2] in volts) as a radar-iq v1 recording, atomically.

geometry: {"tx": [x, y, z], "rx": [[x, y, z], ...]} in metres; scene: a dict of docs/scene.md's
scene keys (initial_position_m, bed_surface_z_m, ...), None for the defaults. sample_type
"int16" stores round(v / scale) counts. Refuses an existing path unless force.)");
  m.def("read_result", &read_result_py, py::arg("path"),
        R"(Reads a radar-result file (what radar process writes) into the dict radar.process returns, with
"drag": the drag law radar analyze drag added to it (the dict fit_drag returns), or None.)");
  static const std::string process_doc = R"(The offline pipeline on a recording, as `radar process` (docs/processing.md).

Returns a dict: time_s [M], position_m [M, 3], velocity_mps [M, 3], path_m [M, R] (absolute
optical bistatic paths) in s, m, m/s; impact {found, speed_mps, speed_sigma_mps, time_s,
position_m, method, speed_source ("fit", or "declared_height": not measured, the fall too short),
...}; iq (per receiver: gain, skew_rad, dc_i_v, dc_q_v, their sigmas, ...);
motion; motion_model; crb_z_sigma_m and crb_speed_sigma_mps (Cramer-Rao bounds); carrier_drift
{modelled, rate_per_s, sigma_per_s} (fitted on the rests; sigma 0: no rest to fit it on); diagnostics.
output / csv: also write the result file / the CSV trajectory (refusing existing files unless
force, and never the input). online=True: the online tracker over the recording (radar
process --online); iq_from: with online, a result file whose IQ corrections the first drop
reuses (--iq-from). A result's provenance (json.loads of its "options" attribute, without
"effective") given back as keywords reproduces its options.
Raises DataError (bad file), ConfigError (bad option), ProcessingError (cannot be processed).

)" + process_options_doc();
  m.def("process", &process, py::arg("path"), py::arg("output") = py::none(), py::arg("csv") = py::none(),
        py::arg("force") = false, process_doc.c_str());
  m.def(
      "process_keywords",
      [] {
        std::vector<std::string> k = {"output", "csv", "force", "online", "iq_from"};
        for (const ProcessOption& o : process_option_table()) k.push_back(o.python_name());
        return k;
      },
      "Every keyword radar.process takes (the command line's process options, '_' for '-').");
  m.def("simulate", &simulate, py::arg("scene"), py::arg("path"), py::arg("force") = false,
        R"(Simulates a recording as `radar sim`: scene is a scene JSON file's path or the same as a dict (docs/scene.md).)");
  bind_stages(m);
}

}  // namespace radar::python
