// trg physics: a model-based trotting controller for the quadruped of data/robots/quadruped.xml
// (Go1-sized, 12 torque-driven joints). No learned policy is available here; this controller is
// written from the textbook pieces:
//   - a trot: diagonal pairs (FR+RL, FL+RR) half a period apart, fixed period and duty factor,
//     with early touchdown (contact in the second half of swing ends the swing) and late
//     touchdown (no contact at the scheduled touchdown: the foot keeps reaching down);
//   - stance: the trunk's desired wrench (PD on height above the estimated ground, attitude and
//     velocity, plus gravity) shared by the stance feet through a small QP (weighted least squares
//     over friction pyramids with a least and a largest normal force; exact, by a primal
//     active-set method) and mapped to joint torques through the feet's Jacobians;
//   - swing: from lift-off to a Raibert foothold (the shoulder's point at touchdown +
//     v T_stance / 2 + k (v - v_des)) on a cycloid in xy, up to swing_height above the highest
//     ground on the way and down onto the foothold, then straight down through it; tracked in
//     joint space by PD on the legs' analytic inverse kinematics;
//   - the ground plane fitted to the last touchdown points of the four feet; the trunk's pitch and
//     roll follow it, its height is kept above it;
//   - a force observer: the CoM's acceleration says what the feet really exerted; the difference
//     from the commanded forces (the legs' own dynamics) is added to the next command.
// What it knows of the ground: the plane fitted to its feet's touchdown points (attitude and
// body height), and, for the swing feet only, the terrain height at the foothold and along the
// way (downward ray casts onto the world's terrain geoms: a perfect height scan, as a robot
// carrying the planner's elevation map would have; terrain_scan = false makes it blind).
// Deterministic: no clocks, no random numbers.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "physics/controller.hpp"
#include "physics/robot.hpp"

namespace trg::physics {

/// The controller's knobs; the defaults are the ones validated in docs/physics.md.
struct QuadrupedParams {
  double control_period = 0.002;  ///< [s]
  // gait
  double gait_period = 0.34;   ///< one trot cycle [s]
  double duty = 0.58;          ///< share of the cycle a foot is on the ground
  double swing_height = 0.09;  ///< swing apex above the straight lift-off -> touchdown line [m]
  double touchdown_depth = 0.02;  ///< the swing ends this far below the expected ground [m]
  double set_down = 0.2;          ///< last share of the swing: straight down onto the foothold
  bool terrain_scan = true;       ///< swing feet read the terrain height at the foothold and on the way
  int scan_every = 5;             ///< control steps between two scans of a swing leg
  double body_height = 0.28;   ///< trunk origin above the ground plane [m]
  double stand_up_time = 0.3;  ///< at most this long joint PD to the standing posture after reset [s]
  double settle_time = 0.6;    ///< standing (force control) until the first step [s]
  double max_wait = 0.12;      ///< longest the gait waits for a late foot [s]
  // command limits (the path follower's command is clamped and rate limited to these)
  double max_speed = 1.0;      ///< forward [m/s]
  double max_lateral = 0.3;    ///< sideways [m/s]
  double max_yaw_rate = 1.5;   ///< [rad/s]
  double max_accel = 1.5;      ///< [m/s^2]
  double max_yaw_accel = 4.0;  ///< [rad/s^2]
  // foothold
  double raibert_gain = 0.08;  ///< k of k (v - v_des) [s]
  double max_step = 0.16;      ///< largest foothold offset from the shoulder [m]
  // trunk wrench (accelerations per unit error)
  double kp_xy = 30, kd_xy = 10;
  double kp_z = 400, kd_z = 40;
  double kp_att = 300, kd_att = 30;
  double max_tilt = 0.45;  ///< largest pitch/roll the trunk follows the ground plane with [rad]
  // force distribution
  double mu = 0.5;         ///< friction coefficient the controller assumes (the low end of the evaluator's range)
  double fz_max = 180;     ///< normal force cap per foot [N]
  double fz_min = 2;       ///< least normal force of a stance foot [N]
  double w_force = 1, w_torque = 20;  ///< QP weights of the wrench's force and torque rows
  double load_time = 0.03; ///< a landed foot's force cap rises from 20 % to fz_max over this [s]
  // force disturbance observer (the legs' own dynamics): filter time and cap (share of weight)
  double observer_time = 0.2;  ///< [s]
  double observer_cap = 0.25;
  // swing PD (joint space), N m/rad and N m s/rad
  double kp_swing = 60, kd_swing = 2.0;
  double kd_stance_foot = 20;  ///< damping of a stance foot's velocity [N s/m]
};

/// What the controller believes, for tests and tools.
struct QuadrupedState {
  std::array<bool, 4> stance{};    ///< per leg (FR, FL, RR, RL): in force-controlled stance
  std::array<bool, 4> contact{};   ///< per leg: foot touching something that is not the robot
  std::array<double, 4> swing_error{};  ///< per leg: swing foot's distance from its trajectory [m]
  std::array<Eigen::Vector3d, 4> force{};  ///< per leg: commanded ground reaction force (world) [N]
  Eigen::Vector3d ground_normal = Eigen::Vector3d::UnitZ();  ///< of the fitted plane
  double ground_height = 0;        ///< of the fitted plane under the trunk [m]
  Eigen::Vector3d v_des = Eigen::Vector3d::Zero();  ///< filtered velocity command (world) [m/s]
  double yaw_rate_des = 0;         ///< filtered yaw-rate command [rad/s]
  bool walking = false;            ///< false while settling
  Eigen::Matrix<double, 6, 1> wrench_error = Eigen::Matrix<double, 6, 1>::Zero();  ///< desired - achieved (force, torque about the CoM) [N, N m]
  Eigen::Vector3d disturbance = Eigen::Vector3d::Zero();  ///< observer's estimate (world) [N]
  int qp_iterations = 0;           ///< active-set iterations of the last force solve
};

class QuadrupedController final : public Controller {
 public:
  explicit QuadrupedController(QuadrupedParams params = {});
  /// Checks the model (names FR/FL/RR/RL_{hip,thigh,calf}_joint, *_foot geoms and sites, a
  /// body "trunk" with a free joint, one actuator per leg joint) and reads the leg geometry, the
  /// masses and the motors from it. Throws PhysicsError naming what is missing.
  void reset(const mjModel* m, mjData* d) override;
  void control(const mjModel* m, mjData* d, const MotionCommand& cmd) override;
  double period() const override { return params_.control_period; }

