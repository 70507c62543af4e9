#pragma once
// Internal to the radar-iq readers and writers (docs/format.md): the names both sides use,
// the objects both writers (RecordingWriter, LiveRecordingWriter) create, and the append of
// rows to an extendable dataset. Not part of the public interface.
#include <cstdint>
#include <string>
#include <vector>

#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"

namespace radar::detail {

inline constexpr const char* kFormat = "radar-iq";
inline constexpr long long kFormatVersion = 1;

// The /scene attribute names and where each lives in Scene: one table for reader and writers.
struct SceneField { const char* name; double Scene::*member; };
inline constexpr SceneField kOptionalScene[] = {
    {"projectile_radius_m", &Scene::projectile_radius_m}, {"projectile_mass_kg", &Scene::projectile_mass_kg},
    {"gravity_mps2", &Scene::gravity_mps2},               {"drag_length_m", &Scene::drag_length_m},
    {"refractive_index", &Scene::refractive_index},       {"bed_radius_m", &Scene::bed_radius_m},
    {"bed_depth_m", &Scene::bed_depth_m},                 {"bed_refractive_index", &Scene::bed_refractive_index},
    {"plane_azimuth_deg", &Scene::plane_azimuth_deg}};

// Receiver constants as two [R] arrays, NaN in both for a receiver to estimate (a JSON null).
inline constexpr const char* kConstantsGain = "receiver_constants_gain";
inline constexpr const char* kConstantsSkew = "receiver_constants_skew_deg";

std::vector<double> flatten(const std::vector<Vec3>& v);

// info.validate() plus what only writing needs; ConfigError naming the field.
void validate_for_writing(const RecordingInfo& info);

// The file's sample type: int16 or float32, little-endian.
hid_t file_sample_type(SampleType type);

// Creates an empty dataset [0, row...] growing along its first dimension, in chunks of
// `chunk_rows` rows.
h5::Node create_extendable(const h5::Node& parent, const std::string& name, hid_t type,
                           const std::vector<hsize_t>& row, hsize_t chunk_rows);

inline constexpr const char* kComplete = "recording_complete";
inline constexpr const char* kIncompleteReason = "incomplete_reason";
inline constexpr const char* kStreamFirstIndex = "stream_first_index";

// Writes the root attributes, an empty /iq, /geometry and /scene into a new file; returns /iq.
// stream_first_index is written when not 0; `live` (a growing file) writes it always and
// recording_complete = 0.
h5::Node write_layout(const h5::Node& file, const RecordingInfo& info, const Provenance& prov, bool live = false);

// Extends `dset` from `rows` to `rows + count` rows and writes `buf` (in `mem_type`) there.
void append_rows(const h5::Node& dset, hsize_t rows, hsize_t count, hid_t mem_type, const void* buf);

// Volts to the file's sample type in a scratch buffer that grows to the largest block, so
// that appending allocates per block at most.
class SampleEncoder {
 public:
  struct Encoded { const void* data; hid_t mem_type; };
  // The `count` samples at `volts` converted; int16 stores round(v / scale), saturated.
  // DataError naming `source` for a NaN bound for int16 (`first`: its file index).
  Encoded encode(const RecordingInfo& info, const double* volts, std::size_t count, std::size_t first,
                 const std::string& source);

 private:
  std::vector<float> f32_;
  std::vector<std::int16_t> i16_;
};

}  // namespace radar::detail
