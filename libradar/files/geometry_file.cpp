#include "libradar/files/geometry_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/base/json_walker.h"
#include "libradar/files/scene_json.h"

namespace radar {
namespace {

using json = nlohmann::json;

constexpr const char* kFormat = "radar-geometry";
constexpr std::uint64_t kVersion = 1;

// A sigma is a standard deviation, or NaN: the data did not determine the quantity.
bool sigma_ok(double s) { return std::isnan(s) || (std::isfinite(s) && s >= 0); }
constexpr const char* kSigmaRange = ">= 0 and finite, or NaN (null: not determined)";

double deg(double rad) { return rad * 180 / M_PI; }

bool empty_or_object(const std::string& text) {
  return text.empty() || json::parse(text, nullptr, false).is_object();
}

void check_covariance(const Eigen::MatrixXd& c, std::size_t n, std::size_t R) {
  require(std::size_t(c.rows()) == n && std::size_t(c.cols()) == n, "covariance_m2 rows", double(c.rows()),
          fmt::format("{} (3 + 3 x {} receivers) and square, or empty", n, R));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double a = c(i, j), b = c(j, i);
      const std::string name = fmt::format("covariance_m2.matrix[{}][{}]", i, j);
      require(!std::isinf(a), name, a, "finite, or NaN (null: not determined)");
      if (i == j) {
        require(std::isnan(a) || a >= 0, name, a, ">= 0 (a variance), or NaN");
        continue;
      }
      // Rounding in the writer's arithmetic may leave the last bits unequal, nothing more.
      double scale = std::sqrt(std::abs(c(i, i) * c(j, j)));
      if (!(scale >= 0)) scale = 0;
      scale = std::max({scale, std::abs(a), std::abs(b)});
      const bool symmetric = std::isnan(a) ? std::isnan(b) : std::abs(a - b) <= 1e-9 * scale;
      require(symmetric, name, a, fmt::format("equal to matrix[{}][{}] = {} (a covariance is symmetric)", j, i, b));
    }
}

CalibratedReceiver parse_receiver(const JsonWalker& w, const json& j, const std::string& p) {
  w.only_keys(j, p, {"gain", "gain_sigma", "skew_deg", "skew_sigma_deg"});
  // A skew left out would silently be 0: a calibration states both constants.
  if (!j.contains("gain") || !j.contains("skew_deg"))
    w.fail(fmt::format("key '{}' must contain 'gain' and 'skew_deg'", p));
  CalibratedReceiver r;
  r.gain = w.number(j["gain"], p + ".gain");
  r.skew_rad = w.number(j["skew_deg"], p + ".skew_deg") * M_PI / 180;
  if (j.contains("gain_sigma")) r.gain_sigma = w.number_or_null(j["gain_sigma"], p + ".gain_sigma");
  if (j.contains("skew_sigma_deg")) r.skew_sigma_rad = w.number_or_null(j["skew_sigma_deg"], p + ".skew_sigma_deg") * M_PI / 180;
  return r;
}

Eigen::MatrixXd parse_covariance(const JsonWalker& w, const json& c, std::size_t R) {
  w.only_keys(c, "covariance_m2", {"parameters", "matrix"});
  if (!c.contains("parameters") || !c.contains("matrix"))
    w.fail("key 'covariance_m2' must contain 'parameters' and 'matrix'");
  const std::vector<std::string> names = geometry_parameter_names(R);
  const std::size_t n = names.size();
  const json& p = w.array(c["parameters"], "covariance_m2.parameters", n);
  for (std::size_t i = 0; i < n; ++i)
    if (!p[i].is_string() || p[i].get<std::string>() != names[i])
      w.fail(fmt::format("key 'covariance_m2.parameters[{}]' must be \"{}\" (the order tx.x, tx.y, tx.z, rx[0].x, ...), "
                         "got {}",
                         i, names[i], p[i].dump()));
  const json& m = w.array(c["matrix"], "covariance_m2.matrix", n);
  Eigen::MatrixXd out(n, n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string row = fmt::format("covariance_m2.matrix[{}]", i);
    w.array(m[i], row, n);
    for (std::size_t j = 0; j < n; ++j) out(i, j) = w.number_or_null(m[i][j], fmt::format("{}[{}]", row, j));
  }
  return out;
}

}  // namespace

std::vector<std::string> geometry_parameter_names(std::size_t num_receivers) {
  std::vector<std::string> out;
  for (std::size_t a = 0; a <= num_receivers; ++a)
    for (const char* axis : {"x", "y", "z"})
      out.push_back(a == 0 ? fmt::format("tx.{}", axis) : fmt::format("rx[{}].{}", a - 1, axis));
  return out;
}

std::vector<std::optional<ReceiverConstants>> CalibratedGeometry::receiver_constants() const {
  std::vector<std::optional<ReceiverConstants>> out;
  for (const CalibratedReceiver& r : receivers)
    out.push_back(r.determined() ? std::optional<ReceiverConstants>(ReceiverConstants{r.gain, r.skew_rad}) : std::nullopt);
  return out;
}

