#include "libradar/process/option_table.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "libradar/base/errors.h"
#include "libradar/files/geometry_file.h"
#include "libradar/files/scene_json.h"

namespace radar {
namespace {

using Role = ProcessOption::Role;
using O = ProcessOptions;

// The field `key` of the fields list `all` (the stage's declaration); a missing key is a bug.
template <class S>
const Field<S>& field_of(const std::vector<Field<S>>& all, const std::string& key) {
  const auto it = std::find_if(all.begin(), all.end(), [&](const Field<S>& f) { return f.key == key; });
  if (it == all.end()) throw std::logic_error("process option table: no field " + key);
  return *it;
}

// An option that sets the field `key` of the stage options `sub` (listed under `prefix`).
template <class S>
ProcessOption stage(const char* name, const char* group, S O::*sub, const char* prefix, const char* key) {
  const Field<S>& f = field_of(S::fields(), key);
  ProcessOption o;
  o.name = name, o.group = group, o.info = f, o.field = std::string(prefix) + "." + key;
  o.get = [sub, get = f.get](const O& p) { return get(p.*sub); };
  o.set = [sub, set = f.set](O& p, double v) { set(p.*sub, v); };
  return o;
}

// An option that sets one of ProcessOptions' own fields.
ProcessOption own(const char* name, const char* group, const char* key) {
  const Field<O>& f = field_of(O::fields(), key);
  ProcessOption o;
  o.name = name, o.group = group, o.info = f, o.field = key, o.get = f.get, o.set = f.set;
  return o;
}

// The option as a flag: given, it sets the field to `on` (in Python, False sets `off`); `help`
// replaces the field's when the flag's sense is not the field's.
ProcessOption as_flag(ProcessOption o, double on, double off, const char* help = nullptr) {
  o.role = Role::Flag, o.on = on, o.off = off;
  if (help) o.info.help = help;
  return o;
}

ProcessOption file(const char* name, const char* field, const char* help) {
  ProcessOption o;
  o.name = name, o.field = field, o.group = "Inputs", o.role = Role::File, o.info.kind = FieldInfo::Kind::Real;
  o.info.help = help;
  return o;
}

// --phase: the tracker's method, or the Doppler-aided unwrapping (which replaces it).
ProcessOption phase_option() {
  ProcessOption o = stage("phase", "Modes and rungs", &O::phase, "phase", "method");
  o.info.choices = {"atan2", "increments", "doppler"}, o.info.hi = 2;
  o.info.help = "phase: atan2 (polynomial, unwrapped; accurate and batch), increments (conjugate products; fast), "
                "doppler (aided unwrapping, low SNR)";
  o.get = [](const O& p) { return p.doppler ? 2.0 : double(int(p.phase.method)); };
  o.set = [](O& p, double v) {
    p.doppler = v == 2;
    if (v < 2) p.phase.method = PhaseOptions::Method(int(v));
  };
  return o;
}

ProcessOption mode_option() {
  ProcessOption o;
  o.name = "mode", o.field = "mode", o.group = "Modes and rungs";
  o.info.kind = FieldInfo::Kind::Choice, o.info.choices = enum_choices<O::Mode>(), o.info.hi = 2;
  o.info.help = "fast (per-sample Gauss-Newton), accurate (joint IQ fit, Ceres per sample), batch (joint IQ fit, one "
                "Ceres fit of the whole trajectory with the free-fall model): the preset every other option changes";
  return o;
}

std::vector<ProcessOption> make_table() {
  const char* rungs = "Modes and rungs";
  const char* iq = "IQ correction";
  const char* later = "Smoothing, locate, impact";
  const char* adv = "Advanced (each stage's tuning)";
  std::vector<ProcessOption> t = {
      mode_option(),
      own("motion-model", rungs, "motion_model"),
      own("plane-azimuth", rungs, "plane_azimuth_deg"),
      own("joint-fit", rungs, "joint_fit"),
      own("joint-fit-below-turns", adv, "joint_fit_below_turns"),
      stage("locate", rungs, &O::locate, "locate", "mode"),
      phase_option(),
      own("iq-decimation", rungs, "iq_decimation"),
      as_flag(own("batch", rungs, "batch"), 1, 0, "one Ceres fit of the whole trajectory after the per-sample solve"),
      as_flag(own("rts", rungs, "rts"), 1, 0),
      own("bed-index", rungs, "estimate_bed_index"),
      own("lateral-drift", rungs, "lateral_drift"),
      as_flag(stage("free-g", rungs, &O::impact, "impact", "gravity"), 1, 0,
              "impact: fit g too (4x the speed sigma; checks the free fall)"),
      own("block", iq, "block_s"),
      own("iq-fit-points", iq, "max_fit_points"),
      stage("joint-fit-points", iq, &O::vertical, "vertical", "max_points"),
      as_flag(stage("algebraic-iq", iq, &O::iq, "iq", "geometric"), 0, 1,
              "IQ: the algebraic fit only, no geometric Levenberg-Marquardt (fast; biased on drifting spirals)"),
      stage("iq-algebraic", iq, &O::iq, "iq", "algebraic"),
      as_flag(own("no-ideal-fallback", iq, "ideal_fallback"), 0, 1,
              "fail when an arc is too short to fit, instead of assuming an ideal receiver"),
      as_flag(own("estimate-iq", "Inputs", "scene_receiver_constants"), 0, 1,
              "ignore the scene's receiver_constants: estimate every receiver's gain and skew"),
      file("receiver-constants", "receiver_constants",
           "JSON: per-receiver gain and skew_deg (calibration); overrides the scene's receiver_constants"),
      file("geometry", "geometry",
           "JSON (radar-geometry v1, as radar calibrate writes): antenna positions replacing the recording's, and its "
           "calibrated receiver constants unless --receiver-constants or --estimate-iq"),
      stage("smoothing-window", later, &O::smoothing, "smoothing", "window_s"),
      own("output-decimation", later, "output_decimation"),
      stage("impact-window", later, &O::impact, "impact", "max_window_s"),
      own("bridge-non-finite", "Inputs", "max_bridged_samples"),
      own("threads", "Inputs", "num_threads"),
      own("read-samples", adv, "read_samples"),
      own("max-clipped-fraction", adv, "max_clipped_fraction"),
      own("fine-means-max-samples", adv, "fine_means_max_samples"),
      stage("detect-noise-window", adv, &O::motion, "motion", "noise_window_s"),
      stage("detect-threshold", adv, &O::motion, "motion", "threshold_sigma"),
      stage("detect-average", adv, &O::motion, "motion", "average_s"),
      stage("detect-reference-fraction", adv, &O::motion, "motion", "reference_fraction"),
      stage("iq-hyper-iterations", adv, &O::iq, "iq", "hyper_iterations"),
      stage("iq-amplitude-degree", adv, &O::iq, "iq", "amplitude_degree"),
      stage("iq-dc-drift-degree", adv, &O::iq, "iq", "dc_drift_degree"),
      stage("iq-min-arc-turns", adv, &O::iq, "iq", "min_arc_turns"),
      stage("iq-max-iterations", adv, &O::iq, "iq", "max_iterations"),
      stage("iq-max-gain", adv, &O::iq, "iq", "max_gain"),
      stage("iq-min-snr", adv, &O::iq, "iq", "min_snr"),
      stage("vertical-max-iterations", adv, &O::vertical, "vertical", "max_iterations"),
      stage("vertical-amplitude-degree", adv, &O::vertical, "vertical", "amplitude_degree"),
      stage("vertical-max-misfit", adv, &O::vertical, "vertical", "max_misfit_m"),
      stage("vertical-max-reduced-chi2", adv, &O::vertical, "vertical", "max_reduced_chi2"),
      stage("vertical-warn-depth-sigma", adv, &O::vertical, "vertical", "warn_depth_sigma_m"),
      stage("phase-arctan", adv, &O::phase, "phase", "arctan"),
      stage("phase-anchor-interval", adv, &O::phase, "phase", "anchor_interval"),
      stage("phase-block-samples", adv, &O::phase, "phase", "block_samples"),
      stage("smoothing-degree", adv, &O::smoothing, "smoothing", "degree"),
      stage("locate-max-iterations", adv, &O::locate, "locate", "max_iterations"),
      stage("locate-tolerance", adv, &O::locate, "locate", "tolerance_m"),
      stage("impact-guard", adv, &O::impact, "impact", "guard_s"),
      stage("impact-min-window", adv, &O::impact, "impact", "min_window_s"),
      stage("drift-min-motion", adv, &O::drift, "lateral_drift", "min_motion_s"),
      stage("drift-min-samples", adv, &O::drift, "lateral_drift", "min_samples"),
      as_flag(stage("no-carrier-drift", adv, &O::carrier, "carrier_drift", "model"), 0, 1,
              "do not fit the carrier's drift on the rests (the paths read on the nominal wavelength)"),
      stage("carrier-drift-significance", adv, &O::carrier, "carrier_drift", "min_significance"),
      stage("carrier-drift-max-reduced-chi2", adv, &O::carrier, "carrier_drift", "max_reduced_chi2"),
      stage("carrier-drift-rest-margin", adv, &O::carrier, "carrier_drift", "rest_margin_s"),
      stage("carrier-drift-min-rest", adv, &O::carrier, "carrier_drift", "min_rest_s"),
      stage("carrier-stability", adv, &O::carrier, "carrier_drift", "stability_per_s"),
  };
  for (auto& o : t) {
    if (o.name == "estimate-iq") o.excludes = {"receiver-constants"};
    if (o.name == "receiver-constants") o.excludes = {"estimate-iq"};
  }
  return t;
}

std::string spelled(const ProcessOption& o, OptionSpelling s) {
  return s == OptionSpelling::CommandLine ? "--" + o.name : o.python_name();
}

const std::string* given_text(const GivenOptions& g, const std::string& name) {
  for (const auto& [n, text] : g.values)
    if (n == name) return &text;
  return nullptr;
}

void apply_file(const ProcessOption& o, ProcessOptions& opt, const std::string& path, std::vector<std::string>& notes) {
  if (o.name == "geometry") {
    const std::vector<std::string> w = apply_geometry_file(opt, path);
    notes.insert(notes.end(), w.begin(), w.end());
  } else {
    opt.receiver_constants = load_receiver_constants(path), opt.receiver_constants_source = path;
  }
}

void apply_value(const ProcessOption& o, ProcessOptions& opt, const std::string& text, OptionSpelling s) {
  const std::string name = spelled(o, s);
  if (o.role == Role::Flag) {
    FieldInfo yes_no;
    yes_no.kind = FieldInfo::Kind::Flag;
    o.set(opt, yes_no.parse(text, name) != 0 ? o.on : o.off);
    return;
  }
  const double v = o.info.parse(text, name);
  if (!o.info.valid(v)) throw ConfigError(fmt::format("{} = {}: must be {}", name, text, o.info.constraint()));
  o.set(opt, v);
}

}  // namespace

std::string ProcessOption::python_name() const {
  std::string n = name;
  std::replace(n.begin(), n.end(), '-', '_');
  return n;
}

std::string ProcessOption::help() const {
  std::string h = info.help;
  if (name == "mode") return h + "; default fast";
  if (role != Role::Value) return h;
  if (info.kind == FieldInfo::Kind::Integer || info.kind == FieldInfo::Kind::Real) h += "; " + info.constraint();
  if (std::isnan(get(O::preset(O::Mode::Fast)))) return h + "; default: not given";
  const std::string fast = info.text(get(O::preset(O::Mode::Fast)));
  const std::string accurate = info.text(get(O::preset(O::Mode::Accurate)));
  const std::string batch = info.text(get(O::preset(O::Mode::Batch)));
  if (fast == accurate && fast == batch) return h + "; default " + fast;
  return fmt::format("{}; default {} (fast), {} (accurate), {} (batch)", h, fast, accurate, batch);
}

const std::vector<ProcessOption>& process_option_table() {
  static const std::vector<ProcessOption> table = make_table();
  return table;
}

const ProcessOption* find_process_option(const std::string& name) {
  for (const auto& o : process_option_table())
    if (o.name == name) return &o;
  return nullptr;
}

ProcessOptions make_process_options(GivenOptions& given, OptionSpelling spelling, ProcessOptions::Mode default_mode) {
  for (const auto& [name, text] : given.values)
    if (!find_process_option(name)) throw ConfigError(fmt::format("no process option named {}", name));
  const ProcessOption& mode = process_option_table().front();
  const std::string* m = given_text(given, mode.name);
  ProcessOptions opt = O::preset(m ? O::Mode(mode.info.parse(*m, spelled(mode, spelling))) : default_mode);
  for (const ProcessOption& o : process_option_table()) {
    const std::string* text = given_text(given, o.name);
    if (!text || &o == &mode) continue;
    for (const std::string& other : o.excludes)
      if (given_text(given, other))
        throw ConfigError(fmt::format("{} cannot be given with {}", spelled(o, spelling),
                                      spelled(*find_process_option(other), spelling)));
    if (o.role == Role::File)
      apply_file(o, opt, *text, given.notes);
    else
      apply_value(o, opt, *text, spelling);
  }
  opt.validate();
  return opt;
}

std::vector<std::string> apply_geometry_file(ProcessOptions& opt, const std::string& path) {
  const CalibratedGeometry cal = read_geometry_file(path);
  opt.geometry = cal.geometry, opt.geometry_source = path;
  const bool use_receivers = opt.receiver_constants.empty() && opt.scene_receiver_constants && !cal.receivers.empty();
  if (use_receivers) opt.receiver_constants = cal.receiver_constants();
  return undetermined_warnings(cal, path, use_receivers);
}

std::string process_options_json(const ProcessOptions& opt) {
  nlohmann::json j = nlohmann::json::object();
  for (const ProcessOption& o : process_option_table()) {
    if (o.name == "mode") continue;  // a preset: the fields it set are listed one by one
    nlohmann::json& v = j[o.python_name()];
    if (o.role == Role::File) {
      const std::string& source = o.name == "geometry" ? opt.geometry_source : opt.receiver_constants_source;
      v = source.empty() ? nlohmann::json() : nlohmann::json(source);
      continue;
    }
    const double x = o.get(opt);
    if (o.role == Role::Flag)
      v = x == o.on;
    else if (o.info.kind == FieldInfo::Kind::Choice)
      v = o.info.choices.at(std::size_t(x));
    else if (o.info.kind == FieldInfo::Kind::Flag)
      v = x != 0;
    else if (o.info.kind == FieldInfo::Kind::Integer)
      v = static_cast<long long>(x);
    else
      v = std::isnan(x) ? nlohmann::json() : nlohmann::json(x);  // JSON has no NaN: null, "not given"
  }
  nlohmann::json rc = nlohmann::json::array();
  for (const auto& c : opt.receiver_constants)
    rc.push_back(c ? nlohmann::json{{"gain", c->gain}, {"skew_rad", c->skew_rad}} : nlohmann::json());
  nlohmann::json geom;  // null: the recording's
  if (opt.geometry) {
    nlohmann::json rx = nlohmann::json::array();
    for (const Vec3& r : opt.geometry->rx) rx.push_back({r.x(), r.y(), r.z()});
    geom = {{"tx", {opt.geometry->tx.x(), opt.geometry->tx.y(), opt.geometry->tx.z()}}, {"rx", rx}};
  }
  j["effective"] = {{"geometry", geom}, {"geometry_source", opt.geometry_origin()}, {"receiver_constants", rc}};
  return j.dump();
}

}  // namespace radar
