// Physics traversal (src/physics): the terrain as a MuJoCo height field, robot descriptions, the
// path follower, the evaluator's outcomes and metrics, and the rover's validation (bounded: the
// full envelope table comes from `trg traverse --validate`, docs/physics.md).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "physics/parallel.hpp"
#include "physics/rover.hpp"
#include "physics/traverse.hpp"
#include "physics/validate.hpp"
#include "terrains.hpp"

using namespace trg;
using namespace trg::physics;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::string tmp(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / ("trg_physics_" + std::to_string(::getpid()) + "_" + name)).string();
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string p = tmp(name);
  std::ofstream(p) << text;
  return p;
}

/// A free ball of radius r: a "robot" for terrain tests (World only, no controller).
RobotSpec ball_robot(double r = 0.1) {
  RobotSpec s;
  s.name = "ball";
  s.file = write_file("ball.xml", "<mujoco model=\"ball\"><option timestep=\"0.002\"/><worldbody><body name=\"ball\" pos=\"0 0 1\">"
                                  "<freejoint/><geom name=\"ball\" type=\"sphere\" size=\"" + std::to_string(r) +
                                  "\" mass=\"1\"/></body></worldbody></mujoco>");
  s.controller = "none";
  s.trunk = "ball";
  s.feet = {"ball"};
  return s;
}

/// Drops the ball at (x, y) from z and returns its resting height.
double drop(const World& w, double x, double y, double z) {
  ModelPtr m = w.make_run_model(1.0);
  DataPtr d(mj_makeData(m.get()));
  d->qpos[0] = x;
  d->qpos[1] = y;
  d->qpos[2] = z;
  for (int i = 0; i < 1000; ++i) mj_step(m.get(), d.get());
  // MuJoCo's prism collider can push a ball that lands on a triangle edge sideways a little
  EXPECT_NEAR(d->qpos[0], x, 0.05) << "the ball rolled";
  EXPECT_NEAR(d->qpos[1], y, 0.05) << "the ball rolled";
  return d->qpos[2];
}

const RobotSpec& rover() {
  static const RobotSpec r = load_robot("rover");
  return r;
}
}  // namespace

// ---- terrain ----------------------------------------------------------------------------------

TEST(HeightField, QuadrantsLandWhereTheMapSaysNotUpsideDown) {
  // NW 0.2, NE 0.6, SW 0.0, SE 0.4 (row 0 of the map is north): unflipped rows would swap N and S
  const ElevationMap map = test::make_map(4, 4, 0.05, [](double x, double y) {
    return y > 2 ? (x < 2 ? 0.2 : 0.6) : (x < 2 ? 0.0 : 0.4);
  });
  const World w(map, ball_robot(0.1));
  EXPECT_NEAR(drop(w, 1, 3, 1.5), 0.2 + 0.1, 0.01);
  EXPECT_NEAR(drop(w, 3, 3, 1.5), 0.6 + 0.1, 0.01);
  EXPECT_NEAR(drop(w, 1, 1, 1.5), 0.0 + 0.1, 0.01);
  EXPECT_NEAR(drop(w, 3, 1, 1.5), 0.4 + 0.1, 0.01);
}