std::vector<std::string> CalibratedGeometry::undetermined() const {
  const std::vector<std::string> names = geometry_parameter_names(rx_sigma_m.size());
  std::vector<std::string> out;
  for (int i = 0; i < 3; ++i)
    if (std::isnan(tx_sigma_m[i])) out.push_back(names[i]);
  for (std::size_t k = 0; k < rx_sigma_m.size(); ++k)
    for (int i = 0; i < 3; ++i)
      if (std::isnan(rx_sigma_m[k][i])) out.push_back(names[3 + 3 * k + i]);
  for (std::size_t k = 0; k < receivers.size(); ++k)
    if (!receivers[k].determined()) out.push_back(fmt::format("receivers[{}]", k));
  return out;
}

std::vector<std::string> undetermined_warnings(const CalibratedGeometry& g, const std::string& source,
                                               bool uses_receivers) {
  std::string positions, receivers;
  for (const std::string& name : g.undetermined()) {
    std::string& list = name.rfind("receivers", 0) == 0 ? receivers : positions;
    list += (list.empty() ? "" : ", ") + name;
  }
  std::vector<std::string> out;
  if (!positions.empty())
    out.push_back(fmt::format("{}: the calibration did not determine {}: used as given, of unknown uncertainty", source,
                              positions));
  if (uses_receivers && !receivers.empty())
    out.push_back(fmt::format("{}: the calibration did not determine the IQ constants of {}: estimated from this run",
                              source, receivers));
  return out;
}

void CalibratedGeometry::validate() const {
  const std::size_t R = geometry.num_receivers();
  require(R >= 1, "rx_m size", 0, ">= 1 (one entry per receiver)");
  geometry.validate();
  for (int i = 0; i < 3; ++i) require(sigma_ok(tx_sigma_m[i]), fmt::format("tx_sigma_m[{}]", i), tx_sigma_m[i], kSigmaRange);
  require(rx_sigma_m.size() == R, "rx_sigma_m size", double(rx_sigma_m.size()), fmt::format("{} (one per receiver)", R));
  for (std::size_t k = 0; k < R; ++k)
    for (int i = 0; i < 3; ++i)
      require(sigma_ok(rx_sigma_m[k][i]), fmt::format("rx_sigma_m[{}][{}]", k, i), rx_sigma_m[k][i], kSigmaRange);
  if (covariance_m2.size()) check_covariance(covariance_m2, 3 + 3 * R, R);
  require(receivers.empty() || receivers.size() == R, "receivers size", double(receivers.size()),
          fmt::format("0 or {} (one per receiver)", R));
  for (std::size_t k = 0; k < receivers.size(); ++k) {
    const CalibratedReceiver& r = receivers[k];
    const std::string p = fmt::format("receivers[{}]", k);
    require(r.gain > 0 && r.gain <= 10, p + ".gain", r.gain, "in (0, 10]");
    require(std::abs(r.skew_rad) < M_PI / 4, p + ".skew_deg", deg(r.skew_rad), "in (-45, 45) deg");
    require(sigma_ok(r.gain_sigma), p + ".gain_sigma", r.gain_sigma, kSigmaRange);
    require(sigma_ok(r.skew_sigma_rad), p + ".skew_sigma_deg", deg(r.skew_sigma_rad), kSigmaRange);
  }
  if (!empty_or_object(fit_json)) throw ConfigError("fit: must be empty or a JSON object");
  if (!empty_or_object(provenance_json)) throw ConfigError("provenance: must be empty or a JSON object");
}

