// trg physics: a robot's validation envelope, measured on synthetic terrains before any planner
// is judged with it (docs/physics.md). Robot-agnostic: it drives the robot with its own
// controller through the same evaluator (traverse()) the planners' paths go through.
//
// Trials (each a straight path, the terrain built from formulas, friction fixed):
//   climb       a ramp at angle a between flat ground below and above, driven up; passes when reached
//   descend     the same ramp driven down; passes when reached with the trunk no more than 0.3 m off
//               the path and never faster than twice the cruise speed (a controlled descent)
//   side slope  a plane tilted at a across the direction of travel, driven along its contour;
//               passes when reached with the trunk no more than 0.3 m off the path
//   step        a step up of height h, at 0.02 m resolution, driven over square; passes when reached
// A limit is searched upwards: coarse steps from the smallest value until a failure, then fine
// steps from the last pass; the limit is the largest value passed with every smaller one tried
// passing too. Flat tracking drives seeded 20 m curves on flat ground (friction from the seed in
// the default range) and counts the goals reached and the cross-track error.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "physics/traverse.hpp"

namespace trg::physics {

/// A ramp rising at `angle` [rad] along +x: flat for `run_up` m, rising over `ramp` m, flat for
/// `top` m, `width` m wide, at `res` [m].
ElevationMap ramp_terrain(double angle, double run_up = 2.0, double ramp = 4.0, double top = 3.0, double width = 3.0,
                          double res = 0.05);
/// A plane rising at `angle` [rad] towards +y, `length` x `width` m.
ElevationMap side_slope_terrain(double angle, double length = 10.0, double width = 8.0, double res = 0.05);
/// Flat ground with a step up of `height` [m] at x = 3 m, 6 m x 2 m at `res`.
ElevationMap step_terrain(double height, double res = 0.02);
/// Points every `spacing` m from a to b, z from the map.
std::vector<Point3> straight_path(const ElevationMap& map, Point2 a, Point2 b, double spacing = 0.1);
/// A smooth seeded curve of `length` m starting at (0, 0) (piecewise-constant curvature up to
/// 0.35 1/m, changed every 2 m, smoothed), points every 0.1 m, z = 0.
std::vector<Point3> flat_test_path(std::uint64_t seed, double length = 20.0);

enum class Trial { Climb, Descend, SideSlope, Step };
const char* to_string(Trial t);

/// One trial run and whether it passed.
struct TrialRun {
  Trial trial = Trial::Climb;
  double value = 0;  ///< angle [rad] or step height [m]
  double friction = 0;
  bool passed = false;
  TraverseResult result;
};
/// Whether a trial's result passes (the criteria above).
bool trial_passed(Trial trial, const TraverseResult& r, const RobotSpec& robot);
/// Runs one trial.
TrialRun run_trial(const RobotSpec& robot, Trial trial, double value, double friction);

/// The outcome of a limit search.
struct Limit {
  Trial trial = Trial::Climb;
  double friction = 0;
  double limit = 0;          ///< largest value passed (0 when the smallest failed)
  double first_failure = 0;  ///< smallest value that failed (NaN when none up to the maximum)
  std::string failure;       ///< outcome and detail of that failure
  int runs = 0;
  double sim_s = 0, cpu_s = 0;  ///< simulated time and thread CPU time of the runs
};
/// Searches the limit of `trial` at `friction`: values from `start` in steps of `coarse` up to
/// `max`, then `fine` steps after the last pass. The defaults (0 for each) are 2 deg .. 60 deg
/// in 4 deg / 1 deg steps for slopes, 0.01 m .. 0.40 m in 0.02 m / 0.005 m steps for the step.
Limit find_limit(const RobotSpec& robot, Trial trial, double friction, double start = 0, double coarse = 0,
                 double fine = 0, double max = 0);

/// Flat-ground tracking over seeds.
struct FlatTracking {
  int runs = 0, reached = 0;
  double cross_track_mean = 0;  ///< mean over runs of each run's mean [m]
  double cross_track_max = 0;   ///< largest over runs [m]
  double speed_mean = 0;        ///< mean over runs [m/s]
  double slip_per_m = 0;        ///< mean over runs of slip / L_trav [-]
  double sim_s = 0, cpu_s = 0;
  std::vector<std::string> failures;  ///< "seed S: outcome (detail)" for each run not reached
};
/// Runs seeds seed0 .. seed0 + runs - 1 on `threads` threads (0 = all cores); the result does not
/// depend on the thread count (but cpu_s does).
FlatTracking flat_tracking(const RobotSpec& robot, int runs, std::uint64_t seed0 = 1, int threads = 1);

/// The whole envelope: flat tracking and the four limits at each friction.
struct Envelope {
  std::string robot;
  FlatTracking flat;
  std::vector<Limit> limits;  ///< per friction: climb, descend, side slope, step
  double sim_s = 0, cpu_s = 0;
};
/// Measures it, the limit searches and the flat runs spread over `threads` threads (0 = all
/// cores). `progress(done, total)` after each search or batch of flat runs.
Envelope measure_envelope(const RobotSpec& robot, const std::vector<double>& frictions, int flat_runs, int threads = 0,
                          const std::function<void(int, int)>& progress = {});

/// CPU time of the calling thread [s] (for real-time factors; never part of a result).
double thread_cpu_seconds();

}  // namespace trg::physics
