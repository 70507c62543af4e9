// `radar control status|start|stop|trigger --port P`: one control command to `radar serve`.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <memory>

#include "apps/commands.h"
#include "apps/token_option.h"
#include "daq/client.h"

namespace radar::app {

Command add_control(CLI::App& root, const std::string&) {
  struct Args {
    std::string command, host = "127.0.0.1";
    unsigned short port = 5500;
    TokenArgs token;
  };
  auto a = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("control", "Send status, start, stop or trigger to `radar serve`");
  app->add_option("command", a->command, "status, start, stop or trigger")
      ->required()
      ->check(CLI::IsMember({"status", "start", "stop", "trigger"}));
  app->add_option("--host", a->host, "server address")->capture_default_str();
  app->add_option("--port", a->port, "server port")->capture_default_str();
  add_token_options(app, a->token, "the server's token (beyond loopback needed by every command)");
  return {app, [a] {
            const auto reply = nlohmann::json::parse(daq::control(a->host, a->port, a->command, given_token(a->token)));
            if (!reply.value("ok", false)) {
              fmt::print(stderr, "radar: error: {}: {}\n", a->command, reply.value("error", reply.dump()));
              return 1;
            }
            fmt::print("{}\n", reply.dump(2));
            return 0;
          }};
}

}  // namespace radar::app
