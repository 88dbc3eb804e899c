// The `trg` command: build a Traversal Risk Graph on a map and plan safe paths on it. This file
// wires the commands' options with CLI11 and dispatches; each command runs in its own file
// (commands.hpp), over the shared part in common.hpp.
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <string>

#include "commands.hpp"
#include "progress.hpp"
#include "serve/http_rules.hpp"
#include "traverse.hpp"

int main(int argc, char** argv) {
  using namespace trg::cli;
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
  travc->remove_option(travc->get_option("--max-nodes"));  // traverse builds no graph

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
  scale->add_option("--save-terrain", scale_opts.save_terrain,
                    "also write the generated terrain as a GeoTIFF (heights in m), for trg build / plan / serve --map");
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
    if (*paper) return run_bench_paper_command(bench_map, bench_opts);
    if (*travc) {
      FileGuard files;
      guard_map_inputs(files, trav_map);
      files.input("--path", trav_opts.path);
      files.folder("--out", trav_opts.out, {"run.json", "trajectory.csv", "traverse.png"});
      files.check();
      return run_traverse(load_map(trav_map).map, trav_map.map, trav_map.config, trav_map.seed, trav_opts);
    }
    if (*envelopec) return run_envelope_command(envelope_opts);
    if (*scale) return run_bench_scale_command(scale_opts, scale_config);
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

