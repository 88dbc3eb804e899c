// trg build: build the graph from a start and write it (commands.hpp).
#include <fmt/core.h>
#include <fmt/format.h>

#include <filesystem>

#include "commands.hpp"
#include "progress.hpp"

namespace trg::cli {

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

}  // namespace trg::cli
