// The HTTP layer of `trg serve` (Boost.Beast + Boost.Asio from Debian). Endpoints in
// docs/viewer.md, the rules for what clients send in http_rules.hpp.
//
// Each connection is a Session on its own strand: wait for the first byte (idle deadline), read
// the head (head deadline, size cap), check Host/Origin/token/method/type before reading any
// body, read the body (deadline, size cap for every transfer coding), answer. Light answers
// (info, sim, static files, errors) are made on the I/O thread; plan, graph and terrain on the
// worker pool (graph and terrain one at a time, so that plans always find a free worker when
// there are two), admitted up to max_heavy_requests at a time (503 beyond), and the slot is
// held until the answer is sent, which bounds the memory answers in flight take.
#include "serve/server.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <list>
#include <unordered_map>
#include <array>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <variant>

#include "serve/http_rules.hpp"
#include "serve/traverse_replay.hpp"
#include "sim/record.hpp"
#include "trg/render.hpp"
#include "path_risk_json.hpp"
#include "trg/zones_io.hpp"

namespace trg::serve {

using nlohmann::json;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using rules::dump;
using rules::excerpt;

namespace {

/// A request we refuse: the message goes to the client with the status.
struct HttpError : std::runtime_error {
  http::status status;
  HttpError(http::status s, const std::string& m) : std::runtime_error(m), status(s) {}
};

constexpr const char* kJson = "application/json; charset=utf-8";
constexpr int kMaxEdgesPerAnswer = 1000000;
constexpr int kMaxNodesPerAnswer = 1000000;
constexpr int kMaxTerrainSide = 2048;
constexpr int kJsonDepth = 64;

/// What a handler answers: status, body, type and any extra header fields.
struct Reply {
  http::status status = http::status::ok;
  std::string body;
  std::string type = kJson;
  std::vector<std::pair<http::field, std::string>> fields;
  std::vector<std::pair<std::string, std::string>> extra;  ///< fields without a Beast name
  bool close = false;  ///< close the connection after this answer
};

Reply json_reply(std::string body) {
  Reply r;
  r.body = std::move(body);
  return r;
}

Reply error_reply(http::status s, const std::string& message) {
  Reply r;
  r.status = s;
  r.body = dump(json{{"error", message}});
  return r;
}

/// The query part of a target ("" when none) and the path before it.
std::pair<std::string_view, std::string_view> split_target(std::string_view target) {
  const std::size_t q = target.find('?');
  if (q == std::string_view::npos) return {target, {}};
  return {target.substr(0, q), target.substr(q + 1)};
}

/// Integer query parameter in [lo, hi], `def` when absent; HttpError 400 otherwise.
long long int_param(std::string_view query, const char* name, long long def, long long lo, long long hi, bool* given = nullptr) {
  const std::optional<std::string> v = rules::query_param(query, name);
  if (given) *given = v.has_value();
  if (!v) return def;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v->c_str(), &end, 10);
  if (v->empty() || *end != '\0' || errno == ERANGE || x < lo || x > hi)
    throw HttpError(http::status::bad_request, std::string("query parameter ") + name + " must be an integer in [" + std::to_string(lo) +
                                                   ", " + std::to_string(hi) + "], got '" + excerpt(*v) + "'");
  return x;
}

/// [x, y] from a JSON field; HttpError 400 naming the field otherwise.
Point2 xy_field(const json& body, const char* name) {
  if (!body.contains(name)) throw HttpError(http::status::bad_request, std::string("missing field '") + name + "': expected [x, y] in metres");
  const json& v = body[name];
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
    throw HttpError(http::status::bad_request, std::string("field '") + name + "' must be [x, y] (two numbers), got " + rules::excerpt_json(v));
  const Point2 p{v[0].get<double>(), v[1].get<double>()};
  if (!std::isfinite(p.x) || !std::isfinite(p.y))
    throw HttpError(http::status::bad_request, std::string("field '") + name + "' is not finite");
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

/// run.json and trajectory.csv of a `trg sim --out` directory as one JSON document {"run",
/// "trajectory"}: read within the record's limits (no FIFO waited on) and checked by the record's
/// reader (sim/record.hpp), which shares its field names with the writer.
std::string load_sim(const std::string& dir) {
  namespace fs = std::filesystem;
  const std::string hint = "is it a trg sim --out directory?";
  const sim::SimRecordLimits lim;
  const std::string run = read_bounded("sim run", fs::path(dir) / "run.json", lim.max_run_bytes, hint);
  const std::string csv = read_bounded("sim run", fs::path(dir) / "trajectory.csv", lim.max_csv_bytes, hint);
  const sim::SimRecord rec = sim::parse_sim_record(run, csv, dir, lim);
  return dump(json{{"run", sim::sim_record_json(rec)}, {"trajectory", sim::sim_trajectory_json(rec)}});
}

/// "application/json" with any parameters, case-insensitively.
bool is_json_type(std::string_view ct) {
  const std::size_t semi = ct.find(';');
  std::string_view t = ct.substr(0, semi);
  while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.remove_suffix(1);
  while (!t.empty() && (t.front() == ' ' || t.front() == '\t')) t.remove_prefix(1);
  return beast::iequals(t, "application/json");
}

enum class Route { Info, Terrain, Graph, Plan, Sim, Traverse, Tile, Zones, Static, NotFound };

// ---- graph tiles (level of detail for big graphs) ----------------------------------------------
// Level z splits the square of side `side` whose north-west corner is the map's into 2^z x 2^z
// tiles of kTilePx pixels; tile (x, y) counts columns from the west and rows from the north.
constexpr int kTilePx = 256;
constexpr int kMaxTileZoom = 16;
/// The viewer's colours: white at w = 0 to red at w = 1, as its edge lines (render_png turns
/// fully red at 0.5 instead).
render::TileOptions tile_options() {
  render::TileOptions o;
  o.w_full_red = 1.0;
  return o;
}

struct TileScheme {
  double x0 = 0, y1 = 0, side = 1;  // the square: [x0, x0 + side] x [y1 - side, y1]
  int max_zoom = 0;
  Box box(int z, int x, int y) const {
    const double ts = side / static_cast<double>(1u << z);
    return {x0 + x * ts, y1 - (y + 1) * ts, x0 + (x + 1) * ts, y1 - y * ts};
  }
};

/// The scheme of a map: the deepest level is the first whose pixels are at most half a cell.
TileScheme tile_scheme(const ElevationMap& map) {
  TileScheme t;
  t.x0 = map.x_min();
  t.y1 = map.y_max();
  t.side = std::max({map.x_max() - map.x_min(), map.y_max() - map.y_min(), 1e-3});
  while (t.max_zoom < kMaxTileZoom && t.side / (static_cast<double>(1u << t.max_zoom) * kTilePx) > 0.5 * map.resolution()) ++t.max_zoom;
  return t;
}

/// z, x, y of "/api/tiles/Z/X/Y.png"; HttpError 400 naming what is wrong otherwise.
std::array<int, 3> parse_tile_path(std::string_view path, int max_zoom) {
  std::string_view rest = path.substr(std::string_view("/api/tiles/").size());
  const auto bad = [&](const std::string& why) {
    return HttpError(http::status::bad_request, "tile '" + excerpt(path) + "': " + why + " (GET /api/tiles/Z/X/Y.png, Z in 0.." +
                                                    std::to_string(max_zoom) + ", X and Y in 0..2^Z - 1)");
  };
  if (rest.size() < 4 || rest.substr(rest.size() - 4) != ".png") throw bad("the name must end in .png");
  rest.remove_suffix(4);
  std::array<int, 3> v{};
  for (int k = 0; k < 3; ++k) {
    const std::size_t slash = rest.find('/');
    const std::string_view f = k < 2 ? rest.substr(0, slash) : rest;
    if ((k < 2 && slash == std::string_view::npos) || f.empty() || f.size() > 6 ||
        !std::all_of(f.begin(), f.end(), [](char c) { return c >= '0' && c <= '9'; }))
      throw bad("Z, X and Y must be whole numbers");
    v[k] = std::stoi(std::string(f));
    if (k < 2) rest.remove_prefix(slash + 1);
  }
  if (v[0] > max_zoom) throw bad("zoom " + std::to_string(v[0]) + " is beyond this map's deepest level");
  const int n = 1 << v[0];
  if (v[1] >= n || v[2] >= n) throw bad("X and Y must be below " + std::to_string(n) + " at zoom " + std::to_string(v[0]));
  return v;
}

/// PNG tiles of one graph revision, least recently used dropped past a byte budget.
class TileCache {
 public:
  explicit TileCache(std::size_t max_bytes) : max_bytes_(max_bytes) {}
  std::shared_ptr<const std::string> get(std::uint64_t lineage, std::uint64_t rev, std::uint64_t key) {
    std::lock_guard lock(m_);
    if (!same(lineage, rev)) return nullptr;
    const auto it = index_.find(key);
    if (it == index_.end()) return nullptr;
    lru_.splice(lru_.begin(), lru_, it->second);
    return it->second->second;
  }
  void put(std::uint64_t lineage, std::uint64_t rev, std::uint64_t key, std::shared_ptr<const std::string> png) {
    std::lock_guard lock(m_);
    if (!same(lineage, rev)) {  // another revision: the old tiles are of no use
      lru_.clear();
      index_.clear();
      bytes_ = 0;
      lineage_ = lineage;
      rev_ = rev;
    }
    if (png->size() > max_bytes_ || index_.count(key)) return;
    bytes_ += png->size();
    lru_.emplace_front(key, std::move(png));
    index_[key] = lru_.begin();
    while (bytes_ > max_bytes_) {
      bytes_ -= lru_.back().second->size();
      index_.erase(lru_.back().first);
      lru_.pop_back();
    }
  }

 private:
  bool same(std::uint64_t lineage, std::uint64_t rev) const { return lineage == lineage_ && rev == rev_; }
  std::mutex m_;
  std::size_t max_bytes_, bytes_ = 0;
  std::uint64_t lineage_ = ~0ull, rev_ = ~0ull;
  std::list<std::pair<std::uint64_t, std::shared_ptr<const std::string>>> lru_;
  std::unordered_map<std::uint64_t, decltype(lru_)::iterator> index_;
};

std::uint64_t tile_key(const std::array<int, 3>& t) {
  return (static_cast<std::uint64_t>(t[0]) << 48) | (static_cast<std::uint64_t>(t[1]) << 24) | static_cast<std::uint64_t>(t[2]);
}

Reply tile_reply(std::shared_ptr<const std::string> png, std::uint64_t rev, bool hit) {
  Reply r;
  r.body = *png;
  r.type = "image/png";
  r.extra.emplace_back("X-Graph-Revision", std::to_string(rev));
  r.extra.emplace_back("X-Tile-Cache", hit ? "hit" : "miss");
  return r;
}

}  // namespace

struct Server::Impl {
  struct Session;  // one connection (below)
  std::shared_ptr<service::PlanningService> service;
  Params params;
  ServerOptions opt;
  std::string sim_json;  // empty: no sim
  std::optional<TraverseReplay> traverse;  // --traverse: checked at start, never changed
  TileScheme tiles;
  std::unique_ptr<TileCache> tile_cache;
  std::string web_root;  // canonical web directory; empty: none
  std::string no_page_why;
  rules::HostPolicy hosts{"127.0.0.1", {}};
  std::string token;
  bool is_loopback = true;

