// The HTTP layer of `trg serve` (cpp-httplib from Debian). Endpoints in docs/viewer.md.
#include "serve/server.hpp"

#include <httplib.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace trg::serve {

using nlohmann::json;

namespace {

/// A request we refuse: the message goes to the client with the status.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& m) : std::runtime_error(m), status(s) {}
};

/// JSON text; bytes that are not UTF-8 (from a request path or body) become U+FFFD instead of
/// throwing, because this runs where an exception would end the server.
std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

// "; charset=utf-8" also keeps cpp-httplib from compressing the answer: Debian's build picks
// brotli at its slowest setting, which takes seconds on a graph that goes over loopback in 70 ms
constexpr const char* kJson = "application/json; charset=utf-8";

void send_json(httplib::Response& res, const std::string& body, int status = 200) {
  res.status = status;
  res.set_content(body, kJson);
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, dump(json{{"error", message}}), status);
}

/// Integer query parameter in [lo, hi], `def` when absent; HttpError 400 otherwise.
int int_param(const httplib::Request& req, const char* name, int def, int lo, int hi) {
  if (!req.has_param(name)) return def;
  const std::string v = req.get_param_value(name);
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno == ERANGE || x < lo || x > hi)
    throw HttpError(400, std::string("query parameter ") + name + " must be an integer in [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "], got '" + v + "'");
  return static_cast<int>(x);
}

/// [x, y] from a JSON field; HttpError 400 naming the field otherwise.
Point2 xy_field(const json& body, const char* name) {
  if (!body.contains(name)) throw HttpError(400, std::string("missing field '") + name + "': expected [x, y] in metres");
  const json& v = body[name];
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
    throw HttpError(400, std::string("field '") + name + "' must be [x, y] (two numbers), got " + dump(v));
  const Point2 p{v[0].get<double>(), v[1].get<double>()};
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) throw HttpError(400, std::string("field '") + name + "' is not finite");
  return p;
}

void append_xyz(std::string& out, const std::vector<Point3>& pts) {
  char buf[96];
  out += '[';
  for (std::size_t k = 0; k < pts.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%s[%.4f,%.4f,%.4f]", k ? "," : "", pts[k].x, pts[k].y, pts[k].z);
    out += buf;
  }
  out += ']';
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  return f;
}

/// run.json and trajectory.csv of a `trg sim --out` directory as one JSON document.
std::string load_sim(const std::string& dir) {
  namespace fs = std::filesystem;
  const fs::path run = fs::path(dir) / "run.json", traj = fs::path(dir) / "trajectory.csv";
  std::ifstream rin(run);
  if (!rin) throw std::runtime_error("sim run '" + dir + "': cannot read " + run.string() + " (is it a trg sim --out directory?)");
  json doc;
  try {
    doc["run"] = json::parse(rin);
  } catch (const json::exception& e) {
    throw std::runtime_error("sim run '" + run.string() + "': not valid JSON: " + e.what());
  }
  std::ifstream tin(traj);
  if (!tin) throw std::runtime_error("sim run '" + dir + "': cannot read " + traj.string());
  std::string line;
  std::getline(tin, line);
  const std::vector<std::string> header = split_csv_line(line);
  json rows = json::array();
  int n = 1;
  while (std::getline(tin, line)) {
    ++n;
    if (line.empty()) continue;
    const std::vector<std::string> f = split_csv_line(line);
    if (f.size() != header.size())
      throw std::runtime_error("sim run '" + traj.string() + "': line " + std::to_string(n) + " has " + std::to_string(f.size()) +
                               " fields, the header " + std::to_string(header.size()));
    json row = json::object();
    for (std::size_t k = 0; k < f.size(); ++k) {
      char* end = nullptr;
      const double v = std::strtod(f[k].c_str(), &end);
      if (end == f[k].c_str() || *end != '\0')
        throw std::runtime_error("sim run '" + traj.string() + "': line " + std::to_string(n) + ": '" + f[k] + "' is not a number");
      row[header[k]] = v;
    }
    rows.push_back(std::move(row));
  }
  doc["trajectory"] = std::move(rows);
  return dump(doc);
}

}  // namespace

struct Server::Impl {
  std::shared_ptr<service::PlanningService> service;
  Params params;
  ServerOptions opt;
  std::string sim_json;  // empty: no sim
  httplib::Server http;

