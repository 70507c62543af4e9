#include <catch2/catch.hpp>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <thread>

#include "daq/dashboard.h"
#include "daq/dashboard_model.h"
#include "daq/sources.h"
#include "libradar/recording/recording.h"
#include "tests/daq/daq_support.h"
#include "tests/daq/net_faults.h"

using namespace radar;
using namespace radar::daq;
using json = nlohmann::json;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = boost::asio::ip::tcp;

namespace {

// The model fed a whole simulated drop in blocks of `block` samples, as the stream brings them.
json model_after_drop(std::size_t block, double height_m) {
  const SimOptions scene = test::sample_scene(height_m, 7);
  SimSourceOptions so;
  so.paced = false, so.block_samples = block, so.drop_period_s = 5, so.first_drop_s = 0.5;  // after 0.5 s of rest to learn from
  SimSource src(scene, so, "sim");
  DashboardModel model(DashboardModelOptions{}, src.info(), "test");
  Block b;
  const std::uint64_t total = 2000 * 333;  // 3.33 s, whole blocks of either size
  json history = {{"t_s", json::array()}, {"z_mm", json::array()}};
  while (b.first_index + b.num_samples < total && src.next(b)) {
    model.on_block(b);
    const json t = model.tick(0);  // ticks between blocks: their history pieces make the whole
    for (const char* key : {"t_s", "z_mm"})
      for (const auto& v : t["history"][key]) history[key].push_back(v);
  }
  model.on_end("test");
  json j = model.tick(0);
  j["whole_history"] = history;
  return j;
}

std::string http_get(unsigned short port, const std::string& target, http::verb verb = http::verb::get,
                     unsigned* status = nullptr, const std::string& host = "127.0.0.1") {
  boost::asio::io_context io;
  beast::tcp_stream s(io);
  s.connect(tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req{verb, target, 11};
  req.set(http::field::host, host);
  req.prepare_payload();
  http::write(s, req);
  beast::flat_buffer buf;
  http::response<http::string_body> res;
  http::read(s, buf, res);
  if (status) *status = res.result_int();
  return res.body();
}

struct Viewer {
  boost::asio::io_context io;
  websocket::stream<tcp::socket> ws{io};
  explicit Viewer(unsigned short port, const std::string& origin = "") {
    ws.next_layer().connect(tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
    if (!origin.empty())
      ws.set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) { r.set(http::field::origin, origin); }));
    ws.handshake("127.0.0.1:" + std::to_string(port), "/ws");
  }
  json next() {
    beast::flat_buffer buf;
    ws.read(buf);
    return json::parse(beast::buffers_to_string(buf.data()));
  }
  json command(const std::string& cmd, const std::string& token = "") {
    ws.write(boost::asio::buffer(json{{"command", cmd}, {"token", token}}.dump()));
    for (;;)
      if (json j = next(); j["type"] == "reply") return j;
  }
  // Reads states until `pred` holds (at most `seconds`).
  json until(const std::function<bool(const json&)>& pred, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    json j;
    while (std::chrono::steady_clock::now() < end)
      if (j = next(); j["type"] != "reply" && pred(j)) return j;
    FAIL("no state satisfied the condition within " << seconds << " s; the last: " << j.dump().substr(0, 400));
    return j;
  }
};

struct LiveDashboard {
  test::RunningServer server;
  Dashboard dash;
  LiveDashboard(const DashboardOptions& base, double first_drop_s, std::string token = "")
      : server(make_source(first_drop_s), server_options(token)), dash(with_stream(base, token), [this] {
          return server.server().status().json();
        }) {
    dash.start();
  }
  static std::unique_ptr<Source> make_source(double first_drop_s) {
    SimSourceOptions so;
    so.drop_period_s = first_drop_s > 0 ? 5 : 0, so.first_drop_s = first_drop_s;
    return std::make_unique<SimSource>(test::sample_scene(0.2, 3), so, "sim");
  }
  static ServerOptions server_options(const std::string& token) {
    ServerOptions o;
    o.token = token;
    return o;
  }
  DashboardOptions with_stream(DashboardOptions o, const std::string& token) {
    o.port = 0, o.stream_port = server.port(), o.token = token;
    return o;
  }
};

