// trg serve: the browser viewer's HTTP API (issue 6) (commands.hpp).
#include <fmt/core.h>
#include <fmt/format.h>

#include <pthread.h>
#include <signal.h>

#include <filesystem>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "progress.hpp"
#include "serve/server.hpp"
#include "service/service.hpp"

namespace trg::cli {

int run_serve(const MapOptions& mo, const ServeOptions& so) {
  const std::vector<trg::io::ZoneFile> zone_list = zone_files(mo);  // a bad --avoid before any work
  const trg::io::LoadedMap loaded = load_map(mo);
  const trg::ElevationMap& map = loaded.map;
  print_map(loaded, mo.map);
  trg::Params params = load_params(mo);
  const trg::ZoneMask zones = load_zone_mask(zone_list, loaded);  // in force from the start; POST/DELETE /api/zones change them
  auto service = std::make_shared<trg::service::PlanningService>(map, params);
  service->set_zones(zones);
  trg::serve::ServerOptions opt;
  opt.host = so.host;
  opt.port = so.port;
  opt.web_dir = so.web;
  opt.sim_dir = so.sim;
  opt.traverse_dir = so.traverse;
  opt.token = so.token;
  opt.allow_hosts = so.allow_hosts;
  opt.map_name = std::filesystem::path(mo.map).filename().string();
  for (const auto& f : zone_list) opt.start_zones.push_back({f.kind, f.factor, f.path, loaded.crs.empty()});
  opt.start_mask = zones;
  if (!so.graph.empty()) {
    trg::io::GraphFile g = load_graph_file(so.graph, map, so.allow_map_mismatch, &zones);
    if (!mo.config.empty() || mo.seed || mo.max_nodes || !mo.robot.empty())
      fmt::print(stderr, "warning: --config/--robot/--seed/--max-nodes ignored for construction: the graph file's parameters are used\n");
    params = g.params;
    service = std::make_shared<trg::service::PlanningService>(map, params);
    service->set_zones(zones);
    service->adopt(std::move(g.graph));
    opt.graph_source = "file";
  } else {
    // from --start, else from the standable cell nearest the map centre
    trg::Point2 start{0.5 * (map.x_min() + map.x_max()), 0.5 * (map.y_min() + map.y_max())};
    if (!so.start.empty()) start = parse_xy(so.start, "--start");
    const auto t0 = Clock::now();
    const trg::BuildStatus st = service->build_from(start, mo.threads);
    if (st != trg::BuildStatus::Ok)
      throw std::runtime_error(fmt::format("cannot build the graph from ({}, {}): {}; give --start at a standable place",
                                           start.x, start.y, to_string(st)));
    const trg::service::GraphInfo gi = service->info();
    fmt::print("graph     {} nodes, {} edges, built in {:.3f} s\n", gi.nodes, gi.edges, seconds_since(t0));
  }
  {  // the planner's search graph now, so that the first request costs what the others do
    const auto t0 = Clock::now();
    const trg::PlannerInfo pi = service->planner_info();
    fmt::print("planner   ready in {:.3f} s ({} slots, {:.0f} MB){}\n", seconds_since(t0), pi.slots, pi.memory_bytes / 1048576.0,
               so.landmarks > 0 ? fmt::format("; {} ALT landmarks made in the background", so.landmarks) : std::string());
    if (so.landmarks > 0) service->keep_landmarks(so.landmarks);
  }
  if (!std::filesystem::is_directory(opt.web_dir) && so.web == TRG_WEB_DIR) {
    // an installed trg: the page installed next to it (PREFIX/share/trg/web)
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    const auto installed = exe.parent_path() / ".." / "share" / "trg" / "web";
    if (!ec && std::filesystem::is_directory(installed, ec)) opt.web_dir = installed.lexically_normal().string();
  }
  if (!std::filesystem::is_directory(opt.web_dir))
    fmt::print(stderr, "warning: no viewer page at '{}' (run `make web`); serving the API only\n", opt.web_dir);
  // SIGINT/SIGTERM stop the server from a thread that waits for them (no work in a handler)
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  trg::serve::Server server(service, params, opt);
  const int port = server.bind();
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    server.stop();
  });
  const std::string host = so.host.find(':') != std::string::npos ? "[" + so.host + "]" : so.host;  // IPv6 literal
  if (!server.loopback())
    fmt::print(stderr, "warning: listening on {}, which is not a loopback address: other machines can reach this server\n", so.host);
  if (!server.token().empty()) {
    fmt::print(stderr, "access token required on every /api request ({}): open http://{}:{}/?token={} or send 'Authorization: Bearer {}'\n",
               so.token.empty() ? "generated for this run, since the address is not loopback" : "given with --token", host, port,
               server.token(), server.token());
  }
  std::fflush(stderr);
  fmt::print("listening on http://{}:{}\n", host, port);
  std::fflush(stdout);
  server.listen();
  pthread_kill(waiter.native_handle(), SIGTERM);  // wakes the waiter if the server stopped on its own
  waiter.join();
  fmt::print("stopped\n");
  return kOk;
}

}  // namespace trg::cli
