// `radar watch`: the live view of a stream (docs/daq.md): levels, I/Q circles, paths, the
// online position, drops, the latency from sample to screen.
#include <fmt/format.h>

#include <atomic>
#include <iostream>

#include "apps/commands.h"
#include "apps/signals.h"
#include "apps/token_option.h"
#include "daq/watch.h"
#include "libradar/files/result_file.h"

namespace radar::app {

Command add_watch(CLI::App& root, const std::string&) {
  auto opt = std::make_shared<daq::WatchOptions>();
  CLI::App* app = root.add_subcommand("watch", "Live view of a stream: signals, I/Q circles, paths, the online position");
  app->add_option("--port", opt->port, "the server's port")->capture_default_str();
  app->add_option("--host", opt->host, "the server's address")->capture_default_str();
  app->add_option("--seconds", opt->seconds, "stop after S seconds (0 = until the stream ends or SIGINT)")
      ->capture_default_str();
  app->add_option("--refresh", opt->refresh_s, "redraw every S seconds")->capture_default_str();
  app->add_flag("--plain", opt->plain, "one status line per refresh instead of the live view (logs, tests)");
  auto token = std::make_shared<TokenArgs>();
  add_token_options(app, *token, "the server's token: beyond loopback the stream needs it");
  auto iq_from = std::make_shared<std::string>();
  app->add_option("--iq-from", *iq_from,
                  "a result (radar process) of this setup whose IQ corrections the first drop reuses, if its rest point "
                  "is on their circle: located at once instead of after ~0.1 s of its own fit");
  return {app, [opt, iq_from, token] {
            opt->token = given_token(*token);
            if (!iq_from->empty()) opt->tracker.initial_iq = read_iq_corrections(*iq_from);
            opt->validate();
            std::atomic<bool> stop{false};
            StopOnSignals signals([&stop] { stop = true; });  // before the client's socket exists
            const daq::WatchSummary s = daq::watch(*opt, std::cout, stop);
            std::cout << fmt::format(
                "radar watch: {} after {} blocks: {} drops ({} tracked), max latency {:.1f} ms sample to screen, "
                "positions at most {:.1f} ms behind the newest sample while tracking{}\n",
                s.end, s.blocks, s.drops, s.tracked, s.max_latency_ms, s.max_tracking_delay_ms,
                s.gaps ? fmt::format(", {} gaps", s.gaps) : "");
            return 0;
          }};
}

}  // namespace radar::app
