// trg physics: run a robot along a path on the terrain and judge the travel from physics alone
// (contacts, the trunk's pose, progress and time). Nothing here knows the planners' rules: no
// TRG risk, no h_max, no footprint radii, no roll/pitch limits other than "fell over" (60 deg).
//
// One run: the robot is spawned at the path's first point, facing the pure-pursuit target,
// level with the ground plane fitted under it and just above the terrain; it settles for its
// settle time with a zero command; then every control period the path follower (pure pursuit,
// PathFollower) turns the trunk's pose into a MotionCommand and the robot's controller into
// actuator commands, and MuJoCo steps (mj_step1, controller, mj_step2: the controller sees the
// current kinematics; MuJoCo then integrates with Euler or implicit, never RK4). The outcome is
// the first of:
//   unstable   MuJoCo found the state diverging (bad qpos/qvel/qacc) and reset it
//   fell       a geom of a trg_fall body touches the terrain, or the trunk tilts beyond max_tilt
//   left map   the trunk's centre is outside the map's extent
//   reached    the trunk's centre is within goal_tolerance (2D) of the path's last point
//   stuck      the progress along the path did not grow by stuck_distance in stuck_time
//   timeout    the time limit passed while the robot was still making progress
// Deterministic: the same world, path and options give the same result (fixed timestep, no
// clock, the friction drawn from the seed alone).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "physics/controller.hpp"
#include "physics/world.hpp"
#include "trg/terrain.hpp"

namespace trg::physics {

enum class Outcome { Reached, Fell, Stuck, LeftMap, Timeout, Unstable };
/// "reached", "fell", "stuck", "left map", "timeout", "unstable".
const char* to_string(Outcome o);

/// The friction of a run drawn from `seed`: uniform in [lo, hi] (splitmix64; the same on every
/// platform).
double draw_friction(std::uint64_t seed, double lo, double hi);

/// Pure pursuit on a polyline. The closest point is searched forward only (from the previous
/// one, at most lookahead + 2 m further along), so a path that passes near itself is followed in
/// order. The target is the point `lookahead` further along the path (the last point near the
/// end); the command turns towards it with curvature 2 sin(alpha) / d (alpha its bearing in the
/// trunk's heading frame, d its distance) at speed v cos(alpha), and turns in place at the
/// largest yaw rate when |alpha| > 60 deg. Within `lookahead` of the goal the speed falls with
/// the distance (to no less than 40 %).
class PathFollower {
 public:
  /// Throws std::invalid_argument when the path has fewer than two distinct points (xy), a
  /// non-finite coordinate, or lookahead <= 0.
  PathFollower(const std::vector<Point3>& path, double lookahead);

  struct Step {
    MotionCommand cmd;
    double s = 0;              ///< arc length (xy) of the closest point [m]
    double cross_track = 0;    ///< distance (xy) to the path [m]
    double goal_distance = 0;  ///< distance (xy) to the last point [m]
    Point2 target;             ///< the pursuit target
  };
  /// The command for a trunk at `pos` with heading `yaw` [rad].
  Step update(Point2 pos, double yaw, double speed, double max_yaw_rate);
  /// Bearing [rad] of the target as seen from `pos` at the start (the spawn heading).
  double initial_heading() const;

  double length() const { return s_.back(); }  ///< xy length [m]
  /// 3D length of the path from its start to the point at xy arc length s [m].
  double length3d(double s) const;
  const std::vector<Point3>& points() const { return pts_; }