std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("radar-dashboard-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

}  // namespace

TEST_CASE("Dashboard model: a drop gives the free-fall impact speed, the live circle and the fitted ellipse") {
  const double h = 0.2;
  const json j = model_after_drop(2000, h);
  const SimOptions scene = test::sample_scene(h, 7);
  REQUIRE(j["last_drop"].is_object());
  CHECK(j["last_drop"]["tracked"] == true);
  // Truth sqrt(2 g h); the fast online path's impact error on this scene is ~1e-5 m/s
  // (test_online.cpp): 1e-3 m/s is 0.05 %, inside issue 3's 0.1 % bound.
  CHECK(j["last_drop"]["impact_speed_mps"].get<double>() == Approx(std::sqrt(2 * scene.scene.gravity_mps2 * h)).margin(1e-3));
  CHECK(j["tracker"]["drops"] == 1);
  CHECK(j["stream"]["ended"] == true);
  for (const json& rx : j["receivers"]) {
    CHECK(rx["trail"].size() == 2 * DashboardModelOptions{}.trail_points);
    REQUIRE(rx["ellipse"].is_array());
    CHECK(rx["ellipse"].size() == 2 * (DashboardModelOptions{}.ellipse_points + 1));
    CHECK(rx["fitted"] == true);
  }
  // The history at 1 kHz: the fall of h (the bed's contact ends it), then the penetration.
  const json& z = j["whole_history"]["z_mm"];
  REQUIRE(z.size() > 300);
  const auto [lo, hi] = std::minmax_element(z.begin(), z.end(), [](const json& a, const json& b) { return a.get<double>() < b.get<double>(); });
  CHECK(hi->get<double>() - lo->get<double>() > 1e3 * h);
}

TEST_CASE("Dashboard model: blocks of any size give the same snapshot") {
  const json a = model_after_drop(2000, 0.1), b = model_after_drop(333, 0.1);
  CHECK(a["whole_history"] == b["whole_history"]);
  CHECK(a["last_drop"] == b["last_drop"]);
  for (int k = 0; k < 3; ++k)
    for (const char* key : {"trail", "ellipse", "fitted", "fit_residual", "arc_turns", "snr_db", "path_change_mm"})
      CHECK(a["receivers"][k][key] == b["receivers"][k][key]);  // not the levels: those of the last block
}

TEST_CASE("Dashboard model: options name the bad field") {
  DashboardModelOptions o;
  o.trail_points = 3;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("dashboard.trail_points"));
  DashboardOptions d;
  d.bind_address = "0.0.0.0";
  CHECK_THROWS_WITH(d.validate(), Catch::Contains("dashboard.token"));
  d = DashboardOptions{};
  d.refresh_s = 0;
  CHECK_THROWS_WITH(d.validate(), Catch::Contains("dashboard.refresh_s"));
  d = DashboardOptions{};
  d.port = 0, d.record_dir = "/nonexistent/dir";
  CHECK_THROWS_WITH(Dashboard(d, [] { return std::string("{}"); }), Catch::Contains("/nonexistent/dir"));
}