TEST(HeightField, ExtentScalingAndBorderMatchTheMap) {
  // an east strip 0.5 m wide and 0.5 m high, the rest at 2.0 m (a non-zero base height)
  const ElevationMap map = test::make_map(3, 2, 0.05, [](double x, double) { return x > 2.5 ? 2.5 : 2.0; });
  TerrainOptions o;
  o.border = 0.5;
  const World w(map, ball_robot(0.05), o);
  const HeightField& hf = w.terrain();
  EXPECT_EQ(hf.border, 10);
  EXPECT_EQ(hf.ncol, 60 + 20);
  EXPECT_EQ(hf.nrow, 40 + 20);
  // the first vertex is the south-west cell centre, moved out by the border
  EXPECT_NEAR(hf.cx - hf.sx, 0.025 - 0.5, 1e-9);
  EXPECT_NEAR(hf.cy - hf.sy, 0.025 - 0.5, 1e-9);
  EXPECT_NEAR(hf.cx + hf.sx, 3 - 0.025 + 0.5, 1e-9);
  EXPECT_NEAR(hf.z0, 2.0, 1e-6);
  EXPECT_NEAR(hf.sz, 0.5, 1e-6);
  EXPECT_NEAR(drop(w, 2.85, 1.0, 2.7), 2.5 + 0.05, 0.01);   // on the strip, inside the map
  EXPECT_NEAR(drop(w, 1.0, 1.0, 2.7), 2.0 + 0.05, 0.01);    // west of it
  EXPECT_NEAR(drop(w, 3.3, 1.0, 2.7), 2.5 + 0.05, 0.01);    // on the border: the east edge repeated
  EXPECT_FALSE(hf.map_box.contains({3.3, 1.0}));
  // a flat map still gets a positive elevation range
  const World flat(test::flat(2, 0.05, 1.0), ball_robot(0.05));
  EXPECT_GT(flat.terrain().sz, 0);
  EXPECT_NEAR(drop(flat, 1, 1, 1.5), 1.05, 0.01);
}

TEST(HeightField, UnknownCellsTakeTheNearestKnownHeightAndAreCounted) {
  // west half 0, east half 1, a NaN band three cells wide on the boundary and a NaN corner
  ElevationMap map = test::make_map(2, 1, 0.1, [](double x, double) { return x < 1 ? 0.0 : 1.0; });
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 9; c <= 11; ++c) map.at(r, c) = NAN;
  map.at(0, 0) = NAN;
  TerrainOptions o;
  o.border = 0;
  const HeightField hf = make_height_field(map, o);
  EXPECT_EQ(hf.unknown_cells, 3 * map.rows() + 1);
  const auto height = [&](int map_row, int col) {
    return hf.z0 + hf.sz * hf.data[static_cast<std::size_t>(hf.nrow - 1 - map_row) * hf.ncol + col];
  };
  for (int r = 0; r < map.rows(); ++r) {
    EXPECT_NEAR(height(r, 9), 0.0, 1e-6);   // next to the west half
    EXPECT_NEAR(height(r, 11), 1.0, 1e-6);  // next to the east half
    const double mid = height(r, 10);
    EXPECT_TRUE(std::abs(mid) < 1e-6 || std::abs(mid - 1) < 1e-6) << mid;
  }
  EXPECT_NEAR(height(0, 0), 0.0, 1e-6);
  EXPECT_TRUE(hf.on_filled_cell(1.05, 0.5));
  EXPECT_TRUE(hf.on_filled_cell(0.05, 0.95));
  EXPECT_FALSE(hf.on_filled_cell(0.5, 0.5));
  EXPECT_FALSE(hf.on_filled_cell(5.0, 0.5));
}

TEST(HeightField, BadMapsAreRefused) {
  EXPECT_THROW(make_height_field(ElevationMap()), std::invalid_argument);
  ElevationMap unknown(10, 10, 0.1);
  EXPECT_THROW(make_height_field(unknown), std::invalid_argument);
  TerrainOptions o;
  o.max_cells = 1000;
  EXPECT_THROW(make_height_field(test::flat(10, 0.1), o), std::invalid_argument);
  o = {};
  o.base = 0;
  EXPECT_THROW(make_height_field(test::flat(2, 0.1), o), std::invalid_argument);
}

// ---- robots -----------------------------------------------------------------------------------

TEST(Robot, TheRoverDescriptionMatchesItsFile) {
  const RobotSpec& r = rover();
  EXPECT_EQ(r.name, "rover");
  EXPECT_EQ(r.controller, "rover");
  EXPECT_EQ(r.trunk, "chassis");
  EXPECT_EQ(r.feet.size(), 4u);
  EXPECT_TRUE(r.fall_bodies.empty());  // a chassis touching the ground is timed, not a fall
  EXPECT_NEAR(r.mass, 15.0, 1e-9);
  EXPECT_NEAR(r.timestep, 0.002, 1e-12);
  const World w(test::flat(3, 0.05), r);
  RoverController c(r, w.model());
  EXPECT_NEAR(c.wheel_radius(), 0.1, 1e-12);
  EXPECT_NEAR(c.track(), 0.4, 1e-12);
  EXPECT_NE(robot_profile("rover"), "");
}

