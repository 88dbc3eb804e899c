// trg physics: a robot as data. A robot is an MJCF file (data/robots/NAME.xml) whose <custom>
// section names the parts the evaluator needs (its trunk, its feet or wheels, the bodies that
// must not touch the ground, where to spawn it) and the controller that drives it; the
// controller is picked by that name from a small table (make_controller, src/physics/robot.cpp).
//
// The <custom> fields (MuJoCo's <text> and <numeric> elements):
//   text    trg_controller   controller name in the table (e.g. "rover", "quadruped")
//   text    trg_trunk        body whose pose is the robot's pose (carries the free joint)
//   text    trg_feet         geoms that may touch the ground: feet or wheels (slip is measured on them)
//   text    trg_fall         bodies none of whose geoms may touch the ground (touching = fell)
//   numeric trg_spawn_height trunk origin height above the ground plane at spawn [m]
//   numeric trg_speed        cruise speed the path follower asks for [m/s]
//   numeric trg_yaw_rate     largest yaw rate the path follower asks for [rad/s]
//   numeric trg_lookahead    pure-pursuit lookahead [m]
//   numeric trg_settle_time  time to settle on the ground with a zero command before the run [s]
// The model's keyframe 0, if there is one, gives the initial joint positions (its free-joint
// pose is replaced by the spawn pose). The MJCF's own <option> (timestep, integrator, cone)
// is used as it is.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "physics/controller.hpp"

namespace trg::physics {

/// Any MuJoCo or robot-description error (bad MJCF, missing field, unknown controller, ...).
struct PhysicsError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The description the evaluator reads from a robot's MJCF file.
struct RobotSpec {
  std::string name;        ///< the file's stem ("rover" for data/robots/rover.xml)
  std::string file;        ///< absolute path of the MJCF file
  std::string controller;  ///< trg_controller
  std::string trunk;       ///< trg_trunk (a body)
  std::vector<std::string> feet;         ///< trg_feet (geoms)
  std::vector<std::string> fall_bodies;  ///< trg_fall (bodies)
  double spawn_height = 0.3;  ///< [m]
  double speed = 0.5;         ///< [m/s]
  double yaw_rate = 1.0;      ///< [rad/s]
  double lookahead = 0.6;     ///< [m]
  double settle_time = 0.5;   ///< [s]
  double mass = 0;            ///< total mass of the model [kg] (computed)
  double timestep = 0;        ///< the MJCF's timestep [s] (read)
};

/// Directory of the bundled robot files: $TRG_ROBOTS_DIR when set, else the source tree's
/// data/robots.
std::string robots_dir();
/// The MJCF file of a robot: NAME -> robots_dir()/NAME.xml; a path ending in .xml is taken as it is.
std::string robot_file(const std::string& name_or_file);
/// The planner profile of a bundled robot: the source tree's config/robots/NAME.yaml
/// ($TRG_CONFIG_DIR/robots/NAME.yaml when set); "" when there is none.
std::string robot_profile(const std::string& name);

/// Loads a robot's description: compiles its MJCF file alone and reads the <custom> fields.
/// Throws PhysicsError naming the file and the field on any problem (unreadable file, MJCF
/// error, missing or malformed field, a name that is not in the model, an unknown controller).
RobotSpec load_robot(const std::string& name_or_file);

/// Makes the controller a robot names (RobotSpec::controller) for one run on model `m` (the
/// composed world: terrain + robot). Throws PhysicsError for an unknown name.
std::unique_ptr<Controller> make_controller(const RobotSpec& robot, const mjModel* m);
/// The controller names make_controller knows.
std::vector<std::string> controller_names();

/// Routes MuJoCo's error callback to a C++ exception (PhysicsError) and its warnings to nowhere
/// (they are read from mjData::warning): by default MuJoCo waits for Enter and exits on an error
/// and writes MUJOCO_LOG.TXT into the working directory on a warning. Called by everything in
/// trg::physics that touches MuJoCo; idempotent and thread-safe.
void install_mujoco_handlers();

/// Owning pointers for MuJoCo's C objects.
struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

/// Id of a named object in a model; throws PhysicsError naming `what` when it is not there.
int require_id(const mjModel* m, mjtObj type, const std::string& name, const std::string& what);

}  // namespace trg::physics