 private:
  Point2 at(double s) const;
  std::vector<Point3> pts_;
  std::vector<double> s_;  // cumulative xy arc length at each point
  std::vector<double> l3_; // cumulative 3D length at each point
  double lookahead_;
  std::size_t seg_ = 0;    // segment of the last closest point
  double s_closest_ = 0;
};

/// What the progress callback gets (every progress_period simulated seconds).
struct TraverseProgress {
  double t = 0;            ///< simulated time since the start [s]
  double s = 0;            ///< progress along the path [m]
  double path_length = 0;  ///< xy length of the path [m]
};

struct TraverseOptions {
  /// The run's sliding friction; unset: drawn from [friction_min, friction_max] with `seed`.
  std::optional<double> friction;
  double friction_min = 0.5, friction_max = 1.0;
  std::uint64_t seed = 1;
  double speed = 0;             ///< cruise speed [m/s]; 0: the robot's (RobotSpec::speed)
  double lookahead = 0;         ///< pure-pursuit lookahead [m]; 0: the robot's
  double goal_tolerance = 0.3;  ///< [m], trunk centre to the last point, 2D
  double time_limit = 0;        ///< simulated seconds after settling; 0: 3 L_path / speed + 30 s
  double stuck_time = 10.0;     ///< [s]
  double stuck_distance = 0.1;  ///< [m] of progress along the path that resets the stuck clock
  double max_tilt = 1.0471975511965976;  ///< trunk z axis from vertical beyond which it fell [rad] (60 deg)
  double sample_period = 0.05;  ///< trajectory samples [s]; 0: none
  double length_step = 0.15;    ///< L_trav sums 3D distances between trunk positions this far apart (2D) [m]
  double progress_period = 1.0; ///< [s] of simulated time between progress calls
  std::function<void(const TraverseProgress&)> progress;
};

/// One trajectory sample.
struct TrajectorySample {
  double t = 0;                ///< [s] since the start (negative while settling)
  Point3 trunk;                ///< trunk origin [m]
  double roll = 0, pitch = 0, yaw = 0;  ///< trunk attitude (z-y-x Euler angles) [rad]
  double speed = 0;            ///< trunk speed, 3D [m/s]
  double slip_rate = 0;        ///< summed tangential speed of the feet/wheels in contact [m/s]
  double s = 0;                ///< progress along the path [m]
  double cross_track = 0;      ///< [m]
  std::vector<Point3> feet;    ///< feet / wheel centres, in RobotSpec::feet order
  std::uint32_t contacts = 0;  ///< bit k set when foot k touches the terrain
};

struct TraverseResult {
  Outcome outcome = Outcome::Unstable;
  std::string detail;       ///< what happened, e.g. "chassis touched the ground", "tilt 63.2 deg"
  double friction = 0;      ///< the run's sliding friction
  double time = 0;          ///< simulated time from the start to the outcome [s] (settling not counted)
  double settle_time = 0;   ///< [s]
  double path_length = 0;   ///< L_path: 3D length of the path given [m]
  double travelled = 0;     ///< L_trav: 3D length the trunk travelled (sampled every length_step) [m]
  double T = 0;             ///< max(0, (L_trav - L_path) / L_trav); 0 when nothing was travelled
  /// 3D length of the path up to the point nearest where the trunk stopped (its progress) [m]
  double path_length_to_stop = 0;
  /// max(0, (L_trav - path_length_to_stop) / L_trav): T without the bias of stopping within the
  /// goal tolerance (L_path counts the last goal_tolerance metres the trunk never needs to drive)
  double T_stop = 0;
  double progress = 0;      ///< largest progress along the path (xy) [m]
  double goal_distance = 0; ///< final trunk distance (2D) to the last point [m]
  double slip = 0;          ///< distance the feet/wheels slid while in contact, summed over them [m]
  double peak_roll = 0, peak_pitch = 0, peak_tilt = 0;  ///< largest |roll|, |pitch|, tilt [rad]
  double energy = 0;        ///< sum over actuators of |tau omega| dt [J]
  double cot = 0;           ///< cost of transport: energy / (m g L_trav); 0 when L_trav = 0
  double mass = 0;          ///< robot mass [kg]
  double cross_track_mean = 0, cross_track_max = 0;  ///< [m], over the control updates of the run
  double filled_contact_time = 0;  ///< time a foot/wheel touched a cell that was unknown in the map [s]
  double body_contact_time = 0;    ///< time another robot geom (not a foot, not trg_fall) touched the terrain [s]
  double speed_mean = 0;    ///< L_trav / time [m/s]
  double peak_speed = 0;    ///< largest trunk speed (3D) during the run [m/s]
  std::int64_t steps = 0;   ///< physics steps, settling included
  int contact_overflows = 0;  ///< MuJoCo's contact/constraint buffer warnings (contacts were dropped)
  Point2 start, goal;       ///< the path's first and last points
  std::vector<std::string> feet;  ///< foot/wheel geom names (TrajectorySample::feet order)
  std::vector<TrajectorySample> trajectory;
};

/// Runs `world`'s robot along `path` (the smoothed path, map frame). Throws
/// std::invalid_argument for a bad path or options (see PathFollower), PhysicsError when
/// MuJoCo fails (its error text) or the robot's controller cannot be made.
TraverseResult traverse(const World& world, const std::vector<Point3>& path, const TraverseOptions& options = {});

}  // namespace trg::physics
