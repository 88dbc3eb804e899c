// `trg traverse` (a robot along a planned path in the physics simulator) and `trg bench envelope`
// (a robot's validation envelope), and the envelope files bench paper reports (docs/physics.md).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "trg/terrain.hpp"

namespace trg::cli {

struct TraverseCliOptions {
  std::string path;             ///< .csv or .json written by trg plan --out
  std::string robot = "rover";  ///< a bundled robot's name or an MJCF file
  std::optional<double> friction;
  double time_limit = 0;        ///< 0: the evaluator's default
  double goal_tolerance = 0.3;
  bool no_smooth = false;       ///< take the path's points as they are
  std::string colour = "slip";  ///< the track's colouring: slip or tilt
  std::string out = "out/traverse";
};

/// Adds the `traverse` subcommand's own options to `app` (the caller adds the map options:
/// --map, --config, --seed, ...) and returns it.
CLI::App* add_traverse_command(CLI::App& app, TraverseCliOptions& options);

/// Runs it: loads the path (map frame; lon/lat files are refused), smooths a raw path with the
/// moving average of the parameters (`config`, else the robot's profile, else the defaults),
/// travels it and writes run.json, trajectory.csv and traverse.png to options.out. `seed` fixes
/// the friction draw (default 1). Returns 0 when the goal was reached, 3 otherwise.
int run_traverse(const ElevationMap& map, const std::string& map_file, const std::string& config,
                 std::optional<std::uint64_t> seed, const TraverseCliOptions& options);

/// Reads a path file: .csv (columns x,y[,z...] after a header line; trg plan's path.csv) or .json
/// (trg plan's plan JSON: "smoothed" when `prefer_smoothed` and present, else "path"). `smoothed`
/// tells which was read. Throws io::IoError naming the file and line on bad input; files over
/// 64 MB or 2,000,000 points are refused.
std::vector<Point3> read_path_file(const std::string& file, bool prefer_smoothed, bool* smoothed = nullptr);

struct EnvelopeCliOptions {
  std::string robot = "rover";
  std::vector<double> frictions{0.5, 1.0};
  int flat_runs = 100;
  int threads = 0;
  std::string out = "out/envelope";
  bool save = false;  ///< also write it next to the robot file (ROBOT.envelope.json), where bench paper reads it
};
CLI::App* add_envelope_command(CLI::App& bench, EnvelopeCliOptions& options);
int run_envelope(const EnvelopeCliOptions& options);

/// The stored envelope of a robot (robots_dir()/NAME.envelope.json), or null when there is none;
/// `stale` is set when the robot file changed since it was measured.
nlohmann::json load_envelope(const std::string& robot, bool* stale = nullptr);
/// The envelope as a Markdown table (one column per friction) with its flat-ground line.
std::string envelope_markdown(const nlohmann::json& envelope);

}  // namespace trg::cli
