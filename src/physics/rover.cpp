// The skid-steer rover's controller.
#include "physics/rover.hpp"

#include <algorithm>
#include <cmath>

namespace trg::physics {

namespace {
constexpr double kAccel = 1.0;        // forward acceleration limit [m/s^2]
constexpr double kYawAccel = 4.0;     // yaw acceleration limit [rad/s^2]
constexpr double kYawP = 1.0;         // yaw-rate loop: proportional gain [-]
constexpr double kYawI = 3.0;         // yaw-rate loop: integral gain [1/s]
constexpr double kYawIMax = 1.5;      // yaw-rate loop: largest integral correction [rad/s]
constexpr double kWheelP = 1.5;       // wheel speed loop: proportional gain [N m s/rad]
constexpr double kWheelI = 20.0;      // wheel speed loop: integral gain [N m/rad]
constexpr double kSpeedShare = 0.95;  // share of the no-load speed the wheels may be asked for

double numeric(const mjModel* m, const char* name, double fallback) {
  const int id = mj_name2id(m, mjOBJ_NUMERIC, name);
  if (id < 0 || m->numeric_size[id] < 1) return fallback;
  return m->numeric_data[m->numeric_adr[id]];
}

double ramp(double current, double target, double max_change) {
  return current + std::clamp(target - current, -max_change, max_change);
}
}  // namespace

RoverController::RoverController(const RobotSpec& robot, const mjModel* m) {
  const std::string what = "rover controller (" + robot.file + ")";
  static const char* names[4] = {"wheel_fl", "wheel_rl", "wheel_fr", "wheel_rr"};
  double y_left = 0, y_right = 0;
  for (int k = 0; k < 4; ++k) {
    Wheel& w = wheels_[k];
    w.actuator = require_id(m, mjOBJ_ACTUATOR, names[k], what);
    const int jnt = require_id(m, mjOBJ_JOINT, names[k], what);
    if (m->jnt_type[jnt] != mjJNT_HINGE) throw PhysicsError(what + ": joint '" + names[k] + "' must be a hinge");
    w.dof = m->jnt_dofadr[jnt];
    w.side = k < 2 ? 1.0 : -1.0;
    const int geom = require_id(m, mjOBJ_GEOM, names[k], what);
    if (k == 0) radius_ = m->geom_size[3 * geom];
    const int body = m->jnt_bodyid[jnt];
    (k < 2 ? y_left : y_right) += 0.5 * m->body_pos[3 * body + 1];
  }
  track_ = y_left - y_right;
  if (!(radius_ > 0) || !(track_ > 0)) throw PhysicsError(what + ": wheel radius and track must be positive");
  trunk_ = require_id(m, mjOBJ_BODY, robot.trunk, what);
  trunk_dof_ = m->jnt_dofadr[m->body_jntadr[trunk_]];
  stall_torque_ = numeric(m, "rover_stall_torque", 6.0);
  noload_speed_ = numeric(m, "rover_noload_speed", 25.0);
  if (!(stall_torque_ > 0) || !(noload_speed_ > 0)) throw PhysicsError(what + ": motor torque and speed must be positive");
  period_ = m->opt.timestep;
}

void RoverController::reset(const mjModel*, mjData*) {
  v_ref_ = w_ref_ = yaw_integral_ = 0;
  for (Wheel& w : wheels_) w.integral = 0;
}

void RoverController::control(const mjModel* m, mjData* d, const MotionCommand& cmd) {
  const double dt = period_;
  v_ref_ = ramp(v_ref_, cmd.v_forward, kAccel * dt);
  w_ref_ = ramp(w_ref_, cmd.yaw_rate, kYawAccel * dt);
  // the trunk's yaw rate about its own z axis (a free joint's angular velocity is in the body frame)
  const double w_meas = d->qvel[trunk_dof_ + 5];
  const double w_err = w_ref_ - w_meas;
  yaw_integral_ = std::clamp(yaw_integral_ + kYawI * w_err * dt, -kYawIMax, kYawIMax);
  const double w_cmd = w_ref_ + kYawP * w_err + yaw_integral_;
  double left = (v_ref_ - 0.5 * track_ * w_cmd) / radius_, right = (v_ref_ + 0.5 * track_ * w_cmd) / radius_;
  const double top = kSpeedShare * noload_speed_, big = std::max(std::abs(left), std::abs(right));
  if (big > top) {
    left *= top / big;
    right *= top / big;
  }
  for (Wheel& w : wheels_) {
    const double target = w.side > 0 ? left : right;
    const double speed = d->qvel[w.dof];
    const double err = target - speed;
    // DC motor envelope at this speed
    const double hi = std::min(stall_torque_, stall_torque_ * (1.0 - speed / noload_speed_));
    const double lo = std::max(-stall_torque_, -stall_torque_ * (1.0 + speed / noload_speed_));
    const double tau_unclipped = kWheelP * err + kWheelI * (w.integral + err * dt);
    // integrate only while the motor is not saturated (anti-windup)
    if (tau_unclipped < hi && tau_unclipped > lo) w.integral += err * dt;
    d->ctrl[w.actuator] = std::clamp(kWheelP * err + kWheelI * w.integral, lo, hi);
  }
  (void)m;
}

std::unique_ptr<Controller> make_rover_controller(const RobotSpec& robot, const mjModel* m) {
  return std::make_unique<RoverController>(robot, m);
}

}  // namespace trg::physics