  asio::io_context ioc;
  tcp::acceptor acceptor{ioc};
  asio::steady_timer accept_retry{ioc};
  std::optional<asio::thread_pool> pool;  // after ioc: destroyed (joined) first
  // graph and terrain answers one at a time on the pool, so that with two workers or more one is
  // always free for plans (a plan beside big answers waits for plans only)
  std::optional<asio::strand<asio::thread_pool::executor_type>> big_lane;

  std::mutex sessions_mutex;
  std::list<std::weak_ptr<Session>> sessions;
  std::atomic<int> connections{0};
  std::atomic<int> rejecting{0};  // connections turned away, being answered 503
  std::atomic<int> heavy{0};
  std::atomic<std::uint64_t> requests{0};
  std::atomic<bool> stopping{false};
  std::atomic<bool> listened{false};

  std::mutex info_mutex;
  std::uint64_t info_revision = ~std::uint64_t{0};
  std::string info_json;

  void log(const std::string& line) {
    if (opt.log) {
      opt.log(line);
    } else {
      const std::string l = line + "\n";
      std::fwrite(l.data(), 1, l.size(), stderr);  // one call: lines from several threads do not mix
    }
  }

  std::string info() {
    const std::uint64_t rev = service->with_manager([](const GraphManager& m) { return m.graph().revision(); });
    std::lock_guard lock(info_mutex);
    if (rev == info_revision) return info_json;
    info_json = service->with_manager([&](const GraphManager& m) {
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
                       {"graph", {{"nodes", m.graph().node_count()}, {"edges", m.graph().live_edge_count()}, {"source", opt.graph_source},
                                  {"revision", m.graph().revision()}}},
                       {"tiles", {{"url", "api/tiles/{z}/{x}/{y}.png"}, {"size_px", kTilePx}, {"max_zoom", tiles.max_zoom},
                                  {"x_min", tiles.x0}, {"y_max", tiles.y1}, {"side", tiles.side}}},
                       {"params", p},
                       {"sim", !sim_json.empty()},
                       {"traverse", traverse.has_value()}});
    });
    info_revision = rev;
    return info_json;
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

  struct GraphQuery {
    bool paged = false;     // offset/limit given: a page of the live edges, not a subsample
    long long max_edges = 300000, offset = 0, limit = kMaxEdgesPerAnswer;
    long long node_offset = 0, node_limit = kMaxNodesPerAnswer;
    std::optional<Box> box;  // box=x0,y0,x1,y1: the edges with an end in it, their nodes only
  };

  /// "x0,y0,x1,y1" (finite, x0 < x1, y0 < y1); HttpError 400 otherwise.
  static Box box_param(const std::string& v) {
    double b[4];
    std::size_t at = 0;
    for (int k = 0; k < 4; ++k) {
      const std::size_t end = k < 3 ? v.find(',', at) : v.size();
      const std::string f = end == std::string::npos ? std::string() : v.substr(at, end - at);
      char* e = nullptr;
      b[k] = std::strtod(f.c_str(), &e);
      if (f.empty() || *e != '\0' || !std::isfinite(b[k]) || std::abs(b[k]) > 1e9)
        throw HttpError(http::status::bad_request, "query parameter box must be x0,y0,x1,y1 (four finite numbers in metres), got '" + excerpt(v) + "'");
      at = end + 1;
    }
    if (at <= v.size()) throw HttpError(http::status::bad_request, "query parameter box has more than four numbers: '" + excerpt(v) + "'");
    if (!(b[0] < b[2]) || !(b[1] < b[3])) throw HttpError(http::status::bad_request, "query parameter box needs x0 < x1 and y0 < y1, got '" + excerpt(v) + "'");
    return {b[0], b[1], b[2], b[3]};
  }

  static GraphQuery graph_query(std::string_view q) {
    GraphQuery g;
    bool has_max = false, has_offset = false, has_limit = false;
    g.max_edges = int_param(q, "max_edges", 300000, 1, kMaxEdgesPerAnswer, &has_max);
    g.offset = int_param(q, "offset", 0, 0, INT_MAX, &has_offset);
    g.limit = int_param(q, "limit", kMaxEdgesPerAnswer, 1, kMaxEdgesPerAnswer, &has_limit);
    g.node_offset = int_param(q, "node_offset", 0, 0, INT_MAX);
    g.node_limit = int_param(q, "node_limit", kMaxNodesPerAnswer, 0, kMaxNodesPerAnswer);
    g.paged = has_offset || has_limit;
    if (const std::optional<std::string> b = rules::query_param(q, "box")) {
      if (g.paged) throw HttpError(http::status::bad_request, "give either box (the edges in a box) or offset/limit, not both");
      g.box = box_param(*b);
    }
    if (g.paged && has_max)
      throw HttpError(http::status::bad_request, "give either max_edges (a subsample) or offset/limit (a page of the edges), not both");
    return g;
  }

