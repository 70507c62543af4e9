// `radar control status|start|stop|trigger --port P`: one control command to `radar serve`.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <memory>

#include "apps/commands.h"
#include "daq/client.h"

namespace radar::app {

Command add_control(CLI::App& root, const std::string&) {
  struct Args {
    std::string command, host = "127.0.0.1", token;
    unsigned short port = 5500;
  };
  auto a = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("control", "Send status, start, stop or trigger to `radar serve`");
  app->add_option("command", a->command, "status, start, stop or trigger")
      ->required()
      ->check(CLI::IsMember({"status", "start", "stop", "trigger"}));
  app->add_option("--host", a->host, "server address")->capture_default_str();
  app->add_option("--port", a->port, "server port")->capture_default_str();
  app->add_option("--token", a->token, "the server's token (default: $RADAR_TOKEN)");
  return {app, [a] {
            if (a->token.empty())
              if (const char* t = std::getenv("RADAR_TOKEN")) a->token = t;
            const auto reply = nlohmann::json::parse(daq::control(a->host, a->port, a->command, a->token));
            if (!reply.value("ok", false)) {
              fmt::print(stderr, "radar: error: {}: {}\n", a->command, reply.value("error", reply.dump()));
              return 1;
            }
            fmt::print("{}\n", reply.dump(2));
            return 0;
          }};
}

}  // namespace radar::app
