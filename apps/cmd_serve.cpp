// `radar serve`: the acquisition daemon (docs/daq.md). One source, any number of clients.
#include <fmt/format.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <memory>

#include "apps/commands.h"
#include "apps/resources.h"
#include "apps/signals.h"
#include "apps/token_option.h"
#include "daq/comedi_source.h"
#include "daq/dashboard.h"
#include "daq/network_source.h"
#include "daq/server.h"
#include "daq/sources.h"
#include "libradar/base/errors.h"
#include "libradar/files/result_file.h"

namespace radar::app {
namespace {

struct ServeArgs {
  std::string simulate, replay, comedi, comedi_config, network, iq_from;
  daq::ServerOptions server;
  daq::SimSourceOptions sim = [] {
    daq::SimSourceOptions o;
    o.drop_period_s = 5;  // something to watch and record without asking
    return o;
  }();
  daq::DashboardOptions dashboard;
  TokenArgs token;
  double queue_mb = 256;
  double block_ms = 10;
  bool fast = false;
  std::uint64_t seed = 0;
};

std::pair<std::string, unsigned short> host_port(const std::string& s) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos) throw ConfigError(fmt::format("--network = '{}': must be HOST:PORT", s));
  const std::string port = s.substr(colon + 1);
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end || p < 1 || p > 65535)
    throw ConfigError(fmt::format("--network = '{}': the port must be in [1, 65535]", s));
  return {s.substr(0, colon), static_cast<unsigned short>(p)};
}

std::unique_ptr<daq::Source> open_source(const ServeArgs& a, const CLI::Option* seed) {
  const auto block = [&](double fs) { return static_cast<std::size_t>(std::max(1.0, std::round(a.block_ms * 1e-3 * fs))); };
  if (!a.replay.empty()) {
    RecordingReader probe(a.replay);
    return std::make_unique<daq::ReplaySource>(a.replay, block(probe.info().sample_rate_hz), !a.fast);
  }
  if (!a.comedi.empty()) return daq::open_comedi(a.comedi, a.comedi_config);
  if (!a.network.empty()) {
    const auto [host, port] = host_port(a.network);
    return std::make_unique<daq::NetworkSource>(host, port, 5.0, a.server.token);
  }
  const std::string scene = a.simulate.empty() ? share_path("data-samples/drop_h20cm.json") : a.simulate;
  SimOptions opt = load_sim_scene(scene);
  if (seed->count()) opt.seed = a.seed;
  daq::SimSourceOptions so = a.sim;
  so.block_samples = block(opt.sample_rate_hz);
  so.paced = !a.fast;
  return std::make_unique<daq::SimSource>(opt, so, "simulate:" + scene);
}

// Where the dashboard, in this process, reaches the stream server.
std::string loopback_for(const std::string& bind) {
  if (bind == "0.0.0.0") return "127.0.0.1";
  if (bind == "::") return "::1";
  return bind;
}

// Who may connect and for how long (docs/protocol.md, "Who may connect").
void add_access_options(CLI::App* app, ServeArgs& args) {
  ServeArgs* a = &args;
  add_token_options(app, a->token, "token for start/stop/trigger/lossless, and beyond loopback for everything");
  app->add_flag("--token-on-loopback", [a](std::int64_t) { a->server.trust_loopback = a->dashboard.trust_loopback = false; },
                "loopback clients too need the token to read the stream, status and the dashboard (a shared machine)");
  app->add_option("--allowed-host", a->dashboard.allowed_hosts,
                  "dashboard: one more name a browser may reach it by (the Host header), beyond its own");
  app->add_option("--handshake", a->server.handshake_s, "seconds a client has to show its token, [0.05, 60]")
      ->capture_default_str();
  app->add_option("--idle-timeout", a->server.idle_timeout_s,
                  "seconds a client may take nothing while data waits before it is closed, [0.1, 3600]")
      ->capture_default_str();
  app->add_option("--max-per-address", a->server.max_per_address,
                  "connections at once from one address beyond loopback, [1, 1000]")
      ->capture_default_str();
  app->add_option("--reserved-clients", a->server.reserved_clients,
                  "slots beyond --max-clients for clients that show the token, [0, 100]")
      ->capture_default_str();
  app->add_option("--queue-mb", a->queue_mb,
                  "MiB of blocks the network thread may lag behind the source before blocks are dropped, [1, 65536]")
      ->capture_default_str();
}

}  // namespace