  /// The live edges with an end in q.box (at most q.max_edges of them, in the order found) and
  /// the nodes they join; i, j index this answer's node list.
  std::string graph_box(const GraphQuery& q) const {
    return service->with_manager([&](const GraphManager& m) {
      const Graph& g = m.graph();
      const Box& b = *q.box;
      std::unordered_map<int, int> local;
      std::vector<int> nodes;
      const auto id = [&](int n) {
        const auto [it, fresh] = local.emplace(n, static_cast<int>(nodes.size()));
        if (fresh) nodes.push_back(n);
        return it->second;
      };
      std::string edges;
      char buf[160];
      long long in_box = 0, written = 0, nodes_in_box = 0;
      g.for_each_node_in_box(b.x0, b.y0, b.x1, b.y1, [&](int n) {
        ++nodes_in_box;
        g.for_each_edge(n, [&](int e, int other) {
          const Edge& ed = g.edge(e);
          if (!ed.alive) return;
          const Point3& o = g.node(other).p;
          if (b.contains({o.x, o.y}) && other < n) return;  // both ends inside: once
          ++in_box;
          if (written >= q.max_edges) return;
          const int i = id(n), j = id(other);
          std::snprintf(buf, sizeof buf, "%s[%d,%d,%.4f]", written ? "," : "", i, j, ed.w);
          edges += buf;
          ++written;
        });
        if (written < q.max_edges) id(n);  // nodes without edges too, while there is room
      });
      std::string out = "{\"nodes\":[";
      out.reserve(nodes.size() * 40 + edges.size() + 256);
      for (std::size_t k = 0; k < nodes.size(); ++k) {
        const Node& n = g.node(nodes[k]);
        std::snprintf(buf, sizeof buf, "%s[%.3f,%.3f,%.3f,%d]", k ? "," : "", n.p.x, n.p.y, n.p.z, static_cast<int>(n.state));
        out += buf;
      }
      out += "],\"edges\":[" + edges;
      std::snprintf(buf, sizeof buf, "],\"truncated\":%s,\"box\":[%.6f,%.6f,%.6f,%.6f],\"edges_in_box\":%lld,\"nodes_in_box\":%lld,",
                    written < in_box ? "true" : "false", b.x0, b.y0, b.x1, b.y1, in_box, nodes_in_box);
      out += buf;
      std::snprintf(buf, sizeof buf, "\"edges_total\":%lld,\"nodes_total\":%d,\"revision\":%llu}", static_cast<long long>(g.live_edge_count()),
                    g.node_count(), static_cast<unsigned long long>(g.revision()));
      out += buf;
      return out;
    });
  }

  std::string graph(const GraphQuery& q) const {
    if (q.box) return graph_box(q);
    return service->with_manager([&](const GraphManager& m) {
      const Graph& g = m.graph();
      const long long live = g.live_edge_count(), nodes = g.node_count();
      long long step = 1, first = 0, count = live;  // live edges first, first + step, ... (count of them)
      if (q.paged) {
        first = std::min(q.offset, live);
        count = std::min(q.limit, live - first);
      } else if (live > q.max_edges) {
        step = (live + q.max_edges - 1) / q.max_edges;
        count = (live + step - 1) / step;
      }
      const long long n0 = std::min(q.node_offset, nodes), n1 = std::min(nodes, n0 + q.node_limit);
      std::string out;
      out.reserve(static_cast<std::size_t>(n1 - n0) * 40 + static_cast<std::size_t>(count) * 24 + 256);
      char buf[160];
      out += "{\"nodes\":[";
      for (long long i = n0; i < n1; ++i) {
        const Node& n = g.node(static_cast<int>(i));
        std::snprintf(buf, sizeof buf, "%s[%.3f,%.3f,%.3f,%d]", i > n0 ? "," : "", n.p.x, n.p.y, n.p.z, static_cast<int>(n.state));
        out += buf;
      }
      out += "],\"edges\":[";
      long long k = 0, written = 0;
      for (int e = 0; e < g.edge_count() && written < count; ++e) {
        const Edge& ed = g.edge(e);
        if (!ed.alive) continue;
        const long long idx = k++;
        if (idx < first || (idx - first) % step) continue;
        std::snprintf(buf, sizeof buf, "%s[%d,%d,%.4f]", written ? "," : "", ed.a, ed.b, ed.w);
        out += buf;
        ++written;
      }
      const long long next_edge = first + written * step;
      const bool more_edges = q.paged && next_edge < live;
      const bool more_nodes = n1 < nodes;
      const std::string next_offset = more_edges ? std::to_string(next_edge) : "null";
      const std::string next_node = more_nodes ? std::to_string(n1) : "null";
      std::snprintf(buf, sizeof buf, "],\"truncated\":%s,\"edge_stride\":%lld,\"edges_total\":%lld,\"offset\":%lld,\"next_offset\":%s,",
                    (step > 1 || more_edges || first > 0) ? "true" : "false", step, live, first, next_offset.c_str());
      out += buf;
      std::snprintf(buf, sizeof buf, "\"nodes_total\":%lld,\"node_offset\":%lld,\"next_node_offset\":%s}", nodes, n0, next_node.c_str());
      out += buf;
      return out;
    });
  }

  /// One tile of the current graph (cached per revision).
  Reply tile(const std::array<int, 3>& t) {
    const std::uint64_t key = tile_key(t);
    return service->with_manager([&](const GraphManager& m) {
      const Graph& g = m.graph();
      if (auto png = tile_cache->get(g.lineage(), g.revision(), key)) return tile_reply(png, g.revision(), true);
      auto png = std::make_shared<const std::string>(render::graph_tile_png(g, tiles.box(t[0], t[1], t[2]), kTilePx, kTilePx, tile_options()));
      tile_cache->put(g.lineage(), g.revision(), key, png);
      return tile_reply(png, g.revision(), false);
    });
  }

  /// The cached tile of the current revision, or nullptr (then it is made on the pool).
  std::shared_ptr<const std::string> cached_tile(const std::array<int, 3>& t, std::uint64_t* rev) {
    return service->with_manager([&](const GraphManager& m) {
      *rev = m.graph().revision();
      return tile_cache->get(m.graph().lineage(), *rev, tile_key(t));
    });
  }

  std::string plan(const std::string& body) const {
    json req;
    try {
      req = rules::parse_json(body, kJsonDepth);
    } catch (const rules::JsonError& e) {
      throw HttpError(http::status::bad_request, std::string("the request body is not JSON: ") + e.what());
    }
    if (!req.is_object())
      throw HttpError(http::status::bad_request, "the request body must be a JSON object {\"start\": [x, y], \"goal\": [x, y]}");
    const Point2 start = xy_field(req, "start"), goal = xy_field(req, "goal");
    double safety = params.safety_factor;
    if (req.contains("safety")) {
      if (!req["safety"].is_number()) throw HttpError(http::status::bad_request, "field 'safety' must be a number (Gamma >= 0), got " + rules::excerpt_json(req["safety"]));
      safety = req["safety"].get<double>();
      if (!std::isfinite(safety) || safety < 0.0 || safety > 1e6)
        throw HttpError(http::status::bad_request, "field 'safety' (Gamma) must be in [0, 1e6], got " + rules::excerpt_json(req["safety"]));
    }
    const auto t0 = Clock::now();
    const PlanResult r = service->plan(start, goal, safety);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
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
    // per segment of the path its risk and the zone it crosses, per point the stability margin (issue 16)
    head["segments"] = segments_json(r.risk);
    head["node_margin"] = margins_json(r.risk);
    std::string out = dump(head);
    out.pop_back();
    out += ",\"path\":";
    append_xyz(out, r.path.points);
    out += ",\"smoothed\":";
    append_xyz(out, r.smoothed);
    out += '}';
    return out;
  }

  // ---- zones (issue 16): GET/POST/DELETE /api/zones ------------------------------------------
  struct ZoneEntry {
    ZoneKind kind = ZoneKind::KeepOut;
    double factor = 0.0;
    json geometry;       // map metres, as given (null: not shown, e.g. a raster mask)
    std::string source;  // "api" or the start file
  };
  std::mutex zones_mutex;           // serialises zone changes (held while they are rasterised and set)
  bool start_in_force = true;       // the start files' zones (opt.start_mask) are part of the zones
  std::vector<ZoneEntry> start_entries;
  std::vector<ZoneEntry> posted;    // added through the API
  std::size_t posted_vertices = 0;
  std::mutex zones_json_mutex;      // guards zones_json (GET answers without waiting for a change)
  std::string zones_json;

