// trg bench paper | envelope | scale (commands.hpp): the files each reads and writes checked
// before any work, then the benchmark (bench_paper.cpp, bench_physics.cpp, bench_scale.cpp).
#include "commands.hpp"

namespace trg::cli {

int run_bench_paper_command(const MapOptions& bench_map, const BenchPaperOptions& bench_opts_in) {
  BenchPaperOptions bench_opts = bench_opts_in;
  MapOptions map_opts = bench_map;
  FileGuard files;
  guard_map_inputs(files, map_opts);
  files.folder("--out", bench_opts.out,
               {"scenarios.csv", "runs.csv", "report.md", "paths_long.csv", "terrain.npy", "terrain.json", "physics_runs.csv",
                "failed_paths.json"});
  files.check();
  apply_bench_robot(map_opts.config, bench_opts.traversal, bench_opts.robot);
  return run_bench_paper(load_map(map_opts).map, map_opts.map, load_params(map_opts), bench_opts);
}

int run_envelope_command(const EnvelopeCliOptions& envelope_opts) {
  FileGuard files;
  files.folder("--out", envelope_opts.out, {envelope_opts.robot + ".envelope.json", envelope_opts.robot + ".envelope.md"});
  files.check();
  return run_envelope(envelope_opts);
}

int run_bench_scale_command(const BenchScaleOptions& scale_opts, const std::string& scale_config) {
  MapOptions so;
  so.config = scale_config;
  FileGuard files;
  files.input("--config", scale_config);
  files.folder("--out", scale_opts.out, {"scale.csv"});
  files.output("--image", scale_opts.image, {".png"});
  files.output("--save-terrain", scale_opts.save_terrain, {".tif", ".tiff"});
  files.check();
  return run_bench_scale(scale_opts, load_params(so));
}

}  // namespace trg::cli
