// The `trg` command: build a Traversal Risk Graph on a map and plan safe paths on it.
#include <fmt/core.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "trg/io.hpp"
#include "trg/render.hpp"
#include "trg/trg.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Exit codes of the command.
enum Exit : int { kOk = 0, kError = 1, kUsage = 2, kNoPath = 3 };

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
  std::string z_range;  // "ZMIN,ZMAX" for PNG heightmaps
  std::string config;
  std::optional<std::uint64_t> seed;
};

void add_map_options(CLI::App* app, MapOptions& o) {
  app->add_option("--map", o.map, "elevation map: GeoTIFF or any single-band raster GDAL reads")
      ->required()->check(CLI::ExistingFile);
  app->add_option("--resolution", o.resolution, "cell size [m] for maps without a geotransform (PNG heightmaps)");
  app->add_option("--z-range", o.z_range, "ZMIN,ZMAX [m]: map an 8/16-bit heightmap's value range onto these heights");
  app->add_option("--config", o.config, "parameters YAML (field names of trg::Params)")->check(CLI::ExistingFile);
  app->add_option("--seed", o.seed, "seed of the random sampling (overrides the config)");
}

trg::ElevationMap load_map(const MapOptions& o) {
  trg::io::RasterOptions ro;
  ro.resolution = o.resolution;
  if (!o.z_range.empty()) {
    const trg::Point2 z = parse_xy(o.z_range, "--z-range");
    ro.z_min = z.x;
    ro.z_max = z.y;
  }
  trg::ElevationMap map = trg::io::load_raster(o.map, ro);
  if (map.known_count() == 0) throw trg::io::IoError("map '" + o.map + "': every height is unknown (NaN/nodata)");
  return map;
}

trg::Params load_params(const MapOptions& o) {
  trg::Params p;
  if (!o.config.empty()) {
    std::vector<std::string> warnings;
    p = trg::io::load_params_yaml(o.config, &warnings);
    for (const auto& w : warnings) fmt::print(stderr, "warning: {}\n", w);
  }
  if (o.seed) p.seed = *o.seed;
  p.validate();
  return p;
}

/// Builds the graph from `start`, with a progress line on a terminal for builds over a second.
trg::BuildResult build_graph(const trg::ElevationMap& map, const trg::Params& params, trg::Point2 start) {
  const trg::GraphBuilder builder(map, params);
  const auto t0 = Clock::now();
  const bool tty = isatty(fileno(stderr));
  bool shown = false;
  trg::BuildResult r = builder.build(start, [&](int nodes, int queued) {
    if (!tty || seconds_since(t0) < 1.0) return;
    fmt::print(stderr, "\rbuilding graph: {:>9} nodes, {:>7} queued, {:6.1f} s", nodes, queued, seconds_since(t0));
    shown = true;
  });
  if (shown) fmt::print(stderr, "\n");
  if (r.status != trg::BuildStatus::Ok)
    throw std::runtime_error(fmt::format("cannot build the graph from ({}, {}): {}", start.x, start.y, to_string(r.status)));
  return r;
}

void print_map(const trg::ElevationMap& map, const std::string& file) {
  const auto [lo, hi] = map.height_range();
  fmt::print("map       {}: {} x {} cells at {} m, x [{:.2f}, {:.2f}] y [{:.2f}, {:.2f}], z [{:.2f}, {:.2f}] m, {:.1f} % known\n",
             file, map.cols(), map.rows(), map.resolution(), map.x_min(), map.x_max(), map.y_min(), map.y_max(), lo, hi,
             100.0 * map.known_count() / (static_cast<double>(map.rows()) * map.cols()));
}

void print_graph(const trg::BuildResult& r, double secs) {
  int valid = 0;
  for (const auto& n : r.graph.nodes()) valid += n.state == trg::NodeState::Valid;
  fmt::print("graph     {} nodes ({} valid), {} edges, built in {:.3f} s ({} samples, {} node and {} edge checks{})\n",
             r.graph.node_count(), valid, r.graph.edge_count(), secs, r.stats.samples, r.stats.node_checks, r.stats.edge_checks,
             r.stats.truncated ? ", TRUNCATED at max_nodes" : "");
}

struct PlanOptions {
  std::string start, goal, image;
  std::optional<double> safety;
  std::vector<std::string> outs;
  bool compare = false;
  int image_size = 1200;
};

void print_path(const trg::PlanResult& plan, double safety, double secs) {
  fmt::print("path      Gamma = {:<4} {:.2f} m ({} waypoints, straight line {:.2f} m), W = {:.4f}, planned in {:.3f} ms ({} nodes expanded)\n",
             safety, plan.metrics.length, plan.metrics.nodes, plan.metrics.direct_distance, plan.metrics.normalised_risk,
             secs * 1e3, plan.expanded);
}