  static std::size_t count_vertices(const json& coords, int depth) {
    if (!coords.is_array()) return 0;
    if (depth == 0) return 1;
    std::size_t n = 0;
    for (const json& c : coords) n += count_vertices(c, depth - 1);
    return n;
  }

  /// The zones' FeatureCollection now (call with zones_mutex held).
  std::string zones_collection() const {
    json features = json::array();
    const auto add = [&](const ZoneEntry& z) {
      json props = {{"kind", to_string(z.kind)}, {"source", z.source}};
      if (z.kind == ZoneKind::Avoid) props["factor"] = z.factor;
      features.push_back({{"type", "Feature"}, {"geometry", z.geometry}, {"properties", std::move(props)}});
    };
    if (start_in_force)
      for (const ZoneEntry& z : start_entries) add(z);
    for (const ZoneEntry& z : posted) add(z);
    return dump(json{{"type", "FeatureCollection"}, {"frame", "map"}, {"cells", cells_json(in_force)}, {"features", std::move(features)}});
  }
  /// The mask in force: the start files' (while in force) and every API zone drawn on it. A
  /// change draws only what it adds (zones only ever add marks), see change_zones.
  ZoneMask in_force;

  static json cells_json(const ZoneMask& m) {
    return {{"keep_out", m.keep_out_cells()}, {"allowed", m.allowed_cells()}, {"avoid", m.avoid_cells()}};
  }

  void init_zones() {
    in_force = opt.start_mask;
    for (const ServerOptions::StartZone& f : opt.start_zones) {
      ZoneEntry e{f.kind, f.factor, nullptr, f.file};
      // a GeoJSON file in map metres: its polygons as given (bounded as the zone loader bounds it)
      std::error_code ec;
      const auto size = std::filesystem::file_size(f.file, ec);
      if (f.map_frame && !ec && size <= opt.max_body_bytes * 16) {
        std::ifstream in(f.file, std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        try {
          const json doc = rules::parse_json(ss.str(), kJsonDepth);
          json geoms = json::array();
          const auto take = [&](const json& g) {
            if (g.is_object() && g.contains("type") && (g["type"] == "Polygon" || g["type"] == "MultiPolygon")) geoms.push_back(g);
          };
          if (doc.is_object() && doc.value("type", "") == "FeatureCollection" && doc.contains("features") && doc["features"].is_array()) {
            for (const json& ft : doc["features"])
              if (ft.is_object() && ft.contains("geometry")) take(ft["geometry"]);
          } else if (doc.is_object() && doc.value("type", "") == "Feature" && doc.contains("geometry")) {
            take(doc["geometry"]);
          } else {
            take(doc);
          }
          if (geoms.size() == 1) e.geometry = geoms[0];
          else if (!geoms.empty()) e.geometry = {{"type", "GeometryCollection"}, {"geometries", geoms}};
        } catch (const rules::JsonError&) {
          // not JSON (a Shapefile, GeoPackage or raster): shown without geometry
        }
      }
      start_entries.push_back(std::move(e));
    }
    zones_json = zones_collection();
  }

  std::string zones_answer() {
    std::lock_guard lock(zones_json_mutex);
    return zones_json;
  }

  static ZoneKind zone_kind(const json& v, const std::string& where) {
    if (!v.is_string()) throw HttpError(http::status::bad_request, where + ": 'kind' must be keep_out, allowed or avoid, got " + rules::excerpt_json(v));
    const std::string k = v.get<std::string>();
    if (k == "keep_out") return ZoneKind::KeepOut;
    if (k == "allowed") return ZoneKind::Allowed;
    if (k == "avoid") return ZoneKind::Avoid;
    throw HttpError(http::status::bad_request, where + ": unknown zone kind '" + excerpt(k) + "' (keep_out, allowed or avoid)");
  }

  /// The zones of a POST body: a Polygon/MultiPolygon, a Feature or a FeatureCollection in map
  /// metres; kind and factor from each feature's properties, else from ?kind=&factor=.
  std::vector<ZoneEntry> parse_zones(const std::string& body, std::string_view query, std::size_t* vertices) const {
    json doc;
    try {
      doc = rules::parse_json(body, kJsonDepth);
    } catch (const rules::JsonError& e) {
      throw HttpError(http::status::bad_request, std::string("the request body is not JSON: ") + e.what());
    }
    if (!doc.is_object() || !doc.contains("type") || !doc["type"].is_string())
      throw HttpError(http::status::bad_request, "the request body must be a GeoJSON Polygon, MultiPolygon, Feature or FeatureCollection (map metres)");
    json q_kind = nullptr, q_factor = nullptr;
    if (const auto k = rules::query_param(query, "kind")) q_kind = *k;
    if (const auto f = rules::query_param(query, "factor")) {
      char* end = nullptr;
      const double v = std::strtod(f->c_str(), &end);
      if (f->empty() || *end != '\0') throw HttpError(http::status::bad_request, "query parameter 'factor' must be a number, got '" + excerpt(*f) + "'");
      q_factor = v;
    }
    std::vector<std::pair<const json*, const json*>> items;  // geometry, properties (or nullptr)
    const std::string type = doc["type"].get<std::string>();
    if (type == "FeatureCollection") {
      if (!doc.contains("features") || !doc["features"].is_array())
        throw HttpError(http::status::bad_request, "a FeatureCollection needs a 'features' array");
      if (doc["features"].size() > opt.max_zone_features)
        throw HttpError(http::status::bad_request, std::to_string(doc["features"].size()) + " features, more than the " +
                                                       std::to_string(opt.max_zone_features) + " one request may hold");
      for (const json& f : doc["features"]) {
        if (!f.is_object() || f.value("type", json("")) != "Feature" || !f.contains("geometry"))
          throw HttpError(http::status::bad_request, "feature " + std::to_string(items.size()) + " is not a GeoJSON Feature with a geometry");
        items.emplace_back(&f["geometry"], f.contains("properties") ? &f["properties"] : nullptr);
      }
    } else if (type == "Feature") {
      if (!doc.contains("geometry")) throw HttpError(http::status::bad_request, "the Feature has no 'geometry'");
      items.emplace_back(&doc["geometry"], doc.contains("properties") ? &doc["properties"] : nullptr);
    } else {
      items.emplace_back(&doc, nullptr);
    }
    if (items.empty()) throw HttpError(http::status::bad_request, "the FeatureCollection holds no feature");
    std::vector<ZoneEntry> out;
    *vertices = 0;
    for (std::size_t i = 0; i < items.size(); ++i) {
      const std::string where = items.size() == 1 && type != "FeatureCollection" ? std::string("the zone") : "feature " + std::to_string(i);
      const json& g = *items[i].first;
      const json* props = items[i].second && items[i].second->is_object() ? items[i].second : nullptr;
      if (!g.is_object() || !g.contains("type") || !(g["type"] == "Polygon" || g["type"] == "MultiPolygon"))
        throw HttpError(http::status::bad_request, where + ": the geometry must be a Polygon or MultiPolygon, got " +
                                                       rules::excerpt_json(g.is_object() && g.contains("type") ? g["type"] : g));
      if (!g.contains("coordinates") || !g["coordinates"].is_array())
        throw HttpError(http::status::bad_request, where + ": invalid polygon: no 'coordinates' array");
      *vertices += count_vertices(g["coordinates"], g["type"] == "Polygon" ? 2 : 3);
      if (*vertices > opt.max_zone_vertices)
        throw HttpError(http::status::bad_request, "more than " + std::to_string(opt.max_zone_vertices) + " vertices in one request");
      const json kind_v = props && props->contains("kind") ? (*props)["kind"] : q_kind;
      if (kind_v.is_null()) throw HttpError(http::status::bad_request, where + ": no zone kind (properties.kind or ?kind=keep_out|allowed|avoid)");
      ZoneEntry e{zone_kind(kind_v, where), 0.0, g, "api"};
      const json factor_v = props && props->contains("factor") ? (*props)["factor"] : q_factor;
      if (e.kind == ZoneKind::Avoid) {
        if (!factor_v.is_number()) throw HttpError(http::status::bad_request, where + ": an avoid zone needs a numeric 'factor' in (0, 1e6], got " + rules::excerpt_json(factor_v));
        e.factor = factor_v.get<double>();
        if (!std::isfinite(e.factor) || !(e.factor > 0.0) || e.factor > io::kMaxAvoidFactor)
          throw HttpError(http::status::bad_request, where + ": avoid factor out of range: " + rules::excerpt_json(factor_v) + " (it must lie in (0, 1e6])");
      }
      out.push_back(std::move(e));
    }
    return out;
  }

  /// Rasterises `zones` onto a mask on the map's grid (from `base` when given); HttpError 400
  /// naming the zone when one is refused (invalid polygon, off the map).
  ZoneMask rasterise(const std::vector<ZoneEntry>& zones, const ZoneMask* base) {
    return service->with_manager([&](const GraphManager& m) {
      ZoneMask mask = base && base->rows() > 0 ? *base : ZoneMask(m.map());
      io::ZoneLoadOptions o;
      o.frame = io::ZoneFrame::Map;
      o.limits.max_file_bytes = opt.max_body_bytes;
      o.limits.max_features = opt.max_zone_features;
      o.limits.max_vertices = opt.max_zone_vertices;
      for (std::size_t i = 0; i < zones.size(); ++i) {
        try {
          io::add_zone_geojson(mask, m.map(), io::Crs{}, dump(zones[i].geometry), zones[i].kind, zones[i].factor,
                               "feature " + std::to_string(i), o);
        } catch (const io::IoError& e) {
          throw HttpError(http::status::bad_request, e.what());
        }
      }
      return mask;
    });
  }

  /// POST (add or replace) and DELETE: the new zones put in force, with what they changed.
  std::string change_zones(const std::string* body, std::string_view query) {
    bool replace = body == nullptr;
    if (body) {
      const std::string mode = rules::query_param(query, "mode").value_or("add");
      if (mode != "add" && mode != "replace")
        throw HttpError(http::status::bad_request, "query parameter 'mode' must be add or replace, got '" + excerpt(mode) + "'");
      replace = mode == "replace";
    }
    std::lock_guard lock(zones_mutex);
    std::vector<ZoneEntry> incoming;
    std::size_t vertices = 0;
    if (body) incoming = parse_zones(*body, query, &vertices);
    if (!replace && (posted.size() + incoming.size() > opt.max_zone_features || posted_vertices + vertices > opt.max_zone_vertices))
      throw HttpError(http::status::bad_request, "too many zones: at most " + std::to_string(opt.max_zone_features) + " features and " +
                                                     std::to_string(opt.max_zone_vertices) + " vertices in force from the API (replace or delete some)");
    const bool keep_start = start_in_force && !replace;
    // zones only ever add marks (ZoneMask::mark sets flags and keeps the largest avoid factor, in
    // any order), so an add draws only the new zones onto the mask in force; replace and delete
    // start from no zones (the start files' too)
    ZoneMask mask = rasterise(incoming, replace ? nullptr : &in_force);
    const std::uint64_t rev0 = service->info().revision;
    const UpdateStats st = service->set_zones(mask);
    const service::GraphInfo gi = service->info();
    if (replace) posted.clear();
    posted.insert(posted.end(), std::make_move_iterator(incoming.begin()), std::make_move_iterator(incoming.end()));
    posted_vertices = replace ? vertices : posted_vertices + vertices;
    start_in_force = keep_start;
    in_force = std::move(mask);
    {
      std::lock_guard jl(zones_json_mutex);
      zones_json = zones_collection();
    }
    return dump(json{{"mode", body ? (replace ? "replace" : "add") : "delete"},
                     {"features", (start_in_force ? start_entries.size() : 0) + posted.size()},
                     {"cells", cells_json(in_force)},
                     {"changed",
                      {{"nodes_rechecked", st.local_nodes},
                       {"nodes_invalidated", st.invalidated},
                       {"nodes_revalidated", st.revalidated},
                       {"edges_rechecked", st.edges_checked},
                       {"edges_removed", st.edges_removed},
                       {"edges_added", st.edges_added}}},
                     {"graph", {{"nodes", gi.nodes}, {"edges", gi.edges}, {"revision", gi.revision}, {"revision_before", rev0}}}});
  }

  void accept();
  void on_accept(beast::error_code ec, tcp::socket socket);
  void close_all();
};

namespace {
/// Runs f and turns every failure into a JSON error reply.
template <class F>
Reply guarded(F&& f) {
  try {
    return f();
  } catch (const HttpError& e) {
    return error_reply(e.status, e.what());
  } catch (const std::bad_alloc&) {
    return error_reply(http::status::service_unavailable, "out of memory for this answer");
  } catch (const std::exception& e) {
    return error_reply(http::status::internal_server_error, std::string("internal error: ") + excerpt(std::string_view(e.what()), 200));
  }
}
}  // namespace

/// One connection, on its own strand.
struct Server::Impl::Session : std::enable_shared_from_this<Session> {
  Impl& srv;
  beast::tcp_stream stream;
  beast::flat_buffer buffer;
  std::optional<http::request_parser<http::string_body>> parser;
  std::string client, local_ip;
  std::atomic<bool> idle{false};
  std::atomic<Clock::rep> idle_since{0};  // when the wait for the next request began

