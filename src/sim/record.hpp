// trg sim's run record: the files `trg sim --out DIR` writes for a run (DIR/run.json and
// DIR/trajectory.csv) and `trg serve --sim DIR` reads again for the viewer's replay. One module
// with the writer and the reader, so that both use the same field and column names.
//
// run.json (an object):
//   outcome (to_string(SimOutcome)), reached, duration_s, distance_m, straight_line_m, replans,
//   replans_by_reason {to_string(ReplanReason): count}, subgoals,
//   timing_ms {updates, update_mean, update_max, plans, plan_mean, plan_max, simulation_wall_clock_s},
//   graph {nodes, valid, frontier, invalid, edges},
//   run {map, prior, walls [{from [x, y], to [x, y], height}], start [x, y], start_heading_rad,
//        goal [x, y], sensor_radius, circular_sensor, speed, lookahead, max_cut, max_turn_rate, dt,
//        update_period, plan_period, time_limit, no_path_timeout, stuck_timeout, stuck_distance},
//   params {trg::Params by for_each_param's names},
//   events [{t, kind (to_string(SimEventKind)), detail, where [x, y], reason (replan events),
//            node and was_frontier (subgoal events)}],
//   last_path [[x, y, z], ...]
// trajectory.csv: the header kTrajectoryHeader, then one row per simulation step.
//
// The reader treats every byte as hostile: the texts' sizes, the rows, events, walls and path
// points are bounded before the work they cause; every field must be there with its type, every
// number finite, every name one the writer writes; nothing else is accepted. Errors
// (SimRecordError) name the file, and the field or the line and column.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sim/sim.hpp"
#include "trg/params.hpp"
#include "trg/terrain.hpp"

namespace trg::sim {

/// A record that cannot be read: the message names the file and what is wrong.
struct SimRecordError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The columns of trajectory.csv, in order.
inline constexpr const char* kTrajectoryHeader = "t,x,y,z,heading,nodes,edges,frontier,update_ms,plan_ms";

/// A wall added to the true terrain (trg sim --add-wall).
struct SimWall {
  Point2 a, b;
  double height = 0.0;
};

/// Node counts of the robot's graph at the end of a run.
struct SimGraphCounts {
  int nodes = 0, valid = 0, frontier = 0, invalid = 0, edges = 0;
};

/// Everything one run record holds.
struct SimRecord {
  SimOutcome outcome = SimOutcome::None;
  bool reached = false;
  double duration_s = 0.0, distance_m = 0.0, straight_line_m = 0.0;
  int replans = 0;
  std::map<ReplanReason, int> replans_by_reason;
  int subgoals = 0;
  SimTiming timing;
  double wall_clock_s = 0.0;  ///< the simulation's wall-clock time
  SimGraphCounts graph;
  // the run's setup
  std::string map, prior;
  std::vector<SimWall> walls;
  SimOptions options;  ///< its zones are not part of the record (the zone files are the CLI's)
  Params params;
  std::vector<SimEvent> events;
  std::vector<Point3> last_path;
  std::vector<SimSample> trajectory;  ///< has_path is not recorded
};

/// What a record may hold. The defaults are far beyond what `trg sim` writes (its time limit is a
/// day: 864,000 steps at 0.1 s).
struct SimRecordLimits {
  std::uintmax_t max_run_bytes = 8u << 20;    ///< run.json
  std::uintmax_t max_csv_bytes = 256u << 20;  ///< trajectory.csv
  std::size_t max_rows = 1000000;             ///< trajectory samples
  std::size_t max_events = 100000;
  std::size_t max_walls = 1000;
  std::size_t max_path_points = 200000;  ///< last_path
  std::size_t max_string_bytes = 4096;   ///< map, prior, an event's detail
};

/// The record of a finished run, from what the simulator returned and what it was given.
SimRecord make_sim_record(const SimResult& r, const SimOptions& options, const Params& params, std::string map,
                          std::string prior, std::vector<SimWall> walls, double wall_clock_s);

/// run.json's object (everything but the trajectory).
nlohmann::json sim_record_json(const SimRecord& rec);
/// The trajectory as an array of {column: value} objects, the columns of kTrajectoryHeader.
nlohmann::json sim_trajectory_json(const SimRecord& rec);
/// trajectory.csv's text.
std::string sim_trajectory_csv(const SimRecord& rec);

/// Writes DIR/run.json and DIR/trajectory.csv, each atomically (trg/atomic_file.hpp): a failed
/// write leaves the old file. Throws trg::io::IoError naming the file.
void write_sim_record(const std::string& dir, const SimRecord& rec);

/// Parses a record from the texts of its two files (`where` names the directory in messages).
/// Throws SimRecordError naming the file and the field or line and column.
SimRecord parse_sim_record(std::string_view run_json, std::string_view trajectory_csv, const std::string& where,
                           const SimRecordLimits& limits = {});

}  // namespace trg::sim
