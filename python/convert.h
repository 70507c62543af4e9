#pragma once
// Conversions between the libradar types and numpy arrays / Python dicts, shared by the
// module's files (module.cpp, stages.cpp).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/base/scene.h"
#include "libradar/fit/drag_fit.h"

namespace radar::python {
namespace py = pybind11;

// Input arrays: C-contiguous float64, converted from any numeric array or sequence.
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

Array rows_of_vec3(const std::vector<Vec3>& v);                       // [M, 3]
Array array2d(const std::vector<double>& v, std::size_t rows, std::size_t cols);
Array array1d(const std::vector<double>& v);
std::vector<Vec3> vec3_rows(const Array& a, const char* name);        // [M, 3], else ConfigError naming it
Vec3 vec3(const Array& a, const char* name);                          // [3]
std::vector<double> vector1d(const Array& a, const char* name);       // [M]

py::object json_to_python(const std::string& json_text);
std::string python_to_json(const py::handle& obj);

Geometry geometry_from(const py::handle& tx, const py::handle& rx);  // validated
py::dict geometry_dict(const Geometry& g);
Scene scene_from(const py::object& scene);  // a dict of docs/scene.md's "scene" keys; None = defaults
py::dict scene_dict(const Scene& s);

py::dict correction_dict(const ReceiverCorrection& c);
ReceiverCorrection correction_from(const py::dict& d);
py::dict impact_dict(const ImpactResult& r);
py::dict result_dict(const ProcessResult& r);
py::dict drag_dict(const DragFitResult& r);  // fit_drag's, and read_result's "drag"

// Removes and returns kw[key]; None when absent.
py::object pop(py::kwargs& kw, const char* key);

// Keyword arguments left after a function took its own: TypeError naming the first, as
// Python does for an unexpected keyword.
void no_more_kwargs(const py::kwargs& kw, const char* function);

}  // namespace radar::python