  // the request being answered (for the answer and the access log)
  std::string method = "-", target = "-";
  unsigned version = 11;
  bool keep_alive = false;
  Clock::time_point t0;
  bool heavy_slot = false;
  std::variant<std::monostate, http::response<http::string_body>, http::response<http::file_body>> res;
  std::uint64_t body_bytes = 0;
  unsigned status = 0;

  bool turned_away;  // only answers 503 (too many connections) and closes

  Session(Impl& s, tcp::socket&& socket, bool reject) : srv(s), stream(std::move(socket)), turned_away(reject) {
    beast::error_code ec;
    const tcp::endpoint remote = stream.socket().remote_endpoint(ec);
    client = ec ? std::string("?") : remote.address().to_string() + ":" + std::to_string(remote.port());
    const tcp::endpoint local = stream.socket().local_endpoint(ec);
    if (!ec) local_ip = local.address().to_string();
  }
  ~Session() {
    release_heavy();
    (turned_away ? srv.rejecting : srv.connections).fetch_sub(1);
  }

  void release_heavy() {
    if (heavy_slot) srv.heavy.fetch_sub(1);
    heavy_slot = false;
  }

  void start() {
    asio::dispatch(stream.get_executor(), [self = shared_from_this()] {
      if (!self->turned_away) return self->wait_request();
      self->t0 = Clock::now();
      Reply busy = error_reply(http::status::service_unavailable,
                               "too many open connections (" + std::to_string(self->srv.opt.max_connections) + "); retry in a second");
      busy.fields.emplace_back(http::field::retry_after, "1");
      self->refuse(std::move(busy));
    });
  }

  /// Closes from any thread.
  void close_async() {
    asio::post(stream.get_executor(), [self = shared_from_this()] {
      beast::error_code ec;
      self->stream.socket().shutdown(tcp::socket::shutdown_both, ec);
      self->stream.close();
    });
  }

  // ---- reading ------------------------------------------------------------------------------
  void wait_request() {
    if (srv.stopping) return shut();
    method = "-", target = "-";
    if (buffer.size() > 0) return read_head();  // pipelined: the next request is here already
    idle_since = Clock::now().time_since_epoch().count();
    idle = true;
    stream.expires_after(srv.opt.idle_timeout);
    stream.async_read_some(buffer.prepare(4096), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->idle = false;
      if (ec) return self->shut();  // closed, idle too long, or stopped
      self->buffer.commit(n);
      self->read_head();
    });
  }

