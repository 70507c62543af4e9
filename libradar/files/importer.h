#pragma once
// `radar import` (docs/import.md): a lab's own recordings (delimited text, or raw int16 /
// float32 binary) converted to radar-iq v1. The input is streamed in blocks: memory is
// bounded by ImportOptions::block_samples, not by the file size.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "libradar/recording/recording.h"

namespace radar {

enum class ImportFormat { Text, Binary };
enum class BinarySample { Int16, Float32 };
enum class HeaderMode { Auto, Present, Absent };

struct ImportOptions {
  // Common.
  double sample_rate_hz = 0.0;        // [Hz], 0 or (0, 1e7]; 0 = from the setup, else the time column
  double carrier_frequency_hz = 0.0;  // [Hz], 0 or (0, 1e12]; 0 = from the setup, else 10 GHz
  ImportFormat format = ImportFormat::Text;
  std::size_t block_samples = 8192;   // samples per block read and appended, [1, 1e7]

  // Text only.
  char delimiter = 0;                 // 0 = auto, ',', ';', '\t', or ' ' (runs of blanks)
  HeaderMode header = HeaderMode::Auto;  // Auto: the first line is a header if not all numeric
  // Columns of I_k and Q_k, by header name or 0-based index (all digits); both empty =
  // header names I0/Q0, I1/Q1... (any case; numbering may start at 1), or without a header
  // all columns except the time column, in the order I0,Q0,I1,Q1,...
  std::vector<std::string> i_columns, q_columns;
  std::string time_column;            // name or index of a time column [s]; "" = none

  // Binary only: little-endian samples, one value per channel per sample, no gaps.
  BinarySample binary_type = BinarySample::Int16;
  std::string channel_order;          // e.g. "I0,I1,I2,Q0,Q1,Q2"; "" = I0,Q0,I1,Q1,...
  double scale_v_per_count = 0.0;     // [V/count], > 0, required for int16; 0 for float32
  std::uint64_t skip_bytes = 0;       // header bytes before the first sample, [0, 2^63)
  bool allow_truncated = false;       // drop an incomplete final sample instead of failing

  void validate() const;              // ConfigError naming the bad field
  std::string to_json() const;        // the options, for provenance
};

// The experiment around the data (docs/import.md, "setup JSON"): the set-up, of which the file
// may leave out the rates (the carrier is then Setup's 10 GHz default), and the run's start.
// Its sample_type is not the file's: the import stores what the input holds (binary_type).
struct ImportSetup : Setup {
  bool has_sample_rate = false;  // the file gave sample_rate_hz; else the option or the time column
  std::string start_time;        // ISO 8601; "" = the input file's modification time
  std::string source;            // the file it came from
};

// DataError naming the file and the key for unknown keys, bad values and bad syntax.
ImportSetup load_import_setup(const std::string& path);
ImportSetup parse_import_setup(const std::string& json_text, const std::string& source_name);

// ".csv", ".txt", ".tsv" -> Text; ".bin", ".dat", ".raw" -> Binary (any case); else ConfigError.
ImportFormat format_from_extension(const std::string& path);
// "," ";" "tab" "\t" "space" "whitespace" " " -> the ImportOptions::delimiter; else ConfigError.
char parse_delimiter(const std::string& text);
// "a, b,c" -> {"a", "b", "c"}: blanks around items dropped, empty items kept (and rejected later).
std::vector<std::string> split_list(const std::string& text);

struct ImportSummary {
  std::size_t num_samples = 0, num_receivers = 0;
  double sample_rate_hz = 0.0;
  std::string rate_source;      // "option", "setup" or "time column"
  std::string layout;           // how the input was read, e.g. "text ',' header, I0=col 1, ..."
  std::uint64_t dropped_bytes = 0;  // of a truncated final binary sample (allow_truncated)
  std::string brief() const;    // one line
};

// Reads `input`, writes `output` atomically (nothing is left behind on failure). DataError
// names the input and the line (text) or byte offset (binary) of bad data.
ImportSummary import_recording(const std::string& input, const ImportSetup& setup, const ImportOptions& opt,
                               const std::string& output, const std::string& command_line, bool overwrite);

}  // namespace radar
