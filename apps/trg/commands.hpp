// The `trg` commands' options and their runs: one file per command (plan.cpp, build.cpp,
// sim.cpp, serve.cpp, bench.cpp); main.cpp wires the options with CLI11 and calls the run.
// Each run returns the exit code (common.hpp's Exit) or throws: CLI::ValidationError (usage, 2),
// NoPathError (3), anything else (1).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "bench_paper.hpp"
#include "bench_physics.hpp"
#include "bench_scale.hpp"
#include "common.hpp"
#include "traverse.hpp"

namespace trg::cli {

// ---- trg plan ----------------------------------------------------------------------------------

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

int run_plan(const MapOptions& mo, const PlanOptions& po);

// ---- trg build ---------------------------------------------------------------------------------

struct BuildOptions {
  std::string start, json, image, save, geojson, traversability;
};

int run_build(const MapOptions& mo, const BuildOptions& bo);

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

int run_sim(const MapOptions& mo, const SimCliOptions& so);

// ---- trg serve: the browser viewer's HTTP API (issue 6) ------------------------------------------

struct ServeOptions {
  std::string graph, start, host = "127.0.0.1", web = TRG_WEB_DIR, sim, token;
  std::string traverse;  // a trg traverse --out directory to replay
  std::vector<std::string> allow_hosts;
  int port = 8080;
  bool allow_map_mismatch = false;
  int landmarks = 8;  // ALT landmarks kept in the background (0: none)
};

int run_serve(const MapOptions& mo, const ServeOptions& so);

// ---- trg bench paper | envelope | scale: the files checked, then the benchmark ----------------

int run_bench_paper_command(const MapOptions& bench_map, const BenchPaperOptions& bench_opts);
int run_envelope_command(const EnvelopeCliOptions& envelope_opts);
int run_bench_scale_command(const BenchScaleOptions& scale_opts, const std::string& scale_config);

}  // namespace trg::cli