  void read_head() {
    parser.emplace();
    parser->header_limit(static_cast<std::uint32_t>(std::min<std::size_t>(srv.opt.max_header_bytes, UINT32_MAX)));
    parser->body_limit(srv.opt.max_body_bytes);
    t0 = Clock::now();
    stream.expires_after(srv.opt.header_timeout);
    http::async_read_header(stream, buffer, *parser, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_head(ec); });
  }

  void on_head(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == asio::error::operation_aborted ||
        ec == asio::error::connection_reset)
      return shut();
    if (ec == http::error::header_limit)
      return refuse(error_reply(http::status::request_header_fields_too_large,
                                "the request head is larger than " + std::to_string(srv.opt.max_header_bytes) + " bytes"));
    if (ec == http::error::body_limit) return refuse(too_large());
    if (ec) return refuse(error_reply(http::status::bad_request, "malformed HTTP request: " + ec.message()));
    const auto& req = parser->get();
    method = std::string(req.method_string());
    target = std::string(req.target());
    version = req.version();
    keep_alive = req.keep_alive();
    if (std::optional<Reply> no = check_head()) return refuse(std::move(*no));
    // a client waiting for "100 Continue" before it sends the body gets it now that the head is fine
    const auto expect = req.find(http::field::expect);
    if (expect != req.end() && !parser->is_done()) {
      if (!beast::iequals(expect->value(), "100-continue"))
        return refuse(error_reply(http::status::expectation_failed, "only 'Expect: 100-continue' is understood"));
      auto cont = std::make_shared<http::response<http::empty_body>>(http::status::continue_, version);
      stream.expires_after(srv.opt.write_timeout);
      return http::async_write(stream, *cont, [self = shared_from_this(), cont](beast::error_code ec2, std::size_t) {
        if (ec2) return self->shut();
        self->read_body();
      });
    }
    read_body();
  }

  void read_body() {
    if (parser->is_done()) return dispatch();
    stream.expires_after(srv.opt.body_timeout);
    http::async_read(stream, buffer, *parser, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec == http::error::body_limit) return self->refuse(self->too_large());
      if (ec == beast::error::timeout || ec == asio::error::operation_aborted || ec == http::error::end_of_stream ||
          ec == asio::error::connection_reset)
        return self->shut();
      if (ec) return self->refuse(error_reply(http::status::bad_request, "malformed HTTP request body: " + ec.message()));
      self->dispatch();
    });
  }

  Reply too_large() const {
    return error_reply(http::status::payload_too_large,
                       "request body too large: at most " + std::to_string(srv.opt.max_body_bytes) + " bytes");
  }

  Route route(std::string_view path) const {
    if (path == "/api/info") return Route::Info;
    if (path == "/api/terrain") return Route::Terrain;
    if (path == "/api/graph") return Route::Graph;
    if (path == "/api/plan") return Route::Plan;
    if (path == "/api/sim") return Route::Sim;
    if (path == "/api/traverse") return Route::Traverse;
    if (path == "/api/zones") return Route::Zones;
    if (path.rfind("/api/tiles/", 0) == 0) return Route::Tile;
    if (path == "/api" || path.rfind("/api/", 0) == 0) return Route::NotFound;
    return Route::Static;
  }

  /// Everything decided by the head alone, before any body byte is read: nullopt when fine.
  std::optional<Reply> check_head() const {
    const auto& req = parser->get();
    if (version != 10 && version != 11)
      return error_reply(http::status::http_version_not_supported, "only HTTP/1.0 and HTTP/1.1 are spoken here");
    // Host: this server's names only (a page elsewhere cannot reach us through DNS rebinding)
    const auto host_field = req.find(http::field::host);
    if (host_field == req.end()) {
      if (version == 11) return error_reply(http::status::bad_request, "HTTP/1.1 requests need a Host header");
    } else {
      const std::optional<std::string> host = rules::host_of(host_field->value());
      if (!host) return error_reply(http::status::bad_request, "malformed Host header '" + excerpt(host_field->value()) + "'");
      if (!srv.hosts.allows(*host, local_ip))
        return error_reply(http::status::misdirected_request,
                           "Host '" + excerpt(*host) + "' is not this server's name (start trg serve with --allow-host " +
                               excerpt(*host) + " if it is)");
    }
    // no cross-origin requests: a page from elsewhere gets no CORS headers and is refused here
    const auto origin = req.find(http::field::origin);
    if (origin != req.end()) {
      const std::optional<std::string> oh = rules::origin_host(origin->value());
      if (!oh || !srv.hosts.allows(*oh, local_ip))
        return error_reply(http::status::forbidden, "cross-origin request from '" + excerpt(origin->value()) + "' refused");
    }
    const auto [path, query] = split_target(target);
    if (path.empty() || path.front() != '/') return error_reply(http::status::bad_request, "the request target must be a path starting with '/'");
    const Route r = route(path);
    if (r != Route::Static) {
      if (!srv.token.empty()) {
        bool ok = false;
        const auto auth = req.find(http::field::authorization);
        if (auth != req.end()) {
          const std::string_view a = auth->value();
          if (a.size() > 7 && beast::iequals(a.substr(0, 7), "Bearer ")) ok = rules::tokens_equal(a.substr(7), srv.token);
        }
        if (!ok) {
          const std::optional<std::string> t = rules::query_param(query, "token");
          ok = t && rules::tokens_equal(*t, srv.token);
        }
        if (!ok) {
          Reply no = error_reply(http::status::unauthorized,
                                 "this server needs its access token on /api requests: 'Authorization: Bearer TOKEN' or "
                                 "?token=TOKEN (trg serve prints it at start)");
          no.fields.emplace_back(http::field::www_authenticate, "Bearer realm=\"trg\"");
          return no;
        }
      }
      if (r == Route::Zones) {
        const http::verb m = req.method();
        if (m != http::verb::get && m != http::verb::post && m != http::verb::delete_) {
          Reply no = error_reply(http::status::method_not_allowed,
                                 "use GET (the zones in force), POST (a GeoJSON zone, ?mode=add|replace) or DELETE (clear them)");
          no.fields.emplace_back(http::field::allow, "GET, POST, DELETE");
          return no;
        }
        if (m == http::verb::post) {
          const auto ct = req.find(http::field::content_type);
          if (ct == req.end() || !is_json_type(ct->value()))
            return error_reply(http::status::unsupported_media_type,
                               "POST /api/zones needs 'Content-Type: application/json' (got '" +
                                   (ct == req.end() ? std::string("none") : excerpt(ct->value())) + "')");
        }
        return std::nullopt;
      }
      const http::verb want = r == Route::Plan ? http::verb::post : http::verb::get;
      if (r != Route::NotFound && req.method() != want) {
        Reply no = error_reply(http::status::method_not_allowed,
                               r == Route::Plan ? "use POST with {\"start\": [x, y], \"goal\": [x, y], \"safety\": Gamma}" : "use GET");
        no.fields.emplace_back(http::field::allow, r == Route::Plan ? "POST" : "GET");
        return no;
      }
      if (r == Route::Plan) {
        const auto ct = req.find(http::field::content_type);
        if (ct == req.end() || !is_json_type(ct->value()))
          return error_reply(http::status::unsupported_media_type,
                             "POST /api/plan needs 'Content-Type: application/json' (got '" +
                                 (ct == req.end() ? std::string("none") : excerpt(ct->value())) + "')");
      }
    } else if (req.method() != http::verb::get && req.method() != http::verb::head) {
      Reply no = error_reply(http::status::method_not_allowed, "use GET");
      no.fields.emplace_back(http::field::allow, "GET, HEAD");
      return no;
    }
    return std::nullopt;
  }

  // ---- answering ----------------------------------------------------------------------------
  void dispatch() {
    const auto [path, query] = split_target(target);
    const Route r = route(path);
    switch (r) {
      case Route::Info:
        return send(guarded([&] { return json_reply(srv.info()); }));
      case Route::Sim:
        if (srv.sim_json.empty())
          return send(error_reply(http::status::not_found, "no simulation run: start trg serve with --sim DIR (a trg sim --out directory)"));
        return send(json_reply(srv.sim_json));
      case Route::NotFound:
        return send(error_reply(http::status::not_found, "no such resource: " + excerpt(path)));
      case Route::Static:
        return send_static(path);
      case Route::Traverse:
        if (!srv.traverse)
          return send(error_reply(http::status::not_found,
                                  "no traverse run: start trg serve with --traverse DIR (a trg traverse --out directory)"));
        break;
      case Route::Zones:
        if (parser->get().method() == http::verb::get) return send(guarded([&] { return json_reply(srv.zones_answer()); }));
        break;
      case Route::Terrain:
      case Route::Graph:
      case Route::Plan:
      case Route::Tile:
        break;
    }
    // the heavy ones: parameters checked here, the work on the pool
    std::function<Reply()> job;
    try {
      if (r == Route::Terrain) {
        const int side = static_cast<int>(int_param(query, "max_side", 512, 16, kMaxTerrainSide));
        job = [&s = srv, side] { return json_reply(s.terrain(side)); };
      } else if (r == Route::Graph) {
        const Impl::GraphQuery q = Impl::graph_query(query);
        job = [&s = srv, q] { return json_reply(s.graph(q)); };
      } else if (r == Route::Traverse) {
        const auto n = static_cast<std::size_t>(int_param(query, "max_samples", kDefaultTraverseSamples, 2, kMaxTraverseSamples));
        job = [&s = srv, n] { return json_reply(traverse_json(*s.traverse, n)); };
      } else if (r == Route::Tile) {
        const std::array<int, 3> t = parse_tile_path(path, srv.tiles.max_zoom);
        std::uint64_t rev = 0;
        // a tile made before is answered here; a new one is drawn on the pool
        if (auto png = srv.cached_tile(t, &rev)) return send(tile_reply(png, rev, true));
        job = [&s = srv, t] { return s.tile(t); };
      } else if (r == Route::Zones) {
        const bool del = parser->get().method() == http::verb::delete_;
        job = [&s = srv, del, q = std::string(query), body = std::move(parser->get().body())] {
          return json_reply(s.change_zones(del ? nullptr : &body, q));
        };
      } else {
        job = [&s = srv, body = std::move(parser->get().body())] { return json_reply(s.plan(body)); };
      }
    } catch (const HttpError& e) {
      return send(error_reply(e.status, e.what()));
    }
    if (srv.heavy.fetch_add(1) >= srv.opt.max_heavy_requests) {
      srv.heavy.fetch_sub(1);
      Reply busy = error_reply(http::status::service_unavailable,
                               "the server is busy: " + std::to_string(srv.opt.max_heavy_requests) +
                                   " plan/graph/terrain requests are in progress; retry in a second");
      busy.fields.emplace_back(http::field::retry_after, "1");
      return send(std::move(busy));
    }
    heavy_slot = true;
    const char* what = r == Route::Plan    ? "plan"
                       : r == Route::Graph   ? "graph"
                       : r == Route::Traverse ? "traverse"
                       : r == Route::Tile    ? "tile"
                       : r == Route::Zones   ? "zones"
                                             : "terrain";
    auto work = [self = shared_from_this(), job = std::move(job), what, guard = asio::make_work_guard(srv.ioc)]() mutable {
      if (self->srv.opt.before_heavy) self->srv.opt.before_heavy(what);
      Reply reply = guarded([&] { return job(); });
      asio::post(self->stream.get_executor(), [self, reply = std::move(reply)]() mutable { self->send(std::move(reply)); });
    };
    if (r == Route::Plan)
      asio::post(*srv.pool, std::move(work));
    else
      asio::post(*srv.big_lane, std::move(work));
  }

  template <class Body>
  void common_fields(http::response<Body>& m, const Reply* r) {
    m.version(version);
    m.set(http::field::server, "trg");
    m.set("X-Content-Type-Options", "nosniff");
    m.set("Referrer-Policy", "no-referrer");
    if (r) {
      m.set(http::field::content_type, r->type);
      m.set(http::field::cache_control, "no-store");
      for (const auto& [f, v] : r->fields) m.set(f, v);
      for (const auto& [f, v] : r->extra) m.set(f, v);
    }
    m.keep_alive(keep_alive);
  }

  void send(Reply r) {
    if (r.close) keep_alive = false;
    http::response<http::string_body> m{r.status, version};
    common_fields(m, &r);
    m.body() = std::move(r.body);
    m.prepare_payload();
    body_bytes = m.body().size();
    status = static_cast<unsigned>(r.status);
    res = std::move(m);
    write(std::get<http::response<http::string_body>>(res));
  }

  /// An answer after which the connection closes: the client may still be sending a body we
  /// will not read.
  void refuse(Reply r) {
    keep_alive = false;
    r.close = true;
    send(std::move(r));
  }

  template <class Message>
  void write(Message& m) {
    stream.expires_after(srv.opt.write_timeout);
    http::async_write(stream, m, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_written(ec); });
  }

  void on_written(beast::error_code ec) {
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    char tail[96];
    std::snprintf(tail, sizeof tail, " %u %.1f ms %llu B%s", status, ms, static_cast<unsigned long long>(body_bytes),
                  ec ? " (not all sent)" : "");
    srv.requests.fetch_add(1);
    srv.log(client + " " + rules::log_target(method) + " " + rules::log_target(target) + tail);
    res = std::monostate{};
    release_heavy();
    if (ec) return shut();
    if (!keep_alive) return linger();
    wait_request();
  }

  /// Stops sending, then reads and drops what the client still sends (at most 1 MB, 1 s) so
  /// that the answer reaches it before the connection closes (closing a socket with unread
  /// data resets it, and the client may lose the answer).
  void linger() {
    beast::error_code ec;
    stream.socket().shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return shut();
    buffer.consume(buffer.size());
    stream.expires_after(std::chrono::seconds(1));
    drain(0);
  }

  void drain(std::size_t dropped) {
    if (dropped > (1u << 20) || srv.stopping) return shut();
    stream.async_read_some(buffer.prepare(65536), [self = shared_from_this(), dropped](beast::error_code ec, std::size_t n) {
      if (ec) return self->shut();
      self->buffer.consume(self->buffer.size() + n);
      self->drain(dropped + n);
    });
  }

  void shut() {
    beast::error_code ec;
    stream.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream.close();
  }

  // ---- static files -------------------------------------------------------------------------
  void send_static(std::string_view path) {
    namespace fs = std::filesystem;
    if (srv.web_root.empty()) {
      if (path == "/" || path == "/index.html") {
        Reply page;
        page.type = "text/html; charset=utf-8";
        page.body = "<!doctype html><title>trg serve</title><p>trg serve: the viewer page is not built (" + srv.no_page_why +
                    "; run <code>make web</code>). The API is at <code>/api/info</code>.</p>";
        return send(std::move(page));
      }
      return send(error_reply(http::status::not_found, "no such resource: " + excerpt(path)));
    }
    std::string why;
    const std::optional<std::string> rel = rules::static_relative_path(path, &why);
    if (!rel) return send(error_reply(http::status::bad_request, "refused path '" + excerpt(path) + "': " + why));
    std::error_code ec;
    fs::path file = fs::canonical(fs::path(srv.web_root) / *rel, ec);
    if (!ec && fs::is_directory(file, ec)) file = fs::canonical(file / "index.html", ec);
    const std::string f = file.string();
    const bool inside = !ec && f.size() > srv.web_root.size() && f.compare(0, srv.web_root.size(), srv.web_root) == 0 &&
                        f[srv.web_root.size()] == '/';
    const int fd = inside ? ::open(f.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK) : -1;
    struct stat st {};
    if (fd < 0 || ::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      if (fd >= 0) ::close(fd);
      return send(error_reply(http::status::not_found, "no such resource: " + excerpt(path)));
    }
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
    beast::file_posix posix;
    posix.native_handle(fd);  // owns fd from here
    const char* type = rules::mime_type(f);
    // vite's bundle files under assets/ carry a content hash in their names: cache them for good
    const bool hashed = rel->rfind("assets/", 0) == 0;
    const char* cache = hashed ? "public, max-age=31536000, immutable" : "no-cache";
    status = 200;
    if (parser->get().method() == http::verb::head) {
      http::response<http::string_body> m{http::status::ok, version};
      common_fields(m, nullptr);
      m.set(http::field::content_type, type);
      m.set(http::field::cache_control, cache);
      m.content_length(static_cast<std::uint64_t>(st.st_size));
      body_bytes = 0;
      res = std::move(m);
      // the head only: a serializer for a string_body would write the (empty) body, which is fine
      return write(std::get<http::response<http::string_body>>(res));
    }
    http::response<http::file_body> m{http::status::ok, version};
    common_fields(m, nullptr);
    m.set(http::field::content_type, type);
    m.set(http::field::cache_control, cache);
    if (std::string_view(type).rfind("text/html", 0) == 0) {
      m.set("X-Frame-Options", "DENY");
      m.set("Content-Security-Policy", "frame-ancestors 'none'");
    }
    beast::error_code bec;
    m.body().reset(std::move(posix), bec);
    if (bec) return send(error_reply(http::status::internal_server_error, "cannot read '" + excerpt(path) + "': " + bec.message()));
    m.prepare_payload();
    body_bytes = m.body().size();
    res = std::move(m);
    write(std::get<http::response<http::file_body>>(res));
  }
};