Command add_serve(CLI::App& root, const std::string&) {
  auto a = std::make_shared<ServeArgs>();
  a->server.port = 5500;  // what `radar record` and `radar watch` try by default
  CLI::App* app = root.add_subcommand("serve", "Stream a source to TCP clients (docs/protocol.md)");
  auto* sim = app->add_option("--simulate", a->simulate, "the simulator as a device, from a scene (default: the bundled drop)")
                  ->expected(0, 1);
  auto* replay = app->add_option("--replay", a->replay, "replay a recording");
  auto* comedi = app->add_option("--comedi", a->comedi, "a Comedi DAQ card, e.g. /dev/comedi0 (docs/daq.md)");
  auto* network = app->add_option("--network", a->network, "a front end streaming the protocol, HOST:PORT");
  sim->excludes(replay)->excludes(comedi)->excludes(network);
  replay->excludes(comedi)->excludes(network);
  comedi->excludes(network);
  auto* comedi_config = app->add_option("--comedi-config", a->comedi_config,
                                        "the card's channels, ranges and geometry (JSON, docs/daq.md)");
  comedi->needs(comedi_config);
  comedi_config->needs(comedi);
  app->add_option("--port", a->server.port, "TCP port to listen on (0 = any free port, printed)")->capture_default_str();
  app->add_option("--bind", a->server.bind_address, "address to listen on; beyond loopback needs a token (--token-file, $RADAR_TOKEN)")->capture_default_str();
  add_access_options(app, *a);
  app->add_option("--client-queue", a->server.client_queue_blocks,
                  "blocks queued per client: beyond, a device's slow client loses blocks, a replay or the simulator "
                  "waits for its lossless clients")
      ->capture_default_str();
  app->add_option("--max-clients", a->server.max_clients, "clients at once, [1, 1000]; more are refused with an end frame")
      ->capture_default_str();
  app->add_option("--wait-clients", a->server.wait_for_clients, "start acquiring once this many clients are connected")
      ->capture_default_str();
  app->add_flag("--stopped", a->server.start_stopped, "begin with streaming stopped (`start` resumes)");
  app->add_option("--block-ms", a->block_ms, "block length [ms], (0, 1000]")->capture_default_str();
  app->add_flag("--fast", a->fast, "simulate or replay as fast as possible, not in real time");
  app->add_option("--drop-every", a->sim.drop_period_s, "simulator: a drop every S seconds (0 = on trigger only)")
      ->capture_default_str();
  app->add_option("--first-drop", a->sim.first_drop_s, "simulator: the first timed drop after S seconds")->capture_default_str();
  auto* seed = app->add_option("--seed", a->seed, "simulator: noise seed, overrides the scene's");
  auto* dashboard = app->add_option("--dashboard", a->dashboard.port,
                                    "serve the browser dashboard on this port (docs/dashboard.md; 0 = any free port)")
                        ->expected(0, 1)
                        ->default_str(std::to_string(a->dashboard.port));
  app->add_option("--record-dir", a->dashboard.record_dir, "dashboard: where its Record button writes")
      ->capture_default_str()
      ->needs(dashboard);
  app->add_option("--iq-from", a->iq_from, "dashboard: a result of this setup whose IQ corrections its first drop reuses")
      ->needs(dashboard);

  return {app, [a, seed, dashboard] {
            require(a->block_ms > 0 && a->block_ms <= 1000, "--block-ms", a->block_ms, "in (0, 1000] ms");
            if (!a->iq_from.empty()) a->dashboard.model.tracker.initial_iq = read_iq_corrections(a->iq_from);
            a->server.token = given_token(a->token);
            require(a->queue_mb >= 1 && a->queue_mb <= 65536, "--queue-mb", a->queue_mb, "in [1, 65536] MiB");
            a->server.network_queue_bytes = static_cast<std::size_t>(a->queue_mb * (1 << 20));
            // Signals are blocked before any thread exists (the source's, the server's).
            std::atomic<daq::Server*> running{nullptr};
            StopOnSignals signals([&running] {
              if (daq::Server* s = running.load()) s->stop();
            });
            daq::Server server(open_source(*a, seed), a->server);
            std::unique_ptr<daq::Dashboard> dash;
            if (dashboard->count()) {
              daq::DashboardOptions& d = a->dashboard;
              d.bind_address = a->server.bind_address, d.token = a->server.token;
              d.handshake_s = a->server.handshake_s, d.idle_timeout_s = a->server.idle_timeout_s;
              d.max_per_address = std::min<std::size_t>(a->server.max_per_address, 256);  // its own range
              d.stream_host = loopback_for(a->server.bind_address), d.stream_port = server.port();
              dash = std::make_unique<daq::Dashboard>(d, [&server] { return server.status().json(); });
            }
            running = &server;
            if (signals.received()) server.stop();
            const daq::StreamInfo& info = server.info();
            fmt::print("radar serve: {} ({} receivers, {:g} Hz, {}) on {}:{}\n", info.source, info.num_receivers(),
                       info.recording.sample_rate_hz, info.recording.sample_type == SampleType::Int16 ? "int16" : "float32",
                       a->server.bind_address, server.port());
            if (dash) {
              const bool v6 = a->server.bind_address.find(':') != std::string::npos;
              fmt::print("radar serve: dashboard on http://{}:{}/\n",
                         v6 ? "[" + a->server.bind_address + "]" : a->server.bind_address, dash->port());
              dash->start();
            }
            std::fflush(stdout);
            server.run();
            running = nullptr;
            if (dash) dash->stop();
            const daq::ServerStatus s = server.status();
            fmt::print("radar serve: stopped after {} blocks ({} samples){}\n", s.blocks, s.samples,
                       signals.received() ? " on a signal" : "");
            if (s.source_error.empty()) return 0;
            fmt::print(stderr, "radar: error: the source failed: {}\n", s.source_error);
            return 1;
          }};
}

}  // namespace radar::app