CalibratedGeometry parse_geometry_json(const std::string& json_text, const std::string& source_name) {
  const JsonWalker w(source_name);
  const json j = w.parse(json_text);
  w.only_keys(j, "", {"format", "version", "tx_m", "rx_m", "tx_sigma_m", "rx_sigma_m", "covariance_m2", "receivers",
                      "fit", "provenance"});
  std::string format = kFormat;
  w.get(j, "", "format", format);
  if (format != kFormat) w.fail(fmt::format("key 'format' must be \"{}\", got \"{}\"", kFormat, format));
  std::uint64_t version = kVersion;
  w.get(j, "", "version", version);
  if (version != kVersion)
    w.fail(fmt::format("key 'version': unsupported version {} (this reader knows {})", version, kVersion));
  for (const char* key : {"tx_m", "rx_m"})
    if (!j.contains(key)) w.fail(fmt::format("missing key '{}'", key));
  CalibratedGeometry g;
  g.geometry.tx = w.vec3(j["tx_m"], "tx_m");
  const json& rx = w.array(j["rx_m"], "rx_m");
  if (rx.empty()) w.fail("key 'rx_m' must list at least one receiver");
  for (std::size_t k = 0; k < rx.size(); ++k) g.geometry.rx.push_back(w.vec3(rx[k], fmt::format("rx_m[{}]", k)));
  const std::size_t R = rx.size();
  if (j.contains("tx_sigma_m")) g.tx_sigma_m = w.vec3(j["tx_sigma_m"], "tx_sigma_m", true);
  g.rx_sigma_m.assign(R, Vec3::Zero());
  if (j.contains("rx_sigma_m")) {
    const json& s = w.array(j["rx_sigma_m"], "rx_sigma_m", R);
    for (std::size_t k = 0; k < R; ++k) g.rx_sigma_m[k] = w.vec3(s[k], fmt::format("rx_sigma_m[{}]", k), true);
  }
  if (j.contains("covariance_m2")) g.covariance_m2 = parse_covariance(w, j["covariance_m2"], R);
  if (j.contains("receivers")) {
    const json& arr = w.array(j["receivers"], "receivers", R);
    for (std::size_t k = 0; k < R; ++k) g.receivers.push_back(parse_receiver(w, arr[k], fmt::format("receivers[{}]", k)));
  }
  for (auto [key, out] : {std::pair{"fit", &g.fit_json}, std::pair{"provenance", &g.provenance_json}}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_object()) w.fail(fmt::format("key '{}' must be an object, got {}", key, j[key].type_name()));
    *out = j[key].dump();
  }
  try {
    g.validate();
  } catch (const ConfigError& e) {
    w.fail(e.what());
  }
  return g;
}

CalibratedGeometry read_geometry_file(const std::string& path) { return parse_geometry_json(read_text_file(path), path); }

std::string to_geometry_json(const CalibratedGeometry& g) {
  g.validate();
  auto num = [](double v) { return std::isnan(v) ? json() : json(v); };
  auto vec = [&](const Vec3& v) { return json::array({num(v.x()), num(v.y()), num(v.z())}); };
  auto vecs = [&](const std::vector<Vec3>& vs) {
    json out = json::array();
    for (const Vec3& v : vs) out.push_back(vec(v));
    return out;
  };
  // One key per line, the covariance one row per line: the file is read by people too.
  std::vector<std::pair<std::string, std::string>> items = {
      {"format", json(kFormat).dump()},
      {"version", json(kVersion).dump()},
      {"tx_m", vec(g.geometry.tx).dump()},
      {"rx_m", vecs(g.geometry.rx).dump()},
      {"tx_sigma_m", vec(g.tx_sigma_m).dump()},
      {"rx_sigma_m", vecs(g.rx_sigma_m).dump()}};
  if (g.covariance_m2.size()) {
    std::string rows;
    for (Eigen::Index i = 0; i < g.covariance_m2.rows(); ++i) {
      json row = json::array();
      for (Eigen::Index j = 0; j < g.covariance_m2.cols(); ++j) row.push_back(num(g.covariance_m2(i, j)));
      rows += (i ? ",\n    " : "") + row.dump();
    }
    items.emplace_back("covariance_m2",
                       fmt::format("{{\"parameters\": {},\n   \"matrix\": [\n    {}]}}",
                                   json(geometry_parameter_names(g.geometry.num_receivers())).dump(), rows));
  }
  if (!g.receivers.empty()) {
    std::string rows;
    for (std::size_t k = 0; k < g.receivers.size(); ++k) {
      const CalibratedReceiver& r = g.receivers[k];
      // nlohmann's objects sort their keys; written by hand to keep the documented order.
      rows += fmt::format("{}{{\"gain\": {}, \"gain_sigma\": {}, \"skew_deg\": {}, \"skew_sigma_deg\": {}}}",
                          k ? ",\n   " : "", num(r.gain).dump(), num(r.gain_sigma).dump(), num(deg(r.skew_rad)).dump(),
                          num(deg(r.skew_sigma_rad)).dump());
    }
    items.emplace_back("receivers", "[" + rows + "]");
  }
  if (!g.fit_json.empty()) items.emplace_back("fit", json::parse(g.fit_json).dump());
  if (!g.provenance_json.empty()) items.emplace_back("provenance", json::parse(g.provenance_json).dump());
  std::string out = "{\n";
  for (std::size_t i = 0; i < items.size(); ++i)
    out += fmt::format("  \"{}\": {}{}\n", items[i].first, items[i].second, i + 1 < items.size() ? "," : "");
  return out + "}\n";
}

void write_geometry_file(const std::string& path, const CalibratedGeometry& g, bool overwrite) {
  const std::string text = to_geometry_json(g);
  AtomicFile out(path, overwrite);
  {
    std::ofstream f(out.temp_path(), std::ios::binary);
    if (!f) throw DataError(path, fmt::format("cannot create {}: {}", out.temp_path(), std::strerror(errno)));
    f << text;
    f.close();
    if (!f) throw DataError(path, "cannot write (disk full?)");
  }
  out.commit();
}

}  // namespace radar
