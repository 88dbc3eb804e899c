// trg serve's HTTP API against a real server on 127.0.0.1 (an ephemeral port), through raw
// sockets (so that tests can send what no well-behaved client would), answers parsed by Beast.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include "serve/http_rules.hpp"
#include "serve/server.hpp"
#include "serve/traverse_replay.hpp"
#include "sim/record.hpp"
#include "terrains.hpp"
#include "trg/io.hpp"
#include "trg/render.hpp"
#include "trg/trg.hpp"
#include "trg/zones_io.hpp"

using namespace trg;
using nlohmann::json;
namespace fs = std::filesystem;
namespace http = boost::beast::http;
namespace rules = trg::serve::rules;
using Clock = std::chrono::steady_clock;

namespace {
const ElevationMap& olinda() {
  static const ElevationMap m = io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  return m;
}

/// A server on its own thread for the lifetime of the object; its access log lines collected.
struct Running {
  std::unique_ptr<serve::Server> server;
  std::thread thread;
  int port = 0;
  std::mutex log_mutex;
  std::vector<std::string> log;
  Running(std::shared_ptr<service::PlanningService> s, const Params& p, serve::ServerOptions o = {}) {
    o.port = 0;
    if (!o.log)
      o.log = [this](const std::string& line) {
        std::lock_guard lock(log_mutex);
        log.push_back(line);
      };
    server = std::make_unique<serve::Server>(std::move(s), p, std::move(o));
    port = server->bind();
    thread = std::thread([this] { server->listen(); });
  }
  ~Running() { stop(); }
  void stop() {
    if (!thread.joinable()) return;
    server->stop();
    thread.join();
  }
  std::vector<std::string> log_lines() {
    std::lock_guard lock(log_mutex);
    return log;
  }
};

std::shared_ptr<service::PlanningService> olinda_service(const Params& p = {}) {
  auto s = std::make_shared<service::PlanningService>(olinda(), p);
  EXPECT_EQ(s->build_from({5, 25}), BuildStatus::Ok);
  return s;
}

/// A 10 m x 10 m flat map with its graph: quick to build, for the tests of the HTTP layer.
std::shared_ptr<service::PlanningService> small_service() {
  auto s = std::make_shared<service::PlanningService>(test::flat(10.0, 0.05), Params{});
  EXPECT_EQ(s->build_from({5, 5}), BuildStatus::Ok);
  return s;
}

/// A TCP connection to 127.0.0.1:port with poll-bounded reads.
struct Conn {
  int fd = -1;
  std::string pending;  // bytes received past the last answer
  explicit Conn(int port) {
    fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      fd = -1;
    }
  }
  ~Conn() {
    if (fd >= 0) ::close(fd);
  }
  Conn(const Conn&) = delete;
  bool ok() const { return fd >= 0; }
  bool send_all(std::string_view s) {
    while (!s.empty()) {
      const ssize_t n = ::send(fd, s.data(), s.size(), MSG_NOSIGNAL);
      if (n <= 0) return false;
      s.remove_prefix(static_cast<std::size_t>(n));
    }
    return true;
  }
  /// Bytes within timeout_ms; "" on timeout or close (closed() tells which).
  std::string recv_some(int timeout_ms, bool* closed = nullptr) {
    pollfd p{fd, POLLIN, 0};
    if (closed) *closed = false;
    if (::poll(&p, 1, timeout_ms) <= 0) return {};
    char buf[65536];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      if (closed) *closed = true;
      return {};
    }
    return std::string(buf, static_cast<std::size_t>(n));
  }
  /// True when the server closes the connection within timeout_ms (data before that is dropped).
  bool closed_within(int timeout_ms) {
    const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (Clock::now() < end) {
      bool closed = false;
      const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
      recv_some(std::max(1, left), &closed);
      if (closed) return true;
    }
    return false;
  }
};

struct Answer {
  bool ok = false;  ///< a complete answer arrived
  int status = 0;
  std::map<std::string, std::string> fields;  ///< lower-case names
  std::string body;
  json j() const { return json::parse(body); }
  std::string field(const std::string& name) const {
    const auto it = fields.find(name);
    return it == fields.end() ? std::string() : it->second;
  }
};

/// Reads one answer from c (within timeout_ms in all).
Answer read_answer(Conn& c, int timeout_ms = 30000, bool head_request = false) {
  Answer a;
  http::response_parser<http::string_body> p;
  p.body_limit(boost::none);
  p.eager(true);
  if (head_request) p.skip(true);
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  boost::beast::error_code ec;
  for (;;) {
    if (!c.pending.empty()) {
      const std::size_t used = p.put(boost::asio::buffer(c.pending), ec);
      if (ec == http::error::need_more) ec = {};
      if (ec) return a;
      c.pending.erase(0, used);
      if (p.is_done()) break;
      if (used > 0) continue;
    }
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
    if (left <= 0) return a;
    bool closed = false;
    const std::string more = c.recv_some(left, &closed);
    if (closed) {
      p.put_eof(ec);
      if (ec || !p.is_done()) return a;
      break;
    }
    c.pending += more;
  }
  const auto& m = p.get();
  a.ok = true;
  a.status = static_cast<int>(m.result_int());
  for (const auto& f : m) {
    std::string n(f.name_string());
    std::transform(n.begin(), n.end(), n.begin(), ::tolower);
    a.fields[n] = std::string(f.value());
  }
  a.body = m.body();
  return a;
}

/// A request's text: Host 127.0.0.1 and a JSON body type unless `extra` says otherwise.
std::string request_text(const std::string& method, const std::string& target, const std::string& body = "",
                         const std::string& extra = "", bool with_host = true) {
  std::string r = method + " " + target + " HTTP/1.1\r\n";
  if (with_host && extra.find("Host:") == std::string::npos) r += "Host: 127.0.0.1\r\n";
  r += extra;
  if (!body.empty() || method == "POST") {
    if (extra.find("Content-Type") == std::string::npos) r += "Content-Type: application/json\r\n";
    r += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  }
  return r + "\r\n" + body;
}

Answer call(int port, const std::string& method, const std::string& target, const std::string& body = "",
            const std::string& extra = "") {
  Conn c(port);
  EXPECT_TRUE(c.ok());
  if (!c.ok() || !c.send_all(request_text(method, target, body, extra))) return {};
  return read_answer(c, 60000, method == "HEAD");
}
Answer get(int port, const std::string& target, const std::string& extra = "") { return call(port, "GET", target, "", extra); }

json post_plan(int port, const json& body, int expect_status = 200) {
  const Answer a = call(port, "POST", "/api/plan", body.dump());
  EXPECT_TRUE(a.ok) << "no answer";
  if (!a.ok) return {};
  EXPECT_EQ(a.status, expect_status) << a.body;
  return json::parse(a.body);
}

