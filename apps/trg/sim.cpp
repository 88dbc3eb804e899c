// trg sim: closed-loop simulation (issue 3) (commands.hpp).
#include <fmt/core.h>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "commands.hpp"
#include "progress.hpp"
#include "sim/record.hpp"
#include "sim/sim.hpp"

namespace trg::cli {

namespace {

using Wall = trg::sim::SimWall;

/// "X1,Y1,X2,Y2,H" -> wall; throws CLI::ValidationError naming the option.
Wall parse_wall(const std::string& text) {
  Wall w;
  char extra = 0;
  if (std::sscanf(text.c_str(), " %lf , %lf , %lf , %lf , %lf %c", &w.a.x, &w.a.y, &w.b.x, &w.b.y, &w.height, &extra) != 5 ||
      !std::isfinite(w.a.x) || !std::isfinite(w.a.y) || !std::isfinite(w.b.x) || !std::isfinite(w.b.y) ||
      !std::isfinite(w.height))
    throw CLI::ValidationError("--add-wall", "expected X1,Y1,X2,Y2,H in metres, got '" + text + "'");
  return w;
}

/// Refuses `value` of `option` outside [lo, hi] ((lo, hi] when `lo_open`) with one line naming the
/// option, the value and the range, and why the range is what it is.
void require_in(const char* option, double value, double lo, double hi, const char* unit, bool lo_open, const char* why) {
  const bool ok = std::isfinite(value) && (lo_open ? value > lo : value >= lo) && value <= hi;
  if (!ok)
    throw CLI::ValidationError(option, fmt::format("{}: must be in {}{}, {}] {} ({})", value, lo_open ? "(" : "[", lo, hi,
                                                   unit, why));
}

// Bounds of the trg sim options: what a run may cost, and what a ground robot can be.
constexpr double kMaxSensorRadius = 1e4;  // [m]
constexpr double kMaxSpeed = 10.0;        // [m/s]: one 0.1 s step within the 1 m pursuit lookahead
constexpr double kMaxSimTime = 86400.0;   // [s]
constexpr double kMaxFrames = 10000.0;
constexpr std::size_t kMaxWalls = 1000;
constexpr double kMaxWallHeight = 1000.0;  // [m]

trg::sim::SimGraphCounts graph_counts(const trg::Graph& g) {
  trg::sim::SimGraphCounts c;
  c.nodes = g.node_count();
  c.edges = g.live_edge_count();
  for (const auto& n : g.nodes()) {
    c.valid += n.state == trg::NodeState::Valid;
    c.frontier += n.state == trg::NodeState::Frontier;
    c.invalid += n.state == trg::NodeState::Invalid;
  }
  return c;
}

}  // namespace

int run_sim(const MapOptions& mo, const SimCliOptions& so) {
  namespace fs = std::filesystem;
  trg::sim::SimOptions opt;
  opt.start = parse_xy(so.start, "--start");
  opt.goal = parse_xy(so.goal, "--goal");
  // everything that sizes the run or is physically absurd, before any work (issue 12, item 11)
  if (so.heading_deg && !std::isfinite(*so.heading_deg)) throw CLI::ValidationError("--heading", "must be finite (degrees)");
  if (so.heading_deg) opt.start_heading = *so.heading_deg * M_PI / 180.0;
  require_in("--sensor-radius", so.sensor_radius, 0.0, kMaxSensorRadius, "m", true,
             "the half-width of the window the robot senses; the map's resolution is the least, checked with the map");
  require_in("--speed", so.speed, 0.0, kMaxSpeed, "m/s", true,
             "a ground robot; one 0.1 s simulation step must stay within the 1 m pursuit lookahead");
  require_in("--time-limit", so.time_limit, 0.0, kMaxSimTime, "s", true, "at most a day of simulated time");
  if (so.frame_period != 0.0)
    require_in("--frame-period", so.frame_period, std::max(opt.dt, so.time_limit / kMaxFrames), kMaxSimTime, "s", false,
               "0 for no frames; else at least the 0.1 s simulation step and at most 10,000 frames over --time-limit");
  if (so.walls.size() > kMaxWalls)
    throw CLI::ValidationError("--add-wall", fmt::format("given {} times: at most {} walls", so.walls.size(), kMaxWalls));
  require_in("--zones-at", so.zones_at, 0.0, kMaxSimTime, "s", false, "when the zones come into force, in simulated time");
  const std::vector<trg::io::ZoneFile> zone_list = zone_files(mo);
  opt.zones_at = so.zones_at;
  opt.sensor_radius = so.sensor_radius;
  opt.circular_sensor = so.circular;
  opt.speed = so.speed;
  opt.time_limit = so.time_limit;
  std::vector<Wall> walls;
  for (const auto& w : so.walls) {
    walls.push_back(parse_wall(w));
    if (std::abs(walls.back().height) > kMaxWallHeight)
      throw CLI::ValidationError("--add-wall", fmt::format("'{}': the height must be in [-{}, {}] m", w, kMaxWallHeight,
                                                           kMaxWallHeight));
  }
  opt.validate();
  const fs::path out(so.out);
  const fs::path frames_dir = out / "frames";
  const bool prior_file = so.prior != "none" && so.prior != "full";
  {
    FileGuard files;
    guard_map_inputs(files, mo);
    if (prior_file) files.input("--prior", so.prior);
    files.folder("--out", so.out, {"trajectory.csv", "run.json", "final.png", "figures.png"});
    files.folder("--out", frames_dir.string(), {});
    files.check();
    // and no input (the map, config, prior, zone files) may be one of the frames (frame_NNNN.png),
    // which are replaced or removed
    for (const auto& [option, in] : files.inputs()) {
      std::error_code ec;
      const fs::path p(in);
      if (!in.empty() && p.filename().string().rfind("frame_", 0) == 0 &&
          fs::equivalent(fs::absolute(p, ec).parent_path(), frames_dir, ec))
        throw CLI::ValidationError("--out", fmt::format("'{}' holds the {} input '{}' among its frames: refusing to "
                                                        "overwrite an input", frames_dir.string(), option, in));
    }
  }
  const trg::Params params = load_params(mo);

  // the true terrain: the map plus the walls; the prior: nothing, the map without the walls, or a file
  const trg::io::LoadedMap loaded = load_map(mo);
  const trg::ElevationMap& map = loaded.map;
  print_map(loaded, mo.map);
  if (so.sensor_radius < map.resolution())
    throw CLI::ValidationError("--sensor-radius", fmt::format("{} m: must be at least the map's resolution, {} m (a "
                                                              "smaller window holds no more than one cell)",
                                                              so.sensor_radius, map.resolution()));
  trg::ElevationMap truth = map;
  for (const Wall& w : walls) {
    const int cells = trg::sim::add_wall(truth, w.a, w.b, w.height);
    fmt::print("wall      ({:.2f}, {:.2f}) - ({:.2f}, {:.2f}), {:.2f} m high: {} cells raised\n", w.a.x, w.a.y, w.b.x, w.b.y,
               w.height, cells);
  }
  opt.zones = load_zone_mask(zone_list, loaded);
  if (!zone_list.empty() && so.zones_at > 0.0) fmt::print("zones     come into force at t = {} s (--zones-at)\n", so.zones_at);
  print_robot(params);
  {  // start and goal on the true terrain before the run: why the robot cannot stand there; --snap
    // (zones that come later do not stop the start; a goal in them is refused now)
    const trg::RiskModel risk(truth, params, so.zones_at > 0.0 ? nullptr : &opt.zones);
    const PointCheck s = check_point(risk, opt.start, "start", mo.snap), g = check_point(risk, opt.goal, "goal", mo.snap);
    if (!s.ok) throw NoPathError(s.message + (g.ok ? std::string() : "; and " + g.message));
    if (!g.ok) throw NoPathError(g.message);
    opt.start = s.p;
    opt.goal = g.p;
  }
  trg::ElevationMap prior;
  if (so.prior == "none") {
    prior = trg::ElevationMap(map.rows(), map.cols(), map.resolution(), map.x_min(), map.y_max());
  } else if (so.prior == "full") {
    prior = map;
  } else {
    const trg::io::LoadedMap prior_file_map = load_map(mo, so.prior);
    prior = prior_file_map.map;
    if (prior.rows() != map.rows() || prior.cols() != map.cols() || prior.resolution() != map.resolution() ||
        prior.x_min() != map.x_min() || prior.y_max() != map.y_max())
      throw trg::io::IoError(fmt::format(
          "prior map '{}': {} x {} cells at {} m from ({}, {}) does not match the true map's {} x {} cells at {} m from ({}, {})",
          so.prior, prior.cols(), prior.rows(), prior.resolution(), prior.x_min(), prior.y_max(), map.cols(), map.rows(),
          map.resolution(), map.x_min(), map.y_max()));
    print_map(prior_file_map, so.prior);
  }

  std::error_code ec;
  fs::create_directories(frames_dir, ec);
  if (ec) throw trg::io::IoError("cannot create '" + frames_dir.string() + "': " + ec.message());

  const auto path_layer = [](const std::vector<trg::Point3>& pts, trg::render::Colour c, double width, std::string label) {
    trg::render::PathLayer l;
    l.points = pts;
    l.colour = c;
    l.width_px = width;
    l.label = std::move(label);
    return l;
  };
  const trg::render::Colour magenta{0.9, 0.0, 0.8}, green{0.0, 0.75, 0.15};

  trg::sim::Simulator sim(truth, std::move(prior), params, opt);
  int frames = 0;
  const auto on_frame = [&](const trg::sim::SimFrame& f) {
    trg::render::RenderOptions ro;
    ro.max_side_px = so.frame_size;
    ro.start = opt.start;
    ro.goal = opt.goal;
    ro.title = fmt::format("t = {:.1f} s, {} nodes", f.t, f.manager.graph().node_count());
    ro.zones = &f.manager.zones();  // those in force at this time (--zones-at)
    std::vector<trg::render::PathLayer> layers;
    if (f.driven.size() >= 2) layers.push_back(path_layer(f.driven, magenta, 2.0, ""));
    if (f.plan.plan.found()) layers.push_back(path_layer(f.plan.plan.smoothed, green, 2.0, ""));
    const std::string file = (frames_dir / fmt::format("frame_{:04d}.png", frames)).string();
    trg::render::render_png(file, f.manager.map(), &f.manager.graph(), layers, ro);
    ++frames;
  };
  const auto t0 = Clock::now();
  trg::sim::SimResult r = so.frame_period > 0 ? sim.run(on_frame, so.frame_period) : sim.run();
  const double wall_s = seconds_since(t0);
  // frames of an earlier, longer run, beyond this run's last (the others were replaced one by one)
  for (const auto& e : fs::directory_iterator(frames_dir)) {
    const std::string name = e.path().filename().string();
    int k = -1;
    char tail = 0;
    if (name.rfind("frame_", 0) == 0 && std::sscanf(name.c_str(), "frame_%d.pn%c", &k, &tail) == 2 && tail == 'g' &&
        name == fmt::format("frame_{:04d}.png", k) && k >= frames)
      fs::remove(e.path());
  }

  // summary
  trg::sim::SimRecord record = trg::sim::make_sim_record(r, opt, params, mo.map, so.prior, walls, wall_s);
  const trg::sim::SimGraphCounts gc = record.graph = graph_counts(sim.manager().graph());
  std::map<std::string, int> by_reason;  // by name, as printed
  for (const auto& [reason, n] : record.replans_by_reason) by_reason[trg::to_string(reason)] = n;
  const int subgoals = record.subgoals;
  std::string reasons;
  for (const auto& [k, n] : by_reason) reasons += fmt::format("{}{} {}", reasons.empty() ? "" : ", ", k, n);
  const std::string ending = r.events.empty() ? std::string() : r.events.back().detail;
  fmt::print("sim       prior {}, sensor {:.2f} m {}, speed {:.2f} m/s, start ({:.2f}, {:.2f}) goal ({:.2f}, {:.2f}), straight line {:.2f} m\n",
             so.prior, opt.sensor_radius, opt.circular_sensor ? "disc" : "square", opt.speed, opt.start.x, opt.start.y,
             opt.goal.x, opt.goal.y, std::hypot(opt.goal.x - opt.start.x, opt.goal.y - opt.start.y));
  fmt::print("outcome   {} at t = {:.1f} s ({}), driven {:.2f} m, simulated in {:.2f} s\n", trg::sim::to_string(r.outcome), r.duration, ending,
             r.distance_driven, wall_s);
  fmt::print("replans   {}{}{}, {} sub-goals\n", r.replans, reasons.empty() ? "" : ": ", reasons, subgoals);
  fmt::print("graph     {} nodes ({} valid, {} frontier, {} invalid), {} edges; {:.1f} % of the map known\n", gc.nodes, gc.valid,
             gc.frontier, gc.invalid, gc.edges,
             100.0 * sim.manager().map().known_count() / (static_cast<double>(map.rows()) * map.cols()));
  fmt::print("update    mean {:.3f} ms, max {:.3f} ms ({} updates at {:.0f} Hz)\n", r.timing.update_ms_mean,
             r.timing.update_ms_max, r.timing.updates, 1.0 / opt.update_period);
  fmt::print("plan      mean {:.3f} ms, max {:.3f} ms ({} navigator steps at {:.0f} Hz)\n", r.timing.plan_ms_mean,
             r.timing.plan_ms_max, r.timing.plans, 1.0 / opt.plan_period);

  // files
  const std::string csv = (out / "trajectory.csv").string(), json_file = (out / "run.json").string(),
                    png = (out / "final.png").string(), figures = (out / "figures.png").string();
  trg::sim::write_sim_record(out.string(), record);
  trg::render::RenderOptions ro;
  ro.start = opt.start;
  ro.goal = opt.goal;
  ro.title = fmt::format("trg sim: {} at t = {:.1f} s, {:.1f} m driven, {} replans (prior {})", trg::sim::to_string(r.outcome), r.duration,
                         r.distance_driven, r.replans, so.prior);
  ro.zones = &sim.manager().zones();
  std::vector<trg::render::PathLayer> layers;
  layers.push_back(path_layer(r.driven, magenta, 3.0, fmt::format("driven: {:.1f} m", r.distance_driven)));
  if (!r.last_path.empty())
    layers.push_back(path_layer(r.last_path, green, 3.0, r.last_plan.plan.found() ? "last planned path" : "last path found"));
  trg::render::render_png(png, sim.manager().map(), &sim.manager().graph(), layers, ro);

  // figures over simulated time; the times only at the steps where an update / navigator step ran
  const auto series = [](std::string label, trg::render::Colour c) {
    trg::render::Series s;
    s.label = std::move(label);
    s.colour = c;
    return s;
  };
  trg::render::Series nodes_s = series("nodes", {0.12, 0.47, 0.71}), edges_s = series("live edges", {0.17, 0.63, 0.17}),
                      frontier_s = series("frontier nodes", {1.0, 0.55, 0.0}),
                      update_s = series(fmt::format("graph update ({} at {:.0f} Hz)", r.timing.updates, 1.0 / opt.update_period),
                                        {0.58, 0.40, 0.74}),
                      plan_s = series(fmt::format("navigator step ({} at {:.0f} Hz)", r.timing.plans, 1.0 / opt.plan_period),
                                      {0.84, 0.15, 0.16});
  const auto add = [](trg::render::Series& s, double t, double y) {
    s.x.push_back(t);
    s.y.push_back(y);
  };
  for (const trg::sim::SimSample& s : r.trajectory) {
    add(nodes_s, s.t, s.nodes);
    add(edges_s, s.t, s.edges);
    add(frontier_s, s.t, s.frontier);
    if (s.update_ms > 0.0) add(update_s, s.t, s.update_ms);
    if (s.plan_ms > 0.0) add(plan_s, s.t, s.plan_ms);
  }
  std::vector<trg::render::Panel> panels(3);
  panels[0].title = "graph size";
  panels[0].y_label = "count";
  panels[0].series = {std::move(nodes_s), std::move(edges_s)};
  panels[1].title = "frontier";
  panels[1].y_label = "nodes";
  panels[1].series = {std::move(frontier_s)};
  panels[2].title = "update and planning time";
  panels[2].y_label = "time [ms]";
  panels[2].series = {std::move(update_s), std::move(plan_s)};
  trg::render::render_chart_png(figures, panels, "simulated time t [s]");
  fmt::print("wrote     {}, {}, {}, {}", csv, json_file, png, figures);
  if (frames > 0) fmt::print(", {} frames in {}", frames, frames_dir.string());
  fmt::print("\n");
  if (!r.reached) {
    std::fflush(stdout);  // the summary first, also when both go to one pipe
    fmt::print(stderr, "error: goal not reached: {} ({})\n", trg::sim::to_string(r.outcome), ending);
    return kNoPath;
  }
  return kOk;
}

}  // namespace trg::cli
