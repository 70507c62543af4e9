#pragma once
// The options of `radar process` as a user spells them (docs/processing.md, "Options"): one
// table, from which the command line (apps/), the keywords of radar.process (python/), the
// provenance JSON and the range checks are built. Each entry sets one field of
// ProcessOptions, whose kind, valid range, unit and help come from the stage that declares
// the field (its Options::fields()): nothing about an option is written twice.
//
// One name per option: `--smoothing-window` on the command line, `smoothing_window=` in
// Python, "smoothing_window" in the provenance. A result's provenance, given back as
// keywords, reproduces its options exactly.
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "libradar/base/option_fields.h"
#include "libradar/process/options.h"

namespace radar {

struct ProcessOption {
  enum class Role {
    Value,  // takes a value: --name V, name=V
    Flag,   // --name sets the field to `on`; in Python name=False sets it to `off`
    File,   // a file's path: its contents set the field (a geometry, receiver constants)
  };
  std::string name;   // as typed on the command line, without "--"
  std::string field;  // the field it sets, as validation errors name it ("smoothing.window_s")
  std::string group;  // the heading it is listed under in --help
  Role role = Role::Value;
  FieldInfo info;     // kind, range, unit and help of the field (or of the file)
  double on = 1, off = 0;              // Flag
  std::vector<std::string> excludes;   // options it cannot be given with
  std::function<double(const ProcessOptions&)> get;
  std::function<void(ProcessOptions&, double)> set;
  std::string python_name() const;     // name with '_' for '-'
  std::string help() const;            // info.help with its unit, range or choices
};

// Every option of `radar process`, in the order they are applied (the mode's preset first).
const std::vector<ProcessOption>& process_option_table();
const ProcessOption* find_process_option(const std::string& name);  // nullptr if none

// How the options were given: errors name them as the user typed them.
enum class OptionSpelling { CommandLine, Python };

struct GivenOptions {
  std::vector<std::pair<std::string, std::string>> values;  // (name as in the table, text)
  std::vector<std::string> notes;  // warnings from the files given (a geometry's undetermined parts)
};

// ProcessOptions from what a user gave: the mode's preset (`default_mode` when no mode is
// given), then each given option in the table's order, each range-checked, then
// ProcessOptions::validate(). ConfigError naming the option in `spelling` (DataError for an
// unreadable file). Notes from the files go to `given.notes`.
ProcessOptions make_process_options(GivenOptions& given, OptionSpelling spelling,
                                    ProcessOptions::Mode default_mode = ProcessOptions::Mode::Fast);

// The effective options as JSON, one key per option (the Python keyword), and under
// "effective" the geometry and receiver constants that the files gave: the provenance.
std::string process_options_json(const ProcessOptions& opt);

// A calibration's geometry file (radar-geometry v1) applied to opt: its antenna positions,
// and its receiver constants unless opt already has some or estimates them
// (scene_receiver_constants false). Returns the warnings of what the file leaves undetermined.
std::vector<std::string> apply_geometry_file(ProcessOptions& opt, const std::string& path);

}  // namespace radar
