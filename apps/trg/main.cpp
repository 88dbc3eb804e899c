// The `trg` command: build a Traversal Risk Graph on a map and plan safe paths on it.
#include <fmt/core.h>
#include <fmt/format.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <thread>

#include "bench_paper.hpp"
#include "bench_scale.hpp"
#include "bench_physics.hpp"
#include "physics/robot.hpp"
#include "progress.hpp"
#include "traverse.hpp"
#include "serve/http_rules.hpp"
#include "serve/server.hpp"
#include "service/workers.hpp"
#include "sim/record.hpp"
#include "sim/sim.hpp"
#include "trg/atomic_file.hpp"
#include "trg/graph_file.hpp"
#include "trg/io.hpp"
#include "trg/load_map.hpp"
#include "trg/manager.hpp"
#include "trg/navigator.hpp"
#include "trg/pointcloud.hpp"
#include "trg/render.hpp"
#include "trg/traversability_tif.hpp"
#include "trg/trg.hpp"
#include "trg/zones_io.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Exit codes of the command.
enum Exit : int { kOk = 0, kError = 1, kUsage = 2, kNoPath = 3 };

/// A request the robot cannot carry out (exit code 3, "no path"): a start or goal it cannot stand
/// at, a graph that cannot be built from the start.
struct NoPathError : std::runtime_error {
  using std::runtime_error::runtime_error;
};


/// "X,Y" -> point; throws CLI::ValidationError naming the option.
trg::Point2 parse_xy(const std::string& text, const std::string& option) {
  double x = 0, y = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), " %lf , %lf %c", &x, &y, &extra) != 2 || !std::isfinite(x) || !std::isfinite(y))
    throw CLI::ValidationError(option, "expected X,Y in metres, got '" + text + "'");
  return {x, y};
}

struct MapOptions {
  std::string map;
  std::optional<double> resolution;
  std::optional<int> band;        // rasters
  std::optional<int> min_points;  // point clouds (unset: the library's default)
  std::optional<int> fill_holes;
  std::string ground;  // point clouds: morphological | quantile (empty: the library's default)
  std::optional<double> ground_quantile, ground_window, ground_slope, ground_threshold, ground_max_threshold;
  std::string z_range;  // "ZMIN,ZMAX" for PNG heightmaps
  std::string config;
  std::optional<std::uint64_t> seed;
  int threads = 0;  // for the graph build; 0: one per hardware thread
  std::string robot;          // --robot NAME: the planner profile config/robots/NAME.yaml (plan, build, sim)
  std::optional<double> snap;  // --snap R: move a start/goal the robot cannot stand at up to R m (plan, build, sim)
  std::vector<std::string> keep_out, allowed_area, avoid;  // zone files (plan, build, sim; issue 16)
};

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

/// The files a command reads and writes. check() refuses, before anything is loaded or built, an
/// output that is the same file as an input (device and inode, symlinks followed: `build --save
/// map.tif --map map.tif` must not destroy the map), one named twice, one with an unknown
/// extension, one whose folder is missing or not writable, and one that is a folder or a device.
class FileGuard {
 public:
  void input(const std::string& option, const std::string& path) {
    if (!path.empty()) inputs_.push_back({option, path});
  }
  /// An output file; `extensions` lower case with the dot (".png"), empty for any.
  void output(const std::string& option, const std::string& path, std::vector<std::string> extensions = {}) {
    if (!path.empty()) outputs_.push_back({option, path, std::move(extensions), false});
  }
  /// An output folder (made later when missing) and the files the command writes into it.
  void folder(const std::string& option, const std::string& dir, const std::vector<std::string>& names) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::path existing = fs::absolute(dir, ec);  // the nearest folder that exists must take the new ones
    while (!existing.empty() && !fs::exists(existing, ec) && existing != existing.parent_path()) existing = existing.parent_path();
    if (!fs::is_directory(existing, ec))
      throw CLI::ValidationError(option, "'" + dir + "': '" + existing.string() + "' is not a folder");
    if (::access(existing.c_str(), W_OK | X_OK) != 0)
      throw CLI::ValidationError(option, "'" + dir + "': folder '" + existing.string() + "' is not writable");
    for (const auto& n : names) outputs_.push_back({option, (fs::path(dir) / n).string(), {}, true});
  }
  /// The inputs given so far: option, path.
  const std::vector<std::pair<std::string, std::string>>& inputs() const { return inputs_; }
  void check() const {
    namespace fs = std::filesystem;
    for (std::size_t k = 0; k < outputs_.size(); ++k) {
      const Output& o = outputs_[k];
      for (const auto& [in_option, in] : inputs_)
        if (trg::io::same_file(o.path, in))
          throw CLI::ValidationError(o.option, "'" + o.path + "' is the same file as the " + in_option + " input '" + in +
                                                   "': refusing to overwrite an input");
      std::error_code ec;
      for (std::size_t j = 0; j < k; ++j)
        if (trg::io::same_file(o.path, outputs_[j].path) ||
            fs::absolute(o.path, ec).lexically_normal() == fs::absolute(outputs_[j].path, ec).lexically_normal())
          throw CLI::ValidationError(o.option, "'" + o.path + "' is also the " + outputs_[j].option + " output");
      if (!o.extensions.empty() &&
          std::find(o.extensions.begin(), o.extensions.end(), lower_extension(o.path)) == o.extensions.end()) {
        std::string list;
        for (std::size_t i = 0; i < o.extensions.size(); ++i)
          list += (i == 0 ? "" : i + 1 == o.extensions.size() ? " or " : ", ") + o.extensions[i];
        throw CLI::ValidationError(o.option, "'" + o.path + "': unknown output format (use " + list + ")");
      }
      // (a file in a folder still to be made: folder() checked the folder can be made)
      if (o.in_folder && !fs::is_directory(fs::path(o.path).parent_path(), ec)) continue;
      try {
        trg::io::check_output_path(o.path);
      } catch (const trg::io::IoError& e) {
        throw CLI::ValidationError(o.option, e.what());
      }
    }
  }

 private:
  struct Output {
    std::string option, path;
    std::vector<std::string> extensions;
    bool in_folder = false;
  };
  std::vector<std::pair<std::string, std::string>> inputs_;  // option, path
  std::vector<Output> outputs_;
};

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
trg::io::LoadedMap load_map(const MapOptions& o, const std::string& file = {}) {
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
  p.validate();
  return p;
}