/// This process's resident memory [bytes].
std::size_t resident_bytes() {
  std::ifstream f("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
}

fs::path scratch_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("trg_serve_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

// ---- the API --------------------------------------------------------------------------------

TEST(Serve, InfoTerrainAndGraphDescribeTheMap) {
  Running srv(olinda_service(), Params{});
  Answer r = get(srv.port, "/api/info");
  ASSERT_TRUE(r.ok);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.field("content-type"), "application/json; charset=utf-8");
  EXPECT_EQ(r.field("access-control-allow-origin"), "");  // no CORS
  const json info = r.j();
  EXPECT_EQ(info["map"]["rows"], 1000);
  EXPECT_DOUBLE_EQ(info["map"]["resolution"].get<double>(), 0.05);
  EXPECT_GT(info["graph"]["nodes"].get<int>(), 10000);
  EXPECT_EQ(info["params"]["safety_factor"], 3.0);
  EXPECT_EQ(info["sim"], false);

  r = get(srv.port, "/api/terrain?max_side=100");
  ASSERT_EQ(r.status, 200);
  const json t = r.j();
  EXPECT_EQ(t["stride"], 10);
  EXPECT_EQ(t["rows"], 100);
  EXPECT_EQ(t["cols"], 100);
  ASSERT_EQ(t["heights"].size(), 100u * 100u);
  EXPECT_NEAR(t["heights"][5 * 100 + 7].get<double>(), olinda().at(50, 70), 1e-3);  // row 0 = north

  r = get(srv.port, "/api/graph");
  ASSERT_EQ(r.status, 200);
  const json g = r.j();
  EXPECT_EQ(g["nodes"].size(), static_cast<std::size_t>(info["graph"]["nodes"].get<int>()));
  EXPECT_EQ(g["edges"].size(), static_cast<std::size_t>(info["graph"]["edges"].get<int>()));
  EXPECT_EQ(g["truncated"], false);
  EXPECT_EQ(g["edges_total"], info["graph"]["edges"]);
  EXPECT_EQ(g["nodes_total"], info["graph"]["nodes"]);
  EXPECT_TRUE(g["next_offset"].is_null());
  EXPECT_TRUE(g["next_node_offset"].is_null());
  for (const auto& e : g["edges"]) {
    ASSERT_LT(e[0].get<int>(), static_cast<int>(g["nodes"].size()));
    ASSERT_GE(e[2].get<double>(), 0.0);
    ASSERT_LE(e[2].get<double>(), 1.0);
  }
  r = get(srv.port, "/api/graph?max_edges=1000");
  const json gt = r.j();
  EXPECT_EQ(gt["truncated"], true);
  EXPECT_LE(gt["edges"].size(), 1000u);
}

TEST(Serve, PlanFindsThePathTheLibraryFindsAndSafetyTradesLengthForRisk) {
  Running srv(olinda_service(), Params{});
  const json a = post_plan(srv.port, {{"start", {5, 25}}, {"goal", {45, 5}}});
  ASSERT_EQ(a["status"], "found") << a.dump();
  const auto& path = a["path"];
  ASSERT_GE(path.size(), 10u);
  EXPECT_NEAR(path.back()[0].get<double>(), 45.0, 1e-3);
  EXPECT_NEAR(path.back()[1].get<double>(), 5.0, 1e-3);
  EXPECT_GT(a["metrics"]["length_m"].get<double>(), 44.7);
  EXPECT_GE(a["time_ms"].get<double>(), 0.0);
  // the same answer as the library on the same graph
  const BuildResult b = GraphBuilder(olinda(), Params{}).build({5, 25});
  Planner planner(b.graph, olinda(), Params{});
  const PlanResult lib = planner.plan({5, 25}, {45, 5}, 3.0);
  EXPECT_NEAR(a["metrics"]["length_m"].get<double>(), lib.metrics.length, 1e-9);
  EXPECT_EQ(path.size(), lib.path.points.size());
  // per segment the library's risk and zone, per point its margin (issue 16)
  ASSERT_EQ(a["segments"].size(), lib.risk.segments.size());
  ASSERT_EQ(a["node_margin"].size(), lib.risk.node_margin.size());
  for (std::size_t k = 0; k < lib.risk.segments.size(); ++k) {
    EXPECT_NEAR(a["segments"][k]["w"].get<double>(), lib.risk.segments[k].w, 1e-9);
    EXPECT_NEAR(a["segments"][k]["r_lat"].get<double>(), lib.risk.segments[k].r_lat, 1e-9);
    EXPECT_NEAR(a["segments"][k]["slope_deg"].get<double>(), lib.risk.segments[k].slope_deg, 1e-9);
    EXPECT_EQ(a["segments"][k]["zone"], "none");
  }
  EXPECT_NEAR(a["node_margin"][0].get<double>(), lib.risk.node_margin[0], 1e-9);

  const json g1 = post_plan(srv.port, {{"start", {5, 25}}, {"goal", {45, 5}}, {"safety", 1}});
  const json g10 = post_plan(srv.port, {{"start", {5, 25}}, {"goal", {45, 5}}, {"safety", 10}});
  ASSERT_EQ(g1["status"], "found");
  ASSERT_EQ(g10["status"], "found");
  EXPECT_LT(g1["metrics"]["length_m"].get<double>(), g10["metrics"]["length_m"].get<double>());
  EXPECT_GT(g1["metrics"]["normalised_risk"].get<double>(), g10["metrics"]["normalised_risk"].get<double>());
}

TEST(Serve, PlanningOutcomesAreStatusesNotErrors) {
  Running srv(olinda_service(), Params{});
  EXPECT_EQ(post_plan(srv.port, {{"start", {100, 5}}, {"goal", {45, 5}}})["status"], "start_off_map");
  EXPECT_EQ(post_plan(srv.port, {{"start", {5, 25}}, {"goal", {45, -5}}})["status"], "goal_off_map");
}

// ---- zones (issue 16) -----------------------------------------------------------------------

namespace {
json square(double x0, double y0, double x1, double y1) {
  return {{"type", "Polygon"}, {"coordinates", {{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, {x0, y0}}}}};
}
/// The shortest distance from (px, py) to the box [x0, x1] x [y0, y1] (0 inside).
double box_distance(double px, double py, double x0, double y0, double x1, double y1) {
  const double dx = std::max({x0 - px, 0.0, px - x1}), dy = std::max({y0 - py, 0.0, py - y1});
  return std::hypot(dx, dy);
}
}  // namespace

TEST(Serve, ZonesPostedAtRunTimeReroutePlansAndDeletingThemBringsThePathBack) {
  Running srv(olinda_service(), Params{});
  const json route = {{"start", {10, 25}}, {"goal", {40, 25}}};
  const json before = post_plan(srv.port, route);
  ASSERT_EQ(before["status"], "found");
  // the straight route crosses x = 22..28 near y = 25
  bool crosses = false;
  for (const auto& p : before["path"]) crosses |= box_distance(p[0], p[1], 22, 17, 28, 33) == 0.0;
  ASSERT_TRUE(crosses) << "the route does not cross the square; the test proves nothing";
  Answer z = get(srv.port, "/api/zones");
  ASSERT_EQ(z.status, 200) << z.body;
  EXPECT_EQ(z.j()["type"], "FeatureCollection");
  EXPECT_TRUE(z.j()["features"].empty());
  const std::uint64_t rev0 = get(srv.port, "/api/info").j()["graph"]["revision"];

  // a 6 m x 16 m keep-out square across it (a Feature with its kind in the properties)
  const json feature = {{"type", "Feature"}, {"geometry", square(22, 17, 28, 33)}, {"properties", {{"kind", "keep_out"}}}};
  Answer a = call(srv.port, "POST", "/api/zones", feature.dump());
  ASSERT_EQ(a.status, 200) << a.body;
  const json ch = a.j();
  EXPECT_EQ(ch["mode"], "add");
  EXPECT_EQ(ch["features"], 1);
  // 120 x 320 cells, all touched: at least the square's cells
  EXPECT_GE(ch["cells"]["keep_out"].get<int>(), 120 * 320);
  EXPECT_GT(ch["changed"]["nodes_rechecked"].get<int>(), 0);
  EXPECT_GT(ch["changed"]["nodes_invalidated"].get<int>(), 0);
  EXPECT_GT(ch["changed"]["edges_removed"].get<int>(), 0);
  EXPECT_GT(ch["graph"]["revision"].get<std::uint64_t>(), rev0);
  EXPECT_EQ(get(srv.port, "/api/info").j()["graph"]["revision"], ch["graph"]["revision"]);  // info and tiles follow
  // GET shows it as given, in the map frame
  z = get(srv.port, "/api/zones");
  ASSERT_EQ(z.j()["features"].size(), 1u);
  EXPECT_EQ(z.j()["features"][0]["properties"]["kind"], "keep_out");
  EXPECT_EQ(z.j()["features"][0]["geometry"], square(22, 17, 28, 33));

  const json detour = post_plan(srv.port, route);
  ASSERT_EQ(detour["status"], "found") << detour.dump();
  EXPECT_GT(detour["metrics"]["length_m"].get<double>(), before["metrics"]["length_m"].get<double>() + 1.0);
  for (const auto& p : detour["path"])
    ASSERT_GT(box_distance(p[0], p[1], 22, 17, 28, 33), Params{}.r_robot - 1e-9) << p.dump();
  // a goal inside it is named as such
  EXPECT_EQ(post_plan(srv.port, {{"start", {10, 25}}, {"goal", {25, 25}}})["status"], "goal_in_zone");

  // DELETE clears them: every node back, the first path again
  a = call(srv.port, "DELETE", "/api/zones");
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_EQ(a.j()["mode"], "delete");
  EXPECT_EQ(a.j()["cells"]["keep_out"], 0);
  EXPECT_EQ(a.j()["changed"]["nodes_revalidated"], ch["changed"]["nodes_invalidated"]);
  EXPECT_TRUE(get(srv.port, "/api/zones").j()["features"].empty());
  // the path comes back across the square; not necessarily edge for edge: the re-check joins the
  // nodes it gives back by the local update's rule, not the build's, so it may differ by a few dm
  const json back = post_plan(srv.port, route);
  ASSERT_EQ(back["status"], "found");
  bool crosses_again = false;
  for (const auto& p : back["path"]) crosses_again |= box_distance(p[0], p[1], 22, 17, 28, 33) == 0.0;
  EXPECT_TRUE(crosses_again);
  EXPECT_LT(back["metrics"]["length_m"].get<double>(), detour["metrics"]["length_m"].get<double>());
  EXPECT_NEAR(back["metrics"]["length_m"].get<double>(), before["metrics"]["length_m"].get<double>(),
              0.02 * before["metrics"]["length_m"].get<double>());
}

TEST(Serve, ZonesAddOrReplaceAndAvoidZonesCarryTheirFactor) {
  Running srv(olinda_service(), Params{});
  // a bare Polygon with its kind in the query
  Answer a = call(srv.port, "POST", "/api/zones?kind=keep_out", square(22, 17, 28, 33).dump());
  ASSERT_EQ(a.status, 200) << a.body;
  // a collection of an avoid zone and an allowed area, added
  const json fc = {{"type", "FeatureCollection"},
                   {"features",
                    {{{"type", "Feature"}, {"geometry", square(5, 5, 15, 15)}, {"properties", {{"kind", "avoid"}, {"factor", 2.5}}}},
                     {{"type", "Feature"}, {"geometry", square(1, 1, 49, 49)}, {"properties", {{"kind", "allowed"}}}}}}};
  a = call(srv.port, "POST", "/api/zones?mode=add", fc.dump());
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_EQ(a.j()["features"], 3);
  EXPECT_GT(a.j()["cells"]["avoid"].get<int>(), 0);
  EXPECT_GT(a.j()["cells"]["allowed"].get<int>(), 0);
  json z = get(srv.port, "/api/zones").j();
  ASSERT_EQ(z["features"].size(), 3u);
  EXPECT_EQ(z["features"][1]["properties"]["kind"], "avoid");
  EXPECT_DOUBLE_EQ(z["features"][1]["properties"]["factor"].get<double>(), 2.5);
  EXPECT_FALSE(z["features"][0]["properties"].contains("factor"));
  // a plan through the avoid zone names it per segment
  const json p = post_plan(srv.port, {{"start", {6, 10}}, {"goal", {14, 10}}});
  ASSERT_EQ(p["status"], "found") << p.dump();
  bool avoid_seen = false;
  for (const auto& s : p["segments"]) avoid_seen |= s["zone"] == "avoid" && s["avoid"].get<double>() > 0.0;
  EXPECT_TRUE(avoid_seen);
  // replace: only the new one is left, and the keep-out square's ground is back
  a = call(srv.port, "POST", "/api/zones?mode=replace&kind=avoid&factor=1", square(30, 30, 35, 35).dump());
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_EQ(a.j()["mode"], "replace");
  EXPECT_EQ(a.j()["features"], 1);
  EXPECT_EQ(a.j()["cells"]["keep_out"], 0);
  EXPECT_EQ(a.j()["cells"]["allowed"], 0);
  EXPECT_EQ(post_plan(srv.port, {{"start", {10, 25}}, {"goal", {25, 25}}})["status"], "found");
}

TEST(Serve, BadZonesAre400WithOneLineAndNothingChanges) {
  serve::ServerOptions o;
  o.max_zone_features = 3;
  o.max_zone_vertices = 50;
  Running srv(olinda_service(), Params{}, o);
  const std::uint64_t rev0 = get(srv.port, "/api/info").j()["graph"]["revision"];
  const auto refused = [&](const std::string& target, const std::string& body, const std::string& needle) {
    const Answer a = call(srv.port, "POST", target, body);
    ASSERT_TRUE(a.ok);
    EXPECT_EQ(a.status, 400) << target << " " << body << ": " << a.body;
    const std::string msg = a.j().value("error", "");
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  };
  const std::string sq = square(22, 17, 28, 33).dump();
  refused("/api/zones", sq, "no zone kind");
  refused("/api/zones?kind=lava", sq, "unknown zone kind 'lava'");
  refused("/api/zones?kind=avoid", sq, "needs a numeric 'factor'");
  refused("/api/zones?kind=avoid&factor=0", sq, "factor out of range");
  refused("/api/zones?kind=avoid&factor=2e6", sq, "factor out of range");
  refused("/api/zones?kind=avoid&factor=abc", sq, "'factor' must be a number");
  refused("/api/zones?kind=keep_out&mode=merge", sq, "'mode' must be add or replace");
  // a bow tie (self-intersecting), a ring of two points, off the map, not a polygon, not JSON
  const json bowtie = {{"type", "Polygon"}, {"coordinates", {{{20, 20}, {30, 30}, {30, 20}, {20, 30}, {20, 20}}}}};
  refused("/api/zones?kind=keep_out", bowtie.dump(), "keep_out zone feature 0");
  const json two = {{"type", "Polygon"}, {"coordinates", {{{20, 20}, {30, 30}}}}};
  refused("/api/zones?kind=keep_out", two.dump(), "feature 0");
  refused("/api/zones?kind=keep_out", square(100, 100, 110, 110).dump(), "off the map");
  refused("/api/zones?kind=keep_out", json{{"type", "LineString"}, {"coordinates", {{0, 0}, {1, 1}}}}.dump(), "Polygon or MultiPolygon");
  refused("/api/zones?kind=keep_out", json{{"type", "Polygon"}, {"coordinates", 5}}.dump(), "invalid polygon");
  refused("/api/zones?kind=keep_out", "{\"type\":", "not JSON");
  refused("/api/zones?kind=keep_out", std::string(200, '[') + std::string(200, ']'), "not JSON");  // nesting cap
  // the caps: features per request, vertices
  json many = {{"type", "FeatureCollection"}, {"features", json::array()}};
  for (int k = 0; k < 4; ++k)
    many["features"].push_back({{"type", "Feature"}, {"geometry", square(1 + k, 1, 2 + k, 2)}, {"properties", {{"kind", "keep_out"}}}});
  refused("/api/zones", many.dump(), "4 features, more than the 3");
  json ring = json::array();
  for (int k = 0; k < 60; ++k) ring.push_back({25 + 5 * std::cos(k * 0.1), 25 + 5 * std::sin(k * 0.1)});
  ring.push_back(ring[0]);
  refused("/api/zones?kind=keep_out", json{{"type", "Polygon"}, {"coordinates", {ring}}}.dump(), "more than 50 vertices");
  // a collection whose second feature is bad: none of it is applied
  json mixed = {{"type", "FeatureCollection"},
                {"features",
                 {{{"type", "Feature"}, {"geometry", square(22, 17, 28, 33)}, {"properties", {{"kind", "keep_out"}}}},
                  {{"type", "Feature"}, {"geometry", square(100, 100, 110, 110)}, {"properties", {{"kind", "keep_out"}}}}}}};
  refused("/api/zones", mixed.dump(), "feature 1");
  // the methods and the type
  Answer a = call(srv.port, "PUT", "/api/zones", sq);
  EXPECT_EQ(a.status, 405);
  EXPECT_EQ(a.field("allow"), "GET, POST, DELETE");
  a = call(srv.port, "POST", "/api/zones?kind=keep_out", sq, "Content-Type: text/plain\r\n");
  EXPECT_EQ(a.status, 415);
  // nothing changed, and the server lives on
  EXPECT_TRUE(get(srv.port, "/api/zones").j()["features"].empty());
  EXPECT_EQ(get(srv.port, "/api/info").j()["graph"]["revision"], rev0);
  EXPECT_EQ(post_plan(srv.port, {{"start", {10, 25}}, {"goal", {25, 25}}})["status"], "found");
}

TEST(Serve, StartZonesAreInForceAndShownAsGiven) {
  // as trg serve --keep-out F does: the file's mask on the service, the file for GET
  const fs::path d = scratch_dir("startzones");
  const fs::path f = d / "keep.geojson";
  const json feature = {{"type", "Feature"}, {"properties", json::object()}, {"geometry", square(22, 17, 28, 33)}};
  std::ofstream(f) << feature.dump();
  auto svc = std::make_shared<service::PlanningService>(olinda(), Params{});
  const ZoneMask mask = io::load_zones(olinda(), io::Crs{}, {{ZoneKind::KeepOut, f.string(), 0.0}});
  svc->set_zones(mask);
  ASSERT_EQ(svc->build_from({10, 25}), BuildStatus::Ok);
  serve::ServerOptions o;
  o.start_zones.push_back({ZoneKind::KeepOut, 0.0, f.string(), true});
  o.start_mask = mask;
  Running srv(svc, Params{}, o);
  json z = get(srv.port, "/api/zones").j();
  ASSERT_EQ(z["features"].size(), 1u);
  EXPECT_EQ(z["features"][0]["geometry"], square(22, 17, 28, 33));
  EXPECT_EQ(z["features"][0]["properties"]["source"], f.string());
  EXPECT_EQ(z["cells"]["keep_out"].get<std::size_t>(), mask.keep_out_cells());
  EXPECT_EQ(post_plan(srv.port, {{"start", {10, 25}}, {"goal", {25, 25}}})["status"], "goal_in_zone");
  // adding keeps them; DELETE clears them too
  ASSERT_EQ(call(srv.port, "POST", "/api/zones?kind=avoid&factor=3", square(5, 5, 8, 8).dump()).status, 200);
  EXPECT_EQ(get(srv.port, "/api/zones").j()["features"].size(), 2u);
  const Answer del = call(srv.port, "DELETE", "/api/zones");
  ASSERT_EQ(del.status, 200);
  EXPECT_EQ(del.j()["cells"]["keep_out"], 0);
  EXPECT_EQ(del.j()["features"], 0);
  EXPECT_TRUE(get(srv.port, "/api/zones").j()["features"].empty());
  // the goal is no longer in a zone, and the graph built round the square has grown into it
  // (set_zones grows the graph into freed ground): the plan reaches it
  EXPECT_EQ(post_plan(srv.port, {{"start", {10, 25}}, {"goal", {25, 25}}})["status"], "found");
  fs::remove_all(d);
}

TEST(Serve, StartEqualsGoalIsAZeroMetrePathAsInTheCli) {
  // The CLI builds its graph from the start, so start == goal sits on a node there: 0 m. The
  // server's graph was built elsewhere: a point between nodes once gave an out-and-back path to
  // the nearest node (0.27 m, W = 1.63 on olinda).
  Running srv(olinda_service(), Params{});
  for (const json& p : {json{5, 25}, json{20.013, 30.027}, json{44.021, 5.017}}) {
    const json a = post_plan(srv.port, {{"start", p}, {"goal", p}});
    ASSERT_EQ(a["status"], "found") << p << " " << a.dump();
    EXPECT_EQ(a["metrics"]["length_m"].get<double>(), 0.0) << p;
    EXPECT_EQ(a["metrics"]["normalised_risk"].get<double>(), 0.0) << p;
    ASSERT_GE(a["path"].size(), 1u);
    for (const auto& q : a["path"]) {
      EXPECT_NEAR(q[0].get<double>(), p[0].get<double>(), 1e-4) << p;
      EXPECT_NEAR(q[1].get<double>(), p[1].get<double>(), 1e-4) << p;
    }
  }
}

TEST(Serve, BadRequestsGet4xxWithAJsonErrorAndTheServerLivesOn) {
  serve::ServerOptions o;
  o.max_body_bytes = 4096;
  Running srv(olinda_service(), Params{}, o);
  struct Case {
    std::string body;
    int status;
    std::string expect;
  };
  const Case cases[] = {
      {"{\"start\": [5, 25]", 400, "not JSON"},
      {"[1, 2]", 400, "JSON object"},
      {"{\"start\": [5, 25]}", 400, "missing field 'goal'"},
      {"{\"start\": [5, 25], \"goal\": \"here\"}", 400, "'goal' must be [x, y]"},
      {"{\"start\": [5, 25, 1], \"goal\": [45, 5]}", 400, "'start' must be [x, y]"},
      {"{\"start\": [5, 25], \"goal\": [45, 5], \"safety\": -1}", 400, "safety"},
      {"{\"start\": [5, 25], \"goal\": [45, 5], \"safety\": \"high\"}", 400, "safety"},
      {"{\"start\": [5, 25], \"goal\": [45, 5], \"safety\": 1e300}", 400, "safety"},
      {"{\"start\": [5, 25], \"goal\": [45, 5]}" + std::string(8000, ' '), 413, "too large"},
  };
  for (const Case& k : cases) {
    const Answer r = call(srv.port, "POST", "/api/plan", k.body);
    ASSERT_TRUE(r.ok) << k.body.substr(0, 60);
    EXPECT_EQ(r.status, k.status) << k.body.substr(0, 60) << " -> " << r.body;
    json j;
    ASSERT_NO_THROW(j = r.j()) << r.body;
    EXPECT_NE(j["error"].get<std::string>().find(k.expect), std::string::npos) << j.dump();
  }
  for (const auto& [path, status] : std::vector<std::pair<std::string, int>>{{"/api/terrain?max_side=0", 400},
                                                                             {"/api/terrain?max_side=abc", 400},
                                                                             {"/api/terrain?max_side=4096", 400},
                                                                             {"/api/graph?max_edges=-3", 400},
                                                                             {"/api/nothing", 404},
                                                                             {"/api/plan", 405},
                                                                             {"/api/sim", 404}}) {
    const Answer r = get(srv.port, path);
    ASSERT_TRUE(r.ok) << path;
    EXPECT_EQ(r.status, status) << path << " -> " << r.body;
    EXPECT_TRUE(r.j().contains("error")) << path;
  }
  EXPECT_EQ(get(srv.port, "/api/plan").field("allow"), "POST");
  EXPECT_EQ(call(srv.port, "POST", "/api/info", "{}").status, 405);
  EXPECT_EQ(call(srv.port, "DELETE", "/index.html").status, 405);
  // still serving
  const Answer r = get(srv.port, "/api/info");
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.status, 200);
}