  std::string info() const {
    return service->with_manager([&](const GraphManager& m) {
      const ElevationMap& map = m.map();
      const auto [lo, hi] = map.height_range();
      json p = json::object();
      for_each_param(params, [&](const char* name, const auto& v) { p[name] = v; });
      const double cells = static_cast<double>(map.rows()) * map.cols();
      return dump(json{{"map",
                   {{"file", opt.map_name},
                    {"rows", map.rows()},
                    {"cols", map.cols()},
                    {"resolution", map.resolution()},
                    {"x_min", map.x_min()},
                    {"x_max", map.x_max()},
                    {"y_min", map.y_min()},
                    {"y_max", map.y_max()},
                    {"z_min", std::isfinite(lo) ? json(lo) : json(nullptr)},
                    {"z_max", std::isfinite(hi) ? json(hi) : json(nullptr)},
                    {"known_fraction", cells > 0 ? map.known_count() / cells : 0.0}}},
                  {"graph", {{"nodes", m.graph().node_count()}, {"edges", m.graph().live_edge_count()}, {"source", opt.graph_source}}},
                  {"params", p},
                  {"sim", !sim_json.empty()}});
    });
  }

  std::string terrain(int max_side) const {
    return service->with_manager([&](const GraphManager& m) {
      const ElevationMap& map = m.map();
      const int stride = std::max(1, (std::max(map.rows(), map.cols()) + max_side - 1) / max_side);
      const int rows = (map.rows() + stride - 1) / stride, cols = (map.cols() + stride - 1) / stride;
      std::string out;
      out.reserve(static_cast<std::size_t>(rows) * cols * 8 + 256);
      char buf[128];
      std::snprintf(buf, sizeof buf, "{\"rows\":%d,\"cols\":%d,\"stride\":%d,\"x_min\":%.6f,\"y_max\":%.6f,\"cell\":%.6f,\"heights\":[",
                    rows, cols, stride, map.x_min(), map.y_max(), map.resolution() * stride);
      out += buf;
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) {
          const float z = map.at(r * stride, c * stride);
          if (r || c) out += ',';
          if (std::isfinite(z)) {
            std::snprintf(buf, sizeof buf, "%.3f", z);
            out += buf;
          } else {
            out += "null";
          }
        }
      out += "]}";
      return out;
    });
  }

  std::string graph(int max_edges) const {
    return service->with_manager([&](const GraphManager& m) {
      const Graph& g = m.graph();
      const int live = g.live_edge_count();
      const int step = live > max_edges ? (live + max_edges - 1) / max_edges : 1;
      std::string out;
      out.reserve(static_cast<std::size_t>(g.node_count()) * 40 + static_cast<std::size_t>(live / step) * 24 + 64);
      char buf[128];
      out += "{\"nodes\":[";
      for (int i = 0; i < g.node_count(); ++i) {
        const Node& n = g.node(i);
        std::snprintf(buf, sizeof buf, "%s[%.3f,%.3f,%.3f,%d]", i ? "," : "", n.p.x, n.p.y, n.p.z, static_cast<int>(n.state));
        out += buf;
      }
      out += "],\"edges\":[";
      int k = 0, written = 0;
      for (int e = 0; e < g.edge_count(); ++e) {
        const Edge& ed = g.edge(e);
        if (!ed.alive) continue;
        if (k++ % step) continue;
        std::snprintf(buf, sizeof buf, "%s[%d,%d,%.4f]", written ? "," : "", ed.a, ed.b, ed.w);
        out += buf;
        ++written;
      }
      std::snprintf(buf, sizeof buf, "],\"truncated\":%s,\"edge_stride\":%d}", step > 1 ? "true" : "false", step);
      out += buf;
      return out;
    });
  }

  std::string plan(const std::string& body) const {
    json req;
    try {
      req = json::parse(body);
    } catch (const json::exception& e) {
      throw HttpError(400, std::string("the request body is not JSON: ") + e.what());
    }
    if (!req.is_object()) throw HttpError(400, "the request body must be a JSON object {\"start\": [x, y], \"goal\": [x, y]}");
    const Point2 start = xy_field(req, "start"), goal = xy_field(req, "goal");
    double safety = params.safety_factor;
    if (req.contains("safety")) {
      if (!req["safety"].is_number()) throw HttpError(400, "field 'safety' must be a number (Gamma >= 0)");
      safety = req["safety"].get<double>();
      if (!std::isfinite(safety) || safety < 0.0 || safety > 1e6)
        throw HttpError(400, "field 'safety' (Gamma) must be in [0, 1e6], got " + dump(req["safety"]));
    }
    const auto t0 = std::chrono::steady_clock::now();
    const PlanResult r = service->plan(start, goal, safety);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    json head = {{"status", to_string(r.status)},
                 {"message", r.message},
                 {"safety", safety},
                 {"time_ms", ms},
                 {"metrics",
                  {{"length_m", r.metrics.length},
                   {"normalised_risk", r.metrics.normalised_risk},
                   {"risk_sum", r.metrics.risk_sum},
                   {"direct_distance_m", r.metrics.direct_distance},
                   {"waypoints", r.metrics.nodes},
                   {"expanded", r.expanded}}}};
    std::string out = dump(head);
    out.pop_back();
    out += ",\"path\":";
    append_xyz(out, r.path.points);
    out += ",\"smoothed\":";
    append_xyz(out, r.smoothed);
    out += '}';
    return out;
  }

  /// Runs a handler and turns every failure into a JSON error response.
  template <class F>
  static void guarded(httplib::Response& res, F&& f) {
    try {
      f();
    } catch (const HttpError& e) {
      send_error(res, e.status, e.what());
    } catch (const std::exception& e) {
      send_error(res, 500, std::string("internal error: ") + e.what());
    }
  }

  void routes() {
    // httplib's default also sets SO_REUSEPORT, which would let a second server share the port
    // silently; keep SO_REUSEADDR only (restart while old connections linger in TIME_WAIT)
    http.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof yes);
    });
    http.set_payload_max_length(opt.max_body_bytes);
    // a client that stops sending cannot hold one of the worker threads for long
    http.set_read_timeout(5, 0);
    http.set_write_timeout(5, 0);
    http.set_keep_alive_timeout(2);
    http.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) { guarded(res, [&] { send_json(res, info()); }); });
    http.Get("/api/terrain", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] { send_json(res, terrain(int_param(req, "max_side", 512, 16, 4096))); });
    });
    http.Get("/api/graph", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] { send_json(res, graph(int_param(req, "max_edges", 300000, 1, 50000000))); });
    });
    http.Post("/api/plan", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] { send_json(res, plan(req.body)); });
    });
    http.Get("/api/sim", [this](const httplib::Request&, httplib::Response& res) {
      guarded(res, [&] {
        if (sim_json.empty()) throw HttpError(404, "no simulation run: start trg serve with --sim DIR (a trg sim --out directory)");
        send_json(res, sim_json);
      });
    });
    // wrong methods on API paths get a JSON 405 rather than httplib's empty 404
    for (const char* path : {"/api/info", "/api/terrain", "/api/graph", "/api/sim"})
      http.Post(path, [](const httplib::Request&, httplib::Response& res) { send_error(res, 405, "use GET"); });
    http.Get("/api/plan", [](const httplib::Request&, httplib::Response& res) {
      send_error(res, 405, "use POST with {\"start\": [x, y], \"goal\": [x, y], \"safety\": Gamma}");
    });
    // the page's files uncompressed too (the JS bundle is the big one; see kJson)
    http.set_file_extension_and_mimetype_mapping("js", "application/javascript; charset=utf-8");
    http.set_file_extension_and_mimetype_mapping("mjs", "application/javascript; charset=utf-8");
    http.set_file_extension_and_mimetype_mapping("json", kJson);
    bool have_page = false;
    if (!opt.web_dir.empty()) have_page = http.set_mount_point("/", opt.web_dir);
    if (!have_page) {
      const std::string why = opt.web_dir.empty() ? "no --web directory given" : "'" + opt.web_dir + "' is not a directory";
      http.Get("/", [why](const httplib::Request&, httplib::Response& res) {
        res.set_content("<!doctype html><title>trg serve</title><p>trg serve: the viewer page is not built (" + why +
                            "; run <code>make web</code>). The API is at <code>/api/info</code>.</p>",
                        "text/html");
      });
    }
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      const std::string what = res.status == 404 ? "no such resource: " + req.path
                               : res.status == 413 ? "request body too large"
                                                   : "request failed with HTTP " + std::to_string(res.status);
      send_error(res, res.status, what);
    });
    http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
      std::string what = "unknown";
      try {
        if (ep) std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      send_error(res, 500, "internal error: " + what);
    });
  }
};