/// Builds the graph from `start`, with progress for builds over 2 s (progress.hpp; the share is
/// estimated from the map's known area).
trg::BuildResult build_graph(const trg::ElevationMap& map, const trg::Params& params, trg::Point2 start, int threads,
                             const trg::Box* bounds = nullptr, const trg::ZoneMask* zones = nullptr) {
  const trg::GraphBuilder builder(map, params, zones);
  trg::service::WorkerPool pool(threads);  // evaluations ahead on every worker; the same graph
  const trg::Parallel parallel = pool.parallel();
  trg::cli::Progress progress("building graph");
  const double expected = trg::cli::expected_build_nodes(map, params);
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

void print_graph(const trg::BuildResult& r, double secs) {
  int valid = 0;
  for (const auto& n : r.graph.nodes()) valid += n.state == trg::NodeState::Valid;
  fmt::print("graph     {} nodes ({} valid), {} edges, built in {:.3f} s ({} samples, {} node and {} edge checks{})\n",
             r.graph.node_count(), valid, r.graph.edge_count(), secs, r.stats.samples, r.stats.node_checks, r.stats.edge_checks,
             r.stats.truncated ? ", TRUNCATED at max_nodes" : "");
}

// ---- the start and goal: why the robot cannot stand there, --snap (issue 15) ----------------------

/// --safety into the parameters; a value out of range is a usage error naming the option.
void set_safety(trg::Params& p, double safety) {
  p.safety_factor = safety;
  try {
    p.validate();
  } catch (const trg::ParamError& e) {
    throw CLI::ValidationError("--safety", fmt::format("{}: {}", safety, e.what()));
  }
}

/// A point as every message prints it.
std::string xy(trg::Point2 p) { return fmt::format("({:.2f}, {:.2f})", p.x, p.y); }

/// The robot's limits, in the summary: what it stands on and the steepest slope it climbs.
void print_robot(const trg::Params& p) {
  fmt::print("robot     r_robot {:.2f} m, h_max {:.2f} m: stands where the ground under it varies by less than h_max, "
             "climbs slopes up to {:.1f} deg (atan(h_max / r_robot))\n",
             p.r_robot, p.h_max, trg::max_slope_deg(p));
}

/// A start or goal checked before any graph is built (trg/standing.hpp).
struct PointCheck {
  trg::Point2 p;        // where to plan from / to: as given, or moved by --snap
  bool ok = true;       // the robot can stand at p
  trg::PlanStatus status = trg::PlanStatus::Found;  // else why not, as the planner names it
  std::string message;  // else one line: what, where and why, and the nearest standable point
};

/// Checks `p` (`what`: "start" or "goal"). Where the robot cannot stand: with --snap R, moved to
/// the nearest standable point within R m (and printed); else refused with the reason and the
/// nearest standable point found. `extra` is added to the message of a point off the map.
PointCheck check_point(const trg::RiskModel& risk, trg::Point2 p, const std::string& what, std::optional<double> snap,
                       const std::string& extra = {}) {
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

struct PlanOptions {
  std::string start, goal, image, graph;
  bool lonlat = false;
  bool allow_map_mismatch = false;
  std::optional<double> safety;
  std::vector<std::string> outs;
  bool compare = false;
  bool smoothed = false;  // --smoothed: a CSV --out holds the smoothed path
  std::string traversability;  // --traversability F.tif
  int image_size = 1200;
  std::optional<double> build_radius;  // build only within this distance of the start [m]
  bool full_build = false;             // build the whole map even when it is big
};

/// Maps with more cells than this get a corridor build round the query (trg plan without
/// --graph): 4e6 cells is 200 m x 200 m at 0.1 m.
constexpr double kCorridorCells = 4e6;

/// The box round start and goal with `margin` [m] on every side, clipped to the map.
trg::Box corridor_box(const trg::ElevationMap& map, trg::Point2 a, trg::Point2 b, double margin) {
  return {std::max(map.x_min(), std::min(a.x, b.x) - margin), std::max(map.y_min(), std::min(a.y, b.y) - margin),
          std::min(map.x_max(), std::max(a.x, b.x) + margin), std::min(map.y_max(), std::max(a.y, b.y) + margin)};
}

bool covers_map(const trg::ElevationMap& map, const trg::Box& b) {
  return b.x0 <= map.x_min() && b.y0 <= map.y_min() && b.x1 >= map.x_max() && b.y1 >= map.y_max();
}

/// The graph for one query on the map: the whole map's, or on a big map (or with --build-radius)
/// one built only in a corridor round the query, widened (margin doubled) while the path runs
/// along a side of the corridor that is not the map's edge or no path is found in it. Prints
/// which it built. The corridor's path is optimal on the corridor's graph; the whole map's
/// graph (another sampling) may hold a slightly different one.
trg::BuildResult build_for_query(const trg::ElevationMap& map, const trg::Params& params, trg::Point2 start, trg::Point2 goal,
                                 const MapOptions& mo, const PlanOptions& po, const trg::ZoneMask* zones) {
  const double cells = static_cast<double>(map.rows()) * map.cols();
  const auto t0 = Clock::now();
  if (po.build_radius) {
    const trg::Box b = corridor_box(map, start, start, *po.build_radius);
    trg::BuildResult built = build_graph(map, params, start, mo.threads, &b, zones);
    print_graph(built, seconds_since(t0));
    fmt::print("build     within {:.1f} m of the start (--build-radius): x [{:.1f}, {:.1f}] y [{:.1f}, {:.1f}]; paths are optimal on this graph only\n",
               *po.build_radius, b.x0, b.x1, b.y0, b.y1);
    return built;
  }
  if (po.full_build || cells <= kCorridorCells) {
    trg::BuildResult built = build_graph(map, params, start, mo.threads, nullptr, zones);
    print_graph(built, seconds_since(t0));
    return built;
  }
  double margin = std::max(10.0, 0.5 * std::hypot(goal.x - start.x, goal.y - start.y));
  for (int round = 1;; ++round) {
    const trg::Box b = corridor_box(map, start, goal, margin);
    const bool whole = covers_map(map, b);
    trg::BuildResult built = build_graph(map, params, start, mo.threads, whole ? nullptr : &b, zones);
    if (whole) {
      print_graph(built, seconds_since(t0));
      fmt::print("build     the whole map (a corridor round the query would have been as big)\n");
      return built;
    }
    const trg::Planner probe(built.graph, map, params, zones);
    const trg::PlanResult r = probe.plan(start, goal, po.safety ? *po.safety : params.safety_factor);
    // a side of the corridor the path comes near (within 2 r_exp), where the map goes on
    const double near = 2.0 * params.r_exp;
    bool on_side = !r.found();
    for (const trg::Point3& p : r.path.points)
      on_side |= (p.x - b.x0 < near && b.x0 > map.x_min()) || (b.x1 - p.x < near && b.x1 < map.x_max()) ||
                 (p.y - b.y0 < near && b.y0 > map.y_min()) || (b.y1 - p.y < near && b.y1 < map.y_max());
    if (!on_side) {
      print_graph(built, seconds_since(t0));
      const double share = 100.0 * (b.x1 - b.x0) * (b.y1 - b.y0) / ((map.x_max() - map.x_min()) * (map.y_max() - map.y_min()));
      fmt::print("build     a corridor round the query, x [{:.1f}, {:.1f}] y [{:.1f}, {:.1f}] ({:.1f} % of the map, {} round{}): "
                 "the path is optimal on the corridor's graph (--full-build builds the whole map)\n",
                 b.x0, b.x1, b.y0, b.y1, share, round, round == 1 ? "" : "s");
      return built;
    }
    fmt::print("build     corridor x [{:.1f}, {:.1f}] y [{:.1f}, {:.1f}]: {}; widening\n", b.x0, b.x1, b.y0, b.y1,
               r.found() ? "the path runs along its side" : std::string("no path in it (") + trg::to_string(r.status) + ")");
    margin *= 2.0;
  }
}

void print_path(const trg::PlanResult& plan, double safety, double secs) {
  fmt::print("path      Gamma = {:<4} {:.2f} m ({} waypoints, straight line {:.2f} m), W = {:.4f}, planned in {:.3f} ms ({} nodes expanded)\n",
             safety, plan.metrics.length, plan.metrics.nodes, plan.metrics.direct_distance, plan.metrics.normalised_risk,
             secs * 1e3, plan.expanded);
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
trg::io::GraphFile load_graph_file(const std::string& file, const trg::ElevationMap& map, bool allow_mismatch = false,
                                   const trg::ZoneMask* zones = nullptr) {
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

/// The file of one --compare strategy's path: "P.csv" -> "P_gamma3.csv".
std::string compare_file(const std::string& out, double safety) {
  const std::filesystem::path p(out);
  return (p.parent_path() / fmt::format("{}_gamma{}{}", p.stem().string(), safety, p.extension().string())).string();
}

int run_plan(const MapOptions& mo, const PlanOptions& po) {
  trg::Point2 start = parse_xy(po.start, "--start"), goal = parse_xy(po.goal, "--goal");
  const std::vector<trg::io::ZoneFile> zone_list = zone_files(mo);
  FileGuard files;
  guard_map_inputs(files, mo);
  files.input("--graph", po.graph);
  for (const auto& f : po.outs) {
    files.output("--out", f, {".csv", ".json", ".geojson"});
    if (po.compare)
      for (const double safety : {1.0, 3.0, 10.0}) files.output("--out (--compare)", compare_file(f, safety), {".csv", ".json", ".geojson"});
  }
  files.output("--image", po.image, {".png"});
  files.output("--traversability", po.traversability, {".tif", ".tiff"});
  files.check();
  trg::Params params = load_params(mo);
  if (po.safety) set_safety(params, *po.safety);  // a bad --safety before any work
  const trg::io::LoadedMap loaded = load_map(mo);
  const trg::ElevationMap& map = loaded.map;
  print_map(loaded, mo.map);
  const trg::io::OutputFrame frame = output_frame(mo, loaded, po.lonlat);
  const trg::ZoneMask zones = load_zone_mask(zone_list, loaded);
  std::string start_hint, goal_hint;  // --lonlat: an off-map point whose swapped order is on the map
  if (po.lonlat) {
    const trg::io::LonLatTransform t(frame.crs);
    const auto swapped_hint = [&](trg::Point2 ll, const char* option) {
      try {
        const trg::Point2 q = t.from_lonlat({ll.y, ll.x});
        if (map.contains(q))
          return fmt::format("with --lonlat the order is LON,LAT: {} {:.7f},{:.7f} (swapped) would be on the map, at {}", option,
                             ll.y, ll.x, xy(q));
      } catch (const std::exception&) {
      }
      return std::string();
    };
    start_hint = swapped_hint(start, "--start");
    goal_hint = swapped_hint(goal, "--goal");
    start = t.from_lonlat(start);
    goal = t.from_lonlat(goal);
    fmt::print("frame     {} (EPSG {}): start ({:.3f}, {:.3f}), goal ({:.3f}, {:.3f})\n", frame.crs.name, frame.crs.epsg,
               start.x, start.y, goal.x, goal.y);
  }
  trg::Graph graph;
  if (!po.graph.empty()) {
    trg::io::GraphFile g = load_graph_file(po.graph, map, po.allow_map_mismatch, &zones);
    if (!mo.config.empty() || mo.seed || !mo.robot.empty())
      fmt::print(stderr, "warning: --config/--robot/--seed ignored for construction: the graph file's parameters are used\n");
    params = g.params;
    graph = std::move(g.graph);
  }
  if (po.safety) params.safety_factor = *po.safety;
  params.validate();
  print_robot(params);
  trg::render::RenderOptions ro;
  ro.max_side_px = po.image_size;
  ro.zones = &zones;  // drawn under the graph (issue 16)
  // outputs that say there is no path (JSON/GeoJSON: the status and message, no path; CSV: the
  // header only), so that no earlier "found" file is left under these names
  const auto no_path = [&](const trg::PlanResult& plan) {
    ro.start = start;
    ro.goal = goal;
    for (const auto& f : po.outs) {
      trg::io::write_plan(f, plan, params.safety_factor, frame);
      fmt::print("wrote     {} (no path: {})\n", f, trg::to_string(plan.status));
    }
    if (!po.image.empty()) {
      ro.title = fmt::format("no path: {}", trg::describe(plan.status));
      draw_picture(po.image, map, graph.node_count() > 0 ? &graph : nullptr, {}, ro);
      fmt::print("wrote     {} (no path: the map{}, start and goal)\n", po.image, graph.node_count() > 0 ? ", the graph" : "");
    }
    std::fflush(stdout);  // the summary first, also when both go to one pipe
    fmt::print(stderr, "error: no path: {}\n", plan.message);
    return kNoPath;
  };
  {  // start and goal before any graph is built: why the robot cannot stand there; --snap
    const trg::RiskModel risk(map, params, &zones);
    const PointCheck s = check_point(risk, start, "start", mo.snap, start_hint);
    const PointCheck g = check_point(risk, goal, "goal", mo.snap, goal_hint);
    if (!s.ok || !g.ok) {
      trg::PlanResult refused;
      refused.status = !s.ok ? s.status : g.status;
      refused.message = !s.ok ? s.message : g.message;
      if (!s.ok && !g.ok) refused.message += "; and " + g.message;
      return no_path(refused);
    }
    start = s.p;
    goal = g.p;
  }
  if (po.graph.empty()) {
    trg::BuildResult built = build_for_query(map, params, start, goal, mo, po, &zones);
    graph = std::move(built.graph);
  }
  if (!po.traversability.empty()) write_traversability(po.traversability, map, params, graph, loaded.crs, &zones);
  trg::Planner planner(graph, map, params, &zones);
  const auto t1 = Clock::now();
  const trg::PlanResult plan = planner.plan(start, goal);
  const double plan_s = seconds_since(t1);
  ro.start = start;
  ro.goal = goal;
  if (!plan.found()) return no_path(plan);
  print_path(plan, params.safety_factor, plan_s);
  // a path to a file: with --smoothed a CSV holds the smoothed path (its segments scored as
  // edges are, EdgeMode::Score); JSON and GeoJSON always hold both
  const auto write_out = [&](const std::string& f, const trg::PlanResult& r, double safety) {
    if (po.smoothed && r.found() && lower_extension(f) == ".csv") {
      trg::Path sp;
      sp.points = r.smoothed;
      const trg::PathRisk pr = trg::path_risk(sp.points, trg::RiskModel(map, params));
      for (const trg::SegmentRisk& seg : pr.segments) sp.segment_w.push_back(seg.w);
      trg::io::write_path_csv(f, sp, frame, &pr);
      return std::string(" (the smoothed path)");
    }
    trg::io::write_plan(f, r, safety, frame);
    return r.found() ? std::string() : fmt::format(" (no path: {})", trg::to_string(r.status));
  };
  for (const auto& f : po.outs) fmt::print("wrote     {}{}\n", f, write_out(f, plan, params.safety_factor));
  std::vector<trg::render::PathLayer> layers;
  const auto layer = [](const trg::PlanResult& r, double safety, const char* name, trg::render::Colour c) {
    trg::render::PathLayer l;
    l.points = r.smoothed;
    l.colour = c;
    l.label = fmt::format("{}Gamma = {}: L = {:.1f} m, W = {:.3f}", name, safety, r.metrics.length, r.metrics.normalised_risk);
    return l;
  };
  if (po.compare) {
    // the paper's three strategies side by side (Table II)
    const struct {
      double safety;
      const char* name;
      trg::render::Colour colour;
    } strategies[] = {{1.0, "optimistic, ", {0.95, 0.75, 0.0}},
                      {3.0, "balanced, ", {0.0, 0.75, 0.15}},
                      {10.0, "conservative, ", {0.1, 0.35, 1.0}}};
    for (const auto& st : strategies) {
      const auto t2 = Clock::now();
      const trg::PlanResult r = planner.plan(start, goal, st.safety);
      print_path(r, st.safety, seconds_since(t2));
      if (r.found()) layers.push_back(layer(r, st.safety, st.name, st.colour));
      for (const auto& f : po.outs) {  // each strategy's path in its own file: P_gamma1.csv, ...
        const std::string g = compare_file(f, st.safety);
        fmt::print("wrote     {}{}\n", g, write_out(g, r, st.safety));
      }
    }
  } else {
    layers.push_back(layer(plan, params.safety_factor, "TRG path, ", {0.0, 0.75, 0.15}));
  }
  if (!po.image.empty()) {
    draw_picture(po.image, map, &graph, layers, ro);
    fmt::print("wrote     {}\n", po.image);
  }
  return kOk;
}

struct BuildOptions {
  std::string start, json, image, save, geojson, traversability;
};

int run_build(const MapOptions& mo, const BuildOptions& bo) {
  trg::Point2 start = parse_xy(bo.start, "--start");
  const std::vector<trg::io::ZoneFile> zone_list = zone_files(mo);
  FileGuard files;
  guard_map_inputs(files, mo);
  files.output("--save", bo.save, {".trg"});
  files.output("--geojson", bo.geojson, {".geojson", ".json"});
  files.output("--json", bo.json, {".json"});
  files.output("--image", bo.image, {".png"});
  files.output("--traversability", bo.traversability, {".tif", ".tiff"});
  files.check();
  const trg::Params params = load_params(mo);
  const trg::io::LoadedMap loaded = load_map(mo);
  const trg::ElevationMap& map = loaded.map;
  print_map(loaded, mo.map);
  const trg::ZoneMask zones = load_zone_mask(zone_list, loaded);
  print_robot(params);
  {  // the start before the build: why the robot cannot stand there; --snap
    const PointCheck s = check_point(trg::RiskModel(map, params, &zones), start, "start", mo.snap);
    if (!s.ok) throw NoPathError(s.message);
    start = s.p;
  }
  const auto t0 = Clock::now();
  const trg::BuildResult built = build_graph(map, params, start, mo.threads, nullptr, &zones);
  print_graph(built, seconds_since(t0));
  if (!bo.traversability.empty()) write_traversability(bo.traversability, map, params, built.graph, loaded.crs, &zones);
  const std::string& json = bo.json;
  const std::string& image = bo.image;
  if (!bo.save.empty()) {
    const auto t1 = Clock::now();
    trg::cli::Progress progress("saving graph");
    trg::io::save_graph(bo.save, built.graph, params, map, progress.callback(), zones.signature());
    progress.finish();
    fmt::print("wrote     {} ({:.1f} MB in {:.3f} s)\n", bo.save, std::filesystem::file_size(bo.save) / 1e6, seconds_since(t1));
  }
  if (!bo.geojson.empty()) {
    trg::io::write_graph_geojson(bo.geojson, built.graph, params.safety_factor, output_frame(mo, loaded, false));
    fmt::print("wrote     {}\n", bo.geojson);
  }
  if (!json.empty()) {
    trg::io::write_graph_json(json, built.graph);
    fmt::print("wrote     {}\n", json);
  }
  if (!image.empty()) {
    trg::render::RenderOptions ro;
    ro.start = start;
    ro.zones = &zones;
    draw_picture(image, map, &built.graph, {}, ro);
    fmt::print("wrote     {}\n", image);
  }
  return kOk;
}


// ---- trg sim: closed-loop simulation (issue 3) ---------------------------------------------------

struct SimCliOptions {
  std::string start, goal, prior = "none", out = "out/sim";
  std::optional<double> heading_deg;
  double sensor_radius = 5.0, speed = 0.5, time_limit = 600.0, frame_period = 2.0;
  bool circular = false;
  int frame_size = 500;
  std::vector<std::string> walls;
  double zones_at = 0.0;  // when the zone options come into force [s]
};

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

// ---- trg serve: the browser viewer's HTTP API (issue 6) ------------------------------------------

struct ServeOptions {
  std::string graph, start, host = "127.0.0.1", web = TRG_WEB_DIR, sim, token;
  std::string traverse;  // a trg traverse --out directory to replay
  std::vector<std::string> allow_hosts;
  int port = 8080;
  bool allow_map_mismatch = false;
  int landmarks = 8;  // ALT landmarks kept in the background (0: none)
};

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

}  // namespace

int main(int argc, char** argv) {
  trg::cli::line_buffer_stdout();  // a pipe or a file gets each line as it is printed
  CLI::App app{"trg: safe paths for ground robots on rough terrain (TRG-planner, RA-L 2025)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "trg 0.1.0");

  MapOptions plan_map;
  PlanOptions plan_opts;
  CLI::App* plan = app.add_subcommand("plan", "build the graph from the start and plan a path to the goal");
  add_map_options(plan, plan_map);
  add_robot_options(plan, plan_map);
  add_zone_options(plan, plan_map);
  add_build_threads(plan, plan_map);
  plan->add_option("--start", plan_opts.start, "start X,Y in the map's frame (its CRS, metres), or LON,LAT with --lonlat")
      ->required();
  plan->add_option("--goal", plan_opts.goal, "goal X,Y in the map's frame, or LON,LAT with --lonlat")->required();
  plan->add_option("--graph", plan_opts.graph, "plan on this prebuilt graph (trg build --save) instead of building one")
      ->check(CLI::ExistingFile);
  plan->add_flag("--allow-map-mismatch", plan_opts.allow_map_mismatch,
                 "with --graph: use a graph built on another map (its map signature differs) after re-checking every "
                 "node and edge against this map and dropping what fails there; without it such a graph is refused");
  plan->add_flag("--lonlat", plan_opts.lonlat,
                 "--start/--goal and the written paths in WGS84 longitude/latitude (the map needs a CRS)");
  plan->add_option("--safety", plan_opts.safety, "safety factor Gamma (eq. 7), >= 0; default from the config (3.0)");
  plan->add_option("--out", plan_opts.outs, "write the path: .csv, .json or .geojson (repeatable)");
  plan->add_option("--image", plan_opts.image, "write a PNG of terrain, graph and path");
  // a 8192 px square is 256 MB of pixels (20000 px was 1.6 GB)
  plan->add_option("--image-size", plan_opts.image_size, "longest side of the PNG in pixels, 16 to 8192")->check(CLI::Range(16, 8192));
  plan->add_flag("--compare", plan_opts.compare,
                 "also plan with Gamma = 1, 3 and 10 (optimistic, balanced, conservative), draw all three and write "
                 "each to its own file next to every --out (P_gamma1.csv, P_gamma3.csv, P_gamma10.csv)");
  plan->add_option("--traversability", plan_opts.traversability,
                    "write a GeoTIFF on the map's grid and CRS: per cell the best edge risk w of the graph's nodes there, "
                    "-1 where the robot cannot stand, -2 where it could but the graph does not reach, NaN unknown");
  plan->add_flag("--smoothed", plan_opts.smoothed,
                 "a .csv --out holds the smoothed path (the one the pictures draw) instead of the graph's waypoints; "
                 "its segments' risk is scored on the map");
  auto* radius_opt = plan->add_option("--build-radius", plan_opts.build_radius,
                                      "build the graph only within R m of the start (paths are then optimal on that graph)")
                         ->check(CLI::Range(1.0, 1e6));
  plan->add_flag("--full-build", plan_opts.full_build,
                 "build the whole map even when it is big (by default maps over 4e6 cells get a corridor round the query)")
      ->excludes(radius_opt);

  MapOptions build_map;
  BuildOptions build_opts;
  CLI::App* build = app.add_subcommand("build", "build the graph from a start position and report it");
  add_map_options(build, build_map);
  add_robot_options(build, build_map);
  add_zone_options(build, build_map);
  add_build_threads(build, build_map);
  build->add_option("--start", build_opts.start, "start X,Y [m] in the map frame")->required();
  build->add_option("--save", build_opts.save, "save the graph (binary, versioned, checked) for trg plan --graph");
  build->add_option("--geojson", build_opts.geojson,
                    "write the graph as GeoJSON in the Nav2 Route Server's graph layout (nodes, directed edges with d, w, cost)");
  build->add_option("--json", build_opts.json, "write nodes (x, y, z, state) and edges (i, j, d, w) as JSON");
  build->add_option("--image", build_opts.image, "write a PNG of terrain and graph");
  build->add_option("--traversability", build_opts.traversability,
                    "write a GeoTIFF on the map's grid and CRS: per cell the best edge risk w of the graph's nodes there, "
                    "-1 where the robot cannot stand, -2 where it could but the graph does not reach, NaN unknown");

  MapOptions sim_map;
  SimCliOptions sim_opts;
  CLI::App* simc = app.add_subcommand(
      "sim",
      "closed-loop simulation: a robot senses the true map through a local window, keeps its graph up to date, "
      "replans and drives (pure pursuit) to the goal");
  simc->footer(
      "The true terrain is --map plus the --add-wall walls. --prior is what the robot knows at the start: none "
      "(nothing: it explores through frontier sub-goals), full (the map WITHOUT the added walls: the paper's Fig. 5, "
      "where the prior lacks a wall the robot then meets) or a raster of the same geometry. Writes trajectory.csv, "
      "run.json, final.png, figures.png (graph size, frontier and update/planning times over simulated time) and "
      "frames/frame_NNNN.png to --out. Exit code 0 when the goal is reached, 3 otherwise.");
  add_map_options(simc, sim_map);
  add_robot_options(simc, sim_map);
  add_zone_options(simc, sim_map);
  simc->add_option("--start", sim_opts.start, "start X,Y [m] in the map frame")->required();
  simc->add_option("--goal", sim_opts.goal, "goal X,Y [m] in the map frame")->required();
  simc->add_option("--heading", sim_opts.heading_deg, "start heading [deg], 0 = east, counter-clockwise (default 0)");
  simc->add_option("--prior", sim_opts.prior, "none | full | PRIOR.tif: the robot's map at the start (default none)");
  simc->add_option("--sensor-radius", sim_opts.sensor_radius,
                   "half-width of the square sensor window [m], from the map's resolution to 10000 (default 5)");
  simc->add_flag("--circular", sim_opts.circular, "a disc of --sensor-radius instead of a square");
  simc->add_option("--speed", sim_opts.speed, "forward speed [m/s], in (0, 10] (default 0.5)");
  simc->add_option("--add-wall", sim_opts.walls,
                   "X1,Y1,X2,Y2,H: a wall 0.3 m thick and H m high on the segment, in the true terrain only (repeatable)");
  simc->add_option("--zones-at", sim_opts.zones_at,
                   "simulated time [s] at which the --keep-out/--allowed-area/--avoid zones come into force (default 0: from the start)");
  simc->add_option("--time-limit", sim_opts.time_limit, "simulated seconds before giving up, in (0, 86400] (default 600)");
  simc->add_option("--out", sim_opts.out, "output directory (default out/sim)");
  simc->add_option("--frame-period", sim_opts.frame_period,
                   "simulated seconds between frames, 0 for none; at least 0.1 and --time-limit / 10000 (default 2)");
  simc->add_option("--frame-size", sim_opts.frame_size, "longest side of a frame in pixels, 16 to 4096 (default 500)")
      ->check(CLI::Range(16, 4096));

  MapOptions serve_map;
  ServeOptions serve_opts;
  CLI::App* servec = app.add_subcommand("serve", "HTTP API and browser viewer: terrain, graph, planning, sim replay");
  servec->footer("Prints 'listening on http://HOST:PORT' when ready; SIGINT/SIGTERM stop it. The page is web/dist "
                 "(make web). API: GET /api/info, /api/terrain?max_side=N, /api/graph?max_edges=N (or offset/limit pages), "
                 "/api/sim; POST /api/plan {\"start\": [x, y], \"goal\": [x, y], \"safety\": Gamma} with Content-Type "
                 "application/json (docs/viewer.md). Requests must name this server in Host (see --allow-host); off "
                 "loopback every /api request needs the access token printed at start. One access log line per request "
                 "on stderr.");
  add_map_options(servec, serve_map);
  servec->add_option("--graph", serve_opts.graph, "serve this prebuilt graph (trg build --save) instead of building one")
      ->check(CLI::ExistingFile);
  servec->add_option("--start", serve_opts.start, "build the graph from X,Y [m] (default: the map centre)");
  add_build_threads(servec, serve_map);
  add_zone_options(servec, serve_map);  // the zones at start; GET/POST/DELETE /api/zones (docs/zones.md)
  servec->add_flag("--allow-map-mismatch", serve_opts.allow_map_mismatch,
                   "serve a --graph built on another map: re-check every node and edge against this map and drop what fails");
  servec->add_option("--landmarks", serve_opts.landmarks, "ALT landmarks kept in the background for faster plans, 0 to 64 (default 8)")
      ->check(CLI::Range(0, 64));
  servec->add_option("--host", serve_opts.host, "address to listen on (default 127.0.0.1: this machine only)");
  servec->add_option("--port", serve_opts.port, "port (default 8080; 0 = any free port)")->check(CLI::Range(0, 65535));
  servec->add_option("--web", serve_opts.web, "directory of the built viewer page (default: the source tree's web/dist)");
  servec->add_option("--sim", serve_opts.sim, "a trg sim --out directory to replay in the viewer")->check(CLI::ExistingDirectory);
  servec->add_option("--traverse", serve_opts.traverse,
                     "a trg traverse --out directory (run.json, trajectory.csv) to replay in the viewer: trunk, feet, planned "
                     "path and travelled track")
      ->check(CLI::ExistingDirectory);
  servec->add_option("--allow-host", serve_opts.allow_hosts,
                     "also accept requests whose Host header names NAME (repeatable; localhost, 127.0.0.1, [::1] and --host "
                     "always are): for a name this machine is reached by, or a reverse proxy")
      ->type_name("NAME")
      ->allow_extra_args(false)
      ->check(CLI::Validator(
          [](std::string& h) { return trg::serve::rules::host_of(h) ? std::string() : "'" + h + "' is not a host name"; }, "NAME"));
  servec->add_option("--token", serve_opts.token,
                     "access token every /api request must carry (Authorization: Bearer T, or ?token=T in the page URL); "
                     "default: none on a loopback --host, a random one printed at start otherwise")
      ->type_name("T")
      ->check(CLI::Validator([](std::string& t) { return trg::serve::rules::token_problem(t); }, "T"));

  MapOptions trav_map;
  trg::cli::TraverseCliOptions trav_opts;
  CLI::App* travc = trg::cli::add_traverse_command(app, trav_opts);
  add_map_options(travc, trav_map);

  MapOptions bench_map;
  trg::cli::BenchPaperOptions bench_opts;
  CLI::App* benchc = app.add_subcommand("bench", "benchmarks");
  benchc->require_subcommand(1);
  CLI::App* paper = benchc->add_subcommand(
      "paper", "the paper's experiments: TRG (Gamma 1, 3, 10), grid A* and PRM* on the same Short/Medium/Long scenarios");
  paper->footer("Writes scenarios.csv (the problems), runs.csv (every run), report.md (the paper's Tables II-IV and "
                "Fig. 8 as tables), paths_long.csv and terrain.npy/terrain.json (for Fig. 9) to --out; "
                "scripts/plot_bench.py OUT draws Fig. 8 and Fig. 9 from them with matplotlib.");
  add_map_options(paper, bench_map);
  paper->add_option("--scenarios", bench_opts.scenarios, "scenarios per sequence, 1 to 1000 (default 100, as in the paper)")
      ->check(CLI::Range(1, 1000));
  paper->add_option("--out", bench_opts.out, "output directory (default out/bench)");
  paper->add_option("--traversal", bench_opts.traversal,
                    "how the paths are travelled: kinematic (a fast screen, default) or physics (MuJoCo; needs --robot)")
      ->check(CLI::IsMember({"kinematic", "physics"}));
  paper->add_option("--robot", bench_opts.robot,
                    "rover | quadruped | an MJCF file: the robot physics travels with; its planner profile "
                    "config/robots/ROBOT.yaml is used unless --config is given");
  paper->add_option("--threads", bench_opts.threads, "physics: threads over the travels (default 0: all cores)")
      ->check(CLI::Range(0, 1024));
  trg::cli::EnvelopeCliOptions envelope_opts;
  CLI::App* envelopec = trg::cli::add_envelope_command(*benchc, envelope_opts);
  trg::cli::BenchScaleOptions scale_opts;
  std::string scale_config;
  CLI::App* scale = benchc->add_subcommand(
      "scale", "graph build, a long plan and local updates on a generated S m x S m terrain: time and peak memory");
  scale->footer("Generates a deterministic fractal terrain with ridges and cliffs (the seed fixes everything), builds "
                "the graph from near the south-west corner, plans about min(300 m, 0.75 S) towards the north-east, runs "
                "local updates of a 10 m x 10 m window along the path and appends a row to OUT/scale.csv. "
                "scripts/run_scale.sh runs the sizes of docs/scale.md; scripts/plot_scale.py plots them.");
  scale->add_option("--size", scale_opts.size, "side S of the square terrain [m]")->required()->check(CLI::Range(12.0, 4600.0));
  scale->add_option("--resolution", scale_opts.resolution, "cell size [m] (default 0.1)");
  scale->add_option("--seed", scale_opts.seed, "seed of terrain, sampling, start/goal and updates (default 1)");
  scale->add_option("--out", scale_opts.out, "output directory of scale.csv (default out/scale)");
  scale->add_option("--max-nodes", scale_opts.max_nodes, "Params::max_nodes for the build (default 2e7; the Params default is 5e6)");
  scale->add_option("--updates", scale_opts.updates, "local updates along the path, 1 to 1000 (default 20)")->check(CLI::Range(1, 1000));
  scale->add_option("--image", scale_opts.image, "also write a PNG of the terrain and the path");
  scale->add_option("--threads", scale_opts.threads, "build threads (default 0: one per core)")->check(CLI::Range(0, 256));
  scale->add_flag("--one-thread-too", scale_opts.one_thread_too, "also time the build on one thread (the same graph)");
  scale->add_option("--landmarks", scale_opts.landmarks, "ALT landmarks for the planner, 0 to 64 (default 8)")->check(CLI::Range(0, 64));
  scale->add_option("--config", scale_config, "parameters YAML (field names of trg::Params)")->check(CLI::ExistingFile);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kOk : kUsage;
  }
  try {
    if (*plan) return run_plan(plan_map, plan_opts);
    if (*build) return run_build(build_map, build_opts);
    if (*simc) return run_sim(sim_map, sim_opts);
    if (*servec) return run_serve(serve_map, serve_opts);
    if (*paper) {
      FileGuard files;
      guard_map_inputs(files, bench_map);
      files.folder("--out", bench_opts.out,
                   {"scenarios.csv", "runs.csv", "report.md", "paths_long.csv", "terrain.npy", "terrain.json", "physics_runs.csv",
                    "failed_paths.json"});
      files.check();
      trg::cli::apply_bench_robot(bench_map.config, bench_opts.traversal, bench_opts.robot);
      return trg::cli::run_bench_paper(load_map(bench_map).map, bench_map.map, load_params(bench_map), bench_opts);
    }
    if (*travc) {
      FileGuard files;
      guard_map_inputs(files, trav_map);
      files.input("--path", trav_opts.path);
      files.folder("--out", trav_opts.out, {"run.json", "trajectory.csv", "traverse.png"});
      files.check();
      return trg::cli::run_traverse(load_map(trav_map).map, trav_map.map, trav_map.config, trav_map.seed, trav_opts);
    }
    if (*envelopec) {
      FileGuard files;
      files.folder("--out", envelope_opts.out, {envelope_opts.robot + ".envelope.json", envelope_opts.robot + ".envelope.md"});
      files.check();
      return trg::cli::run_envelope(envelope_opts);
    }
    if (*scale) {
      MapOptions so;
      so.config = scale_config;
      FileGuard files;
      files.input("--config", scale_config);
      files.folder("--out", scale_opts.out, {"scale.csv"});
      files.output("--image", scale_opts.image, {".png"});
      files.check();
      return trg::cli::run_bench_scale(scale_opts, load_params(so));
    }
  } catch (const CLI::ValidationError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kUsage;
  } catch (const NoPathError& e) {
    fmt::print(stderr, "error: no path: {}\n", e.what());
    return kNoPath;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kError;
  }
  return kUsage;
}