TEST(Serve, ALargeMapIsDownsampledAndALargeGraphCapped) {
  // 4000 x 4000 cells (16 M) of gentle hills; a graph on one corner is enough for the API
  ElevationMap big(4000, 4000, 0.05, 0.0, 200.0);
  for (int r = 0; r < big.rows(); ++r)
    for (int c = 0; c < big.cols(); ++c) big.at(r, c) = static_cast<float>(0.3 * std::sin(0.01 * r) * std::cos(0.013 * c));
  auto s = std::make_shared<service::PlanningService>(big, Params{});
  const ElevationMap corner = big.crop({0, 190, 10, 200});
  s->adopt(GraphBuilder(corner, Params{}).build({5, 195}).graph);
  Running srv(s, Params{});
  Answer r = get(srv.port, "/api/terrain");  // default max_side 512
  ASSERT_EQ(r.status, 200);
  json t = r.j();
  EXPECT_LE(t["rows"].get<int>(), 512);
  EXPECT_LE(t["cols"].get<int>(), 512);
  EXPECT_EQ(t["stride"], 8);
  EXPECT_EQ(t["heights"].size(), static_cast<std::size_t>(t["rows"].get<int>() * t["cols"].get<int>()));
  EXPECT_NEAR(t["cell"].get<double>(), 0.4, 1e-9);
  EXPECT_LT(r.body.size(), 4u << 20);  // a few MB, not the 16 M cells
  r = get(srv.port, "/api/terrain?max_side=2048");  // the largest answer allowed: 2000 x 2000
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.j()["stride"], 2);
  r = get(srv.port, "/api/graph?max_edges=500");
  t = r.j();
  EXPECT_LE(t["edges"].size(), 500u);
  EXPECT_EQ(t["truncated"], true);
}

TEST(Serve, GraphAnswersAreCappedAndPaged) {
  Running srv(olinda_service(), Params{});
  // one answer holds at most 1,000,000 edges (the issue's 50,000,000 took 1.7 GB for four)
  Answer r = get(srv.port, "/api/graph?max_edges=50000000");
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.j()["error"].get<std::string>().find("[1, 1000000]"), std::string::npos) << r.body;
  EXPECT_EQ(get(srv.port, "/api/graph?limit=1000001").status, 400);
  EXPECT_EQ(get(srv.port, "/api/graph?max_edges=10&offset=5").status, 400);  // a subsample or a page, not both

  const json full = get(srv.port, "/api/graph").j();
  const int total = full["edges_total"].get<int>();
  ASSERT_GT(total, 50000);
  // pages of 20,000 edges, nodes only with the first: together, the whole edge list in order
  json edges = json::array();
  long long offset = 0;
  int pages = 0;
  for (;;) {
    const std::string q = "/api/graph?limit=20000&offset=" + std::to_string(offset) + (pages ? "&node_limit=0" : "");
    r = get(srv.port, q);
    ASSERT_EQ(r.status, 200) << r.body.substr(0, 200);
    const json page = r.j();
    ++pages;
    EXPECT_EQ(page["edges_total"], total);
    EXPECT_EQ(page["offset"], offset);
    EXPECT_EQ(page["edge_stride"], 1);
    EXPECT_EQ(page["nodes"].size(), pages == 1 ? full["nodes"].size() : 0u);
    for (const auto& e : page["edges"]) edges.push_back(e);
    if (page["next_offset"].is_null()) {
      EXPECT_EQ(page["truncated"], true);  // the last page, but not the whole list
      break;
    }
    EXPECT_EQ(page["edges"].size(), 20000u);
    offset = page["next_offset"].get<long long>();
    ASSERT_LT(pages, 100);
  }
  EXPECT_EQ(pages, (total + 19999) / 20000);
  EXPECT_EQ(edges, full["edges"]);
  // past the end: an empty page
  r = get(srv.port, "/api/graph?offset=" + std::to_string(total + 5) + "&limit=10");
  EXPECT_EQ(r.j()["edges"].size(), 0u);
  EXPECT_TRUE(r.j()["next_offset"].is_null());
  // nodes paged too
  const json np = get(srv.port, "/api/graph?node_offset=100&node_limit=50&max_edges=1").j();
  ASSERT_EQ(np["nodes"].size(), 50u);
  EXPECT_EQ(np["nodes"][0], full["nodes"][100]);
  EXPECT_EQ(np["next_node_offset"], 150);
}

namespace {
/// A trg sim --out directory's record (sim/record.hpp): reached, one replan event, and the
/// trajectory `csv` (header included).
void write_sim_dir(const fs::path& dir, const std::string& csv) {
  trg::sim::SimRecord rec;
  rec.outcome = trg::sim::SimOutcome::GoalReached;
  rec.reached = true;
  rec.events.push_back({1.0, trg::sim::SimEventKind::Replan, "new goal", {5.0, 25.0}, trg::ReplanReason::NewGoal});
  trg::sim::write_sim_record(dir.string(), rec);
  std::ofstream(dir / "trajectory.csv") << csv;
}
}  // namespace

