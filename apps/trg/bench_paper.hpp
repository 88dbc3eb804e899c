// `trg bench paper`: the paper's experiments on one terrain.
#pragma once

#include <string>

#include "trg/builder.hpp"
#include "trg/params.hpp"
#include "trg/terrain.hpp"

namespace trg::cli {

struct BenchPaperOptions {
  int scenarios = 100;  ///< per sequence
  std::string out = "out/bench";
  std::string traversal = "kinematic";  ///< kinematic (the fast screen, docs/traversal.md) or physics (docs/physics.md)
  std::string robot;                    ///< physics: rover, quadruped or an MJCF file
  int threads = 0;                      ///< physics: threads (0 = all cores); the results do not depend on it
};

/// Runs every method on the Short / Medium / Long scenarios and writes runs.csv, report.md and
/// path pictures to options.out. Returns the exit code.
int run_bench_paper(const ElevationMap& map, const std::string& map_name, const Params& params,
                    const BenchPaperOptions& options);

}  // namespace trg::cli
