#pragma once
// The client side of docs/protocol.md: connect, read the hello, then frames one by one with
// a timeout. Used by `radar record` and `radar watch`, and by the network source to read a
// front end (which speaks the same protocol).
#include <memory>
#include <string>

#include "daq/stream.h"

namespace radar::daq {

// How a client reads a source without a clock (docs/daq.md): lossless holds the source back to
// this client's pace (needs the token when the server has one), lossy may lose blocks.
// Default: the server's default (lossless without a token, lossy with one).
enum class Reading { Default, Lossless, Lossy };

class StreamClient {
 public:
  // Connects and reads the hello within timeout_s; DataError naming host:port otherwise. A
  // `reading` other than Default is declared at once, before the hello is read, so that the
  // server knows it before the first block; its reply is taken by next(), not returned (see
  // reading_refused()). A token is shown first of all (`auth`): a server beyond loopback
  // sends nothing before it.
  StreamClient(const std::string& host, unsigned short port, double timeout_s = 5.0, Reading reading = Reading::Default,
               const std::string& token = "");
  ~StreamClient();
  const StreamInfo& info() const;
  const std::string& peer() const;  // "host:port"

  enum class Event { Data, Notice, Reply, End, Timeout, Closed };
  // The next frame within timeout_s: a data frame fills `block`, the others' JSON `text`.
  // Closed: the connection was lost (or the peer closed it without an end frame).
  Event next(Block& block, std::string& text, double timeout_s);
  void send_control(const std::string& command, const std::string& token = "");
  std::uint64_t malformed() const;  // frames rejected so far (docs/protocol.md)
  // The server's refusal of the declared reading (a wrong token), once its reply has come;
  // empty while it has not or when it was accepted.
  const std::string& reading_refused() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One control command on a connection of its own; returns the reply's JSON text.
// DataError when the server cannot be reached or does not answer within timeout_s.
std::string control(const std::string& host, unsigned short port, const std::string& command,
                    const std::string& token = "", double timeout_s = 5.0);

}  // namespace radar::daq
