// `radar record --port P --seconds S -o FILE`: what `radar serve` streams, into recordings
// readable while they grow and after a crash (docs/daq.md). Exit codes: 0 recorded, 1 samples
// missing (gaps, a sequence that does not add up, a failed source) or nothing recorded, 2 bad
// usage or unreachable server, 3 the file could not be written.
#include <fmt/format.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>

#include "apps/commands.h"
#include "apps/signals.h"
#include "apps/token_option.h"
#include "daq/recorder.h"

namespace radar::app {

Command add_record(CLI::App& root, const std::string& command_line) {
  auto opt = std::make_shared<daq::RecorderOptions>();
  CLI::App* app = root.add_subcommand("record", "Record the stream of `radar serve` (HDF5, crash-safe)");
  app->add_option("--host", opt->host, "server address")->capture_default_str();
  app->add_option("--port", opt->port, "server port")->capture_default_str();
  auto token = std::make_shared<TokenArgs>();
  add_token_options(app, *token, "the server's token: lossless reading needs it, and beyond loopback the stream");
  app->add_option("-o,--output", opt->output, "recording to write; with --trigger FILE-001.h5, FILE-002.h5, ...")
      ->required();
  app->add_option("--seconds", opt->seconds, "seconds to record (with --trigger: to listen); 0 = until stopped")
      ->capture_default_str();
  app->add_flag("--force", opt->force, "overwrite existing files");
  app->add_option("--flush", opt->flush_interval_s, "seconds between flushes, (0, 0.5]: what a crash can lose")
      ->capture_default_str();
  app->add_option("--reconnect", opt->reconnect_s, "seconds to keep reconnecting after the connection is lost")
      ->capture_default_str();
  app->add_flag("--trigger", opt->trigger, "one file per drop: start on motion, stop after rest");
  app->add_option("--pre-trigger", opt->pre_trigger_s, "seconds kept before the motion")->capture_default_str();
  app->add_option("--rest", opt->motion.rest_s, "seconds of rest that end a drop")->capture_default_str();
  app->add_option("--min-motion", opt->motion.min_motion_s, "seconds of motion that start a drop")->capture_default_str();
  app->add_option("--threshold", opt->motion.threshold_sigma, "motion threshold in noise sigmas")->capture_default_str();

  return {app, [opt, token, command_line] {
            opt->command_line = command_line;
            opt->token = given_token(*token);
            // A file size limit (ulimit -f) then fails a write with EFBIG, reported like a
            // full disk, instead of killing the recorder mid-flush.
            std::signal(SIGXFSZ, SIG_IGN);
            std::atomic<daq::Recorder*> running{nullptr};
            StopOnSignals signals([&running] {
              if (daq::Recorder* r = running.load()) r->stop();
            });
            daq::Recorder recorder(*opt);
            running = &recorder;
            if (signals.received()) recorder.stop();
            daq::RecorderSummary s;
            try {
              s = recorder.run([](const std::string& line) { std::cerr << "radar record: " << line << "\n"; });
            } catch (const daq::RecordingWriteError& e) {
              // Its own exit code: the lab's scripts must tell a full disk from lost samples.
              std::cerr << "radar record: error: " << e.what() << "\n";
              // Not exit(): HDF5's exit handler would try to close the abandoned file and
              // crash (LiveRecordingWriter). Nothing else is left to flush.
              std::fflush(stdout);
              std::_Exit(3);
            }
            running = nullptr;
            fmt::print("radar record: {} file{}, {} samples, {} gaps ({} samples missing), {} reconnections, "
                       "{} malformed frames{}; {}\n",
                       s.files.size(), s.files.size() == 1 ? "" : "s", s.samples, s.gaps, s.missing_samples,
                       s.reconnections, s.malformed_frames,
                       s.sequence_errors ? fmt::format(", {} sequence errors", s.sequence_errors) : "", s.end_reason);
            // Losing samples is a failed recording, even though what arrived is on disk.
            return s.lost_samples() || (!opt->trigger && s.files.empty()) ? 1 : 0;
          }};
}

}  // namespace radar::app
