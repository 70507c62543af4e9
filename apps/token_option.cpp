#include "apps/token_option.h"

#include <fmt/format.h>

#include <vector>

#include "daq/auth.h"

namespace radar::app {

void add_token_options(CLI::App* app, TokenArgs& args, const std::string& use) {
  auto* token = app->add_option("--token", args.token, use + "; visible to every user in `ps`: prefer --token-file or $RADAR_TOKEN");
  auto* file = app->add_option("--token-file", args.file, "read the token from the first line of this file (chmod 600)");
  token->excludes(file);
}

std::string given_token(const TokenArgs& args) {
  std::vector<std::string> warnings;
  std::string token = daq::resolve_token(args.token, args.file, warnings);
  for (const std::string& w : warnings) fmt::print(stderr, "radar: warning: {}\n", w);
  return token;
}

}  // namespace radar::app
