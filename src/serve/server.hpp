// trg serve: an HTTP server (Boost.Beast over Boost.Asio) for the browser viewer: terrain,
// graph, planning requests and a recorded simulation, as JSON. A thin layer over the planning
// service; it never dies on input: every bad request gets a 4xx with {"error": "..."}.
//
// One or two I/O threads run every connection asynchronously, each with deadlines (idle, head,
// body, write); the heavy answers (plan, graph, terrain) are computed on a small worker pool,
// and past a fixed number of them in progress the server answers 503 with Retry-After instead
// of queueing. Requests must name this server in Host (DNS rebinding), cross-origin requests
// are refused, and /api needs an access token when the server listens beyond loopback (or when
// one is given). Endpoints and limits: docs/viewer.md.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "service/service.hpp"
#include "trg/params.hpp"
#include "trg/terrain.hpp"
#include "trg/zones.hpp"

namespace trg::serve {

struct ServerOptions {
  std::string host = "127.0.0.1";  ///< listen address (loopback unless asked otherwise)
  int port = 8080;                 ///< 0: any free port (see Server::port())
  std::string web_dir;             ///< built page (web/dist); empty: API only
  std::string sim_dir;             ///< a `trg sim --out` directory to replay; empty: none
  std::string traverse_dir;        ///< a `trg traverse --out` directory to replay; empty: none
  std::string map_name;            ///< shown in /api/info
  std::string graph_source = "built";
  std::size_t tile_cache_bytes = 64u << 20;  ///< PNG tiles of the current graph revision kept (least recently used dropped)
  std::size_t max_body_bytes = 1 << 20;  ///< larger request bodies get 413, whatever their transfer coding
  std::size_t max_header_bytes = 16 << 10;  ///< larger request heads (request line + fields) get 431

  /// Host names requests may name besides localhost, 127.0.0.1, [::1] and the listen address
  /// (`--allow-host`); others get 421.
  std::vector<std::string> allow_hosts;
  /// The access token every /api request must carry (`Authorization: Bearer T` or `?token=T`).
  /// Empty: none on a loopback address, a random one (see Server::token()) on any other.
  std::string token;

  int max_connections = 256;   ///< open connections; beyond, the longest idle one is closed, else the new one gets 503
  int io_threads = 1;          ///< threads running the connections
  int workers = 2;             ///< threads computing plan, graph and terrain answers
  int max_heavy_requests = 8;  ///< plan/graph/terrain answers queued, computed or being sent; beyond: 503
  std::chrono::milliseconds idle_timeout{5000};     ///< a connection may wait this long for a request's first byte
  std::chrono::milliseconds header_timeout{10000};  ///< then the request head must arrive within this
  std::chrono::milliseconds body_timeout{30000};    ///< then the body
  std::chrono::milliseconds write_timeout{60000};   ///< an answer must be sent within this

  /// Receives one line (no newline) per request: client, method, target (token hidden),
  /// status, milliseconds, body bytes; and "stopped after N requests" when listen() returns.
  /// Unset: the lines go to stderr. Called from the server's threads.
  std::function<void(const std::string&)> log;
  /// Zones in force at start (issue 16; the caller has put `start_mask` on the service with
  /// PlanningService::set_zones): one entry per file, shown by GET /api/zones. `map_frame`: the
  /// file's coordinates are map metres (a map without a CRS), so that a GeoJSON file's polygons
  /// can be shown as given; otherwise (and for raster masks) the entry has no geometry.
  struct StartZone {
    ZoneKind kind = ZoneKind::KeepOut;
    double factor = 0.0;
    std::string file;
    bool map_frame = false;
  };
  std::vector<StartZone> start_zones;
  ZoneMask start_mask;
  /// POST /api/zones: features per request and kept in all, vertices per request and in all.
  std::size_t max_zone_features = 1000;
  std::size_t max_zone_vertices = 200000;

  /// For tests: called on a worker thread before each plan/graph/terrain answer is computed,
  /// with "plan", "graph", "terrain", "traverse", "tile" or "zones".
  std::function<void(const std::string&)> before_heavy;
};

/// Everything the API needs; the heavy parts (graph, map) live in the planning service.
class Server {
 public:
  /// `service` must hold the graph already (built or adopted). Throws std::runtime_error when
  /// the sim directory is given but cannot be read, TraverseError (a std::runtime_error naming
  /// the file and line) when the traverse directory is refused, std::invalid_argument for bad
  /// options.
  Server(std::shared_ptr<service::PlanningService> service, const Params& params, ServerOptions options);
  /// Stops the server; a thread running listen() must have returned (joined) before.
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Binds host:port; returns the port (the chosen one for port 0). Throws std::runtime_error
  /// naming the address when it cannot bind. Decides the access token (see token()).
  int bind();
  /// Serves until stop() (from another thread or a signal handler's helper thread), then
  /// returns once every connection is closed and every answer in progress is done. Once only.
  void listen();
  /// Stops accepting, closes every connection; listen() returns. Thread-safe, idempotent.
  void stop();
  int port() const { return port_; }
  /// The token /api requests need after bind(); empty when none is needed.
  const std::string& token() const;
  /// True when bind() chose a loopback address.
  bool loopback() const;
  /// Requests answered so far.
  std::uint64_t requests() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = -1;
};

}  // namespace trg::serve