TEST_CASE("Dashboard: the page, the state and nothing else over HTTP") {
  DashboardOptions o;
  o.record_dir = temp_dir("http");
  LiveDashboard live(o, 0);
  unsigned status = 0;
  CHECK(http_get(live.dash.port(), "/", http::verb::get, &status).find("<canvas") != std::string::npos);
  CHECK(status == 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const json state = json::parse(http_get(live.dash.port(), "/api/state", http::verb::get, &status));
  CHECK(status == 200);
  CHECK(state["stream"]["receivers"] == 3);
  CHECK(state["stream"]["blocks"].get<int>() > 0);
  http_get(live.dash.port(), "/etc/passwd", http::verb::get, &status);
  CHECK(status == 404);
  http_get(live.dash.port(), "/", http::verb::post, &status);
  CHECK(status == 405);
  // Another site cannot reach it through the lab's browser: not by a DNS name rebound to
  // loopback, not by a WebSocket from its own page.
  CHECK(http_get(live.dash.port(), "/api/state", http::verb::get, &status, "evil.example:80").find("its own names only") != std::string::npos);
  CHECK(status == 403);
  http_get(live.dash.port(), "/", http::verb::get, &status, "localhost:" + std::to_string(live.dash.port()));
  CHECK(status == 200);
  http_get(live.dash.port(), "/", http::verb::get, &status, "[::1]:" + std::to_string(live.dash.port()));
  CHECK(status == 200);
  CHECK_THROWS_WITH(Viewer(live.dash.port(), "http://evil.example"), Catch::Contains("handshake was declined"));
  Viewer own(live.dash.port(), "http://127.0.0.1:" + std::to_string(live.dash.port()));
  CHECK(own.next()["type"] == "history");
}

TEST_CASE("Dashboard: a viewer gets the whole state, then ticks, and sees a drop's impact") {
  DashboardOptions o;
  o.record_dir = temp_dir("drop");
  LiveDashboard live(o, 0.3);
  Viewer v(live.dash.port());
  CHECK(v.next()["type"] == "history");
  CHECK(v.next()["type"] == "tick");
  // Released at 0.3 s, in the bed 0.2 s later, the drop ended after 50 ms of rest.
  const json j = v.until([](const json& s) { return s["last_drop"].is_object(); }, 5);
  CHECK(j["last_drop"]["impact_speed_mps"].get<double>() == Approx(1.981).margin(2e-3));
  CHECK(j["receivers"][0]["ellipse"].is_array());
  CHECK(j["server"]["ok"] == true);
}

TEST_CASE("Dashboard: Record writes a complete recording, commands need the token") {
  DashboardOptions o;
  o.record_dir = temp_dir("record");
  LiveDashboard live(o, 0, "s3cret");
  Viewer v(live.dash.port());
  CHECK(v.command("record_start", "wrong")["error"].get<std::string>().find("token") != std::string::npos);
  CHECK(v.command("dance", "s3cret")["error"].get<std::string>().find("unknown command") != std::string::npos);
  const json started = v.command("record_start", "s3cret");
  REQUIRE(started["ok"] == true);
  const std::string file = started["file"];
  CHECK(v.command("record_start", "s3cret")["error"].get<std::string>().find("already recording") != std::string::npos);
  v.until([](const json& s) { return s["recording"]["active"] == true && s["recording"]["seconds"].get<double>() > 1.0; }, 5);
  CHECK(v.command("record_stop", "s3cret")["ok"] == true);
  const json done = v.until([](const json& s) { return s["recording"]["active"] == false; }, 5);
  CHECK(done["recording"]["last"]["complete"] == true);
  CHECK(done["recording"]["last"]["gaps"] == 0);
  RecordingReader rd(file);
  CHECK(rd.info().num_samples == done["recording"]["last"]["samples"].get<std::uint64_t>());
  CHECK(double(rd.info().num_samples) / rd.info().sample_rate_hz > 0.9);  // recording for > 1 s, less the connection's start
  CHECK(v.command("record_stop", "s3cret")["error"] == "not recording");
  // A second recording never overwrites the first, even within the same second.
  const json again = v.command("record_start", "s3cret");
  REQUIRE(again["ok"] == true);
  CHECK(again["file"] != file);
  CHECK(v.command("trigger", "s3cret")["ok"] == true);
  const json t = v.until([](const json& s) { return s["server_reply"].is_object(); }, 5);
  CHECK(t["server_reply"]["ok"] == true);  // the simulator accepted the trigger
}

TEST_CASE("Dashboard: a viewer that never reads does not hold the others back") {
  DashboardOptions o;
  o.record_dir = temp_dir("slow");
  o.refresh_s = 0.01;
  LiveDashboard live(o, 0);
  Viewer stuck(live.dash.port());  // connected, never read
  Viewer v(live.dash.port());
  const auto blocks = [](const json& s) { return s["stream"].is_object() ? s["stream"]["blocks"].get<std::uint64_t>() : 0; };
  const std::uint64_t b0 = blocks(v.next());
  const json later = v.until([&](const json& s) { return blocks(s) > b0 + 100; }, 5);  // 1 s of 10 ms blocks
  CHECK(later["stream"]["server_dropped"] == 0);
}

namespace {

struct Reply {
  unsigned status = 0;
  std::string body, cookie;
};

// One request from 127.0.0.1 with the given Host and headers.
Reply request(unsigned short port, const std::string& target, const std::string& host,
              const std::vector<std::pair<http::field, std::string>>& headers = {}, const std::string& from = "127.0.0.1") {
  boost::asio::io_context io;
  beast::tcp_stream s(io);
  s.connect(tcp::endpoint(boost::asio::ip::make_address(from), port));
  http::request<http::string_body> req{http::verb::get, target, 11};
  req.set(http::field::host, host);
  for (const auto& [f, v] : headers) req.set(f, v);
  req.prepare_payload();
  http::write(s, req);
  beast::flat_buffer buf;
  http::response<http::string_body> res;
  http::read(s, buf, res);
  return {res.result_int(), res.body(), std::string(res[http::field::set_cookie])};
}

bool ws_opens(unsigned short port, const std::string& cookie) {
  try {
    boost::asio::io_context io;
    websocket::stream<tcp::socket> ws{io};
    ws.next_layer().connect(tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
    ws.set_option(websocket::stream_base::decorator([cookie](websocket::request_type& r) {
      if (!cookie.empty()) r.set(http::field::cookie, cookie);
    }));
    ws.handshake("127.0.0.1:" + std::to_string(port), "/ws");
    beast::flat_buffer buf;
    ws.read(buf);
    return json::parse(beast::buffers_to_string(buf.data()))["type"] == "history";
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

TEST_CASE("Dashboard access: beyond loopback, the page, the state and the WebSocket need the token") {
  DashboardOptions o;
  o.record_dir = temp_dir("access");
  o.trust_loopback = false;  // every browser is beyond loopback: the path a remote one takes
  LiveDashboard live(o, 0, "s3cret");
  const unsigned short port = live.dash.port();
  const std::string host = "127.0.0.1:" + std::to_string(port);
  CHECK(request(port, "/", host).status == 401);
  CHECK(request(port, "/api/state", host).status == 401);
  CHECK(request(port, "/?token=s3cre", host).status == 401);
  CHECK(request(port, "/api/state", host, {{http::field::authorization, "Bearer s3cretX"}}).status == 401);
  CHECK_FALSE(ws_opens(port, ""));
  // The page once with the token: a cookie for what follows (the page drops the token from its address).
  const Reply page = request(port, "/?token=s3cret", host);
  CHECK(page.status == 200);
  CHECK(page.body.find("history.replaceState") != std::string::npos);
  REQUIRE(page.cookie.find("radar_token=s3cret;") == 0);
  CHECK(page.cookie.find("HttpOnly") != std::string::npos);
  const std::string cookie = page.cookie.substr(0, page.cookie.find(';'));
  CHECK(request(port, "/", host, {{http::field::cookie, cookie}}).status == 200);
  CHECK(request(port, "/api/state", host, {{http::field::cookie, cookie}}).status == 200);
  CHECK(request(port, "/api/state", host, {{http::field::authorization, "Bearer s3cret"}}).status == 200);
  CHECK(ws_opens(port, cookie));
}

TEST_CASE("Dashboard access: from this machine's own address beyond loopback, nothing without the token") {
  const auto address = test::own_address();
  if (!address) {
    WARN("no IPv4 address beyond loopback here: the trust_loopback = false test covers the path");
    return;
  }
  DashboardOptions o;
  o.record_dir = temp_dir("own-address");
  o.bind_address = "0.0.0.0";
  LiveDashboard live(o, 0, "s3cret");
  const unsigned short port = live.dash.port();
  const std::string host = *address + ":" + std::to_string(port);  // one of its own names
  CHECK(request(port, "/", host, {}, *address).status == 401);
  CHECK(request(port, "/api/state", host, {}, *address).status == 401);
  CHECK(request(port, "/api/state", host, {{http::field::authorization, "Bearer s3cret"}}, *address).status == 200);
  CHECK(request(port, "/?token=s3cret", host, {}, *address).status == 200);
  CHECK(request(port, "/api/state", "127.0.0.1:" + std::to_string(port)).status == 200);  // loopback: trusted
}

TEST_CASE("Dashboard access: on every bind, a Host not the server's own and a foreign Origin are refused") {
  DashboardOptions o;
  o.record_dir = temp_dir("rebind");
  o.bind_address = "0.0.0.0";  // before, only a loopback bind checked the Host
  o.allowed_hosts = {"radar.lab.example"};
  LiveDashboard live(o, 0, "s3cret");
  const unsigned short port = live.dash.port();
  const std::string p = ":" + std::to_string(port);
  const Reply evil = request(port, "/api/state", "evil.example" + p);
  CHECK(evil.status == 403);
  CHECK(evil.body.find("--allowed-host") != std::string::npos);
  CHECK(request(port, "/api/state", "radar.lab.example" + p).status == 200);  // loopback: trusted, no token
  CHECK(request(port, "/api/state", "RADAR.lab.example." + p).status == 200);  // names are case-blind
  CHECK(request(port, "/api/state", "127.0.0.1" + p).status == 200);
  CHECK(request(port, "/api/state", "localhost" + p, {{http::field::origin, "http://evil.example"}}).status == 403);
  CHECK(request(port, "/api/state", "localhost" + p, {{http::field::origin, "http://localhost" + p}}).status == 200);
}

TEST_CASE("Dashboard access: idle sockets do not lock out a token holder or a viewer") {
  DashboardOptions o;
  o.record_dir = temp_dir("idle");
  LiveDashboard live(o, 0, "s3cret");
  const unsigned short port = live.dash.port();
  const std::string host = "127.0.0.1:" + std::to_string(port);
  boost::asio::io_context io;
  std::vector<tcp::socket> idle;  // 30 connections that never send a request: max_viewers + reserved is 20
  for (int i = 0; i < 30; ++i) {
    idle.emplace_back(io);
    idle.back().connect(tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
  }
  // The oldest silent one makes room for each newcomer: the token holder and a plain viewer get in.
  CHECK(request(port, "/api/state", host, {{http::field::authorization, "Bearer s3cret"}}).status == 200);
  CHECK(request(port, "/api/state", host).status == 200);
  CHECK(ws_opens(port, ""));
}

TEST_CASE("Dashboard access: one address holds at most max_per_address connections") {
  DashboardOptions o;
  o.record_dir = temp_dir("per-address");
  o.trust_loopback = false;  // loopback is then one address among others
  o.max_per_address = 2;
  LiveDashboard live(o, 0, "s3cret");
  const unsigned short port = live.dash.port();
  boost::asio::io_context io;
  std::vector<tcp::socket> kept;
  for (int i = 0; i < 2; ++i) {
    kept.emplace_back(io);
    kept.back().connect(tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
  }
  const std::string host = "127.0.0.1:" + std::to_string(port);
  CHECK_THROWS_WITH(request(port, "/api/state", host, {{http::field::authorization, "Bearer s3cret"}}),  // closed at once
                    Catch::Contains("end of stream") || Catch::Contains("reset"));
  kept.clear();
  CHECK(test::eventually([&] {
    try {
      return request(port, "/api/state", host, {{http::field::authorization, "Bearer s3cret"}}).status == 200;
    } catch (const std::exception&) {
      return false;  // the closed ones may not be forgotten yet
    }
  }));
}
