// The dashboard's WebSocket messages (daq/dashboard.cpp) from untrusted bytes: any browser,
// or anything that speaks HTTP, can open /ws. The input is what a client sends after a valid
// upgrade request: WebSocket frames (masked or not, fragmented, control frames, bad opcodes,
// lengths beyond the limit), read by Boost.Beast in the server role with the dashboard's own
// message limit; every message it returns goes to check_viewer_command, with and without a
// token. Properties: a message never exceeds the limit; a command is accepted only when it is
// one of the three, and with a token only when the message carries exactly that token.
#include <boost/beast/_experimental/test/stream.hpp>
#include <cstring>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "daq/dashboard_command.h"
#include "daq/protocol.h"
#include "tests/fuzz/fuzz_support.h"

namespace beast = boost::beast;
namespace websocket = beast::websocket;
using radar::daq::check_viewer_command;

namespace {

constexpr std::size_t kMaxCommandBytes = 4096;  // the dashboard's read_message_max
const char* const kToken = "fuzz-token";

const char* const kUpgrade =
    "GET /ws HTTP/1.1\r\nHost: 127.0.0.1:5580\r\nUpgrade: websocket\r\nConnection: upgrade\r\n"
    "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";

void check_message(const std::string& text) {
  FUZZ_CHECK(text.size() <= kMaxCommandBytes, "a message beyond read_message_max: " + std::to_string(text.size()));
  const auto open = check_viewer_command(text, "");
  const auto guarded = check_viewer_command(text, kToken);
  const bool known = open.command == "trigger" || open.command == "record_start" || open.command == "record_stop";
  FUZZ_CHECK(open.error.empty() == known, "accepted without a token: '" + open.command + "'");
  FUZZ_CHECK(guarded.command == open.command, "the token changed what the command is");
  if (guarded.error.empty()) {
    // Accepted with a token: the message is an object whose "token" is exactly it.
    const auto j = radar::daq::protocol::parse_json(text);
    FUZZ_CHECK(known && j.is_object() && j.contains("token") && j["token"] == kToken,
               "accepted without the token: " + text.substr(0, 200));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  beast::net::io_context io;
  websocket::stream<beast::test::stream> ws(io);
  beast::test::stream client(io);
  ws.next_layer().connect(client);
  client.write_some(beast::net::buffer(kUpgrade, std::strlen(kUpgrade)));
  client.write_some(beast::net::buffer(data, size));
  client.close();  // the end of the input is the end of the connection
  ws.read_message_max(kMaxCommandBytes);
  beast::error_code ec;
  ws.accept(ec);
  FUZZ_CHECK(!ec, "the fixed upgrade request was refused: " + ec.message());
  beast::flat_buffer in;
  for (int messages = 0; messages < 256; ++messages) {  // each frame at least 2 bytes: bounded anyway
    ws.read(in, ec);
    if (ec) break;  // a protocol violation, an oversized message or the end: the dashboard closes the viewer
    check_message(beast::buffers_to_string(in.data()));
    in.consume(in.size());
  }
  return 0;
}
