// radar import INPUT --setup SETUP.json -o OUT.h5 [--format text|binary] ... (docs/import.md)
#include <fmt/format.h>

#include <memory>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "libradar/base/errors.h"
#include "libradar/files/importer.h"

namespace radar::app {
namespace {

struct ImportArgs {
  std::string input, setup, output, format, delimiter, header = "auto", columns, binary_type = "int16";
  bool force = false, quiet = false;
  ImportOptions opt;
};

}  // namespace

Command add_import(CLI::App& root, const std::string& command_line) {
  auto args = std::make_shared<ImportArgs>();
  ImportOptions& o = args->opt;
  auto* app = root.add_subcommand("import", "Convert a lab's text or raw binary recording to radar-iq v1");
  app->add_option("input", args->input, "text (.csv .txt .tsv) or binary (.bin .dat .raw) recording")->required();
  app->add_option("--setup", args->setup, "JSON: geometry, scene and optionally rates, start time")->required();
  app->add_option("-o,--output", args->output, "radar-iq v1 recording to write (HDF5)")->required();
  app->add_option("--format", args->format, "input format (default: from the extension)")
      ->check(CLI::IsMember({"text", "binary"}));
  app->add_option("--sample-rate", o.sample_rate_hz, "samples per second per channel [Hz] (overrides the setup)");
  app->add_option("--carrier-frequency", o.carrier_frequency_hz, "radar carrier [Hz] (overrides the setup; default 10 GHz)");
  app->add_option("--delimiter", args->delimiter, "text: ',' ';' tab whitespace (default: detected)");
  app->add_option("--header", args->header, "text: is the first line a header (default: if not numeric)")
      ->check(CLI::IsMember({"auto", "present", "absent"}));
  app->add_option("--columns", args->columns, "text: I0,Q0,I1,Q1,... as header names or 0-based indices");
  app->add_option("--time-column", o.time_column, "text: time column [s] (name or index), checked against the rate");
  app->add_option("--binary-type", args->binary_type, "binary: sample type")->check(CLI::IsMember({"int16", "float32"}));
  app->add_option("--channel-order", o.channel_order, "binary: values of one sample, e.g. I0,I1,I2,Q0,Q1,Q2");
  app->add_option("--scale", o.scale_v_per_count, "binary int16: volts per count (required)");
  app->add_option("--skip-bytes", o.skip_bytes, "binary: header bytes before the first sample");
  app->add_flag("--allow-truncated", o.allow_truncated, "binary: drop an incomplete final sample");
  app->add_flag("-f,--force", args->force, "overwrite an existing output");
  app->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  return {app, [args, command_line]() {
            ImportArgs& a = *args;
            ImportOptions& opt = a.opt;
            opt.format = a.format.empty()      ? format_from_extension(a.input)
                         : a.format == "text" ? ImportFormat::Text
                                              : ImportFormat::Binary;
            opt.delimiter = parse_delimiter(a.delimiter);
            opt.header = a.header == "auto" ? HeaderMode::Auto : a.header == "present" ? HeaderMode::Present : HeaderMode::Absent;
            opt.binary_type = a.binary_type == "int16" ? BinarySample::Int16 : BinarySample::Float32;
            if (!a.columns.empty()) {
              const auto list = split_list(a.columns);
              if (list.size() % 2)
                throw ConfigError(fmt::format("columns = \"{}\": must be I,Q pairs, one per receiver", a.columns));
              for (std::size_t i = 0; i < list.size(); ++i) (i % 2 ? opt.q_columns : opt.i_columns).push_back(list[i]);
            }
            refuse_outputs_over_inputs({a.input, a.setup}, {a.output});
            const ImportSetup setup = load_import_setup(a.setup);
            const ImportSummary s = import_recording(a.input, setup, opt, a.output, command_line, a.force);
            if (!a.quiet) fmt::print("{} -> {}: {}\n", a.input, a.output, s.brief());
            return 0;
          }};
}

}  // namespace radar::app