void Server::Impl::accept() {
  acceptor.async_accept(asio::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) { on_accept(ec, std::move(socket)); });
}

void Server::Impl::on_accept(beast::error_code ec, tcp::socket socket) {
  if (stopping || ec == asio::error::operation_aborted) return;
  if (ec) {  // out of file descriptors and the like: wait a little rather than spin
    accept_retry.expires_after(std::chrono::milliseconds(100));
    accept_retry.async_wait([this](beast::error_code e) {
      if (!e && !stopping) accept();
    });
    return;
  }
  if (connections.load() >= opt.max_connections) {
    // full: make room by closing the connection idle the longest, else turn this one away
    std::shared_ptr<Session> oldest;
    {
      std::lock_guard lock(sessions_mutex);
      for (const auto& w : sessions)
        if (auto s = w.lock(); s && s->idle && (!oldest || s->idle_since < oldest->idle_since)) oldest = s;
    }
    if (oldest) {
      oldest->idle = false;
      oldest->close_async();
    } else {
      // a 503, then a short linger so that it is read before the close (at most 64 such at once;
      // beyond, the connection is simply closed)
      if (rejecting.fetch_add(1) < 64) {
        auto s = std::make_shared<Session>(*this, std::move(socket), true);
        s->start();
      } else {
        rejecting.fetch_sub(1);
        beast::error_code ignored;
        socket.close(ignored);
      }
      return accept();
    }
  }
  connections.fetch_add(1);
  auto s = std::make_shared<Session>(*this, std::move(socket), false);
  {
    std::lock_guard lock(sessions_mutex);
    sessions.remove_if([](const std::weak_ptr<Session>& w) { return w.expired(); });
    sessions.push_back(s);
  }
  s->start();
  accept();
}

