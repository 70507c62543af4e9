// The NI-DAQmx front end (daq/frontends/ni_frontend.py, on the stand-in nidaqmx of
// tests/daq/fake_nidaqmx) read by the toolkit's own decoder: the hello parses into the
// configured stream and the samples are the stand-in's. tests/daq/ni_frontend.sh checks the
// framing in detail from Python.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "daq/protocol.h"
#include "tests/support.h"

using namespace radar;
using namespace radar::daq;
namespace proto = radar::daq::protocol;

namespace {

// tests/daq/fake_nidaqmx/nidaqmx/fake_signal.py, channel c at stream index n.
double fake_volts(int c, std::uint64_t n, double rate_hz) {
  return 0.5 * std::sin(2 * M_PI * 37.0 * (c + 1) * (double(n) / rate_hz) + 0.3 * c) + 0.05 * (c - 2);
}

// The front end as a child process; its stderr lines tell the port.
struct FrontEnd {
  FILE* out = nullptr;
  pid_t pid = 0;
  int port = 0;
  explicit FrontEnd(const std::string& config) {
    const std::string src = RADAR_SOURCE_DIR;
    const std::string cmd = "echo $$; exec env PYTHONPATH=" + src + "/tests/daq/fake_nidaqmx PYTHONDONTWRITEBYTECODE=1 "
                            "/usr/bin/python3 " + src + "/daq/frontends/ni_frontend.py --config " + config + " --port 0 2>&1";
    out = ::popen(cmd.c_str(), "r");
    REQUIRE(out);
    char line[512];
    while (port == 0 && std::fgets(line, sizeof line, out)) {
      if (!pid) pid = std::atoi(line);
      if (const char* at = std::strstr(line, "listening on 127.0.0.1:")) port = std::atoi(at + 23);
    }
    REQUIRE(port > 0);
  }
  int stop() {  // SIGTERM, then the exit status
    ::kill(pid, SIGTERM);
    char line[512];
    while (std::fgets(line, sizeof line, out)) {  // its last lines: a closed pipe would fail them
    }
    const int status = ::pclose(out);
    out = nullptr;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  ~FrontEnd() {
    if (out) stop();
  }
};

int connect_to(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(std::uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  return fd;
}

bool next_frame(int fd, proto::FrameDecoder& dec, proto::Frame& f) {
  std::uint8_t buf[1 << 16];
  while (!dec.next(f)) {
    const ssize_t got = ::recv(fd, buf, sizeof buf, 0);
    if (got <= 0) return false;
    dec.feed(buf, std::size_t(got));
  }
  return true;
}

}  // namespace

TEST_CASE("NI front end: radar's decoder reads its hello and blocks") {
  for (const char* type : {"float32", "int16"}) {
    INFO("sample type " << type);
    test::TempDir tmp("ni-frontend");
    const std::string config = tmp.file("ni.json");
    std::ofstream(config) << R"({"channels": [["Dev1/ai0", "Dev1/ai1"], ["Dev1/ai2", "Dev1/ai3"]], "range_v": [-1, 1],
      "block_samples": 1000, "sample_type": ")" << type << R"(", "setup": {"description": "catch",
      "geometry": )" << test::bundled_geometry_json(2) << "}}";  // the bundled rig's first two receivers
    FrontEnd fe(config);
    const int fd = connect_to(fe.port);
    proto::FrameDecoder dec;
    proto::Frame f;
    REQUIRE(next_frame(fd, dec, f));
    REQUIRE(f.type == proto::FrameType::Hello);
    const StreamInfo info = proto::parse_hello(std::string(f.payload.begin(), f.payload.end()), "front end");
    CHECK(info.num_receivers() == 2);
    CHECK(info.block_samples == 1000);
    CHECK(info.recording.sample_rate_hz == 200000.0);
    CHECK(info.recording.description == "catch");
    const bool int16 = std::string(type) == "int16";
    CHECK((info.recording.sample_type == SampleType::Int16) == int16);
    if (int16) CHECK(info.recording.scale == Approx(1.0 / 32767).epsilon(1e-12));
    std::vector<double> volts(1000 * 2 * 2);
    std::uint64_t last = 0;
    for (int b = 0; b < 10; ++b) {
      REQUIRE(next_frame(fd, dec, f));
      REQUIRE(f.type == proto::FrameType::Data);
      Block block;
      proto::decode_data(info, f, block, "front end");
      if (b > 0) CHECK(block.sequence == last + 1);
      last = block.sequence;
      CHECK(block.first_index == block.sequence * 1000);
      to_volts(info, block, volts.data());
      // float32 rounds to 2^-24 relative (|v| < 0.75 V); int16 to half a count.
      const double tol = int16 ? 0.5 * info.recording.scale + 1e-12 : 1e-7;
      double worst = 0;
      for (std::size_t n = 0; n < 1000; ++n)
        for (int c = 0; c < 4; ++c)
          worst = std::max(worst, std::abs(volts[n * 4 + c] - fake_volts(c, block.first_index + n, 200000.0)));
      CHECK(worst <= tol);
    }
    CHECK(dec.malformed() == 0);
    CHECK(fe.stop() == 0);
    // What was sent before SIGTERM, then the end frame.
    bool ended = false;
    while (!ended && next_frame(fd, dec, f)) ended = f.type == proto::FrameType::End;
    CHECK(ended);
    ::close(fd);
  }
}