TEST(Serve, ASimRunIsServedForReplayAndABrokenOneIsRefusedAtStart) {
  const fs::path dir = scratch_dir("sim");
  write_sim_dir(dir, "t,x,y,z,heading,nodes,edges,frontier,update_ms,plan_ms\n"
                     "0.00,5.0,25.0,0.3,0.0,10,20,3,1.0,0.5\n"
                     "0.20,5.1,25.0,0.3,0.0,12,25,4,1.1,0.4\n");
  serve::ServerOptions o;
  o.sim_dir = dir.string();
  {
    Running srv(small_service(), Params{}, o);
    const Answer r = get(srv.port, "/api/sim");
    ASSERT_EQ(r.status, 200);
    const json j = r.j();
    EXPECT_EQ(j["run"]["reached"], true);
    EXPECT_EQ(j["run"]["events"][0]["reason"], "new goal");
    ASSERT_EQ(j["trajectory"].size(), 2u);
    EXPECT_DOUBLE_EQ(j["trajectory"][1]["x"].get<double>(), 5.1);
    EXPECT_EQ(j["trajectory"][1]["nodes"], 12.0);
    EXPECT_EQ(get(srv.port, "/api/info").j()["sim"], true);
  }
  std::ofstream(dir / "trajectory.csv") << "t,x,y,z,heading,nodes,edges,frontier,update_ms,plan_ms\n0.0,5.0\n";
  try {
    serve::Server s(small_service(), Params{}, o);
    ADD_FAILURE() << "a broken trajectory was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Serve, ASimRunIsReadAsATraverseRunIsBoundedAndFiniteAndAFifoIsNotWaitedOn) {
  const fs::path dir = scratch_dir("simfifo");
  serve::ServerOptions o;
  o.sim_dir = dir.string();
  const auto refusal = [&] {
    try {
      serve::Server s(small_service(), Params{}, o);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  write_sim_dir(dir, "t,x,y,z,heading,nodes,edges,frontier,update_ms,plan_ms\n0.0,5.0,nan,0,0,1,1,1,0,0\n");
  EXPECT_NE(refusal().find("trajectory.csv line 2, column y: 'nan' is not a finite number"), std::string::npos) << refusal();
  fs::remove(dir / "trajectory.csv");
  ASSERT_EQ(::mkfifo((dir / "trajectory.csv").c_str(), 0600), 0);  // a plain open would block the server's start
  EXPECT_NE(refusal().find("trajectory.csv is not a regular file"), std::string::npos) << refusal();
  fs::remove_all(dir);
}

// ---- traverse replay (trg serve --traverse DIR) ---------------------------------------------

namespace {
/// A traverse directory as `trg traverse --out` writes it (the same columns and run.json fields),
/// with `rows` samples of a trunk driving east along y = 5 on the 10 m test map, two wheels.
struct TraverseFiles {
  std::string run = R"({"outcome": "reached", "detail": "within 0.30 m of the goal", "robot": {"name": "rover"},
    "T": 0.01, "L_path_m": 8.0, "L_trav_m": 8.08, "slip_m": 0.4, "friction": 0.7, "peak_roll_deg": 2.5,
    "envelope": {"flat": {"success_pct": 100.0}}, "path": [[1.0, 5.0, 0.0], [5.0, 5.0, 0.0], [9.0, 5.0, 0.0]]})";
  std::string header = "t,x,y,z,roll_deg,pitch_deg,yaw_deg,speed,slip_rate,s,cross_track,"
                       "FL_wheel_x,FL_wheel_y,FL_wheel_z,FL_wheel_contact,FR_wheel_x,FR_wheel_y,FR_wheel_z,FR_wheel_contact";
  std::vector<std::string> lines;
  explicit TraverseFiles(int rows = 500) {
    for (int i = 0; i < rows; ++i) {
      const double t = -1.0 + 0.05 * i, x = 1.0 + 0.016 * i;
      char b[400];
      std::snprintf(b, sizeof b, "%.3f,%.4f,5.0000,0.2000,0.500,-1.250,%.3f,0.3200,0.0100,%.4f,0.0020,%.4f,5.2000,0.1000,1,%.4f,4.8000,0.1000,%d",
                    t, x, 0.01 * i, x - 1.0, x, x, i % 2);
      lines.emplace_back(b);
    }
  }
  void write(const fs::path& dir) const {
    std::ofstream(dir / "run.json") << run;
    std::ofstream csv(dir / "trajectory.csv");
    csv << header << "\n";
    for (const auto& l : lines) csv << l << "\n";
  }
};

/// The message a server with --traverse dir refuses to start with ("" when it starts).
std::string traverse_refusal(const fs::path& dir) {
  serve::ServerOptions o;
  o.traverse_dir = dir.string();
  try {
    serve::Server s(small_service(), Params{}, o);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return {};
}
}  // namespace

TEST(Serve, ATraverseRunIsServedForReplayWholeOrDownsampled) {
  const fs::path dir = scratch_dir("traverse");
  TraverseFiles files(500);
  files.write(dir);
  serve::ServerOptions o;
  o.traverse_dir = dir.string();
  Running srv(small_service(), Params{}, o);
  EXPECT_EQ(get(srv.port, "/api/info").j()["traverse"], true);

  Answer r = get(srv.port, "/api/traverse");
  ASSERT_EQ(r.status, 200) << r.body;
  json j = r.j();
  EXPECT_EQ(j["run"]["outcome"], "reached");
  EXPECT_EQ(j["run"]["robot"]["name"], "rover");
  EXPECT_FALSE(j["run"].contains("path"));  // given once, as "path"
  ASSERT_EQ(j["path"].size(), 3u);
  EXPECT_EQ(j["path"][2], json({9.0, 5.0, 0.0}));
  EXPECT_EQ(j["feet"], json({"FL_wheel", "FR_wheel"}));
  ASSERT_EQ(j["columns"].size(), 19u);
  EXPECT_EQ(j["columns"][6], "yaw_deg");
  EXPECT_EQ(j["rows_total"], 500);
  EXPECT_EQ(j["stride"], 1);
  ASSERT_EQ(j["samples"].size(), 500u);
  EXPECT_EQ(j["samples_sent"], 500);
  // the numbers as written, exactly
  EXPECT_DOUBLE_EQ(j["samples"][123][0].get<double>(), std::stod(files.lines[123].substr(0, files.lines[123].find(','))));
  EXPECT_DOUBLE_EQ(j["samples"][123][1].get<double>(), 1.0 + 0.016 * 123);
  EXPECT_DOUBLE_EQ(j["samples"][123][6].get<double>(), 1.23);
  EXPECT_EQ(j["samples"][123][18], 1.0);
  EXPECT_EQ(j["samples"][124][18], 0.0);

  // at most max_samples rows: every stride-th one and the last
  r = get(srv.port, "/api/traverse?max_samples=50");
  ASSERT_EQ(r.status, 200) << r.body;
  j = r.j();
  const int stride = j["stride"];
  EXPECT_EQ(stride, 11);  // ceil(499 / 49): rows 0, 11, ..., 495, then 499
  ASSERT_LE(j["samples"].size(), 50u);
  ASSERT_EQ(j["samples"].size(), 47u);
  for (std::size_t k = 0; k + 1 < j["samples"].size(); ++k)
    EXPECT_DOUBLE_EQ(j["samples"][k][1].get<double>(), 1.0 + 0.016 * (k * stride)) << k;
  EXPECT_DOUBLE_EQ(j["samples"].back()[1].get<double>(), 1.0 + 0.016 * 499);
  for (const std::string q : {"max_samples=1", "max_samples=100001", "max_samples=x"}) {
    r = get(srv.port, "/api/traverse?" + q);
    EXPECT_EQ(r.status, 400) << q;
    EXPECT_NE(r.j()["error"].get<std::string>().find("max_samples"), std::string::npos) << r.body;
  }
  EXPECT_EQ(call(srv.port, "POST", "/api/traverse", "{}").status, 405);
  fs::remove_all(dir);
}

TEST(Serve, WithoutATraverseRunTheEndpointIs404) {
  Running srv(small_service(), Params{});
  const Answer r = get(srv.port, "/api/traverse");
  EXPECT_EQ(r.status, 404);
  EXPECT_NE(r.j()["error"].get<std::string>().find("--traverse"), std::string::npos) << r.body;
  EXPECT_EQ(get(srv.port, "/api/info").j()["traverse"], false);
}

TEST(Serve, BrokenTraverseDirectoriesAreRefusedAtStartNamingTheFileAndLine) {
  const fs::path dir = scratch_dir("badtraverse");
  struct Case {
    std::string name;
    std::function<void(TraverseFiles&)> breakit;
    std::string expect;  // in the message
  };
  const std::vector<Case> cases = {
      {"run.json not JSON", [](TraverseFiles& f) { f.run = "{\"outcome\": "; }, "run.json is not valid JSON"},
      {"run.json an array", [](TraverseFiles& f) { f.run = "[1, 2]"; }, "run.json must hold a JSON object"},
      {"no outcome", [](TraverseFiles& f) { f.run = R"({"path": [[1, 5, 0], [9, 5, 0]]})"; }, "'outcome'"},
      {"no path", [](TraverseFiles& f) { f.run = R"({"outcome": "fell"})"; }, "'path'"},
      {"one-point path", [](TraverseFiles& f) { f.run = R"({"outcome": "fell", "path": [[1, 5, 0]]})"; }, "'path' has 1 points"},
      {"bad point", [](TraverseFiles& f) { f.run = R"({"outcome": "fell", "path": [[1, 5, 0], [9, "5", 0]]})"; }, "path[1] must be [x, y, z]"},
      {"infinite number", [](TraverseFiles& f) { f.run = R"({"outcome": "fell", "T": 1e999, "path": [[1, 5, 0], [9, 5, 0]]})"; },
       "run.json is not valid JSON: number overflow"},
      {"deep nesting", [](TraverseFiles& f) { f.run = std::string(100, '[') + std::string(100, ']'); }, "run.json is not valid JSON"},
      {"another map", [](TraverseFiles& f) { f.run = R"({"outcome": "fell", "path": [[50, 50, 0], [60, 50, 0]]})"; },
       "off the served map"},
      {"wrong header", [](TraverseFiles& f) { f.header = "t,x,y,heading"; }, "trajectory.csv line 1: the header must start"},
      {"duplicate column", [](TraverseFiles& f) { f.header += ",speed"; for (auto& l : f.lines) l += ",1"; }, "appears twice"},
      {"odd column name", [](TraverseFiles& f) { f.header += ",a b"; }, "line 1: column 20 name 'a b'"},
      {"nan", [](TraverseFiles& f) {
         std::string& l = f.lines[1];
         const std::size_t a = l.find(','), b = l.find(',', a + 1);
         l = l.substr(0, a + 1) + "nan" + l.substr(b);
       }, "line 3, column x: 'nan' is not a finite number"},
      {"text", [](TraverseFiles& f) { f.lines[7].replace(0, 6, "zero"); }, "trajectory.csv line 9, column t: 'zero' is not a finite number"},
      {"spaces", [](TraverseFiles& f) { f.lines[2].insert(0, " "); }, "line 4, column t"},
      {"huge number", [](TraverseFiles& f) { f.lines[3].replace(0, 6, "1e999"); }, "line 5, column t"},
      {"missing field", [](TraverseFiles& f) { f.lines[4] = f.lines[4].substr(0, f.lines[4].rfind(',')); }, "line 6: 18 fields, the header has 19"},
      {"extra field", [](TraverseFiles& f) { f.lines[4] += ",3"; }, "line 6: more fields than the header's 19"},
      {"contact 2", [](TraverseFiles& f) { f.lines[5].back() = '2'; }, "line 7, column FR_wheel_contact: a contact flag must be 0 or 1"},
      {"time back", [](TraverseFiles& f) { std::swap(f.lines[10], f.lines[11]); }, "line 13, column t: time goes back"},
      {"empty line", [](TraverseFiles& f) { f.lines[3] = ""; }, "line 5: an empty line"},
      {"no samples", [](TraverseFiles& f) { f.lines.clear(); }, "has a header but no samples"},
  };
  for (const Case& c : cases) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    TraverseFiles f(20);
    c.breakit(f);
    f.write(dir);
    const std::string why = traverse_refusal(dir);
    EXPECT_NE(why.find(c.expect), std::string::npos) << c.name << ": got '" << why << "'";
  }
  // missing files, something else in their place
  fs::remove_all(dir);
  fs::create_directories(dir);
  EXPECT_NE(traverse_refusal(dir).find("cannot read " + (dir / "run.json").string()), std::string::npos);
  TraverseFiles(20).write(dir);
  fs::remove(dir / "trajectory.csv");
  EXPECT_NE(traverse_refusal(dir).find("cannot read " + (dir / "trajectory.csv").string()), std::string::npos);
  ASSERT_EQ(::mkfifo((dir / "trajectory.csv").c_str(), 0600), 0);  // a FIFO would block a plain open: refused, not waited on
  EXPECT_NE(traverse_refusal(dir).find("trajectory.csv is not a regular file"), std::string::npos);
  fs::remove(dir / "trajectory.csv");
  fs::create_directories(dir / "trajectory.csv");
  EXPECT_NE(traverse_refusal(dir).find("trajectory.csv is not a regular file"), std::string::npos);
  EXPECT_NE(traverse_refusal(dir / "nothing").find("is not a directory"), std::string::npos);
  fs::remove_all(dir);

  // the bounds: bytes and rows checked before the work they would cause
  fs::create_directories(dir);
  TraverseFiles(100).write(dir);
  serve::TraverseLimits lim;
  EXPECT_EQ(serve::load_traverse(dir.string(), lim).rows(), 100u);
  lim.max_csv_bytes = 1000;
  try {
    serve::load_traverse(dir.string(), lim);
    ADD_FAILURE() << "a file over the byte limit was read";
  } catch (const serve::TraverseError& e) {
    EXPECT_NE(std::string(e.what()).find("trajectory.csv is "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("more than the 1000 allowed"), std::string::npos) << e.what();
  }
  lim = {};
  lim.max_rows = 40;
  try {
    serve::load_traverse(dir.string(), lim);
    ADD_FAILURE() << "rows over the limit were read";
  } catch (const serve::TraverseError& e) {
    EXPECT_NE(std::string(e.what()).find("line 42: more than 40 rows"), std::string::npos) << e.what();
  }
  lim = {};
  lim.max_run_bytes = 100;
  EXPECT_THROW(serve::load_traverse(dir.string(), lim), serve::TraverseError);
  fs::remove_all(dir);
}

// ---- graph tiles and boxes (level of detail) --------------------------------------------------

namespace {
/// Width and height from a PNG's IHDR; {0, 0} when the bytes are not a PNG.
std::pair<int, int> png_size(const std::string& b) {
  if (b.size() < 24 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR") != 0) return {0, 0};
  const auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(b[at]) << 24) | (static_cast<unsigned char>(b[at + 1]) << 16) |
           (static_cast<unsigned char>(b[at + 2]) << 8) | static_cast<unsigned char>(b[at + 3]);
  };
  return {be32(16), be32(20)};
}
std::string tile_of(const service::PlanningService& s, const Box& box) {
  render::TileOptions o;
  o.w_full_red = 1.0;  // the viewer's colours (white at w = 0 to red at w = 1)
  return s.with_manager([&](const GraphManager& m) { return render::graph_tile_png(m.graph(), box, 256, 256, o); });
}
}  // namespace

TEST(Serve, GraphTilesArePngsOfTheCurrentGraphCachedPerRevision) {
  // a 12 m flat prior, then a wall the robot sees: the graph changes, so must the tiles
  const ElevationMap truth = test::wall(1.0, 6.0, 0.4, 12.0, 0.05, 3.0, 1e9);
  auto svc = std::make_shared<service::PlanningService>(test::flat(12.0, 0.05), Params{});
  ASSERT_EQ(svc->build_from({2, 6}), BuildStatus::Ok);
  Running srv(svc, Params{});
  const json info = get(srv.port, "/api/info").j();
  EXPECT_EQ(info["tiles"]["size_px"], 256);
  EXPECT_EQ(info["tiles"]["max_zoom"], 1);  // 12 m / 256 px = 4.7 cm at zoom 0, 2.3 cm (under half a cell) at zoom 1
  EXPECT_DOUBLE_EQ(info["tiles"]["side"].get<double>(), 12.0);
  EXPECT_DOUBLE_EQ(info["tiles"]["y_max"].get<double>(), 12.0);

  Answer a = get(srv.port, "/api/tiles/0/0/0.png");
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_EQ(a.field("content-type"), "image/png");
  EXPECT_EQ(png_size(a.body), std::make_pair(256, 256));
  EXPECT_EQ(a.field("x-tile-cache"), "miss");
  EXPECT_EQ(a.body, tile_of(*svc, {0, 0, 12, 12}));  // the whole square
  const std::string rev0 = a.field("x-graph-revision");
  EXPECT_EQ(rev0, std::to_string(info["graph"]["revision"].get<std::uint64_t>()));
  const Answer again = get(srv.port, "/api/tiles/0/0/0.png");
  EXPECT_EQ(again.field("x-tile-cache"), "hit");
  EXPECT_EQ(again.body, a.body);
  // zoom 1: x from the west, y from the north
  const Answer ne = get(srv.port, "/api/tiles/1/1/0.png"), sw = get(srv.port, "/api/tiles/1/0/1.png");
  ASSERT_EQ(ne.status, 200);
  EXPECT_EQ(ne.body, tile_of(*svc, {6, 6, 12, 12}));
  EXPECT_EQ(sw.body, tile_of(*svc, {0, 0, 6, 6}));
  EXPECT_NE(ne.body, sw.body);

  // out of bounds or malformed: 400 saying what the tiles are
  for (const std::string bad : {"/api/tiles/2/0/0.png", "/api/tiles/1/2/0.png", "/api/tiles/1/0/2.png", "/api/tiles/0/0/0",
                                "/api/tiles/0/0/0.jpg", "/api/tiles/a/0/0.png", "/api/tiles/-1/0/0.png", "/api/tiles/0/0/0/0.png",
                                "/api/tiles/0//0.png", "/api/tiles/99999999/0/0.png", "/api/tiles/0/0/+0.png", "/api/tiles/"}) {
    const Answer r = get(srv.port, bad);
    EXPECT_EQ(r.status, 400) << bad << " -> " << r.body;
    EXPECT_NE(r.body.find("/api/tiles/Z/X/Y.png"), std::string::npos) << bad << " -> " << r.body;
  }
  EXPECT_EQ(call(srv.port, "POST", "/api/tiles/0/0/0.png", "{}").status, 405);

  // the robot sees the wall: a new revision, a new tile, the one of the new graph
  svc->update(test::window_of(truth, {6, 6}, 6.0), {6, 6});
  a = get(srv.port, "/api/tiles/0/0/0.png");
  ASSERT_EQ(a.status, 200);
  EXPECT_EQ(a.field("x-tile-cache"), "miss");
  EXPECT_GT(std::stoull(a.field("x-graph-revision")), std::stoull(rev0));
  EXPECT_NE(a.body, again.body);
  EXPECT_EQ(a.body, tile_of(*svc, {0, 0, 12, 12}));
  EXPECT_EQ(get(srv.port, "/api/tiles/1/1/0.png").body, tile_of(*svc, {6, 6, 12, 12}));
}

TEST(Serve, TheTileCacheKeepsItsByteBudget) {
  auto svc = small_service();
  const std::size_t one = tile_of(*svc, {0, 0, 5, 5}).size();
  serve::ServerOptions o;
  o.tile_cache_bytes = one + one / 2;  // room for about one tile
  Running srv(svc, Params{}, o);
  ASSERT_EQ(get(srv.port, "/api/info").j()["tiles"]["max_zoom"], 1);
  EXPECT_EQ(get(srv.port, "/api/tiles/1/0/1.png").field("x-tile-cache"), "miss");
  EXPECT_EQ(get(srv.port, "/api/tiles/1/0/1.png").field("x-tile-cache"), "hit");
  EXPECT_EQ(get(srv.port, "/api/tiles/1/1/1.png").field("x-tile-cache"), "miss");  // the first one dropped for it
  EXPECT_EQ(get(srv.port, "/api/tiles/1/0/1.png").field("x-tile-cache"), "miss");
  o.tile_cache_bytes = 0;  // nothing kept
  Running none(svc, Params{}, o);
  EXPECT_EQ(get(none.port, "/api/tiles/0/0/0.png").field("x-tile-cache"), "miss");
  EXPECT_EQ(get(none.port, "/api/tiles/0/0/0.png").field("x-tile-cache"), "miss");
}

TEST(Serve, GraphInABoxGivesTheEdgesWithAnEndInItAndTheirNodes) {
  auto svc = small_service();
  Running srv(svc, Params{});
  const Box box{2, 3, 4.5, 6};
  Answer r = get(srv.port, "/api/graph?box=2,3,4.5,6");
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = r.j();
  // the same count straight from the graph
  long long expect = 0, nodes_in = 0;
  svc->with_manager([&](const GraphManager& m) {
    const Graph& g = m.graph();
    for (int n = 0; n < g.node_count(); ++n) nodes_in += box.contains({g.node(n).p.x, g.node(n).p.y});
    for (int e = 0; e < g.edge_count(); ++e) {
      const Edge& ed = g.edge(e);
      if (!ed.alive) continue;
      const Point3 a = g.node(ed.a).p, b = g.node(ed.b).p;
      expect += box.contains({a.x, a.y}) || box.contains({b.x, b.y});
    }
    return 0;
  });
  ASSERT_GT(expect, 100);
  EXPECT_EQ(j["edges_in_box"], expect);
  EXPECT_EQ(j["nodes_in_box"], nodes_in);
  EXPECT_EQ(j["truncated"], false);
  ASSERT_EQ(j["edges"].size(), static_cast<std::size_t>(expect));
  const json& nodes = j["nodes"];
  for (const json& e : j["edges"]) {
    const json &a = nodes.at(e[0].get<std::size_t>()), &b = nodes.at(e[1].get<std::size_t>());
    EXPECT_TRUE(box.contains({a[0], a[1]}) || box.contains({b[0], b[1]})) << e;
    EXPECT_GE(e[2].get<double>(), 0.0);
  }
  EXPECT_LT(nodes.size(), static_cast<std::size_t>(svc->info().nodes));  // not the whole node list
  r = get(srv.port, "/api/graph?box=2,3,4.5,6&max_edges=7");
  EXPECT_EQ(r.j()["edges"].size(), 7u);
  EXPECT_EQ(r.j()["truncated"], true);
  for (const std::string bad : {"box=1,2,3", "box=1,2,3,4,5", "box=3,2,1,4", "box=a,b,c,d", "box=0,0,nan,1", "box=1,1,2,2&offset=3"}) {
    const Answer b = get(srv.port, "/api/graph?" + bad);
    EXPECT_EQ(b.status, 400) << bad << " -> " << b.body;
  }
}

TEST(Serve, ConcurrentPlanRequestsAllSucceed) {
  serve::ServerOptions o;
  o.io_threads = 2;  // connections on two I/O threads (each on its own strand)
  Running srv(olinda_service(), Params{}, o);
  std::vector<std::thread> threads;
  std::atomic<int> found{0};
  for (int k = 0; k < 6; ++k)
    threads.emplace_back([&, k] {
      for (int i = 0; i < 5; ++i) {
        const Answer r = call(srv.port, "POST", "/api/plan", json{{"start", {5, 25}}, {"goal", {45.0 - k, 5.0 + i}}}.dump());
        if (r.ok && r.status == 200 && r.j()["status"] == "found") ++found;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(found.load(), 30);
}

TEST(Serve, StopEndsListenWhileRequestsAreInFlight) {
  serve::ServerOptions o;
  o.io_threads = 2;
  Running srv(olinda_service(), Params{}, o);
  std::atomic<bool> done{false};
  std::atomic<int> answered{0};
  std::vector<std::thread> clients;
  for (int k = 0; k < 4; ++k)
    clients.emplace_back([&, k] {
      while (!done) {
        Conn c(srv.port);  // (not call(): here a refused connection is expected)
        if (!c.ok()) break;  // the server has stopped
        const std::string r = k % 2 ? request_text("GET", "/api/graph?max_edges=20000")
                                    : request_text("POST", "/api/plan", json{{"start", {5, 25}}, {"goal", {45, 5}}}.dump());
        if (!c.send_all(r) || !read_answer(c, 30000).ok) break;
        ++answered;
      }
    });
  while (answered < 8) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  srv.stop();  // returns once listen() has (every connection closed, every answer in progress done)
  done = true;
  for (auto& t : clients) t.join();
  const std::vector<std::string> lines = srv.log_lines();
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back(), "stopped after " + std::to_string(srv.server->requests()) + " requests");
  EXPECT_GE(srv.server->requests(), 8u);
  Conn late(srv.port);
  EXPECT_FALSE(late.ok()) << "still accepting after stop";
}

TEST(Serve, ThePortInUseIsAClearError) {
  Running first(small_service(), Params{});
  serve::ServerOptions o;
  o.port = first.port;
  serve::Server second(small_service(), Params{}, o);
  try {
    second.bind();
    ADD_FAILURE() << "bound a port in use";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(first.port)), std::string::npos) << e.what();
  }
}

TEST(Serve, KeepAliveAndPipelinedRequestsAreAnsweredInOrder) {
  Running srv(small_service(), Params{});
  Conn c(srv.port);
  ASSERT_TRUE(c.send_all(request_text("GET", "/api/info") + request_text("GET", "/api/nothing") +
                         request_text("POST", "/api/plan", R"({"start": [5, 5], "goal": [8, 8]})")));
  const Answer a = read_answer(c), b = read_answer(c), p = read_answer(c);
  EXPECT_EQ(a.status, 200);
  EXPECT_EQ(b.status, 404);
  EXPECT_EQ(p.status, 200);
  EXPECT_EQ(p.j()["status"], "found");
  // a client that waits for 100 Continue gets it, then the answer
  ASSERT_TRUE(c.send_all("POST /api/plan HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                         "Expect: 100-continue\r\nContent-Length: 33\r\n\r\n"));
  const Answer cont = read_answer(c);
  EXPECT_EQ(cont.status, 100);
  ASSERT_TRUE(c.send_all(R"({"start": [5, 5], "goal": [8, 8]})"));
  const Answer final_answer = read_answer(c, 10000);
  ASSERT_TRUE(final_answer.ok);
  EXPECT_EQ(final_answer.status, 200);
  EXPECT_EQ(final_answer.j()["status"], "found");
}

// ---- issue 12: what a hostile or careless client may send -----------------------------------

TEST(Serve, DeeplyNestedJsonIsRefusedAndTheServerLivesOn) {
  // 100,000 nested arrays as 'start' (200 KB) once ended the server: the error message dumped
  // the value, and the serializer recursed past the stack
  Running srv(small_service(), Params{});
  const int deep = 100000;
  const std::string nested = std::string(deep, '[') + std::string(deep, ']');
  Answer r = call(srv.port, "POST", "/api/plan", "{\"start\": " + nested + ", \"goal\": [8, 8]}");
  ASSERT_TRUE(r.ok) << "the server did not answer";
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.j()["error"].get<std::string>().find("deeper than 64"), std::string::npos) << r.body.substr(0, 300);
  EXPECT_LT(r.body.size(), 400u);
  // the cap holds for any field, known or not: 63 levels inside the top-level object pass
  const auto with_extra = [](int levels) {
    return "{\"start\": [5, 5], \"goal\": [8, 8], \"extra\": " + std::string(levels, '[') + std::string(levels, ']') + "}";
  };
  EXPECT_EQ(call(srv.port, "POST", "/api/plan", with_extra(63)).status, 200);
  EXPECT_EQ(call(srv.port, "POST", "/api/plan", with_extra(64)).status, 400);
  EXPECT_EQ(call(srv.port, "POST", "/api/plan", "{\"start\": [5, 5], \"goal\": [8, 8], \"x\": " + nested + "}").status, 400);
  // a long or wide value is quoted by a short prefix only, never whole
  r = call(srv.port, "POST", "/api/plan", "{\"start\": \"" + std::string(100000, 'A') + "\", \"goal\": [8, 8]}");
  EXPECT_EQ(r.status, 400);
  EXPECT_LT(r.body.size(), 300u) << r.body.substr(0, 300);
  std::string wide = "[";
  for (int k = 0; k < 20000; ++k) wide += (k ? ",[" : "[") + std::to_string(k) + "]";
  wide += "]";
  r = call(srv.port, "POST", "/api/plan", "{\"start\": [5, 5], \"goal\": " + wide + "}");
  EXPECT_EQ(r.status, 400);
  EXPECT_LT(r.body.size(), 300u);
  // multi-byte characters are not cut in two: the quote stays valid UTF-8
  std::string utf8;
  for (int k = 0; k < 30; ++k) utf8 += "\xc3\xa9";  // é
  r = call(srv.port, "POST", "/api/plan", "{\"start\": [5, 5], \"goal\": \"" + utf8 + "\"}");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.body.find("\xef\xbf\xbd"), std::string::npos) << r.body;  // no U+FFFD from a cut character
  EXPECT_EQ(get(srv.port, "/api/info").status, 200);
}

TEST(Serve, ChunkedBodyOverTheLimitIs413AtOnceWithoutBufferingIt) {
  // 200 MB in 64 KB chunks: the old server read it whole (four at once: 2 GB resident)
  Running srv(small_service(), Params{});
  Conn c(srv.port);
  ASSERT_TRUE(c.ok());
  const std::size_t before = resident_bytes();
  ASSERT_TRUE(c.send_all("POST /api/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                         "Transfer-Encoding: chunked\r\n\r\n"));
  ::fcntl(c.fd, F_SETFL, ::fcntl(c.fd, F_GETFL) | O_NONBLOCK);
  const std::string chunk = "10000\r\n" + std::string(65536, ' ') + "\r\n";
  const std::size_t total = 200u << 20;
  std::size_t sent = 0, pos = 0;
  bool answered = false, reset = false;
  while (sent < total) {
    pollfd p{c.fd, POLLIN | POLLOUT, 0};
    if (::poll(&p, 1, 10000) <= 0) break;
    if (p.revents & POLLIN) {
      answered = true;
      break;
    }
    if (p.revents & (POLLERR | POLLHUP)) {
      reset = true;
      break;
    }
    const ssize_t n = ::send(c.fd, chunk.data() + pos, chunk.size() - pos, MSG_NOSIGNAL);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) continue;
    if (n <= 0) {
      reset = true;
      break;
    }
    sent += static_cast<std::size_t>(n);
    pos = (pos + static_cast<std::size_t>(n)) % chunk.size();
  }
  const std::size_t after = resident_bytes();
  std::printf("chunked 200 MB body: server answered after %.1f MB sent (limit 1 MB; the rest is socket buffers), "
              "resident memory %+.1f MB\n",
              sent / 1048576.0, (static_cast<double>(after) - static_cast<double>(before)) / 1048576.0);
  EXPECT_TRUE(answered || reset);
  EXPECT_LT(sent, 32u << 20) << "the server kept reading past the 1 MB limit";
  EXPECT_LT(after, before + (64u << 20)) << "the body was buffered";
  ::fcntl(c.fd, F_SETFL, ::fcntl(c.fd, F_GETFL) & ~O_NONBLOCK);
  const Answer a = read_answer(c, 10000);
  ASSERT_TRUE(a.ok) << "no 413 before the close";
  EXPECT_EQ(a.status, 413);
  EXPECT_NE(a.body.find("at most 1048576 bytes"), std::string::npos) << a.body;
  EXPECT_EQ(a.field("connection"), "close");
  EXPECT_TRUE(c.closed_within(5000));
  // a declared length over the limit is refused from the head alone
  Conn d(srv.port);
  ASSERT_TRUE(d.send_all("POST /api/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                         "Content-Length: 209715200\r\n\r\n{"));
  EXPECT_EQ(read_answer(d, 10000).status, 413);
  EXPECT_EQ(get(srv.port, "/api/info").status, 200);
}

TEST(Serve, SlowAndIdleClientsDoNotHoldUpOthers) {
  // 32 slow-loris clients (a byte of the head now and then) and 32 idle keep-alive connections:
  // the old server's thread pool was held by 8 of them, and a fresh client timed out
  serve::ServerOptions o;
  o.idle_timeout = std::chrono::seconds(60);
  o.header_timeout = std::chrono::seconds(60);
  Running srv(small_service(), Params{}, o);
  std::vector<std::unique_ptr<Conn>> slow, idle;
  for (int k = 0; k < 32; ++k) {
    slow.push_back(std::make_unique<Conn>(srv.port));
    ASSERT_TRUE(slow.back()->send_all("GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "));
    idle.push_back(std::make_unique<Conn>(srv.port));
    ASSERT_TRUE(idle.back()->send_all(request_text("GET", "/api/info")));
    ASSERT_EQ(read_answer(*idle.back()).status, 200);
  }
  std::atomic<bool> done{false};
  std::thread trickle([&] {
    while (!done) {
      for (auto& c : slow) c->send_all("a");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  double worst = 0;
  for (int k = 0; k < 5; ++k) {
    const auto t0 = Clock::now();
    Conn c(srv.port);
    ASSERT_TRUE(c.send_all(request_text("GET", "/api/info")));
    const Answer a = read_answer(c, 5000);  // a generous bound: the old server never answered
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    worst = std::max(worst, ms);
    ASSERT_TRUE(a.ok) << "no answer within 5 s with 64 slow and idle connections open";
    EXPECT_EQ(a.status, 200);
  }
  done = true;
  trickle.join();
  std::printf("GET /api/info with 32 slow-loris and 32 idle keep-alive connections open: slowest of 5 %.1f ms\n", worst);
  // the slow and idle ones are still open and served
  ASSERT_TRUE(slow[0]->send_all("\r\n\r\n"));
  EXPECT_EQ(read_answer(*slow[0]).status, 200);
  ASSERT_TRUE(idle[0]->send_all(request_text("GET", "/api/info")));
  EXPECT_EQ(read_answer(*idle[0]).status, 200);
}

TEST(Serve, DeadlinesCloseIdleAndSlowConnections) {
  serve::ServerOptions o;
  o.idle_timeout = std::chrono::milliseconds(300);
  o.header_timeout = std::chrono::milliseconds(600);
  o.body_timeout = std::chrono::milliseconds(600);
  Running srv(small_service(), Params{}, o);
  Conn silent(srv.port), kept(srv.port), loris(srv.port), body(srv.port);
  ASSERT_TRUE(kept.send_all(request_text("GET", "/api/info")));
  EXPECT_EQ(read_answer(kept).status, 200);
  ASSERT_TRUE(loris.send_all("GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\n"));
  ASSERT_TRUE(body.send_all("POST /api/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: 50\r\n\r\n{"));
  std::thread trickle([&] {  // a byte of the head every 100 ms: past the 600 ms head deadline
    for (int k = 0; k < 20; ++k) {
      if (!loris.send_all("X")) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  EXPECT_TRUE(silent.closed_within(10000)) << "a connection that never sends was kept";
  EXPECT_TRUE(kept.closed_within(10000)) << "an idle keep-alive connection was kept";
  EXPECT_TRUE(loris.closed_within(10000)) << "a head that never ends was waited for";
  EXPECT_TRUE(body.closed_within(10000)) << "a body that never ends was waited for";
  trickle.join();
  EXPECT_EQ(get(srv.port, "/api/info").status, 200);
}

TEST(Serve, ConnectionsOverTheCapCloseTheLongestIdleOrAreTurnedAway) {
  serve::ServerOptions o;
  o.max_connections = 4;
  o.idle_timeout = std::chrono::seconds(60);
  o.header_timeout = std::chrono::seconds(60);
  Running srv(small_service(), Params{}, o);
  std::vector<std::unique_ptr<Conn>> idle;
  for (int k = 0; k < 4; ++k) {
    idle.push_back(std::make_unique<Conn>(srv.port));
    ASSERT_TRUE(idle.back()->send_all(request_text("GET", "/api/info")));
    ASSERT_EQ(read_answer(*idle.back()).status, 200);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // idle since different times
  }
  // a fifth: the connection idle the longest makes room
  EXPECT_EQ(get(srv.port, "/api/info").status, 200);
  EXPECT_TRUE(idle[0]->closed_within(5000));
  ASSERT_TRUE(idle[3]->send_all(request_text("GET", "/api/info")));
  EXPECT_EQ(read_answer(*idle[3]).status, 200);
  // four connections in the middle of a request (none idle): the next one is turned away
  std::vector<std::unique_ptr<Conn>> busy;
  idle.clear();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the server sees them close
  for (int k = 0; k < 4; ++k) {
    busy.push_back(std::make_unique<Conn>(srv.port));
    ASSERT_TRUE(busy.back()->send_all("GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\n"));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const Answer a = get(srv.port, "/api/info");
  ASSERT_TRUE(a.ok);
  EXPECT_EQ(a.status, 503);
  EXPECT_EQ(a.field("retry-after"), "1");
  ASSERT_TRUE(busy[0]->send_all("\r\n"));
  EXPECT_EQ(read_answer(*busy[0]).status, 200);
}

TEST(Serve, HostMustNameThisServer) {
  // DNS rebinding: a page at rebind.attacker.example whose name now resolves to 127.0.0.1
  serve::ServerOptions o;
  o.allow_hosts = {"robot.local"};
  Running srv(small_service(), Params{}, o);
  const std::string port = std::to_string(srv.port);
  for (const std::string& host : std::vector<std::string>{"rebind.attacker.example", "rebind.attacker.example:" + port, "10.1.2.3", "127.0.0.1.nip.io"}) {
    const Answer a = get(srv.port, "/api/info", "Host: " + host + "\r\n");
    EXPECT_EQ(a.status, 421) << host;
    EXPECT_TRUE(a.j().contains("error")) << host;
  }
  // the static page too: a rebinding page could read it and learn nothing, but it is refused alike
  {
    Conn c(srv.port);
    ASSERT_TRUE(c.send_all("GET / HTTP/1.1\r\nHost: rebind.attacker.example\r\n\r\n"));
    EXPECT_EQ(read_answer(c).status, 421);
  }
  for (const std::string& host : std::vector<std::string>{"127.0.0.1", "127.0.0.1:" + port, "localhost", "LocalHost:" + port, "localhost.", "[::1]:" + port,
                                 "robot.local", "ROBOT.local:" + port})
    EXPECT_EQ(get(srv.port, "/api/info", "Host: " + host + "\r\n").status, 200) << host;
  for (const std::string host : {"", "a b", "127.0.0.1:80:80", "[::1", "host:port"}) {
    Conn c(srv.port);
    ASSERT_TRUE(c.send_all("GET /api/info HTTP/1.1\r\nHost: " + host + "\r\n\r\n"));
    EXPECT_EQ(read_answer(c).status, 400) << "'" << host << "'";
  }
  Conn no_host(srv.port);
  ASSERT_TRUE(no_host.send_all("GET /api/info HTTP/1.1\r\n\r\n"));
  EXPECT_EQ(read_answer(no_host).status, 400);
  Conn http10(srv.port);  // HTTP/1.0 has no Host
  ASSERT_TRUE(http10.send_all("GET /api/info HTTP/1.0\r\n\r\n"));
  EXPECT_EQ(read_answer(http10).status, 200);
}

TEST(Serve, CrossOriginRequestsAreRefused) {
  Running srv(small_service(), Params{});
  const std::string plan = R"({"start": [5, 5], "goal": [8, 8]})";
  // a form or fetch from another site with a "simple" type (no preflight) is not a plan request
  for (const std::string type : {"text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x"}) {
    const Answer a = call(srv.port, "POST", "/api/plan", plan, "Content-Type: " + type + "\r\n");
    EXPECT_EQ(a.status, 415) << type;
    EXPECT_EQ(a.field("access-control-allow-origin"), "");
  }
  const Answer no_type = call(srv.port, "POST", "/api/plan", plan, "Content-Type: \r\n");
  EXPECT_EQ(no_type.status, 415);
  // another origin is refused whatever the type and method, and gets no CORS headers
  for (const std::string origin : {"http://evil.example", "https://evil.example:8080", "null", "http://127.0.0.1.evil.example"}) {
    Answer a = call(srv.port, "POST", "/api/plan", plan, "Origin: " + origin + "\r\n");
    EXPECT_EQ(a.status, 403) << origin;
    EXPECT_EQ(a.field("access-control-allow-origin"), "");
    a = get(srv.port, "/api/graph", "Origin: " + origin + "\r\n");
    EXPECT_EQ(a.status, 403) << origin;
  }
  const Answer preflight = call(srv.port, "OPTIONS", "/api/plan", "",
                                "Origin: http://evil.example\r\nAccess-Control-Request-Method: POST\r\n");
  EXPECT_EQ(preflight.status, 403);
  EXPECT_EQ(preflight.field("access-control-allow-origin"), "");
  // the page's own origin is fine
  const Answer own = call(srv.port, "POST", "/api/plan", plan, "Origin: http://127.0.0.1:" + std::to_string(srv.port) + "\r\n");
  EXPECT_EQ(own.status, 200);
  EXPECT_EQ(call(srv.port, "POST", "/api/plan", plan, "Content-Type: Application/JSON; charset=utf-8\r\n").status, 200);
}

TEST(Serve, ATokenIsRequiredOnEveryApiRequestWhenGiven) {
  serve::ServerOptions o;
  o.token = "s3cret-token-0123456789";
  o.web_dir = scratch_dir("token_web").string();
  std::ofstream(fs::path(o.web_dir) / "index.html") << "<!doctype html><p>viewer</p>";
  Running srv(small_service(), Params{}, o);
  EXPECT_EQ(srv.server->token(), o.token);
  EXPECT_TRUE(srv.server->loopback());
  for (const std::string path : {"/api/info", "/api/graph", "/api/terrain", "/api/sim", "/api/nothing"}) {
    const Answer a = get(srv.port, path);
    EXPECT_EQ(a.status, 401) << path;
    EXPECT_EQ(a.field("www-authenticate"), "Bearer realm=\"trg\"") << path;
  }
  EXPECT_EQ(call(srv.port, "POST", "/api/plan", R"({"start": [5, 5], "goal": [8, 8]})").status, 401);
  EXPECT_EQ(get(srv.port, "/api/info", "Authorization: Bearer s3cret-token-0123456788\r\n").status, 401);
  EXPECT_EQ(get(srv.port, "/api/info", "Authorization: Bearer s3cret-token-012345678\r\n").status, 401);
  EXPECT_EQ(get(srv.port, "/api/info", "Authorization: Basic s3cret-token-0123456789\r\n").status, 401);
  EXPECT_EQ(get(srv.port, "/api/info?token=wrong").status, 401);
  EXPECT_EQ(get(srv.port, "/api/info", "Authorization: Bearer s3cret-token-0123456789\r\n").status, 200);
  EXPECT_EQ(get(srv.port, "/api/info?token=s3cret-token-0123456789").status, 200);
  EXPECT_EQ(get(srv.port, "/api/graph?max_edges=10&token=s3cret-token-0123456789").status, 200);
  EXPECT_EQ(call(srv.port, "POST", "/api/plan", R"({"start": [5, 5], "goal": [8, 8]})",
                 "Authorization: bearer s3cret-token-0123456789\r\n")
                .status,
            200);
  // the page itself needs none (it carries no data; it reads the token from its own URL)
  EXPECT_EQ(get(srv.port, "/").status, 200);
  // and the access log never shows it
  for (const std::string& line : srv.log_lines()) EXPECT_EQ(line.find("s3cret"), std::string::npos) << line;
  fs::remove_all(o.web_dir);
}

TEST(Serve, OffLoopbackATokenIsGeneratedAndLoopbackIsAllOf127Slash8) {
  EXPECT_TRUE(rules::is_loopback_address("127.0.0.1"));
  EXPECT_TRUE(rules::is_loopback_address("127.3.2.1"));
  EXPECT_TRUE(rules::is_loopback_address("::1"));
  EXPECT_TRUE(rules::is_loopback_address("[::1]"));
  EXPECT_TRUE(rules::is_loopback_address("::ffff:127.0.0.1"));
  for (const char* ip : {"0.0.0.0", "::", "10.0.0.1", "192.168.1.10", "128.0.0.1", "::2", "::ffff:10.0.0.1", "localhost", "", "127.0.0",
                         "127.0.0.1.example"})
    EXPECT_FALSE(rules::is_loopback_address(ip)) << ip;
  // a server bound beyond loopback (all addresses; bound, never listening) makes a token
  serve::ServerOptions o;
  o.host = "0.0.0.0";
  o.port = 0;
  serve::Server wide(small_service(), Params{}, o);
  wide.bind();
  EXPECT_FALSE(wide.loopback());
  EXPECT_TRUE(std::regex_match(wide.token(), std::regex("[0-9a-f]{32}"))) << wide.token();
  serve::Server wide2(small_service(), Params{}, o);
  wide2.bind();
  EXPECT_NE(wide.token(), wide2.token());
  // another loopback address needs none
  o.host = "127.0.0.2";
  serve::Server lo(small_service(), Params{}, o);
  lo.bind();
  EXPECT_TRUE(lo.loopback());
  EXPECT_EQ(lo.token(), "");
  // a weak or unusable token is refused before the server starts
  for (const char* bad : {"short", "has space in it 0123", "quote\"0123456789abcdef"}) {
    o.token = bad;
    EXPECT_THROW(serve::Server(small_service(), Params{}, o), std::invalid_argument) << bad;
  }
}

TEST(Serve, HeavyRequestsOverTheCapGet503WithRetryAfter) {
  // one worker, two heavy requests at most; the worker waits in before_heavy until released
  std::mutex m;
  std::condition_variable cv;
  bool release = false;
  int entered = 0;
  serve::ServerOptions o;
  o.workers = 1;
  o.max_heavy_requests = 2;
  o.before_heavy = [&](const std::string&) {
    std::unique_lock lock(m);
    ++entered;
    cv.notify_all();
    cv.wait(lock, [&] { return release; });
  };
  Running srv(small_service(), Params{}, o);
  const std::string plan = R"({"start": [5, 5], "goal": [8, 8]})";
  Conn a(srv.port), b(srv.port);
  ASSERT_TRUE(a.send_all(request_text("POST", "/api/plan", plan)));
  {
    std::unique_lock lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return entered == 1; }));
  }
  ASSERT_TRUE(b.send_all(request_text("GET", "/api/graph?max_edges=10")));  // queued behind a
  std::this_thread::sleep_for(std::chrono::milliseconds(200));             // (admitted by the I/O thread)
  const Answer busy = call(srv.port, "POST", "/api/plan", plan);
  EXPECT_EQ(busy.status, 503);
  EXPECT_EQ(busy.field("retry-after"), "1");
  EXPECT_NE(busy.j()["error"].get<std::string>().find("busy"), std::string::npos);
  EXPECT_EQ(get(srv.port, "/api/terrain").status, 503);
  // light answers do not wait for the workers
  EXPECT_EQ(get(srv.port, "/api/info").status, 200);
  {
    std::lock_guard lock(m);
    release = true;
  }
  cv.notify_all();
  EXPECT_EQ(read_answer(a).status, 200);
  EXPECT_EQ(read_answer(b).status, 200);
  EXPECT_EQ(call(srv.port, "POST", "/api/plan", plan).status, 200);  // the slots are free again
}

TEST(Serve, APlanDoesNotWaitBehindGraphAndTerrainAnswers) {
  // graph and terrain answers take one worker at a time: with two, a plan always finds one
  std::mutex m;
  std::condition_variable cv;
  bool release = false;
  int big = 0;
  serve::ServerOptions o;
  o.workers = 2;
  o.before_heavy = [&](const std::string& what) {
    if (what == "plan") return;
    std::unique_lock lock(m);
    ++big;
    cv.notify_all();
    cv.wait(lock, [&] { return release; });
  };
  Running srv(small_service(), Params{}, o);
  Conn g1(srv.port), g2(srv.port), t1(srv.port);
  ASSERT_TRUE(g1.send_all(request_text("GET", "/api/graph?max_edges=10")));
  ASSERT_TRUE(g2.send_all(request_text("GET", "/api/graph?max_edges=10")));
  ASSERT_TRUE(t1.send_all(request_text("GET", "/api/terrain?max_side=16")));
  {
    std::unique_lock lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return big >= 1; }));
  }
  // one big answer is held on a worker, two wait for it; plans are still answered
  for (int k = 0; k < 3; ++k) {
    const Answer p = call(srv.port, "POST", "/api/plan", R"({"start": [5, 5], "goal": [8, 8]})");
    ASSERT_TRUE(p.ok);
    EXPECT_EQ(p.status, 200);
  }
  {
    std::lock_guard lock(m);
    EXPECT_EQ(big, 1) << "a second big answer ran beside the first";
    release = true;
  }
  cv.notify_all();
  EXPECT_EQ(read_answer(g1).status, 200);
  EXPECT_EQ(read_answer(g2).status, 200);
  EXPECT_EQ(read_answer(t1).status, 200);
}

TEST(Serve, StaticFilesStayInsideTheWebFolder) {
  const fs::path base = scratch_dir("static"), web = base / "web", outside = base / "outside";
  fs::create_directories(web / "assets");
  fs::create_directories(web / "sub");
  fs::create_directories(outside);
  std::ofstream(web / "index.html") << "<!doctype html><title>viewer</title>";
  std::ofstream(web / "app.js") << "console.log(1);";
  std::ofstream(web / "assets" / "index-abc123.js") << "export {};";
  std::ofstream(web / "sub" / "index.html") << "<p>sub</p>";
  std::ofstream(web / "data.bin") << "xyz";
  std::ofstream(web / ".env") << "SECRET=1";
  std::ofstream(outside / "shadow") << "root:secret";
  fs::create_directory_symlink(outside, web / "etcdir");      // a folder that leads out
  fs::create_symlink(outside / "shadow", web / "leak.txt");   // a file that leads out
  fs::create_symlink(web / "app.js", web / "alias.js");       // one that stays inside is fine
  ASSERT_EQ(::mkfifo((web / "pipe.js").c_str(), 0600), 0);    // not a regular file
  serve::ServerOptions o;
  o.web_dir = web.string();
  Running srv(small_service(), Params{}, o);

  Answer a = get(srv.port, "/");
  EXPECT_EQ(a.status, 200);
  EXPECT_EQ(a.field("content-type"), "text/html; charset=utf-8");
  EXPECT_EQ(a.field("cache-control"), "no-cache");
  EXPECT_EQ(a.field("x-content-type-options"), "nosniff");
  EXPECT_EQ(a.field("x-frame-options"), "DENY");
  EXPECT_NE(a.body.find("viewer"), std::string::npos);
  a = get(srv.port, "/app.js");
  EXPECT_EQ(a.status, 200);
  EXPECT_EQ(a.field("content-type"), "text/javascript; charset=utf-8");
  EXPECT_EQ(a.body, "console.log(1);");
  a = get(srv.port, "/assets/index-abc123.js");
  EXPECT_EQ(a.status, 200);
  EXPECT_EQ(a.field("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(get(srv.port, "/sub/").body, "<p>sub</p>");
  EXPECT_EQ(get(srv.port, "/data.bin").field("content-type"), "application/octet-stream");
  EXPECT_EQ(get(srv.port, "/alias.js").status, 200);
  // HEAD: the head with the length, no body
  {
    Conn c(srv.port);
    ASSERT_TRUE(c.send_all(request_text("HEAD", "/app.js")));
    const Answer h = read_answer(c, 10000, true);
    EXPECT_EQ(h.status, 200);
    EXPECT_EQ(h.field("content-length"), "15");
    EXPECT_EQ(h.body, "");
  }
  // a NUL (or any control byte) once served index.html as JavaScript
  for (const char* p : {"/index.html%00.js", "/index.html%0a", "/app.js%7f", "/%2e%2e/outside/shadow", "/sub/%2E%2E/%2E%2E/outside/shadow",
                        "/assets\\..\\..\\outside", "/assets%5c..%5cindex.html", "/.env", "/sub/./index.html", "/%zz"}) {
    a = get(srv.port, p);
    EXPECT_EQ(a.status, 400) << p << " -> " << a.body;
    EXPECT_EQ(a.body.find("root:secret"), std::string::npos) << p;
  }
  // symlinks that lead out of the folder, and what is not a regular file: not found
  for (const char* p : {"/etcdir/shadow", "/leak.txt", "/pipe.js", "/missing.js", "/assets/"}) {
    a = get(srv.port, p);
    EXPECT_EQ(a.status, 404) << p << " -> " << a.body;
    EXPECT_EQ(a.body.find("root:secret"), std::string::npos) << p;
  }
  // a raw "../" (no client sends it unescaped, but a hostile one may)
  {
    Conn c(srv.port);
    ASSERT_TRUE(c.send_all("GET /../outside/shadow HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    const Answer r = read_answer(c);
    EXPECT_EQ(r.status, 400);
    EXPECT_EQ(r.body.find("root:secret"), std::string::npos);
  }
  EXPECT_EQ(get(srv.port, "/api/info").status, 200);
  fs::remove_all(base);
}

TEST(Serve, WithoutAPageTheRootSaysSo) {
  serve::ServerOptions o;
  o.web_dir = (fs::temp_directory_path() / "trg_serve_no_such_dir_x").string();
  Running srv(small_service(), Params{}, o);
  const Answer a = get(srv.port, "/");
  EXPECT_EQ(a.status, 200);
  EXPECT_NE(a.body.find("make web"), std::string::npos);
  EXPECT_EQ(get(srv.port, "/app.js").status, 404);
}

TEST(Serve, AccessLogHasOneLinePerRequestAndAStopLine) {
  serve::ServerOptions o;
  o.token = "log-token-0123456789abcdef";
  Running srv(small_service(), Params{}, o);
  get(srv.port, "/api/info?token=log-token-0123456789abcdef");
  get(srv.port, "/api/graph?max_edges=5&token=log-token-0123456789abcdef");
  call(srv.port, "POST", "/api/plan", "{}", "Authorization: Bearer log-token-0123456789abcdef\r\n");
  get(srv.port, "/api/info");  // 401
  {
    Conn c(srv.port);  // an escape sequence, %-encoded: logged as sent, never decoded
    c.send_all("GET /x%1b[2J HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    read_answer(c);
  }
  srv.stop();
  const std::vector<std::string> lines = srv.log_lines();
  ASSERT_EQ(lines.size(), 6u);
  const std::regex line(R"(127\.0\.0\.1:\d+ (GET|POST) \S+ \d{3} \d+\.\d ms \d+ B)");
  for (std::size_t k = 0; k < 5; ++k) EXPECT_TRUE(std::regex_match(lines[k], line)) << lines[k];
  EXPECT_NE(lines[0].find(" GET /api/info?token=*** 200 "), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find(" GET /api/graph?max_edges=5&token=*** 200 "), std::string::npos) << lines[1];
  EXPECT_NE(lines[2].find(" POST /api/plan 400 "), std::string::npos) << lines[2];
  EXPECT_NE(lines[3].find(" GET /api/info 401 "), std::string::npos) << lines[3];
  EXPECT_NE(lines[4].find(" GET /x%1b[2J 404 "), std::string::npos) << lines[4];
  EXPECT_EQ(lines[4].find('\x1b'), std::string::npos) << lines[4];
  // the byte count is the body's
  const std::regex bytes(R"(.* (\d+) B)");
  std::smatch mt;
  ASSERT_TRUE(std::regex_match(lines[3], mt, bytes));
  EXPECT_GT(std::stoi(mt[1]), 50);
  EXPECT_EQ(lines[5], "stopped after 5 requests");
  EXPECT_EQ(srv.server->requests(), 5u);
}

TEST(Serve, BrokenRequestHeadsGetAnAnswerAndAClose) {
  serve::ServerOptions o;
  o.max_header_bytes = 2048;
  Running srv(small_service(), Params{}, o);
  const auto send_raw = [&](const std::string& raw) {
    Conn c(srv.port);
    c.send_all(raw);
    const Answer a = read_answer(c, 10000);
    EXPECT_TRUE(c.closed_within(5000)) << raw.substr(0, 60);
    return a;
  };
  EXPECT_EQ(send_raw("GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + std::string(4000, 'a') + "\r\n\r\n").status, 431);
  EXPECT_EQ(send_raw("GET /" + std::string(4000, 'a') + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").status, 431);
  EXPECT_EQ(send_raw("GARBAGE\r\n\r\n").status, 400);
  const Answer v2 = send_raw("GET /api/info HTTP/2.0\r\nHost: 127.0.0.1\r\n\r\n");
  EXPECT_EQ(v2.status, 400);
  EXPECT_NE(v2.body.find("version"), std::string::npos) << v2.body;
  EXPECT_EQ(send_raw("POST /api/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: 5\r\n"
                     "Transfer-Encoding: chunked\r\n\r\n")
                .status,
            400);  // both framings: a smuggling attempt
  EXPECT_EQ(send_raw("GET http://evil.example/api/info HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").status, 400);
  EXPECT_EQ(send_raw("POST /api/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nExpect: magic\r\n"
                     "Content-Length: 2\r\n\r\n")
                .status,
            417);
  EXPECT_EQ(get(srv.port, "/api/info").status, 200);
}

// ---- the rules on their own -----------------------------------------------------------------

TEST(ServeRules, HostHeadersAndOrigins) {
  EXPECT_EQ(rules::host_of("LOCALHOST:8080"), "localhost");
  EXPECT_EQ(rules::host_of("localhost."), "localhost");
  EXPECT_EQ(rules::host_of("[::1]:80"), "[::1]");
  EXPECT_EQ(rules::host_of("[0:0::1]"), "[::1]");
  EXPECT_EQ(rules::host_of("127.0.0.1:"), "127.0.0.1");
  EXPECT_EQ(rules::host_of("robot_1.lan"), "robot_1.lan");
  for (const char* bad : {"", ":80", "a:b", "a:1:2", "[::1", "[::1]x", "a b", "a/b", "a@b", "[zz::1]", "a:1234567"})
    EXPECT_FALSE(rules::host_of(bad)) << bad;
  const rules::HostPolicy p("0.0.0.0", {"Robot.Local"});
  EXPECT_TRUE(p.allows("localhost", ""));
  EXPECT_TRUE(p.allows("127.0.0.1", ""));
  EXPECT_TRUE(p.allows("[::1]", ""));
  EXPECT_TRUE(p.allows("robot.local", ""));
  EXPECT_FALSE(p.allows("0.0.0.0", ""));  // a wildcard names no host
  EXPECT_FALSE(p.allows("evil.example", "192.168.1.5"));
  EXPECT_TRUE(p.allows("192.168.1.5", "192.168.1.5"));         // the address the connection came to
  EXPECT_TRUE(p.allows("192.168.1.5", "::ffff:192.168.1.5"));  // on a dual-stack socket
  EXPECT_FALSE(p.allows("192.168.1.6", "192.168.1.5"));
  const rules::HostPolicy v6("::1", {});
  EXPECT_TRUE(v6.allows("[::1]", ""));
  const rules::HostPolicy named("my-robot", {});
  EXPECT_TRUE(named.allows("my-robot", ""));
  EXPECT_EQ(rules::origin_host("http://localhost:5173"), "localhost");
  EXPECT_EQ(rules::origin_host("https://Robot.Local"), "robot.local");
  for (const char* bad : {"null", "file://", "ftp://a", "http://a/b", "http://u@a", "http://"}) EXPECT_FALSE(rules::origin_host(bad)) << bad;
}

TEST(ServeRules, TokensAndQueries) {
  EXPECT_TRUE(rules::tokens_equal("abcdef", "abcdef"));
  EXPECT_FALSE(rules::tokens_equal("abcdef", "abcdeg"));
  EXPECT_FALSE(rules::tokens_equal("abcde", "abcdef"));
  EXPECT_FALSE(rules::tokens_equal("abcdefg", "abcdef"));
  EXPECT_FALSE(rules::tokens_equal("", "abcdef"));
  EXPECT_EQ(rules::token_problem("0123456789abcdef"), "");
  EXPECT_NE(rules::token_problem("0123456789abcde"), "");
  EXPECT_NE(rules::token_problem(std::string("0123456789abcdef\0", 17)), "");
  EXPECT_NE(rules::token_problem("0123456789abcdef&x"), "");
  EXPECT_EQ(rules::query_param("a=1&token=x%2By&b", "token"), "x+y");
  EXPECT_EQ(rules::query_param("a=1&b", "b"), "");
  EXPECT_EQ(rules::query_param("a=1", "token"), std::nullopt);
  EXPECT_EQ(rules::query_param("tokenx=1", "token"), std::nullopt);
  EXPECT_EQ(rules::log_target("/api/info?token=abc&x=1"), "/api/info?token=***&x=1");
  EXPECT_EQ(rules::log_target("/a\x1b[0m\"b"), "/a\\x1b[0m\\x22b");
  EXPECT_EQ(rules::log_target(std::string(300, 'a')).size(), 203u);
}

TEST(ServeRules, StaticPathsAndTypes) {
  std::string why;
  EXPECT_EQ(rules::static_relative_path("/", &why), "");
  EXPECT_EQ(rules::static_relative_path("/assets/index-1.js", &why), "assets/index-1.js");
  EXPECT_EQ(rules::static_relative_path("/a//b%20c.js", &why), "a/b c.js");
  for (const char* bad : {"", "x", "/a/../b", "/..", "/%2e%2E", "/a%00b", "/a%01", "/a\\b", "/a%5Cb", "/.git/config", "/a/%", "/a%g0"})
    EXPECT_FALSE(rules::static_relative_path(bad, &why)) << bad;
  EXPECT_FALSE(rules::static_relative_path("/" + std::string(2000, 'a'), &why));
  EXPECT_STREQ(rules::mime_type("index.HTML"), "text/html; charset=utf-8");
  EXPECT_STREQ(rules::mime_type("a.js"), "text/javascript; charset=utf-8");
  EXPECT_STREQ(rules::mime_type("a.css"), "text/css; charset=utf-8");
  EXPECT_STREQ(rules::mime_type("a.png"), "image/png");
  EXPECT_STREQ(rules::mime_type("a.wasm"), "application/wasm");
  EXPECT_STREQ(rules::mime_type("index.html.exe"), "application/octet-stream");
  EXPECT_STREQ(rules::mime_type("Makefile"), "application/octet-stream");
}

TEST(ServeRules, JsonDepthAndExcerpts) {
  EXPECT_NO_THROW(rules::parse_json(std::string(64, '[') + std::string(64, ']')));
  EXPECT_THROW(rules::parse_json(std::string(65, '[') + std::string(65, ']')), rules::JsonError);
  EXPECT_THROW(rules::parse_json("{\"a\": " + std::string(64, '{') + std::string(64, '}') + "}"), rules::JsonError);
  EXPECT_NO_THROW(rules::parse_json(std::string(3, '[') + std::string(3, ']'), 3));
  EXPECT_THROW(rules::parse_json(std::string(4, '[') + std::string(4, ']'), 3), rules::JsonError);
  try {
    rules::parse_json("[\"" + std::string(100000, 'x') + "\" x]");
    ADD_FAILURE() << "not JSON accepted";
  } catch (const rules::JsonError& e) {
    EXPECT_LT(std::string(e.what()).size(), 200u) << "the parser's message quoted the whole token";
  }
  EXPECT_EQ(rules::excerpt("short"), "short");
  EXPECT_EQ(rules::excerpt(std::string(50, 'a'), 40), std::string(40, 'a') + "...");
  std::string e;
  for (int k = 0; k < 30; ++k) e += "\xc3\xa9";
  const std::string cut = rules::excerpt(e, 41);  // byte 41 is inside a character
  EXPECT_EQ(cut, e.substr(0, 40) + "...");
  EXPECT_EQ(rules::excerpt_json(json::parse(R"({"a": [1, 2, 3]})")), R"({"a":[1,2,3]})");
  const std::string bad_utf8 = rules::dump(json("\xff"));
  EXPECT_EQ(bad_utf8, "\"\xef\xbf\xbd\"");
}

TEST(ServeRules, RandomTokensAreFreshHex) {
  const std::string a = rules::random_token(), b = rules::random_token();
  EXPECT_TRUE(std::regex_match(a, std::regex("[0-9a-f]{32}")));
  EXPECT_NE(a, b);
}
