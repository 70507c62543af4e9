#include "daq/dashboard_command.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "daq/auth.h"
#include "daq/protocol.h"

namespace radar::daq {

ViewerCommand check_viewer_command(const std::string& text, const std::string& token) {
  const nlohmann::json j = protocol::parse_json(text);
  if (!j.is_object() || !j.contains("command") || !j["command"].is_string())
    return {"", "a command must be a JSON object with a string 'command'"};
  ViewerCommand c{j["command"].get<std::string>(), ""};
  if (c.command != "trigger" && c.command != "record_start" && c.command != "record_stop")
    c.error = fmt::format("unknown command '{}' (trigger, record_start, record_stop)", c.command);
  else if (!token.empty() && (!j.contains("token") || !j["token"].is_string() || !tokens_equal(j["token"].get<std::string>(), token)))
    c.error = fmt::format("'{}' needs the server's token (open the page with ?token=...)", c.command);
  return c;
}

}  // namespace radar::daq
