#pragma once
// --token, --token-file and $RADAR_TOKEN, the same on every command that talks to `radar
// serve` (serve, record, watch, control; docs/protocol.md, "Who may connect").
#include <CLI/CLI.hpp>
#include <string>

namespace radar::app {

struct TokenArgs {
  std::string token, file;
};

// The two options on `app`; `use` says what the token is for there.
void add_token_options(CLI::App* app, TokenArgs& args, const std::string& use);

// The token given (daq::resolve_token): --token, else --token-file, else $RADAR_TOKEN, else
// empty. A file readable by others is a warning line on stderr.
std::string given_token(const TokenArgs& args);

}  // namespace radar::app
