// The shared part of the `trg` command (common.hpp).
#include "common.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>

#include "physics/robot.hpp"
#include "progress.hpp"
#include "service/workers.hpp"
#include "trg/traversability_tif.hpp"

namespace trg::cli {


/// "X,Y" -> point; throws CLI::ValidationError naming the option.
trg::Point2 parse_xy(const std::string& text, const std::string& option) {
  double x = 0, y = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), " %lf , %lf %c", &x, &y, &extra) != 2 || !std::isfinite(x) || !std::isfinite(y))
    throw CLI::ValidationError(option, "expected X,Y in metres, got '" + text + "'");
  return {x, y};
}

void add_map_options(CLI::App* app, MapOptions& o) {
  app->add_option("--map", o.map, "elevation map: GeoTIFF or any raster GDAL reads, or a .pcd/.ply point cloud")->required();
  app->add_option("--resolution", o.resolution,
                  "cell size [m]: of the elevation map made from a point cloud (required for .pcd/.ply), of a raster "
                  "without a geotransform (PNG heightmaps; required), or to resample a georeferenced raster to (GDAL, bilinear)");
  app->add_option("--band", o.band, "rasters: the band to read (default 1); the summary says which was read")
      ->check(CLI::Range(1, 1000000));
  app->add_option("--min-points", o.min_points, "point clouds: fewest points that make a cell known (default: from the cloud's density)")
      ->check(CLI::Range(1, 1000000));
  app->add_option("--fill-holes", o.fill_holes, "point clouds: fill unknown holes up to this many cells across (default 0: off)")
      ->check(CLI::Range(0, 1000));
  app->add_option("--ground", o.ground,
                  "point clouds: how ground points are found: morphological (default; a progressive morphological filter "
                  "drops canopy, roofs and overhangs) or quantile (every point of a cell)")
      ->check(CLI::IsMember({"morphological", "quantile"}, CLI::ignore_case));
  app->add_option("--ground-quantile", o.ground_quantile, "point clouds: a cell's height is this quantile of its ground points (default 0.1)")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option("--ground-window", o.ground_window,
                  "point clouds, morphological: largest window [m] (default 2); wider objects over no ground stay")
      ->check(CLI::PositiveNumber);
  app->add_option("--ground-slope", o.ground_slope, "point clouds, morphological: the slope (rise/run) ground may have (default 1)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--ground-threshold", o.ground_threshold,
                  "point clouds, morphological: height [m] above the opened ground within which a point is ground (default 0.15)")
      ->check(CLI::PositiveNumber);
  app->add_option("--ground-max-threshold", o.ground_max_threshold,
                  "point clouds, morphological: the threshold's cap [m] as the windows grow (default 0.5)")
      ->check(CLI::PositiveNumber);
  app->add_option("--z-range", o.z_range, "ZMIN,ZMAX [m]: map an 8/16-bit heightmap's value range onto these heights");
  app->add_option("--config", o.config, "parameters YAML (field names of trg::Params)")->check(CLI::ExistingFile);
  app->add_option("--seed", o.seed, "seed of the random sampling (overrides the config)");
  app->add_option("--max-nodes", o.max_nodes,
                  "bound on the graph's nodes (overrides the config; default 5,000,000, about 6 nodes per m^2 of standable ground)")
      ->check(CLI::Range(1, 1'000'000'000));
}

/// --robot and --snap (plan, build, sim).
void add_robot_options(CLI::App* app, MapOptions& o) {
  auto* robot = app->add_option("--robot", o.robot,
                                "planner profile of a robot: quadruped (the paper's Unitree Go1, the defaults) or rover (a small "
                                "skid-steer rover), config/robots/NAME.yaml; not with --config");
  app->get_option("--config")->excludes(robot);
  app->add_option("--snap", o.snap,
                  "move a start or goal the robot cannot stand at to the nearest point where it can, if within R m (0 to 100); "
                  "says where and by how much")
      ->type_name("R")
      ->check(CLI::Range(0.0, 100.0));
}

/// --keep-out, --allowed-area, --avoid (repeatable; plan, build, sim).
void add_zone_options(CLI::App* app, MapOptions& o) {
  app->add_option("--keep-out", o.keep_out,
                  "keep-out zone: GeoJSON Polygon/MultiPolygon (lon/lat, or a crs member; map metres on maps without a "
                  "CRS) or a raster mask (nonzero = in); no robot circle or edge ellipse may meet it (repeatable)")
      ->allow_extra_args(false);
  app->add_option("--allowed-area", o.allowed_area,
                  "allowed area, as --keep-out: the robot stays inside the allowed areas (repeatable)")->allow_extra_args(false);
  app->add_option("--avoid", o.avoid,
                  "FILE:FACTOR avoid zone: eq. 7's cost times 1 + FACTOR (in (0, 1e6]) by the share of an edge inside (repeatable)")
      ->allow_extra_args(false);
}

/// The zone files of the zone options; a bad --avoid before any work.
std::vector<trg::io::ZoneFile> zone_files(const MapOptions& o) {
  std::vector<trg::io::ZoneFile> out;
  for (const auto& f : o.keep_out) out.push_back({trg::ZoneKind::KeepOut, f, 0.0});
  for (const auto& f : o.allowed_area) out.push_back({trg::ZoneKind::Allowed, f, 0.0});
  for (const auto& a : o.avoid) {
    try {
      out.push_back(trg::io::parse_avoid_spec(a));
    } catch (const trg::io::IoError& e) {
      throw CLI::ValidationError("--avoid", e.what());
    }
  }
  return out;
}

/// The zones on the map's grid (empty without zone options), one summary line per file.
trg::ZoneMask load_zone_mask(const std::vector<trg::io::ZoneFile>& files, const trg::io::LoadedMap& loaded) {
  trg::ZoneMask z(loaded.map);
  for (const auto& f : files) {
    const std::size_t before = z.keep_out_cells() + z.allowed_cells() + z.avoid_cells();
    trg::io::add_zone_file(z, loaded.map, loaded.crs, f);
    const std::size_t cells = z.keep_out_cells() + z.allowed_cells() + z.avoid_cells() - before;
    fmt::print("zone      {} {}: {} cells{}\n", trg::to_string(f.kind), f.path, cells,
               f.kind == trg::ZoneKind::Avoid ? fmt::format(", factor {}", f.factor) : std::string());
  }
  return z;
}

void add_build_threads(CLI::App* app, MapOptions& o) {
  app->add_option("--threads", o.threads,
                  "threads for the graph build (0, the default: one per core); the graph is the same for any number")
      ->check(CLI::Range(0, 256));
}

// ---- files read and written, checked before any work (issue 12, items 8 and 10) ------------------

std::string lower_extension(const std::string& file) {
  std::string ext = std::filesystem::path(file).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

/// The inputs of the map options.
void guard_map_inputs(FileGuard& guard, const MapOptions& o) {
  guard.input("--map", o.map);
  guard.input("--config", o.config);
  for (const auto& f : o.keep_out) guard.input("--keep-out", f);
  for (const auto& f : o.allowed_area) guard.input("--allowed-area", f);
  for (const auto& a : o.avoid) guard.input("--avoid", a.substr(0, a.rfind(':')));
}

/// The map of --map (or `file`) through the front door (trg/load_map.hpp). An option that does
/// not fit the file is a usage error naming the option.
trg::io::LoadedMap load_map(const MapOptions& o, const std::string& file) {
  trg::io::MapLoadOptions lo;
  lo.resolution = o.resolution;
  lo.band = o.band;
  if (o.min_points) lo.cloud.min_points = *o.min_points;
  if (o.fill_holes) lo.cloud.fill_holes = *o.fill_holes;
  if (!o.ground.empty()) lo.cloud.ground_method = trg::io::parse_ground_method(o.ground);
  if (o.ground_quantile) lo.cloud.ground_quantile = *o.ground_quantile;
  if (o.ground_window) lo.cloud.morphological.max_window = *o.ground_window;
  if (o.ground_slope) lo.cloud.morphological.slope = *o.ground_slope;
  if (o.ground_threshold) lo.cloud.morphological.initial_distance = *o.ground_threshold;
  if (o.ground_max_threshold) lo.cloud.morphological.max_distance = *o.ground_max_threshold;
  if (!o.z_range.empty()) {
    const trg::Point2 z = parse_xy(o.z_range, "--z-range");
    lo.z_range = std::pair{z.x, z.y};
  }
  try {
    return trg::io::load_map(file.empty() ? o.map : file, lo);
  } catch (const trg::io::MapOptionError& e) {
    const std::string& f = e.field();
    throw CLI::ValidationError(f == "z_range" ? "--z-range" : f == "band" ? "--band" : "--resolution", e.what());
  } catch (const trg::io::PointCloudOptionError& e) {  // a cloud option out of range, or one the cloud does not fit
    static const std::map<std::string, std::string> option = {
        {"resolution", "--resolution"}, {"min_points", "--min-points"}, {"fill_holes", "--fill-holes"},
        {"ground_method", "--ground"}, {"ground_quantile", "--ground-quantile"},
        {"morphological.max_window", "--ground-window"}, {"morphological.slope", "--ground-slope"},
        {"morphological.initial_distance", "--ground-threshold"}, {"morphological.max_distance", "--ground-max-threshold"}};
    const auto it = option.find(e.field());
    throw CLI::ValidationError(it == option.end() ? "--map" : it->second, e.what());
  }
}

/// The bundled robot profiles' names (config/robots/*.yaml), sorted.
std::vector<std::string> robot_profiles() {
  namespace fs = std::filesystem;
  std::vector<std::string> names;
  const std::string known = trg::physics::robot_profile("quadruped");  // the folder they are in
  std::error_code ec;
  if (!known.empty())
    for (const auto& e : fs::directory_iterator(fs::path(known).parent_path(), ec))
      if (e.path().extension() == ".yaml") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

trg::Params load_params(const MapOptions& o) {
  trg::Params p;
  std::string config = o.config;
  if (!o.robot.empty()) {
    config = o.robot.find('/') == std::string::npos ? trg::physics::robot_profile(o.robot) : std::string();
    if (config.empty())
      throw CLI::ValidationError("--robot", fmt::format("'{}': no such robot profile (config/robots/NAME.yaml: {})", o.robot,
                                                        fmt::join(robot_profiles(), ", ")));
    fmt::print("profile   {} (--robot {})\n", config, o.robot);
  }
  if (!config.empty()) {
    std::vector<std::string> warnings;
    p = trg::io::load_params_yaml(config, &warnings);
    for (const auto& w : warnings) fmt::print(stderr, "warning: {}\n", w);
  }
  if (o.seed) p.seed = *o.seed;
  if (o.max_nodes) p.max_nodes = *o.max_nodes;
  p.validate();
  return p;
}

/// Builds the graph from `start`, with progress for builds over 2 s (progress.hpp; the share is
/// estimated from the map's known area).
trg::BuildResult build_graph(const trg::ElevationMap& map, const trg::Params& params, trg::Point2 start, int threads,
                             const trg::Box* bounds, const trg::ZoneMask* zones) {
  const trg::GraphBuilder builder(map, params, zones);
  trg::service::WorkerPool pool(threads);  // evaluations ahead on every worker; the same graph
  const trg::Parallel parallel = pool.parallel();
  trg::cli::Progress progress("building graph");
  const double expected = trg::cli::expected_build_nodes(map, params, bounds);
  trg::BuildResult r = builder.build(start, [&](int nodes, int queued) {
    progress.update(std::min(0.99, nodes / expected), fmt::format("{} nodes, {} queued", nodes, queued), true);
  }, &parallel, bounds);
  progress.finish();
  if (r.status != trg::BuildStatus::Ok)
    throw NoPathError(fmt::format("cannot build the graph from ({}, {}): {}", start.x, start.y, to_string(r.status)));
  return r;
}

/// render_png with progress for pictures that take over 2 s.
void draw_picture(const std::string& file, const trg::ElevationMap& map, const trg::Graph* graph,
                  const std::vector<trg::render::PathLayer>& layers, trg::render::RenderOptions ro) {
  trg::cli::Progress progress("drawing " + file);
  ro.progress = progress.callback();
  trg::render::render_png(file, map, graph, layers, ro);
  progress.finish();
}

void print_map(const trg::io::LoadedMap& loaded, const std::string& file) {
  const trg::ElevationMap& map = loaded.map;
  const auto [lo, hi] = map.height_range();
  fmt::print("map       {}: {} x {} cells at {} m, x [{:.2f}, {:.2f}] y [{:.2f}, {:.2f}], z [{:.2f}, {:.2f}] m, {:.1f} % known\n",
             file, map.cols(), map.rows(), map.resolution(), map.x_min(), map.x_max(), map.y_min(), map.y_max(), lo, hi,
             100.0 * map.known_count() / (static_cast<double>(map.rows()) * map.cols()));
  for (const std::string& n : loaded.notes) fmt::print("map       {}\n", n);
}

void print_graph(const trg::Graph& g, const trg::BuildStats& st, double secs) {
  int valid = 0;
  for (const auto& n : g.nodes()) valid += n.state == trg::NodeState::Valid;
  fmt::print("graph     {} nodes ({} valid), {} edges, built in {:.3f} s ({} samples, {} node and {} edge checks{})\n",
             g.node_count(), valid, g.edge_count(), secs, st.samples, st.node_checks, st.edge_checks,
             st.truncated ? ", TRUNCATED at max_nodes" : "");
  if (st.truncated)
    fmt::print("graph     the build stopped at max_nodes = {}: the graph does not cover all the ground it reaches; "
               "raise it with --max-nodes N or max_nodes in a --config file (about 6 nodes per m^2 of standable ground at the defaults)\n",
               g.node_count());
}

void print_graph(const trg::BuildResult& r, double secs) { print_graph(r.graph, r.stats, secs); }

/// A point as every message prints it.
std::string xy(trg::Point2 p) { return fmt::format("({:.2f}, {:.2f})", p.x, p.y); }

/// The robot's limits, in the summary: what it stands on and the steepest slope it climbs.
void print_robot(const trg::Params& p) {
  fmt::print("robot     r_robot {:.2f} m, h_max {:.2f} m: stands where the ground under it varies by less than h_max, "
             "climbs slopes up to {:.1f} deg (atan(h_max / r_robot))\n",
             p.r_robot, p.h_max, trg::max_slope_deg(p));
}

/// Checks `p` (`what`: "start" or "goal"). Where the robot cannot stand: with --snap R, moved to
/// the nearest standable point within R m (and printed); else refused with the reason and the
/// nearest standable point found. `extra` is added to the message of a point off the map.
PointCheck check_point(const trg::RiskModel& risk, trg::Point2 p, const std::string& what, std::optional<double> snap,
                       const std::string& extra) {
  PointCheck c;
  c.p = p;
  const trg::StandReport rep = trg::explain_stand(risk, p);
  if (rep.standable()) return c;
  const trg::ElevationMap& map = risk.map();
  std::string why = trg::describe(rep);
  if (rep.verdict == trg::StandVerdict::OffMap)
    why += fmt::format(" (the map is x [{:.2f}, {:.2f}], y [{:.2f}, {:.2f}])", map.x_min(), map.x_max(), map.y_min(), map.y_max());
  // the nearest standable point: within --snap, or (for the message) within 10 m more than the point is off the map
  const double look = std::min(100.0, std::max(snap.value_or(0.0), rep.point_off_map_by + 10.0));
  const std::optional<trg::StandablePoint> near = trg::nearest_standable(risk, p, look);
  if (snap && near && near->distance <= *snap + 1e-6) {
    fmt::print("snap      {} {} -> {}: moved {:.2f} m to the nearest point where the robot can stand (--snap {}); {}\n",
               what, xy(p), xy(near->p), near->distance, *snap, why);
    c.p = near->p;
    return c;
  }
  const bool start = what == "start";
  switch (rep.verdict) {
    case trg::StandVerdict::OffMap:
    case trg::StandVerdict::FootprintOffMap:
      c.status = start ? trg::PlanStatus::StartOffMap : trg::PlanStatus::GoalOffMap;
      break;
    case trg::StandVerdict::TooUnknown: c.status = start ? trg::PlanStatus::StartUnknown : trg::PlanStatus::GoalUnknown; break;
    case trg::StandVerdict::InZone: c.status = start ? trg::PlanStatus::StartInZone : trg::PlanStatus::GoalInZone; break;
    default: c.status = start ? trg::PlanStatus::StartNotStandable : trg::PlanStatus::GoalNotStandable;
  }
  c.ok = false;
  c.message = fmt::format("the robot cannot stand at the {} {}: {}", what, xy(p), why);
  if (!extra.empty() && rep.verdict == trg::StandVerdict::OffMap) c.message += "; " + extra;
  if (near) {
    // an R that covers the distance, rounded up to centimetres
    const double r = std::ceil(near->distance * 100.0 - 1e-3) / 100.0;
    c.message += fmt::format("; the nearest point where it can is {}, {:.2f} m away{}", xy(near->p), near->distance,
                             snap ? fmt::format(", beyond --snap {}", *snap)
                                  : fmt::format(" (--snap {:.2f} moves the {} there)", r, what));
  } else {
    c.message += fmt::format("; no point where it can stand within {:.2f} m", look);
  }
  return c;
}

/// The frame of coordinates on the command line and in the outputs: the map's CRS (none for
/// local maps and point clouds), or WGS84 lon/lat with --lonlat.
trg::io::OutputFrame output_frame(const MapOptions& mo, const trg::io::LoadedMap& loaded, bool lonlat) {
  trg::io::OutputFrame f;
  f.crs = loaded.crs;
  f.lonlat = lonlat;
  if (lonlat && f.crs.empty())
    throw CLI::ValidationError("--lonlat", "map '" + mo.map + "' has no coordinate reference system, so it cannot take longitude/latitude");
  return f;
}

/// A graph loaded from a file. One built on another map (its map signature differs) is refused
/// unless `allow_mismatch`; then every node and edge is re-checked against this map and what
/// fails there is dropped (trg::io::fit_graph_to_map).
trg::io::GraphFile load_graph_file(const std::string& file, const trg::ElevationMap& map, bool allow_mismatch,
                                   const trg::ZoneMask* zones) {
  const auto t0 = Clock::now();
  trg::cli::Progress progress("loading graph");
  trg::io::GraphFile g = trg::io::load_graph(file, progress.callback());
  progress.finish();
  for (const auto& w : g.warnings) fmt::print(stderr, "warning: graph '{}': {}\n", file, w);
  fmt::print("graph     {}: {} nodes, {} edges, loaded in {:.3f} s (written by {}, format {})\n", file, g.graph.node_count(),
             g.graph.live_edge_count(), seconds_since(t0), g.writer, g.version);
  const int edges_before = g.graph.live_edge_count();
  trg::io::MapFit fit;
  try {
    fit = trg::io::fit_graph_to_map(g, map, allow_mismatch, file, zones);
  } catch (const trg::io::MapMismatchError& e) {
    throw trg::io::MapMismatchError(std::string(e.what()) +
                                    "; pass --allow-map-mismatch to re-check the graph against this map and drop what fails there");
  }
  if (!fit.same_map) {
    const trg::RecheckStats& r = fit.recheck;
    fmt::print(stderr, "warning: graph '{}': {}\n", file, fit.mismatch);
    fmt::print("recheck   against this map and zones (--allow-map-mismatch): dropped {} of {} nodes and {} of {} edges ({} re-weighted)\n",
               r.nodes_dropped, r.nodes_checked, r.edges_dropped, edges_before, r.edges_reweighted);
  }
  return g;
}

/// --traversability: the GeoTIFF of trg::traversability() in the map's CRS, and what it holds.
void write_traversability(const std::string& file, const trg::ElevationMap& map, const trg::Params& params,
                          const trg::Graph& graph, const trg::io::Crs& crs, const trg::ZoneMask* zones) {
  const auto t0 = Clock::now();
  const std::vector<float> t = trg::traversability(trg::RiskModel(map, params, zones), graph);
  trg::io::write_traversability_tif(file, map, t, crs);
  std::size_t reached = 0, not_standable = 0, not_reached = 0;
  for (const float v : t) {
    reached += v >= 0.0f;
    not_standable += v == trg::kNotStandable;
    not_reached += v == trg::kNotReached;
  }
  const double n = static_cast<double>(t.size());
  fmt::print("wrote     {} (traversability{}: the best edge risk on {:.1f} % of the cells, -1 not standable on {:.1f} %, -2 "
             "standable but not reached on {:.1f} %, NaN unknown; {:.2f} s)\n",
             file, crs.empty() ? ", local metres" : ", " + crs.name, 100.0 * reached / n, 100.0 * not_standable / n,
             100.0 * not_reached / n, seconds_since(t0));
}

}  // namespace trg::cli
