// `trg bench paper --traversal physics`: every found path travelled by a robot in MuJoCo
// (src/physics), the runs spread over a thread pool, the results the same for any thread count.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/eval.hpp"
#include "physics/traverse.hpp"

namespace trg::cli {

/// One record's physics travel (travelled = false when no path was found).
struct PhysicsRun {
  bool travelled = false;
  physics::TraverseResult r;  ///< without its trajectory
  bool kinematic_success = false;  ///< the kinematic screen's verdict on the same path
  std::string kinematic_failure;
  double cpu_s = 0;
};

struct PhysicsBench {
  std::string robot;
  std::vector<PhysicsRun> runs;  ///< one per record
  int threads = 1;
  double wall_s = 0, cpu_s = 0, sim_s = 0;
  std::int64_t unknown_cells = 0;
  nlohmann::json envelope;  ///< the robot's stored envelope (null when none)
  bool envelope_stale = false;
};

/// Travels every found path of `records` (the smoothed path) with `robot` on `map`, on `threads`
/// threads (0 = all cores). The friction of a scenario is drawn from (seed, scenario id), the
/// same for every method. Replaces each record's trav_success / trav_T / trav_failure (the
/// outcome's name) with the physics verdict and keeps the kinematic screen's in the result.
PhysicsBench travel_physics(const ElevationMap& map, std::vector<eval::RunRecord>& records, const std::string& robot,
                            std::uint64_t seed, int threads);

/// Checks bench paper's --traversal / --robot and picks the planner profile: --traversal physics
/// needs --robot (CLI::ValidationError otherwise); with --robot and no --config, `config` becomes
/// the robot's profile (config/robots/ROBOT.yaml) when it has one.
void apply_bench_robot(std::string& config, const std::string& traversal, const std::string& robot);

/// physics_runs.csv: every record with its physics metrics.
void write_physics_runs(const std::string& file, const std::vector<eval::RunRecord>& records, const PhysicsBench& bench);

/// Every travel that did not reach its goal, for replaying it: `dir`/failed_paths.json, an array of
/// {scenario, sequence, method, outcome, detail, seed, friction, smoothed: [[x, y, z], ...]} with the
/// smoothed path at full precision, so that `trg traverse --path P.json --seed SEED` (one entry
/// saved as its own file) travels exactly the bench's run again. Returns the number of entries.
int write_failed_paths(const std::string& file, const std::vector<eval::RunRecord>& records, const PhysicsBench& bench,
                       std::uint64_t seed);

/// The seed of a scenario's physics travels in the bench (the friction is drawn from it).
std::uint64_t travel_seed(std::uint64_t seed, int scenario_id);

/// The paragraph that says where the travel numbers come from (physics or the kinematic screen).
std::string traversal_note(const PhysicsBench* bench);
/// One line naming the robot and its validated envelope, for under every table.
std::string envelope_line(const PhysicsBench* bench);
/// The physics section: the envelope table, outcomes per method, slip, energy, cost of transport,
/// speed and timing.
std::string physics_section(const std::vector<eval::RunRecord>& records, const PhysicsBench& bench,
                            const std::vector<std::string>& methods);

}  // namespace trg::cli