void Server::Impl::close_all() {
  beast::error_code ignored;
  acceptor.close(ignored);
  accept_retry.cancel();
  std::lock_guard lock(sessions_mutex);
  for (const auto& w : sessions)
    if (auto s = w.lock()) s->close_async();
}

Server::Server(std::shared_ptr<service::PlanningService> service, const Params& params, ServerOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (!service) throw std::invalid_argument("trg serve: no planning service");
  Impl& m = *impl_;
  m.service = std::move(service);
  m.params = params;
  m.opt = std::move(options);
  const ServerOptions& o = m.opt;
  if (o.max_connections < 1 || o.io_threads < 1 || o.workers < 1 || o.max_heavy_requests < 1)
    throw std::invalid_argument("trg serve: max_connections, io_threads, workers and max_heavy_requests must be at least 1");
  if (!o.token.empty()) {
    if (const std::string why = rules::token_problem(o.token); !why.empty()) throw std::invalid_argument("--token: " + why);
  }
  for (const std::string& h : o.allow_hosts)
    if (!rules::host_of(h)) throw std::invalid_argument("--allow-host '" + excerpt(h) + "' is not a host name");
  m.hosts = rules::HostPolicy(o.host, o.allow_hosts);
  if (!o.sim_dir.empty()) m.sim_json = load_sim(o.sim_dir);
  if (!o.traverse_dir.empty()) {
    m.traverse = load_traverse(o.traverse_dir);
    // the run must be on this map: its path starts on the map (trg traverse refuses others)
    const Point3 p0 = m.traverse->path.front();
    m.service->with_manager([&](const GraphManager& g) {
      const ElevationMap& map = g.map();
      const double tol = map.resolution();
      if (p0.x < map.x_min() - tol || p0.x > map.x_max() + tol || p0.y < map.y_min() - tol || p0.y > map.y_max() + tol) {
        char b[200];
        std::snprintf(b, sizeof b, "the path starts at (%.2f, %.2f), off the served map (x %.2f..%.2f, y %.2f..%.2f)", p0.x, p0.y,
                      map.x_min(), map.x_max(), map.y_min(), map.y_max());
        throw TraverseError("traverse: " + (std::filesystem::path(o.traverse_dir) / "run.json").string() + ": " + b +
                            ": is it a traverse on another map?");
      }
      return 0;
    });
  }
  if (o.web_dir.empty()) {
    m.no_page_why = "no --web directory given";
  } else {
    std::error_code ec;
    const auto root = std::filesystem::canonical(o.web_dir, ec);
    if (!ec && std::filesystem::is_directory(root, ec))
      m.web_root = root.string();
    else
      m.no_page_why = "'" + o.web_dir + "' is not a directory";
    if (m.web_root == "/") m.web_root.clear(), m.no_page_why = "the web directory may not be '/'";
  }
  m.tiles = m.service->with_manager([](const GraphManager& g) { return tile_scheme(g.map()); });
  m.tile_cache = std::make_unique<TileCache>(o.tile_cache_bytes);
  m.init_zones();  // the start files' zones, as GET /api/zones shows them
  m.info();  // computed once now (a scan of the map), then again only when the graph changes
  m.pool.emplace(static_cast<std::size_t>(o.workers));
  m.big_lane.emplace(m.pool->get_executor());
}

Server::~Server() {
  stop();
  if (impl_ && impl_->pool) impl_->pool->join();
}

int Server::bind() {
  Impl& m = *impl_;
  const ServerOptions& o = m.opt;
  if (o.port < 0 || o.port > 65535) throw std::runtime_error("port must be in [0, 65535], got " + std::to_string(o.port));
  const std::string where = o.host + ":" + (o.port ? std::to_string(o.port) : std::string("(any port)"));
  beast::error_code ec;
  tcp::resolver resolver(m.ioc);
  const auto found = resolver.resolve(o.host, std::to_string(o.port), tcp::resolver::passive, ec);
  if (ec || found.empty()) throw std::runtime_error("cannot listen on " + where + ": " + (ec ? ec.message() : "no such address"));
  const tcp::endpoint ep = *found.begin();
  m.acceptor.open(ep.protocol(), ec);
  // SO_REUSEADDR (restart while old connections linger in TIME_WAIT), never SO_REUSEPORT,
  // which would let a second server share the port silently
  if (!ec) m.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) m.acceptor.bind(ep, ec);
  if (!ec) m.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    beast::error_code ignored;
    m.acceptor.close(ignored);
    throw std::runtime_error("cannot listen on " + where + " (" + ec.message() + ": in use, or not an address of this machine)");
  }
  const tcp::endpoint bound = m.acceptor.local_endpoint();
  port_ = bound.port();
  m.is_loopback = rules::is_loopback_address(bound.address().to_string());
  m.token = o.token;
  if (m.token.empty() && !m.is_loopback) m.token = rules::random_token();
  return port_;
}

void Server::listen() {
  Impl& m = *impl_;
  if (m.listened.exchange(true)) throw std::logic_error("trg serve: listen() may be called once");
  if (port_ < 0) bind();
  asio::post(m.ioc, [&m] {
    if (m.stopping) return m.close_all();
    m.accept();
  });
  std::vector<std::thread> extra;
  for (int k = 1; k < m.opt.io_threads; ++k) extra.emplace_back([&m] { m.ioc.run(); });
  m.ioc.run();
  for (auto& t : extra) t.join();
  m.log("stopped after " + std::to_string(m.requests.load()) + " requests");
}

void Server::stop() {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  Impl& m = *impl_;
  asio::post(m.ioc, [&m] { m.close_all(); });
}

const std::string& Server::token() const { return impl_->token; }
bool Server::loopback() const { return impl_->is_loopback; }
std::uint64_t Server::requests() const { return impl_->requests.load(); }

}  // namespace trg::serve
