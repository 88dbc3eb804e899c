// The quadruped (data/robots/quadruped.xml) and its trot controller (src/physics/quadruped.cpp),
// validated through the physics evaluator itself (World + traverse) on the validation trials of
// src/physics/validate.hpp: flat-ground curves, ramps, side slopes and steps. These CTest cases
// are a bounded sample of the envelope (one value well inside each limit must pass, one far
// beyond must fail); `trg bench envelope --robot quadruped` measures the whole envelope and
// writes the table of docs/physics.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "physics/quadruped.hpp"
#include "physics/robot.hpp"
#include "physics/traverse.hpp"
#include "physics/validate.hpp"
#include "physics/world.hpp"

using namespace trg;
using namespace trg::physics;

namespace {

constexpr double kPi = 3.14159265358979323846;
double deg(double a) { return a * kPi / 180; }

using HeightFn = std::function<double(double, double)>;

/// A map over [x0, x1] x [y0, y1] at `res` with heights h(x, y) at the cell centres.
ElevationMap make_map(double x0, double x1, double y0, double y1, double res, const HeightFn& h) {
  const int cols = static_cast<int>(std::lround((x1 - x0) / res));
  const int rows = static_cast<int>(std::lround((y1 - y0) / res));
  std::vector<float> z(static_cast<std::size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      z[static_cast<std::size_t>(r) * cols + c] =
          static_cast<float>(h(x0 + (c + 0.5) * res, y1 - (r + 0.5) * res));
  return ElevationMap(rows, cols, res, x0, y1, std::move(z));
}

/// A straight path from (xa, ya) to (xb, yb) every 0.1 m, on the terrain.
std::vector<Point3> line_path(double xa, double ya, double xb, double yb, const HeightFn& h) {
  const double L = std::hypot(xb - xa, yb - ya);
  const int n = std::max(2, static_cast<int>(std::ceil(L / 0.1)) + 1);
  std::vector<Point3> p;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / (n - 1);
    const double x = xa + s * (xb - xa), y = ya + s * (yb - ya);
    p.push_back({x, y, h(x, y)});
  }
  return p;
}

const RobotSpec& quadruped() {
  static const RobotSpec spec = load_robot("quadruped");
  return spec;
}

std::string describe(const TraverseResult& r) {
  char b[256];
  std::snprintf(b, sizeof b, "%s (%s) after %.1f s, progress %.2f m, cross-track mean %.3f max %.3f m", to_string(r.outcome),
                r.detail.c_str(), r.time, r.progress, r.cross_track_mean, r.cross_track_max);
  return b;
}

}  // namespace

// ---- the model ---------------------------------------------------------------------------------

TEST(QuadrupedModel, Go1SizedWithTheEvaluatorsFields) {
  const RobotSpec& r = quadruped();
  EXPECT_EQ(r.controller, "quadruped");
  EXPECT_EQ(r.trunk, "trunk");
  EXPECT_NEAR(r.mass, 12.7, 0.3);
  EXPECT_EQ(r.feet.size(), 4u);
  EXPECT_EQ(r.fall_bodies.size(), 9u);  // trunk, four hips, four thighs
  EXPECT_NEAR(r.timestep, 0.002, 1e-12);
  char err[1000] = "";
  ModelPtr m(mj_loadXML(r.file.c_str(), nullptr, err, sizeof err));
  ASSERT_TRUE(m) << err;
  ASSERT_EQ(m->nu, 12);
  ASSERT_EQ(m->nq, 19);
  // torque limits per joint kind and the speed at which the motor's torque vanishes
  for (int a = 0; a < m->nu; ++a) {
    const std::string name = mj_id2name(m.get(), mjOBJ_ACTUATOR, a);
    const bool knee = name.find("calf") != std::string::npos;
    const double tau = knee ? 35.55 : 23.7, omega = knee ? 20.1 : 30.1;
    EXPECT_NEAR(m->actuator_forcerange[2 * a + 1], tau, 1e-9) << name;
    EXPECT_NEAR(m->actuator_ctrlrange[2 * a + 1] / -m->actuator_biasprm[a * mjNBIAS + 2], omega, 0.05) << name;
  }
}

TEST(QuadrupedModel, ControllerRefusesAModelThatIsNotTheQuadruped) {
  const RobotSpec rover = load_robot("rover");
  char err[1000] = "";
  ModelPtr m(mj_loadXML(rover.file.c_str(), nullptr, err, sizeof err));
  ASSERT_TRUE(m) << err;
  DataPtr d(mj_makeData(m.get()));
  mj_forward(m.get(), d.get());
  QuadrupedController c;
  try {
    c.reset(m.get(), d.get());
    FAIL() << "reset accepted the rover";
  } catch (const PhysicsError& e) {
    EXPECT_NE(std::string(e.what()).find("quadruped controller"), std::string::npos) << e.what();
  }
  EXPECT_THROW(QuadrupedController(QuadrupedParams{.duty = 0.2}), std::invalid_argument);
}

// ---- standing ---------------------------------------------------------------------------------

