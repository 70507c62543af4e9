// radar.process's keyword arguments -> ProcessOptions, through the one option table
// (libradar/process/option_table.h) that the command line's options also come from.
#include <fmt/format.h>

#include "libradar/process/option_table.h"
#include "python/convert.h"

namespace radar::python {
namespace {

// A keyword's value as the command line would have it typed.
std::string keyword_text(const py::object& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return std::to_string(v.cast<long long>());
  if (py::isinstance<py::float_>(v)) return fmt::format("{}", v.cast<double>());  // reads back exactly
  return py::str(v).cast<std::string>();  // a str, or a path-like object
}

}  // namespace

ProcessOptions process_options(py::kwargs& kw, std::vector<std::string>& notes) {
  GivenOptions given;
  for (const ProcessOption& o : process_option_table())
    if (py::object v = pop(kw, o.python_name().c_str()); !v.is_none()) given.values.emplace_back(o.name, keyword_text(v));
  ProcessOptions opt = make_process_options(given, OptionSpelling::Python);
  notes = given.notes;
  return opt;
}

std::string process_options_doc() {
  std::string doc = "Options (keywords: the command line's options, '_' for '-'; None = the default):\n";
  std::string group;
  for (const ProcessOption& o : process_option_table()) {
    if (o.group != group) doc += "\n" + (group = o.group) + ":\n";
    const char* kind = o.role == ProcessOption::Role::Flag   ? "bool"
                       : o.role == ProcessOption::Role::File ? "path"
                       : !o.info.choices.empty()             ? "str"
                       : o.info.kind == FieldInfo::Kind::Integer ? "int"
                                                                 : "float";
    doc += fmt::format("  {} ({}): {}\n", o.python_name(), kind, o.help());
  }
  return doc;
}

}  // namespace radar::python
