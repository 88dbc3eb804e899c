// The part of the `trg` command its subcommands share: the map and robot options, the map and
// parameter loading, the check of the files a command reads and writes, the start/goal check,
// the summary lines and the exit codes. One file per command (plan.cpp, build.cpp, sim.cpp,
// serve.cpp, bench.cpp) builds on it; main.cpp wires the options with CLI11 and dispatches.
#pragma once

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "trg/atomic_file.hpp"
#include "trg/graph_file.hpp"
#include "trg/io.hpp"
#include "trg/load_map.hpp"
#include "trg/render.hpp"
#include "trg/trg.hpp"
#include "trg/zones_io.hpp"

namespace trg::cli {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Exit codes of the command.
enum Exit : int { kOk = 0, kError = 1, kUsage = 2, kNoPath = 3 };

/// A request the robot cannot carry out (exit code 3, "no path"): a start or goal it cannot stand
/// at, a graph that cannot be built from the start.
struct NoPathError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// "X,Y" -> point; throws CLI::ValidationError naming the option.
trg::Point2 parse_xy(const std::string& text, const std::string& option);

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
  std::optional<int> max_nodes;  // --max-nodes: overrides the config
  int threads = 0;  // for the graph build; 0: one per hardware thread
  std::string robot;          // --robot NAME: the planner profile config/robots/NAME.yaml (plan, build, sim)
  std::optional<double> snap;  // --snap R: move a start/goal the robot cannot stand at up to R m (plan, build, sim)
  std::vector<std::string> keep_out, allowed_area, avoid;  // zone files (plan, build, sim; issue 16)
};

/// The map options (--map, --resolution, --band, the point-cloud options, --z-range, --config,
/// --seed) of a command.
void add_map_options(CLI::App* app, MapOptions& o);
/// --robot and --snap (plan, build, sim).
void add_robot_options(CLI::App* app, MapOptions& o);
/// --keep-out, --allowed-area, --avoid (repeatable; plan, build, sim).
void add_zone_options(CLI::App* app, MapOptions& o);
/// --threads for the graph build.
void add_build_threads(CLI::App* app, MapOptions& o);
/// The zone files of the zone options; a bad --avoid before any work.
std::vector<trg::io::ZoneFile> zone_files(const MapOptions& o);
/// The zones on the map's grid (empty without zone options), one summary line per file.
trg::ZoneMask load_zone_mask(const std::vector<trg::io::ZoneFile>& files, const trg::io::LoadedMap& loaded);

// ---- files read and written, checked before any work (issue 12, items 8 and 10) ------------------

/// The extension of `file`, lower case, with the dot ("" when none).
std::string lower_extension(const std::string& file);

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
void guard_map_inputs(FileGuard& guard, const MapOptions& o);

/// The map of --map (or `file`) through the front door (trg/load_map.hpp). An option that does
/// not fit the file is a usage error naming the option.
trg::io::LoadedMap load_map(const MapOptions& o, const std::string& file = {});
/// The bundled robot profiles' names (config/robots/*.yaml), sorted.
std::vector<std::string> robot_profiles();
/// The parameters of --robot or --config, with --seed; a bad one is an error naming it.
trg::Params load_params(const MapOptions& o);
/// Builds the graph from `start`, with progress for builds over 2 s (progress.hpp; the share is
/// estimated from the map's known area). NoPathError when it cannot be built from there.
trg::BuildResult build_graph(const trg::ElevationMap& map, const trg::Params& params, trg::Point2 start, int threads,
                             const trg::Box* bounds = nullptr, const trg::ZoneMask* zones = nullptr);
/// render_png with progress for pictures that take over 2 s.
void draw_picture(const std::string& file, const trg::ElevationMap& map, const trg::Graph* graph,
                  const std::vector<trg::render::PathLayer>& layers, trg::render::RenderOptions ro);
/// The summary lines of a map, a graph built in `secs`, and the robot's limits.
void print_map(const trg::io::LoadedMap& loaded, const std::string& file);
void print_graph(const trg::BuildResult& r, double secs);
/// The same for a graph moved out of its BuildResult.
void print_graph(const trg::Graph& g, const trg::BuildStats& st, double secs);
void print_robot(const trg::Params& p);

/// A point as every message prints it.
std::string xy(trg::Point2 p);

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
                       const std::string& extra = {});

/// The frame of coordinates on the command line and in the outputs: the map's CRS (none for
/// local maps and point clouds), or WGS84 lon/lat with --lonlat.
trg::io::OutputFrame output_frame(const MapOptions& mo, const trg::io::LoadedMap& loaded, bool lonlat);
/// A graph loaded from a file. One built on another map (its map signature differs) is refused
/// unless `allow_mismatch`; then every node and edge is re-checked against this map and what
/// fails there is dropped (trg::io::fit_graph_to_map).
trg::io::GraphFile load_graph_file(const std::string& file, const trg::ElevationMap& map, bool allow_mismatch = false,
                                   const trg::ZoneMask* zones = nullptr);
/// --traversability: the GeoTIFF of trg::traversability() in the map's CRS, and what it holds.
void write_traversability(const std::string& file, const trg::ElevationMap& map, const trg::Params& params,
                          const trg::Graph& graph, const trg::io::Crs& crs, const trg::ZoneMask* zones);

}  // namespace trg::cli
