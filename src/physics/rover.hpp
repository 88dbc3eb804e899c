// trg physics: the skid-steer rover's controller (data/robots/rover.xml).
#pragma once

#include <memory>

#include "physics/controller.hpp"
#include "physics/robot.hpp"

namespace trg::physics {

/// Skid steer from a MotionCommand: the forward speed and yaw rate are ramped (acceleration
/// limits), the yaw rate is closed on the trunk's measured yaw rate (PI: skidding wheels turn the
/// body less than the kinematic track says), split into left and right wheel speeds
/// v -/+ omega B / 2 over the wheel radius (scaled down together when one side would exceed the
/// motor's speed), and each wheel follows its speed with a PI loop whose torque is clipped to a
/// DC motor's envelope: |tau| <= stall torque, and tau in
/// [-tau_s (1 + w / w0), tau_s (1 - w / w0)] at wheel speed w (no-load speed w0). v_lateral is
/// ignored. Wheel radius and track come from the model; the motor from its <custom> fields
/// rover_stall_torque and rover_noload_speed. Runs every physics step.
class RoverController final : public Controller {
 public:
  RoverController(const RobotSpec& robot, const mjModel* m);
  void reset(const mjModel* m, mjData* d) override;
  void control(const mjModel* m, mjData* d, const MotionCommand& cmd) override;
  double period() const override { return period_; }

  double wheel_radius() const { return radius_; }
  double track() const { return track_; }

 private:
  struct Wheel {
    int actuator = -1, dof = -1;
    double side = 0;  ///< +1 left, -1 right
    double integral = 0;
  };
  Wheel wheels_[4];
  int trunk_ = -1, trunk_dof_ = -1;
  double radius_ = 0.1, track_ = 0.4, period_ = 0.002;
  double stall_torque_ = 6, noload_speed_ = 25;
  double v_ref_ = 0, w_ref_ = 0, yaw_integral_ = 0;
};

std::unique_ptr<Controller> make_rover_controller(const RobotSpec& robot, const mjModel* m);

}  // namespace trg::physics