TEST(QuadrupedController, StandsLevelAtItsHeightCarryingItsWeight) {
  const HeightFn flat = [](double, double) { return 0.0; };
  const World world(make_map(-2, 2, -2, 2, 0.05, flat), quadruped());
  ModelPtr m = world.make_run_model(0.7);
  DataPtr dp(mj_makeData(m.get()));
  mjData* d = dp.get();
  mj_resetDataKeyframe(m.get(), d, 0);
  mj_forward(m.get(), d);
  QuadrupedController c(QuadrupedParams{.settle_time = 100});  // never starts stepping
  c.reset(m.get(), d);
  for (int k = 0; k < 1500; ++k) {  // 3 s
    mj_step1(m.get(), d);
    c.control(m.get(), d, MotionCommand{});
    mj_step2(m.get(), d);
  }
  const int trunk = world.trunk_body();
  EXPECT_NEAR(d->xpos[3 * trunk + 2], c.params().body_height, 0.01);
  EXPECT_GT(d->xmat[9 * trunk + 8], std::cos(deg(1)));           // level within 1 deg
  EXPECT_LT(std::hypot(d->xpos[3 * trunk], d->xpos[3 * trunk + 1]), 0.05);  // stayed put
  double fz = 0;
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(c.state().stance[i] && c.state().contact[i]) << "leg " << i;
    fz += c.state().force[i].z();
    EXPECT_GT(c.state().force[i].z(), 0.15 * quadruped().mass * 9.81) << "leg " << i;  // shared
  }
  EXPECT_NEAR(fz, quadruped().mass * 9.81, 0.03 * quadruped().mass * 9.81);
  EXPECT_NEAR(c.state().ground_normal.z(), 1.0, 1e-3);
}

// ---- walking on flat ground ----------------------------------------------------------------------

TEST(QuadrupedValidation, FlatGroundTracksSeeded20mCurves) {
  // 6 of the envelope's 100 seeded curves (friction from the seed in 0.5-1.0)
  const FlatTracking t = flat_tracking(quadruped(), 6, 1, 1);
  EXPECT_EQ(t.reached, t.runs);
  for (const auto& f : t.failures) ADD_FAILURE() << f;
  EXPECT_LT(t.cross_track_mean, 0.05);
  EXPECT_LT(t.cross_track_max, 0.3);
  EXPECT_GT(t.speed_mean, 0.8 * quadruped().speed);
}

TEST(QuadrupedValidation, DeterministicForASeed) {
  const HeightFn flat = [](double, double) { return 0.0; };
  const World world(make_map(-25, 25, -25, 25, 0.1, flat), quadruped());
  TraverseOptions o;
  o.seed = 11;
  o.sample_period = 0.5;
  const TraverseResult a = traverse(world, flat_test_path(11), o), b = traverse(world, flat_test_path(11), o);
  EXPECT_EQ(a.outcome, Outcome::Reached) << describe(a);
  EXPECT_EQ(a.outcome, b.outcome);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.travelled, b.travelled);
  EXPECT_EQ(a.energy, b.energy);
  EXPECT_EQ(a.slip, b.slip);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (std::size_t i = 0; i < a.trajectory.size(); ++i) EXPECT_EQ(a.trajectory[i].trunk.y, b.trajectory[i].trunk.y);
}

TEST(QuadrupedValidation, TurnsOnTheSpotAndBack) {
  // a path that doubles back: pure pursuit turns the robot in place at the corner
  const HeightFn flat = [](double, double) { return 0.0; };
  const World world(make_map(-3, 8, -3, 3, 0.1, flat), quadruped());
  std::vector<Point3> path = line_path(0, 0, 4, 0, flat);
  for (const Point3& p : line_path(4, 0.5, 0, 0.5, flat)) path.push_back(p);
  TraverseOptions o;
  o.friction = 0.6;
  o.sample_period = 0;
  const TraverseResult r = traverse(world, path, o);
  EXPECT_EQ(r.outcome, Outcome::Reached) << describe(r);
}

// ---- slopes and steps: a value well inside the envelope passes, one far beyond it fails -----------

TEST(QuadrupedValidation, TrialsInsideTheEnvelopePass) {
  const RobotSpec& q = quadruped();
  const struct {
    Trial trial;
    double value, friction;
  } inside[] = {{Trial::Climb, deg(12), 0.5},     {Trial::Descend, deg(12), 0.5}, {Trial::SideSlope, deg(12), 0.5},
                {Trial::Climb, deg(16), 1.0},     {Trial::Step, 0.04, 0.5}};
  for (const auto& c : inside) {
    const TrialRun r = run_trial(q, c.trial, c.value, c.friction);
    EXPECT_TRUE(r.passed) << to_string(c.trial) << " " << c.value << " at friction " << c.friction << ": "
                          << describe(r.result);
  }
}

TEST(QuadrupedValidation, TrialsFarBeyondTheEnvelopeFail) {
  const RobotSpec& q = quadruped();
  // a wall higher than the hips, a 40 deg ramp on low friction
  const TrialRun wall = run_trial(q, Trial::Step, 0.35, 1.0);
  EXPECT_FALSE(wall.passed) << describe(wall.result);
  const TrialRun steep = run_trial(q, Trial::Climb, deg(40), 0.5);
  EXPECT_FALSE(steep.passed) << describe(steep.result);
}