  const QuadrupedParams& params() const { return params_; }
  const QuadrupedState& state() const { return state_; }

 private:
  enum class LegMode { Stance, Swing, Late };
  struct Leg {
    int qadr[3]{}, dadr[3]{}, act[3]{};
    int hip_body = -1, foot_site = -1, foot_geom = -1;
    double thigh_dy = 0;        // lateral offset hip -> thigh joint (signed) [m]
    Eigen::Vector3d shoulder = Eigen::Vector3d::Zero();  // thigh joint in the trunk frame at zero abduction [m]
    LegMode mode = LegMode::Stance;
    bool contact = false;
    bool sched_stance = true;  // the schedule's state at the previous control step
    Eigen::Vector3d contact_normal = Eigen::Vector3d::UnitZ();
    Eigen::Vector3d liftoff = Eigen::Vector3d::Zero();
    Eigen::Vector3d touchdown = Eigen::Vector3d::Zero();  // last touchdown point (ground)
    Eigen::Vector3d target = Eigen::Vector3d::Zero();     // planned foothold (foot centre)
    double late_time = 0;
    double air_time = 0;  // time without contact [s]
    double stance_time = 0;  // time in stance [s]
    double target_ground = 0, path_top = 0;  // ground at the foothold, highest on the way [m]
    int scan_countdown = 0;
    Eigen::Vector3d q_spawn = Eigen::Vector3d::Zero();  // joint angles at reset
    Eigen::Vector3d force = Eigen::Vector3d::Zero();      // last stance force (world)
  };

  void read_contacts(const mjModel* m, const mjData* d);
  void fit_ground();
  double ground_z(double x, double y) const;
  /// Terrain height under (x, y) by a ray cast onto the terrain geoms; `fallback` when none is hit.
  double terrain_height(const mjModel* m, const mjData* d, double x, double y, double fallback) const;
  Eigen::Vector3d leg_ik(const Leg& leg, const Eigen::Vector3d& p_hip) const;

  QuadrupedParams params_;
  QuadrupedState state_;
  std::array<Leg, 4> legs_{};
  int trunk_ = -1, root_qadr_ = 0, root_dadr_ = 0;
  double mass_ = 0, l1_ = 0.21, l2_ = 0.21, foot_radius_ = 0.02;
  Eigen::Matrix3d inertia_ = Eigen::Matrix3d::Identity();  // about the CoM, trunk frame
  std::array<double, 3> home_{0.0, 0.8, -1.6};             // settling posture
  long steps_ = 0;
  Eigen::Vector3d disturbance_ = Eigen::Vector3d::Zero();   // feet's force beyond the commanded (world)
  Eigen::Vector3d commanded_sum_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_com_prev_ = Eigen::Vector3d::Zero();
  bool commanded_stance_ = false;
  bool stood_ = false;  // the stand-up (joint PD) is over
  double gait_phase_ = 0;  // [0, 1) of the trot cycle
  // filtered command and targets
  Eigen::Vector3d v_cmd_ = Eigen::Vector3d::Zero();  // heading frame (x, y), z unused
  double yaw_rate_cmd_ = 0, yaw_des_ = 0;
  Eigen::Vector3d p_des_ = Eigen::Vector3d::Zero();
  // ground plane z = a x + b y + c through the touchdown points' centroid (xc, yc, zc)
  double slope_a_ = 0, slope_b_ = 0, xc_ = 0, yc_ = 0, zc_ = 0;
  double fit_a_ = 0, fit_b_ = 0;
  std::vector<double> jac_;  // 3 x nv scratch
  std::vector<int> terrain_geoms_;
};

/// The factory of the controller table (src/physics/robot.cpp): the default parameters.
std::unique_ptr<Controller> make_quadruped_controller(const RobotSpec& robot, const mjModel* m);

}  // namespace trg::physics
