#include "libradar/files/scene_json.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "libradar/base/errors.h"
#include "libradar/base/json_walker.h"

namespace radar {
namespace {

using nlohmann::json;
using Walker = JsonWalker;

json vec3_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// [{"gain": 1.1, "skew_deg": 4.0}, null, ...]: one entry per receiver, null = estimate it.
std::vector<std::optional<ReceiverConstants>> parse_constants(const Walker& w, const json& j, const std::string& path) {
  const json& arr = w.array(j, path);
  std::vector<std::optional<ReceiverConstants>> out;
  for (std::size_t k = 0; k < arr.size(); ++k) {
    const std::string p = fmt::format("{}[{}]", path, k);
    if (arr[k].is_null()) {
      out.emplace_back();
      continue;
    }
    w.only_keys(arr[k], p, {"gain", "skew_deg"});
    // A skew left out would silently be 0: a calibration names both constants.
    if (!arr[k].contains("gain") || !arr[k].contains("skew_deg"))
      w.fail(fmt::format("key '{}' must contain 'gain' and 'skew_deg' (or be null: estimate that receiver)", p));
    ReceiverConstants c;
    c.gain = w.number(arr[k]["gain"], p + ".gain");
    c.skew_rad = w.number(arr[k]["skew_deg"], p + ".skew_deg") * M_PI / 180;
    out.push_back(c);
  }
  return out;
}

json constants_json(const std::vector<std::optional<ReceiverConstants>>& constants) {
  json out = json::array();
  for (const auto& c : constants)
    out.push_back(c ? json{{"gain", c->gain}, {"skew_deg", c->skew_rad * 180 / M_PI}} : json());
  return out;
}

void parse_scene(const Walker& w, const json& j, Scene& sc) {
  w.only_keys(j, "scene",
              {"initial_position_m", "initial_position_sigma_m", "bed_surface_z_m", "projectile_radius_m", "projectile_mass_kg", "gravity_mps2",
               "drag_length_m", "refractive_index", "bed_radius_m", "bed_depth_m", "bed_refractive_index",
               "motion_model", "plane_azimuth_deg", "receiver_constants", "bed_index_model", "lateral_drift"});
  if (j.contains("initial_position_m")) sc.initial_position_m = w.vec3(j["initial_position_m"], "scene.initial_position_m");
  w.get(j, "scene", "initial_position_sigma_m", sc.initial_position_sigma_m);
  w.get(j, "scene", "bed_surface_z_m", sc.bed_surface_z_m);
  w.get(j, "scene", "projectile_radius_m", sc.projectile_radius_m);
  w.get(j, "scene", "projectile_mass_kg", sc.projectile_mass_kg);
  w.get(j, "scene", "gravity_mps2", sc.gravity_mps2);
  w.get(j, "scene", "drag_length_m", sc.drag_length_m);
  w.get(j, "scene", "refractive_index", sc.refractive_index);
  w.get(j, "scene", "bed_radius_m", sc.bed_radius_m);
  w.get(j, "scene", "bed_depth_m", sc.bed_depth_m);
  w.get(j, "scene", "bed_refractive_index", sc.bed_refractive_index);
  if (j.contains("motion_model")) {
    if (!j["motion_model"].is_string())
      w.fail("key 'scene.motion_model' must be a string: auto, vertical, planar or free");
    sc.motion_model = j["motion_model"].get<std::string>();
  }
  w.get(j, "scene", "plane_azimuth_deg", sc.plane_azimuth_deg);
  if (j.contains("receiver_constants"))
    sc.receiver_constants = parse_constants(w, j["receiver_constants"], "scene.receiver_constants");
  w.get(j, "scene", "bed_index_model", sc.bed_index_model);
  w.get(j, "scene", "lateral_drift", sc.lateral_drift);
}

// `key`: "geometry" or "nominal_geometry", the same shape.
Geometry parse_geometry(const Walker& w, const json& j, const std::string& key) {
  w.only_keys(j, key, {"tx", "rx"});
  if (!j.contains("tx") || !j.contains("rx")) w.fail(fmt::format("key '{}' must contain 'tx' and 'rx'", key));
  Geometry g;
  g.tx = w.vec3(j["tx"], key + ".tx");
  const json& rx = w.array(j["rx"], key + ".rx");
  for (std::size_t k = 0; k < rx.size(); ++k) g.rx.push_back(w.vec3(rx[k], fmt::format("{}.rx[{}]", key, k)));
  return g;
}

json geometry_json(const Geometry& g) {
  json rx = json::array();
  for (const Vec3& r : g.rx) rx.push_back(vec3_json(r));
  return {{"tx", vec3_json(g.tx)}, {"rx", rx}};
}

std::vector<double> numbers(const Walker& w, const json& j, const std::string& path) {
  const json& arr = w.array(j, path);
  std::vector<double> out;
  for (std::size_t i = 0; i < arr.size(); ++i) out.push_back(w.number(arr[i], fmt::format("{}[{}]", path, i)));
  return out;
}

ReceiverBench parse_receiver_bench(const Walker& w, const json& j, const std::string& p) {
  w.only_keys(j, p, {"dc_drift_i", "dc_drift_q", "dc_walk_per_sqrt_s", "clutter", "clutter_phase_rad"});
  ReceiverBench r;
  if (j.contains("dc_drift_i")) r.dc_drift_i = numbers(w, j["dc_drift_i"], p + ".dc_drift_i");
  if (j.contains("dc_drift_q")) r.dc_drift_q = numbers(w, j["dc_drift_q"], p + ".dc_drift_q");
  w.get(j, p, "dc_walk_per_sqrt_s", r.dc_walk_per_sqrt_s);
  w.get(j, p, "clutter", r.clutter);
  w.get(j, p, "clutter_phase_rad", r.clutter_phase_rad);
  return r;
}

BenchEffects parse_bench(const Walker& w, const json& j) {
  w.only_keys(j, "bench",
              {"receivers", "echo_planes", "beamwidth_deg", "aim_m", "carrier_drift_ppm_per_s", "adc_channel_interval_s", "crosstalk",
               "crosstalk_phase_rad"});
  BenchEffects b;
  if (j.contains("receivers")) {
    const json& arr = w.array(j["receivers"], "bench.receivers");
    for (std::size_t k = 0; k < arr.size(); ++k)
      b.receivers.push_back(parse_receiver_bench(w, arr[k], fmt::format("bench.receivers[{}]", k)));
  }
  if (j.contains("echo_planes")) {
    const json& arr = w.array(j["echo_planes"], "bench.echo_planes");
    for (std::size_t k = 0; k < arr.size(); ++k) {
      const std::string p = fmt::format("bench.echo_planes[{}]", k);
      w.only_keys(arr[k], p, {"point_m", "normal", "reflection", "phase_rad"});
      if (!arr[k].contains("point_m") || !arr[k].contains("normal") || !arr[k].contains("reflection"))
        w.fail(fmt::format("key '{}' must contain 'point_m', 'normal' and 'reflection'", p));
      EchoPlane e;
      e.point_m = w.vec3(arr[k]["point_m"], p + ".point_m");
      e.normal = w.vec3(arr[k]["normal"], p + ".normal");
      w.get(arr[k], p, "reflection", e.reflection);
      w.get(arr[k], p, "phase_rad", e.phase_rad);
      b.echo_planes.push_back(e);
    }
  }
  w.get(j, "bench", "beamwidth_deg", b.beamwidth_deg);
  if (j.contains("aim_m")) b.aim_m = w.vec3(j["aim_m"], "bench.aim_m");
  w.get(j, "bench", "carrier_drift_ppm_per_s", b.carrier_drift_ppm_per_s);
  w.get(j, "bench", "adc_channel_interval_s", b.adc_channel_interval_s);
  w.get(j, "bench", "crosstalk", b.crosstalk);
  w.get(j, "bench", "crosstalk_phase_rad", b.crosstalk_phase_rad);
  return b;
}

json bench_json(const BenchEffects& b) {
  json planes = json::array();
  for (const EchoPlane& e : b.echo_planes)
    planes.push_back({{"point_m", vec3_json(e.point_m)}, {"normal", vec3_json(e.normal)}, {"reflection", e.reflection},
                      {"phase_rad", e.phase_rad}});
  json receivers = json::array();
  for (const ReceiverBench& r : b.receivers)
    receivers.push_back({{"dc_drift_i", r.dc_drift_i},
                         {"dc_drift_q", r.dc_drift_q},
                         {"dc_walk_per_sqrt_s", r.dc_walk_per_sqrt_s},
                         {"clutter", r.clutter},
                         {"clutter_phase_rad", r.clutter_phase_rad}});
  return {{"receivers", receivers},
          {"echo_planes", planes},
          {"beamwidth_deg", b.beamwidth_deg},
          {"aim_m", vec3_json(b.aim_m)},
          {"carrier_drift_ppm_per_s", b.carrier_drift_ppm_per_s},
          {"adc_channel_interval_s", b.adc_channel_interval_s},
          {"crosstalk", b.crosstalk},
          {"crosstalk_phase_rad", b.crosstalk_phase_rad}};
}


void parse_receivers(const Walker& w, const json& j, std::vector<SimReceiver>& out) {
  const json& arr = w.array(j, "receivers");
  out.clear();
  for (std::size_t k = 0; k < arr.size(); ++k) {
    const std::string p = fmt::format("receivers[{}]", k);
    w.only_keys(arr[k], p, {"gain", "skew_deg", "dc_i", "dc_q", "phase0_rad"});
    SimReceiver r;
    w.get(arr[k], p, "gain", r.gain);
    w.get(arr[k], p, "skew_deg", r.skew_deg);
    w.get(arr[k], p, "dc_i", r.dc_i);
    w.get(arr[k], p, "dc_q", r.dc_q);
    w.get(arr[k], p, "phase0_rad", r.phase0_rad);
    out.push_back(r);
  }
}

// The scene file's top-level keys: the set-up's, then the simulation's (SimOptions beyond
// its Setup). A key in neither list is unknown everywhere.
constexpr const char* kSetupKeys[] = {"sample_rate_hz", "carrier_frequency_hz", "sample_type", "description",
                                      "geometry", "scene"};
constexpr const char* kSimulationKeys[] = {"duration_s", "release_time_s", "amplitude_v", "snr_db", "seed",
                                           "int16_scale_v", "truth_decimation", "drag", "lateral_velocity_mps",
                                           "receivers", "nominal_geometry", "bench"};

template <std::size_t N>
bool listed(const std::string& key, const char* const (&list)[N]) {
  return std::any_of(list, list + N, [&](const char* k) { return key == k; });
}

// allow_simulation: a scene file; else the simulation's keys are refused, naming the first.
void check_top_keys(const Walker& w, const json& j, bool allow_simulation) {
  w.object(j, "");
  for (const auto& item : j.items()) {
    if (listed(item.key(), kSetupKeys)) continue;
    if (!listed(item.key(), kSimulationKeys)) w.fail(fmt::format("unknown key '{}'", item.key()));
    if (!allow_simulation)
      w.fail(fmt::format("unknown key '{}': a scene file's simulation key (docs/scene.md), not part of a set-up",
                         item.key()));
  }
}

// The set-up's keys of a document whose keys were checked; the others are not read.
Setup read_setup(const Walker& w, const json& j) {
  Setup s;
  w.get(j, "", "sample_rate_hz", s.sample_rate_hz);
  w.get(j, "", "carrier_frequency_hz", s.carrier_frequency_hz);
  w.get(j, "", "description", s.description);
  std::string type = "float32";
  w.get(j, "", "sample_type", type);
  if (type != "float32" && type != "int16")
    w.fail(fmt::format("key 'sample_type' must be \"float32\" or \"int16\", got \"{}\"", type));
  s.sample_type = type == "int16" ? SampleType::Int16 : SampleType::Float32;
  if (!j.contains("geometry")) w.fail("missing key 'geometry'");
  s.geometry = parse_geometry(w, j["geometry"], "geometry");
  if (j.contains("scene")) parse_scene(w, j["scene"], s.scene);
  return s;
}

void read_simulation(const Walker& w, const json& j, SimOptions& opt) {
  w.get(j, "", "duration_s", opt.duration_s);
  w.get(j, "", "release_time_s", opt.release_time_s);
  w.get(j, "", "amplitude_v", opt.amplitude_v);
  w.get(j, "", "snr_db", opt.snr_db);
  w.get(j, "", "seed", opt.seed);
  w.get(j, "", "int16_scale_v", opt.int16_scale_v);
  std::uint64_t decimation = opt.truth_decimation;
  w.get(j, "", "truth_decimation", decimation);
  opt.truth_decimation = static_cast<std::size_t>(decimation);
  if (j.contains("nominal_geometry")) opt.nominal_geometry = parse_geometry(w, j["nominal_geometry"], "nominal_geometry");
  if (j.contains("drag")) {
    w.only_keys(j["drag"], "drag", {"gamma_kg_per_m", "kappa_n_per_m"});
    w.get(j["drag"], "drag", "gamma_kg_per_m", opt.gamma_kg_per_m);
    w.get(j["drag"], "drag", "kappa_n_per_m", opt.kappa_n_per_m);
  }
  if (j.contains("lateral_velocity_mps")) {
    const json& lv = w.array(j["lateral_velocity_mps"], "lateral_velocity_mps", 2);
    for (int i = 0; i < 2; ++i) opt.lateral_velocity_mps[i] = w.number(lv[i], fmt::format("lateral_velocity_mps[{}]", i));
  }
  if (j.contains("receivers")) parse_receivers(w, j["receivers"], opt.receivers);
  if (j.contains("bench")) opt.bench = parse_bench(w, j["bench"]);
}

json setup_json(const Setup& s) {
  const Scene& sc = s.scene;
  return {{"sample_rate_hz", s.sample_rate_hz},
          {"carrier_frequency_hz", s.carrier_frequency_hz},
          {"sample_type", s.sample_type == SampleType::Int16 ? "int16" : "float32"},
          {"description", s.description},
          {"geometry", geometry_json(s.geometry)},
          {"scene",
           {{"initial_position_m", vec3_json(sc.initial_position_m)},
            {"initial_position_sigma_m", sc.initial_position_sigma_m},
            {"bed_surface_z_m", sc.bed_surface_z_m},
            {"projectile_radius_m", sc.projectile_radius_m},
            {"projectile_mass_kg", sc.projectile_mass_kg},
            {"gravity_mps2", sc.gravity_mps2},
            {"drag_length_m", sc.drag_length_m},
            {"refractive_index", sc.refractive_index},
            {"bed_radius_m", sc.bed_radius_m},
            {"bed_depth_m", sc.bed_depth_m},
            {"bed_refractive_index", sc.bed_refractive_index},
            {"motion_model", sc.motion_model},
            {"plane_azimuth_deg", sc.plane_azimuth_deg},
            {"receiver_constants", constants_json(sc.receiver_constants)},
            {"bed_index_model", sc.bed_index_model},
            {"lateral_drift", sc.lateral_drift}}}};
}

}  // namespace

Setup parse_setup(const std::string& json_text, const std::string& source_name, SimulationKeys simulation_keys) {
  const Walker w(source_name);
  const json j = w.parse(json_text);
  check_top_keys(w, j, simulation_keys == SimulationKeys::Ignored);
  return read_setup(w, j);
}

SimOptions parse_sim_scene(const std::string& json_text, const std::string& source_name) {
  const Walker w(source_name);
  const json j = w.parse(json_text);
  check_top_keys(w, j, true);
  SimOptions opt;
  static_cast<Setup&>(opt) = read_setup(w, j);
  read_simulation(w, j, opt);
  return opt;
}

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, fmt::format("cannot open: {}", std::strerror(errno)));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw DataError(path, "read failed");
  return text.str();
}