Server::Server(std::shared_ptr<service::PlanningService> service, const Params& params, ServerOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (!service) throw std::invalid_argument("trg serve: no planning service");
  impl_->service = std::move(service);
  impl_->params = params;
  impl_->opt = std::move(options);
  if (!impl_->opt.sim_dir.empty()) impl_->sim_json = load_sim(impl_->opt.sim_dir);
  impl_->routes();
}

Server::~Server() { stop(); }

int Server::bind() {
  const ServerOptions& o = impl_->opt;
  if (o.port < 0 || o.port > 65535) throw std::runtime_error("port must be in [0, 65535], got " + std::to_string(o.port));
  if (o.port == 0) {
    port_ = impl_->http.bind_to_any_port(o.host);
    if (port_ <= 0) throw std::runtime_error("cannot listen on " + o.host + " (any port)");
  } else {
    if (!impl_->http.bind_to_port(o.host, o.port))
      throw std::runtime_error("cannot listen on " + o.host + ":" + std::to_string(o.port) + " (in use, or not an address of this machine)");
    port_ = o.port;
  }
  return port_;
}

void Server::listen() {
  if (port_ < 0) bind();
  impl_->http.listen_after_bind();
}

void Server::stop() {
  if (impl_ && impl_->http.is_running()) impl_->http.stop();
}

}  // namespace trg::serve
