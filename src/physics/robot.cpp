// Robot descriptions from MJCF <custom> fields, the controller table and MuJoCo's handlers.
#include "physics/robot.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <sstream>

#include "physics/quadruped.hpp"
#include "physics/rover.hpp"

namespace trg::physics {

namespace {

// ---- the controller table: one line per controller ------------------------------------------
using Factory = std::unique_ptr<Controller> (*)(const RobotSpec&, const mjModel*);
struct ControllerEntry {
  const char* name;
  Factory make;
};
const ControllerEntry kControllers[] = {
    {"rover", &make_rover_controller},
    {"quadruped", &make_quadruped_controller},
};

[[noreturn]] void throw_mujoco_error(const char* msg) { throw PhysicsError(std::string("MuJoCo: ") + msg); }
void ignore_mujoco_warning(const char*) {}

std::string text_field(const mjModel* m, const std::string& key, const std::string& file, bool required) {
  const int id = mj_name2id(m, mjOBJ_TEXT, key.c_str());
  if (id < 0) {
    if (required) throw PhysicsError("robot '" + file + "': <custom> has no <text name=\"" + key + "\">");
    return "";
  }
  // text_data holds text_size bytes including the terminating 0
  return std::string(m->text_data + m->text_adr[id]);
}

double numeric_field(const mjModel* m, const std::string& key, const std::string& file, double fallback, double lo,
                     double hi) {
  const int id = mj_name2id(m, mjOBJ_NUMERIC, key.c_str());
  if (id < 0) return fallback;
  if (m->numeric_size[id] != 1)
    throw PhysicsError("robot '" + file + "': <numeric name=\"" + key + "\"> must hold one number");
  const double v = m->numeric_data[m->numeric_adr[id]];
  if (!std::isfinite(v) || v < lo || v > hi)
    throw PhysicsError("robot '" + file + "': " + key + " = " + std::to_string(v) + " is outside [" + std::to_string(lo) +
                       ", " + std::to_string(hi) + "]");
  return v;
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}
}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = &throw_mujoco_error;
    mju_user_warning = &ignore_mujoco_warning;
  });
}

int require_id(const mjModel* m, mjtObj type, const std::string& name, const std::string& what) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw PhysicsError(what + ": the model has no " + mju_type2Str(type) + " named '" + name + "'");
  return id;
}

std::string robots_dir() { return env_or("TRG_ROBOTS_DIR", TRG_ROBOTS_DIR); }

std::string robot_file(const std::string& name_or_file) {
  if (name_or_file.size() > 4 && name_or_file.compare(name_or_file.size() - 4, 4, ".xml") == 0) return name_or_file;
  for (char c : name_or_file)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
      throw PhysicsError("robot '" + name_or_file + "': a robot is a name (letters, digits, _ and -) or an .xml file");
  return (std::filesystem::path(robots_dir()) / (name_or_file + ".xml")).string();
}

std::string robot_profile(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(env_or("TRG_CONFIG_DIR", TRG_CONFIG_DIR)) / "robots" / (name + ".yaml");
  std::error_code ec;
  return std::filesystem::is_regular_file(p, ec) ? p.string() : std::string();
}

RobotSpec load_robot(const std::string& name_or_file) {
  install_mujoco_handlers();
  RobotSpec r;
  const std::string file = robot_file(name_or_file);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw PhysicsError("robot '" + name_or_file + "': no robot file '" + file + "' (bundled robots: " + robots_dir() + ")");
  r.file = std::filesystem::absolute(file, ec).string();
  r.name = std::filesystem::path(file).stem().string();
  char err[1000] = "";
  ModelPtr m(mj_loadXML(r.file.c_str(), nullptr, err, sizeof err));
  if (!m) throw PhysicsError("robot '" + r.file + "': " + err);

  r.controller = text_field(m.get(), "trg_controller", r.file, true);
  r.trunk = text_field(m.get(), "trg_trunk", r.file, true);
  r.feet = words(text_field(m.get(), "trg_feet", r.file, true));
  r.fall_bodies = words(text_field(m.get(), "trg_fall", r.file, false));
  if (r.feet.empty()) throw PhysicsError("robot '" + r.file + "': trg_feet names no geom");
  const std::string what = "robot '" + r.file + "'";
  const int trunk = require_id(m.get(), mjOBJ_BODY, r.trunk, what + " trg_trunk");
  const int jnt = m->body_jntadr[trunk];
  if (m->body_jntnum[trunk] < 1 || m->jnt_type[jnt] != mjJNT_FREE)
    throw PhysicsError(what + ": the trunk body '" + r.trunk + "' must carry a free joint (its first joint)");
  for (const auto& g : r.feet) require_id(m.get(), mjOBJ_GEOM, g, what + " trg_feet");
  for (const auto& b : r.fall_bodies) require_id(m.get(), mjOBJ_BODY, b, what + " trg_fall");
  r.spawn_height = numeric_field(m.get(), "trg_spawn_height", r.file, r.spawn_height, 0.01, 5.0);
  r.speed = numeric_field(m.get(), "trg_speed", r.file, r.speed, 0.01, 10.0);
  r.yaw_rate = numeric_field(m.get(), "trg_yaw_rate", r.file, r.yaw_rate, 0.01, 20.0);
  r.lookahead = numeric_field(m.get(), "trg_lookahead", r.file, r.lookahead, 0.05, 10.0);
  r.settle_time = numeric_field(m.get(), "trg_settle_time", r.file, r.settle_time, 0.0, 10.0);
  r.mass = 0;
  for (int b = 1; b < m->nbody; ++b) r.mass += m->body_mass[b];
  r.timestep = m->opt.timestep;
  bool known = false;
  for (const auto& e : kControllers) known = known || r.controller == e.name;
  if (!known) throw PhysicsError(what + ": unknown controller '" + r.controller + "'");
  return r;
}

std::unique_ptr<Controller> make_controller(const RobotSpec& robot, const mjModel* m) {
  install_mujoco_handlers();
  for (const auto& e : kControllers)
    if (robot.controller == e.name) return e.make(robot, m);
  throw PhysicsError("unknown controller '" + robot.controller + "' (robot '" + robot.file + "')");
}

std::vector<std::string> controller_names() {
  std::vector<std::string> v;
  for (const auto& e : kControllers) v.push_back(e.name);
  return v;
}

}  // namespace trg::physics
