// `trg bench scale`: graph build, a long plan and local updates on a generated terrain of a given
// size (issue 8, "Scale").
#pragma once

#include <cstdint>
#include <string>

#include "trg/params.hpp"
#include "trg/terrain.hpp"

namespace trg::cli {

struct BenchScaleOptions {
  double size = 100.0;         ///< side of the square terrain [m]
  double resolution = 0.1;     ///< cell size [m]
  std::uint64_t seed = 1;      ///< fixes the terrain, the sampling, start, goal and the updates
  std::string out = "out/scale";
  double max_nodes = 2.0e7;    ///< Params::max_nodes for the build
  int updates = 20;            ///< local updates along the path
  std::string image;           ///< optional PNG of terrain and path
  std::string save_terrain;    ///< optional GeoTIFF of the generated terrain
  int threads = 0;             ///< build threads (0: one per core)
  bool one_thread_too = false; ///< also time the build on one thread (the same graph)
  int landmarks = 8;           ///< ALT landmarks for the planner (0: none)
};

/// The synthetic terrain of `trg bench scale`: a size x size m map at `resolution` whose north-west
/// corner is at (0, size): fractal value noise (8 octaves, 160 m down to 1.25 m, amplitude 10 m
/// halved per octave) over a plane tilted by 0.04, ridges (5 m (1 - |noise|)^2 of a 60 m noise) and
/// one raised or sunken terrace per 50 m x 50 m whose front edge is a cliff of 0.5 to 2 m (above
/// h_max) and whose other three sides are 8 m ramps. Every height is known. The same (size,
/// resolution, seed) gives the same heights. Throws std::invalid_argument on a bad size.
ElevationMap scale_terrain(double size, double resolution, std::uint64_t seed);

/// Generates the terrain, builds the graph from a standable start near the south-west corner,
/// plans a path of about min(300 m, 0.75 size) towards the north-east, runs local updates of a
/// 10 m x 10 m window along it and appends a row to options.out/scale.csv. Returns the exit code.
int run_bench_scale(const BenchScaleOptions& options, const Params& params);

}  // namespace trg::cli