int run_plan(const MapOptions& mo, const PlanOptions& po) {
  const trg::Point2 start = parse_xy(po.start, "--start"), goal = parse_xy(po.goal, "--goal");
  trg::Params params = load_params(mo);
  if (po.safety) params.safety_factor = *po.safety;
  params.validate();
  const trg::ElevationMap map = load_map(mo);
  print_map(map, mo.map);
  const auto t0 = Clock::now();
  const trg::BuildResult built = build_graph(map, params, start);
  print_graph(built, seconds_since(t0));
  trg::Planner planner(built.graph, map, params);
  const auto t1 = Clock::now();
  const trg::PlanResult plan = planner.plan(start, goal);
  const double plan_s = seconds_since(t1);
  trg::render::RenderOptions ro;
  ro.start = start;
  ro.goal = goal;
  ro.max_side_px = po.image_size;
  if (!plan.found()) {
    fmt::print(stderr, "error: no path: {}\n", plan.message);
    if (!po.image.empty()) {
      ro.title = "no path: " + plan.message;
      trg::render::render_png(po.image, map, &built.graph, {}, ro);
    }
    return kNoPath;
  }
  print_path(plan, params.safety_factor, plan_s);
  for (const auto& f : po.outs) {
    trg::io::write_plan(f, plan, params.safety_factor);
    fmt::print("wrote     {}\n", f);
  }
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
    }
  } else {
    layers.push_back(layer(plan, params.safety_factor, "TRG path, ", {0.0, 0.75, 0.15}));
  }
  if (!po.image.empty()) {
    trg::render::render_png(po.image, map, &built.graph, layers, ro);
    fmt::print("wrote     {}\n", po.image);
  }
  return kOk;
}

int run_build(const MapOptions& mo, const std::string& start_s, const std::string& json, const std::string& image) {
  const trg::Point2 start = parse_xy(start_s, "--start");
  const trg::Params params = load_params(mo);
  const trg::ElevationMap map = load_map(mo);
  print_map(map, mo.map);
  const auto t0 = Clock::now();
  const trg::BuildResult built = build_graph(map, params, start);
  print_graph(built, seconds_since(t0));
  if (!json.empty()) {
    trg::io::write_graph_json(json, built.graph);
    fmt::print("wrote     {}\n", json);
  }
  if (!image.empty()) {
    trg::render::RenderOptions ro;
    ro.start = start;
    trg::render::render_png(image, map, &built.graph, {}, ro);
    fmt::print("wrote     {}\n", image);
  }
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trg: safe paths for ground robots on rough terrain (TRG-planner, RA-L 2025)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "trg 0.1.0");

  MapOptions plan_map;
  PlanOptions plan_opts;
  CLI::App* plan = app.add_subcommand("plan", "build the graph from the start and plan a path to the goal");
  add_map_options(plan, plan_map);
  plan->add_option("--start", plan_opts.start, "start X,Y [m] in the map frame")->required();
  plan->add_option("--goal", plan_opts.goal, "goal X,Y [m] in the map frame")->required();
  plan->add_option("--safety", plan_opts.safety, "safety factor Gamma (eq. 7), >= 0; default from the config (3.0)");
  plan->add_option("--out", plan_opts.outs, "write the path: .csv, .json or .geojson (repeatable)");
  plan->add_option("--image", plan_opts.image, "write a PNG of terrain, graph and path");
  plan->add_option("--image-size", plan_opts.image_size, "longest side of the PNG in pixels")->check(CLI::Range(16, 20000));
  plan->add_flag("--compare", plan_opts.compare,
                 "also plan with Gamma = 1, 3 and 10 (optimistic, balanced, conservative) and draw all three");

  MapOptions build_map;
  std::string build_start, build_json, build_image;
  CLI::App* build = app.add_subcommand("build", "build the graph from a start position and report it");
  add_map_options(build, build_map);
  build->add_option("--start", build_start, "start X,Y [m] in the map frame")->required();
  build->add_option("--json", build_json, "write nodes (x, y, z, state) and edges (i, j, d, w) as JSON");
  build->add_option("--image", build_image, "write a PNG of terrain and graph");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kOk : kUsage;
  }
  try {
    if (*plan) return run_plan(plan_map, plan_opts);
    if (*build) return run_build(build_map, build_start, build_json, build_image);
  } catch (const CLI::ValidationError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kUsage;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kError;
  }
  return kUsage;
}
