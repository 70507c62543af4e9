#pragma once
// A dashboard viewer's WebSocket message (docs/dashboard.md), checked before anything acts
// on it: a JSON object with a string `command` among trigger, record_start and record_stop,
// and with the server's token (compared in constant time) when it has one. Pure: what
// fuzz_websocket drives, and what the dashboard's network thread calls for each message.
#include <string>

namespace radar::daq {

struct ViewerCommand {
  std::string command;  // as sent, when it was a string (the reply names it)
  std::string error;    // empty: the command may run
};

ViewerCommand check_viewer_command(const std::string& text, const std::string& token);

}  // namespace radar::daq