TEST(Robot, BadRobotFilesAreRefusedNamingTheProblem) {
  const auto expect_error = [](const std::string& arg, const std::string& needle) {
    try {
      load_robot(arg);
      ADD_FAILURE() << arg << " was accepted";
    } catch (const PhysicsError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("no_such_robot", "no robot file");
  expect_error("../etc/passwd", "a robot is a name");
  const std::string body = "<worldbody><body name=\"b\"><freejoint/><geom name=\"g\" type=\"sphere\" size=\"0.1\"/></body></worldbody>";
  expect_error(write_file("broken.xml", "<mujoco><worldbody>"), "broken.xml");
  expect_error(write_file("nofields.xml", "<mujoco>" + body + "</mujoco>"), "trg_controller");
  expect_error(write_file("badtrunk.xml", "<mujoco>" + body +
                                              "<custom><text name=\"trg_controller\" data=\"rover\"/><text name=\"trg_trunk\" "
                                              "data=\"nope\"/><text name=\"trg_feet\" data=\"g\"/></custom></mujoco>"),
               "nope");
  expect_error(write_file("badctrl.xml", "<mujoco>" + body +
                                             "<custom><text name=\"trg_controller\" data=\"hovercraft\"/><text name=\"trg_trunk\" "
                                             "data=\"b\"/><text name=\"trg_feet\" data=\"g\"/></custom></mujoco>"),
               "hovercraft");
  expect_error(write_file("badnum.xml", "<mujoco>" + body +
                                            "<custom><text name=\"trg_controller\" data=\"rover\"/><text name=\"trg_trunk\" "
                                            "data=\"b\"/><text name=\"trg_feet\" data=\"g\"/><numeric name=\"trg_speed\" "
                                            "data=\"-1\"/></custom></mujoco>"),
               "trg_speed");
  // a trunk without a free joint
  expect_error(write_file("fixed.xml", "<mujoco><worldbody><body name=\"b\"><geom name=\"g\" type=\"sphere\" size=\"0.1\"/></body>"
                                       "</worldbody><custom><text name=\"trg_controller\" data=\"rover\"/><text name=\"trg_trunk\" "
                                       "data=\"b\"/><text name=\"trg_feet\" data=\"g\"/></custom></mujoco>"),
               "free joint");
  // the rover controller on a model without the rover's wheels
  const RobotSpec ball = ball_robot();
  const World w(test::flat(2, 0.05), ball);
  RobotSpec as_rover = ball;
  as_rover.controller = "rover";
  EXPECT_THROW(make_controller(as_rover, w.model()), PhysicsError);
  as_rover.controller = "hovercraft";
  EXPECT_THROW(make_controller(as_rover, w.model()), PhysicsError);
}

// ---- path follower ----------------------------------------------------------------------------

TEST(PathFollower, PursuitCommandsTurnTowardsThePathAndNeverSkipBack) {
  // straight east: on the path, facing east, no turn
  PathFollower f({{0, 0, 0}, {10, 0, 0}}, 0.6);
  PathFollower::Step s = f.update({1, 0}, 0.0, 0.5, 1.0);
  EXPECT_NEAR(s.cmd.v_forward, 0.5, 1e-12);
  EXPECT_NEAR(s.cmd.yaw_rate, 0.0, 1e-12);
  EXPECT_NEAR(s.s, 1.0, 1e-12);
  // left of the path: turn right (negative yaw rate) with curvature 2 sin(alpha) / d
  s = f.update({2, 0.3}, 0.0, 0.5, 1.0);
  const double alpha = std::atan2(-0.3, 0.6), d = std::hypot(0.6, 0.3);
  EXPECT_NEAR(s.cross_track, 0.3, 1e-12);
  EXPECT_NEAR(s.cmd.v_forward, 0.5 * std::cos(alpha), 1e-9);
  EXPECT_NEAR(s.cmd.yaw_rate, 0.5 * std::cos(alpha) * 2 * std::sin(alpha) / d, 1e-9);
  // facing backwards: turn in place
  s = f.update({3, 0}, M_PI, 0.5, 1.0);
  EXPECT_EQ(s.cmd.v_forward, 0.0);
  EXPECT_NEAR(std::abs(s.cmd.yaw_rate), 1.0, 1e-12);
  // a hairpin whose return leg passes 0.4 m from the outbound leg: the progress stays on the
  // outbound leg (forward-only search), it does not jump to the later, nearer part
  PathFollower h({{0, 0, 0}, {5, 0, 0}, {5, 0.4, 0}, {0, 0.4, 0}}, 0.6);
  h.update({1, 0}, 0, 0.5, 1.0);
  s = h.update({2, 0.25}, 0, 0.5, 1.0);
  EXPECT_NEAR(s.s, 2.0, 1e-9);
  EXPECT_NEAR(s.goal_distance, std::hypot(2, 0.15), 1e-9);
  // bad paths
  EXPECT_THROW(PathFollower({{0, 0, 0}}, 0.6), std::invalid_argument);
  EXPECT_THROW(PathFollower({{0, 0, 0}, {0, 0, 1}}, 0.6), std::invalid_argument);
  EXPECT_THROW(PathFollower({{0, 0, 0}, {NAN, 0, 0}}, 0.6), std::invalid_argument);
  EXPECT_THROW(PathFollower({{0, 0, 0}, {1, 0, 0}}, 0.0), std::invalid_argument);
}

TEST(Traverse, FrictionDrawIsSeededAndInRange) {
  EXPECT_EQ(draw_friction(7, 0.5, 1.0), draw_friction(7, 0.5, 1.0));
  EXPECT_NE(draw_friction(7, 0.5, 1.0), draw_friction(8, 0.5, 1.0));
  double lo = 1, hi = 0;
  for (std::uint64_t s = 0; s < 1000; ++s) {
    const double f = draw_friction(s, 0.5, 1.0);
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  EXPECT_GE(lo, 0.5);
  EXPECT_LT(lo, 0.51);
  EXPECT_LE(hi, 1.0);
  EXPECT_GT(hi, 0.99);
}

// ---- the evaluator ----------------------------------------------------------------------------

TEST(Traverse, SameSeedSameRunAndThreadsDoNotChangeIt) {
  const ElevationMap map = test::sine_hills(0.15, 6.0, 12.0, 0.05);
  const World w(map, rover());
  const std::vector<Point3> path = straight_path(map, {2, 3}, {10, 9});
  TraverseOptions o;
  o.seed = 11;
  const TraverseResult a = traverse(w, path, o), b = traverse(w, path, o);
  EXPECT_EQ(a.outcome, b.outcome);
  EXPECT_EQ(a.friction, b.friction);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.travelled, b.travelled);
  EXPECT_EQ(a.slip, b.slip);
  EXPECT_EQ(a.energy, b.energy);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (std::size_t k = 0; k < a.trajectory.size(); ++k) {
    EXPECT_EQ(a.trajectory[k].trunk.x, b.trajectory[k].trunk.x);
    EXPECT_EQ(a.trajectory[k].trunk.z, b.trajectory[k].trunk.z);
  }
  // two runs on two threads: the same numbers
  std::vector<TraverseResult> par(2);
  parallel_for(2, 2, [&](int i) { par[i] = traverse(w, path, o); });
  for (const auto& r : par) {
    EXPECT_EQ(r.steps, a.steps);
    EXPECT_EQ(r.energy, a.energy);
  }
  o.seed = 12;
  EXPECT_NE(traverse(w, path, o).friction, a.friction);
}

TEST(Traverse, OutcomesComeFromPhysics) {
  TraverseOptions o;
  o.friction = 0.8;
  {  // reached, on flat ground, with the metrics filled in
    const ElevationMap map = test::flat(8, 0.05);
    const World w(map, rover());
    const auto path = straight_path(map, {1, 4}, {7, 4});
    const TraverseResult r = traverse(w, path, o);
    EXPECT_EQ(r.outcome, Outcome::Reached) << r.detail;
    EXPECT_LE(r.goal_distance, o.goal_tolerance);
    EXPECT_NEAR(r.path_length, 6.0, 1e-9);
    EXPECT_NEAR(r.travelled, 6.0 - r.goal_distance, 0.05);
    EXPECT_EQ(r.T, 0.0);  // a straight path is never travelled longer than it is
    EXPECT_NEAR(r.path_length_to_stop, r.progress, 1e-9);  // flat: 3D length = xy length
    EXPECT_NEAR(r.path_length_to_stop, r.travelled, 0.05);
    EXPECT_EQ(r.T_stop, std::max(0.0, (r.travelled - r.path_length_to_stop) / r.travelled));
    EXPECT_LT(r.T_stop, 0.01);
    EXPECT_LT(r.cross_track_max, 0.02);
    EXPECT_LT(r.peak_tilt, 2 * kDeg);
    EXPECT_GT(r.energy, 0);
    EXPECT_NEAR(r.cot, r.energy / (15.0 * 9.81 * r.travelled), 1e-3);
    EXPECT_LT(r.slip / r.travelled, 0.02) << "wheels rolling straight hardly slide";
    EXPECT_NEAR(r.speed_mean, rover().speed, 0.1);
    EXPECT_EQ(r.filled_contact_time, 0.0);
    EXPECT_EQ(r.body_contact_time, 0.0);
    EXPECT_EQ(r.contact_overflows, 0);
    ASSERT_FALSE(r.trajectory.empty());
    EXPECT_EQ(r.trajectory.back().feet.size(), 4u);
    EXPECT_EQ(r.trajectory.back().contacts, 0xFu);
  }
  {  // left the map: the path runs past the east edge
    const ElevationMap map = test::flat(6, 0.05);
    const World w(map, rover());
    const TraverseResult r = traverse(w, {{1, 3, 0}, {9, 3, 0}}, o);
    EXPECT_EQ(r.outcome, Outcome::LeftMap) << r.detail;
    EXPECT_NEAR(r.trajectory.back().trunk.x, 6.0, 0.05);
  }
  {  // fell: off a 1 m cliff
    const ElevationMap map = test::make_map(8, 4, 0.05, [](double x, double) { return x < 4 ? 1.0 : 0.0; });
    const World w(map, rover());
    const TraverseResult r = traverse(w, straight_path(map, {1, 2}, {7, 2}), o);
    EXPECT_EQ(r.outcome, Outcome::Fell) << r.detail;
  }
  {  // stuck: a wall 1 m high across the path (ten wheel radii); the chassis hits it
    const ElevationMap map = test::wall(1.0, 4.0, 0.3, 8.0, 0.05);
    const World w(map, rover());
    TraverseOptions slippery = o;
    slippery.friction = 0.5;
    const TraverseResult r = traverse(w, straight_path(map, {1, 4}, {7, 4}), slippery);
    EXPECT_EQ(r.outcome, Outcome::Stuck) << r.detail;
    EXPECT_LT(r.progress, 3.0);
    EXPECT_GE(r.time, o.stuck_time);
  }
  {  // a rail 0.15 m high between the wheels, along the path: the chassis (0.10 m clearance) runs
     // into its end and rides on it; that is body contact, not a fall
    const ElevationMap map = test::make_map(8, 8, 0.05, [](double x, double y) {
      return x > 3 && std::abs(y - 4) < 0.06 ? 0.15 : 0.0;
    });
    const World w(map, rover());
    const TraverseResult r = traverse(w, straight_path(map, {1, 4}, {7, 4}), o);
    EXPECT_NE(r.outcome, Outcome::Fell) << r.detail;
    EXPECT_GT(r.body_contact_time, 1.0) << to_string(r.outcome) << " " << r.detail;
  }
  {  // timeout: still driving when the time is up
    const ElevationMap map = test::flat(8, 0.05);
    const World w(map, rover());
    TraverseOptions t = o;
    t.time_limit = 3.0;
    const TraverseResult r = traverse(w, straight_path(map, {1, 4}, {7, 4}), t);
    EXPECT_EQ(r.outcome, Outcome::Timeout) << r.detail;
    EXPECT_NEAR(r.time, 3.0, 0.01);
  }
  {  // bad input
    const World w(test::flat(4, 0.05), rover());
    EXPECT_THROW(traverse(w, {{1, 1, 0}}, o), std::invalid_argument);
    TraverseOptions bad = o;
    bad.goal_tolerance = -1;
    EXPECT_THROW(traverse(w, {{1, 1, 0}, {2, 1, 0}}, bad), std::invalid_argument);
    bad = o;
    bad.friction = 0.0;
    EXPECT_THROW(traverse(w, {{1, 1, 0}, {2, 1, 0}}, bad), std::invalid_argument);
  }
}

TEST(Traverse, EnergyPaysForTheClimbAndSkidTurnsSlide) {
  const RobotSpec& r = rover();
  {  // up a 15 deg ramp 4 m long: the motors supply at least the potential energy m g h
    const TrialRun run = run_trial(r, Trial::Climb, 15 * kDeg, 0.8);
    ASSERT_EQ(run.result.outcome, Outcome::Reached) << run.result.detail;
    const double mgh = r.mass * 9.81 * 4.0 * std::tan(15 * kDeg);
    EXPECT_GT(run.result.energy, mgh);
    EXPECT_NEAR(run.result.peak_pitch, 15 * kDeg, 1.5 * kDeg);
  }
  {  // a U-turn of radius 1.5 m: a skid-steer body turns only by sliding its wheels sideways, at
     // least |omega| |x_wheel| each (x_wheel = +-0.15 m for all four), so slip >= 0.6 m * |yaw turned|
    const ElevationMap map = test::flat(10, 0.05);
    const World w(map, r);
    std::vector<Point3> path;
    for (int i = 0; i <= 20; ++i) path.push_back({1 + 0.1 * i, 3, 0});
    for (int i = 1; i <= 60; ++i) path.push_back({3 + 1.5 * std::sin(M_PI * i / 60), 4.5 - 1.5 * std::cos(M_PI * i / 60), 0});
    for (int i = 1; i <= 20; ++i) path.push_back({3 - 0.1 * i, 6, 0});
    TraverseOptions o;
    o.friction = 0.8;
    o.sample_period = 0.01;
    const TraverseResult t = traverse(w, path, o);
    ASSERT_EQ(t.outcome, Outcome::Reached) << t.detail;
    double turned = 0;
    for (std::size_t k = 1; k < t.trajectory.size(); ++k)
      if (t.trajectory[k].t > 0) turned += std::abs(std::remainder(t.trajectory[k].yaw - t.trajectory[k - 1].yaw, 2 * M_PI));
    EXPECT_GT(turned, 0.9 * M_PI);
    EXPECT_GT(t.slip, 0.9 * 0.6 * turned);
    std::printf("U-turn: yaw turned %.2f rad, slip %.2f m (bound %.2f m), energy %.0f J\n", turned, t.slip, 0.6 * turned, t.energy);
  }
}

TEST(Traverse, FeetOnUnknownCellsAreTimed) {
  ElevationMap map = test::flat(8, 0.05);
  test::make_unknown(map, 3.5, 0, 4.5, 8);
  const World w(map, rover());
  EXPECT_GT(w.terrain().unknown_cells, 0);
  TraverseOptions o;
  o.friction = 0.8;
  const TraverseResult r = traverse(w, straight_path(map, {1, 4}, {7, 4}), o);
  EXPECT_EQ(r.outcome, Outcome::Reached) << r.detail;
  // each wheel crosses 1 m of unknown ground at 0.5 m/s, the four not all at once
  EXPECT_GT(r.filled_contact_time, 1.5);
  EXPECT_LT(r.filled_contact_time, 3.5);
}

// ---- the rover's validation (bounded; the full table: trg bench envelope) ----------------------

TEST(RoverValidation, LimitSearchStepsCoarseThenFine) {
  // steps at mu = 1: 0.05 and 0.09 pass, 0.13 fails (above the wheel radius), then the fine step
  // 0.11 fails too: the limit is 0.09 after four runs (the full search gives 0.095 m)
  const Limit l = find_limit(rover(), Trial::Step, 1.0, 0.05, 0.04, 0.02, 0.2);
  EXPECT_EQ(l.runs, 4);
  EXPECT_NEAR(l.limit, 0.09, 1e-9);
  EXPECT_NEAR(l.first_failure, 0.11, 1e-9);
  EXPECT_NE(l.failure.find("stuck"), std::string::npos) << l.failure;
  EXPECT_GT(l.sim_s, 0);
}

TEST(RoverValidation, TracksCurvedPathsOnFlatGround) {
  const double c0 = thread_cpu_seconds();
  const FlatTracking f = flat_tracking(rover(), 4, 1, 2);
  const double cpu = thread_cpu_seconds() - c0;
  for (const auto& s : f.failures) ADD_FAILURE() << s;
  EXPECT_EQ(f.reached, f.runs);
  EXPECT_LT(f.cross_track_mean, 0.05);
  EXPECT_LT(f.cross_track_max, 0.3);
  EXPECT_NEAR(f.speed_mean, rover().speed, 0.1);
  std::printf("flat 20 m curves: %d/%d reached, cross-track mean %.3f m, max %.3f m, speed %.2f m/s, slip %.3f m/m; "
              "%.0f s simulated in %.1f s CPU (%.1fx real time; this thread %.1f s)\n",
              f.reached, f.runs, f.cross_track_mean, f.cross_track_max, f.speed_mean, f.slip_per_m, f.sim_s, f.cpu_s,
              f.sim_s / f.cpu_s, cpu);
}

TEST(RoverValidation, ClimbsUpToTheFrictionLimitAndNoFurther) {
  // all-wheel drive climbs no slope steeper than atan(mu) (26.6 deg at mu = 0.5)
  const RobotSpec& r = rover();
  EXPECT_TRUE(run_trial(r, Trial::Climb, 15 * kDeg, 0.5).passed);
  const TrialRun steep = run_trial(r, Trial::Climb, 30 * kDeg, 0.5);
  EXPECT_FALSE(steep.passed);
  EXPECT_EQ(steep.result.outcome, Outcome::Stuck) << steep.result.detail;
  EXPECT_TRUE(run_trial(r, Trial::Climb, 30 * kDeg, 1.0).passed);
  EXPECT_TRUE(run_trial(r, Trial::Descend, 15 * kDeg, 0.5).passed);
}

TEST(RoverValidation, HoldsSideSlopesUpToTheFrictionLimit) {
  const RobotSpec& r = rover();
  const TrialRun ok = run_trial(r, Trial::SideSlope, 18 * kDeg, 0.5);
  EXPECT_TRUE(ok.passed) << ok.result.detail << ", cross-track max " << ok.result.cross_track_max;
  EXPECT_NEAR(ok.result.peak_roll, 18 * kDeg, 2 * kDeg);
  EXPECT_FALSE(run_trial(r, Trial::SideSlope, 32 * kDeg, 0.5).passed);
}

TEST(RoverValidation, ClimbsLowStepsButNotOneAboveItsAxle) {
  const RobotSpec& r = rover();
  EXPECT_TRUE(run_trial(r, Trial::Step, 0.04, 0.8).passed);
  // a rigid wheel cannot climb a step higher than its radius (0.1 m): the edge is above the axle
  const TrialRun high = run_trial(r, Trial::Step, 0.12, 1.0);
  EXPECT_FALSE(high.passed);
  EXPECT_EQ(high.result.outcome, Outcome::Stuck) << high.result.detail;
}
