#pragma once
// The calibrated geometry file (docs/format.md, "Geometry file"): what `radar calibrate`
// writes and `radar process --geometry` reads. JSON: antenna phase centres with their 1-sigma
// and full covariance, each receiver's IQ constants with their sigma, and the fit's statistics.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "libradar/base/scene.h"

namespace radar {

// One receiver's calibrated IQ constants; a sigma of NaN means "not determined by the data"
// (written as null): such constants are not used by processing.
struct CalibratedReceiver {
  double gain = 1.0, gain_sigma = 0.0;         // g, (0, 10]
  double skew_rad = 0.0, skew_sigma_rad = 0.0;  // psi, (-pi/4, pi/4); stored in degrees
  bool determined() const { return gain_sigma == gain_sigma && skew_sigma_rad == skew_sigma_rad; }
};

struct CalibratedGeometry {
  Geometry geometry;                    // tx_m, rx_m [m]
  Vec3 tx_sigma_m = Vec3::Zero();       // 1-sigma per coordinate; NaN = not determined
  std::vector<Vec3> rx_sigma_m;         // [R]
  // Covariance of (tx, rx_0, ..., rx_{R-1}) coordinates, [3 + 3R]^2 [m^2]; NaN rows/columns
  // for directions the data do not determine. Empty = not given.
  Eigen::MatrixXd covariance_m2;
  std::vector<CalibratedReceiver> receivers;  // [R] or empty (no IQ constants calibrated)
  // The fit's statistics and diagnostics as written by `radar calibrate` (a JSON object,
  // kept verbatim so that readers need not know every field); may be empty.
  std::string fit_json;
  std::string provenance_json;          // toolkit version, command line, options; may be empty

  // The receiver constants processing should use: [R], nullopt for undetermined ones; empty
  // when the file calibrates no receiver.
  std::vector<std::optional<ReceiverConstants>> receiver_constants() const;
  // What the calibration left undetermined (sigma NaN), in the file's names: "tx.z",
  // "rx[1].x", ... and "receivers[2]" (its gain or skew); empty = everything determined.
  std::vector<std::string> undetermined() const;
  void validate() const;  // ConfigError naming the first bad field by its key in the file
};

// Warnings for processing with g, read from `source`: the positions it left undetermined (used
// as they are), and, when its receiver constants are used, the receivers it left undetermined
// (estimated per run instead). Empty when everything is determined.
std::vector<std::string> undetermined_warnings(const CalibratedGeometry& g, const std::string& source,
                                               bool uses_receivers);

// The covariance's parameter order: "tx.x", "tx.y", "tx.z", "rx[0].x", ..., "rx[R-1].z".
std::vector<std::string> geometry_parameter_names(std::size_t num_receivers);

// DataError naming the file and the key (missing, wrong type, wrong length, out of range).
CalibratedGeometry read_geometry_file(const std::string& path);
CalibratedGeometry parse_geometry_json(const std::string& json_text, const std::string& source_name);
// Written atomically (AtomicFile); DataError if it exists and !overwrite.
void write_geometry_file(const std::string& path, const CalibratedGeometry& g, bool overwrite);
std::string to_geometry_json(const CalibratedGeometry& g);

}  // namespace radar
