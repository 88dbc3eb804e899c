// trg physics: the seam between the traversal evaluator (terrain, path following, outcomes) and a
// robot's controller. The evaluator owns the MuJoCo model and data; once per control period it
// asks the path follower for a motion command and the robot's controller for actuator commands.
// Nothing here knows the planners' rules (no TRG risk, no h_max, no roll/pitch thresholds).
#pragma once

#include <mujoco/mujoco.h>

namespace trg::physics {

/// What the path follower asks of the robot, in the trunk's heading frame (x forward, y left,
/// z up, yaw about the world z axis): speeds in m/s, yaw rate in rad/s.
struct MotionCommand {
  double v_forward = 0.0;
  double v_lateral = 0.0;  ///< the rover ignores it (skid steer)
  double yaw_rate = 0.0;
};

/// A robot's controller: turns a motion command and the simulated state into actuator commands.
/// One instance per run; deterministic (no clocks, no global random state).
class Controller {
 public:
  virtual ~Controller() = default;
  /// Called once after the model is loaded, the robot placed on the terrain and mj_forward run.
  virtual void reset(const mjModel* m, mjData* d) = 0;
  /// Writes d->ctrl (all of it) for the next control period.
  virtual void control(const mjModel* m, mjData* d, const MotionCommand& cmd) = 0;
  /// The control period [s]: control() is called every period / m->opt.timestep physics steps.
  virtual double period() const = 0;
};

}  // namespace trg::physics