SimOptions load_sim_scene(const std::string& path) { return parse_sim_scene(read_text_file(path), path); }

Setup load_setup(const std::string& path, SimulationKeys simulation_keys) {
  return parse_setup(read_text_file(path), path, simulation_keys);
}

std::vector<std::optional<ReceiverConstants>> load_receiver_constants(const std::string& path) {
  const Walker w(path);
  return parse_constants(w, w.parse(read_text_file(path)), "receiver_constants");
}

std::string to_setup_json(const Setup& setup) { return setup_json(setup).dump(); }

std::string to_scene_json(const SimOptions& opt) {
  json receivers = json::array();
  for (const SimReceiver& r : opt.receivers)
    receivers.push_back({{"gain", r.gain}, {"skew_deg", r.skew_deg}, {"dc_i", r.dc_i}, {"dc_q", r.dc_q},
                         {"phase0_rad", r.phase0_rad}});
  json j = setup_json(opt);
  j["duration_s"] = opt.duration_s;
  j["release_time_s"] = opt.release_time_s;
  j["amplitude_v"] = opt.amplitude_v;
  j["snr_db"] = opt.snr_db;
  j["seed"] = opt.seed;
  j["int16_scale_v"] = opt.int16_scale_v;
  j["truth_decimation"] = static_cast<std::uint64_t>(opt.truth_decimation);
  j["drag"] = {{"gamma_kg_per_m", opt.gamma_kg_per_m}, {"kappa_n_per_m", opt.kappa_n_per_m}};
  j["lateral_velocity_mps"] = json::array({opt.lateral_velocity_mps.x(), opt.lateral_velocity_mps.y()});
  j["receivers"] = receivers;
  // Only when set: the options of a scene without one stay as they were.
  if (opt.nominal_geometry) j["nominal_geometry"] = geometry_json(*opt.nominal_geometry);
  if (opt.bench.any()) j["bench"] = bench_json(opt.bench);
  return j.dump();  // compact: it is stored as a one-line provenance attribute
}

}  // namespace radar
