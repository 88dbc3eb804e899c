// The quadruped (data/robots/quadruped.xml) and its trot controller (src/physics/quadruped.cpp),
// validated through the physics evaluator itself (World + traverse) on synthetic terrains:
// flat ground, ramps, side slopes and steps. The CTest cases are a bounded sample of the
// envelope; `trg_physics_quadruped_tests --envelope [FILE]` measures the whole envelope
// (100 flat seeds, angle and height sweeps until failure) and writes the table of
// docs/physics.md (markdown) to FILE or stdout.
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

/// splitmix64 in [0, 1): the test's own seeded offsets.
double unit(std::uint64_t seed, int k) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(k) * 0xBF58476D1CE4E5B9ull + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) / 9007199254740992.0;
}

// ---- the scenarios ---------------------------------------------------------------------------

/// Flat ground, a 20 m straight path; the seed draws the friction (0.5-1.0), and starts the
/// robot up to 0.25 m beside the line, heading up to ~25 deg off it (its first path point is
/// off the line, so the spawn heading points at the line).
struct FlatRun {
  TraverseResult result;
  double wall = 0;
};
FlatRun flat_run(std::uint64_t seed) {
  static const HeightFn flat = [](double, double) { return 0.0; };
  static const World world(make_map(-2, 23, -3, 3, 0.1, flat), quadruped());
  const double dy = 0.5 * (unit(seed, 1) - 0.5);      // [-0.25, 0.25] m
  const double ahead = 0.5 + 0.5 * unit(seed, 2);     // where the start rejoins the line
  std::vector<Point3> path{{0, dy, 0}};
  for (const Point3& p : line_path(ahead, 0, 20, 0, flat)) path.push_back(p);
  TraverseOptions o;
  o.seed = seed;
  o.sample_period = 0;
  const auto t0 = std::chrono::steady_clock::now();
  FlatRun r{traverse(world, path, o), 0};
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

/// A ramp along +x: flat to x = 0, then slope `angle` (up when > 0) for `run` metres
/// horizontally, then flat; the path crosses it. The robot meets the ramp head on.
TraverseResult ramp_run(double angle, double friction, double run = 2.5) {
  const double k = std::tan(angle);
  const HeightFn h = [k, run](double x, double) { return k * std::clamp(x, 0.0, run); };
  const World world(make_map(-3, run + 3, -1.5, 1.5, 0.05, h), quadruped());
  TraverseOptions o;
  o.friction = friction;
  o.sample_period = 0;
  o.time_limit = 60;
  return traverse(world, line_path(-2, 0, run + 2, 0, h), o);
}

/// A side slope: the ground rises along +y at `angle`; the path runs along the contour (x).
TraverseResult side_slope_run(double angle, double friction) {
  const double k = std::tan(angle);
  const HeightFn h = [k](double, double y) { return k * y; };
  const World world(make_map(-2, 8, -1.5, 1.5, 0.05, h), quadruped());
  TraverseOptions o;
  o.friction = friction;
  o.sample_period = 0;
  o.time_limit = 60;
  return traverse(world, line_path(0, 0, 6, 0, h), o);
}

/// A step up of `height` at x = 1 (a vertical face at the map's 0.02 m resolution), then flat.
TraverseResult step_run(double height, double friction) {
  const HeightFn h = [height](double x, double) { return x < 1.0 ? 0.0 : height; };
  const World world(make_map(-1.5, 4, -1, 1, 0.02, h), quadruped());
  TraverseOptions o;
  o.friction = friction;
  o.sample_period = 0;
  o.time_limit = 40;
  return traverse(world, line_path(-0.5, 0, 3, 0, h), o);
}

/// A path with a turn: 5 m east, then a quarter circle of radius 1.5 m, then 5 m north.
TraverseResult turn_run(double friction) {
  static const HeightFn flat = [](double, double) { return 0.0; };
  const World world(make_map(-2, 9, -2, 9, 0.1, flat), quadruped());
  std::vector<Point3> path = line_path(0, 0, 5, 0, flat);
  for (int i = 1; i <= 24; ++i) {
    const double a = -kPi / 2 + kPi / 2 * i / 24.0;
    path.push_back({5 + 1.5 * std::cos(a), 1.5 + 1.5 * std::sin(a), 0});
  }
  for (const Point3& p : line_path(6.5, 1.6, 6.5, 6.5, flat)) path.push_back(p);
  TraverseOptions o;
  o.friction = friction;
  o.sample_period = 0;
  return traverse(world, path, o);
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

TEST(QuadrupedValidation, FlatGroundTracksA20mPathOverSeeds) {
  // 6 of the envelope's 100 seeds (the tool runs them all)
  for (std::uint64_t seed : {1, 2, 3, 4, 5, 6}) {
    const FlatRun r = flat_run(seed);
    EXPECT_EQ(r.result.outcome, Outcome::Reached) << "seed " << seed << ": " << describe(r.result);
    EXPECT_LT(r.result.cross_track_mean, 0.08) << "seed " << seed << ": " << describe(r.result);
    EXPECT_LT(r.result.cross_track_max, 0.35) << "seed " << seed << ": " << describe(r.result);
    EXPECT_GT(r.result.speed_mean, 0.4) << "seed " << seed;
    EXPECT_EQ(r.result.contact_overflows, 0);
  }
}

TEST(QuadrupedValidation, DeterministicForASeed) {
  const FlatRun a = flat_run(11), b = flat_run(11);
  EXPECT_EQ(a.result.outcome, b.result.outcome);
  EXPECT_EQ(a.result.steps, b.result.steps);
  EXPECT_EQ(a.result.travelled, b.result.travelled);
  EXPECT_EQ(a.result.energy, b.result.energy);
  EXPECT_EQ(a.result.slip, b.result.slip);
}

TEST(QuadrupedValidation, FollowsATurn) {
  const TraverseResult r = turn_run(0.6);
  EXPECT_EQ(r.outcome, Outcome::Reached) << describe(r);
  EXPECT_LT(r.cross_track_max, 0.4) << describe(r);
}

// ---- slopes and steps: a case inside the envelope passes, one beyond it fails -----------------------

TEST(QuadrupedValidation, ClimbsAndDescendsA15DegreeRamp) {
  for (double a : {15.0, -15.0}) {
    const TraverseResult r = ramp_run(deg(a), 0.5);
    EXPECT_EQ(r.outcome, Outcome::Reached) << a << " deg: " << describe(r);
  }
}

TEST(QuadrupedValidation, HoldsA15DegreeSideSlope) {
  const TraverseResult r = side_slope_run(deg(15), 0.5);
  EXPECT_EQ(r.outcome, Outcome::Reached) << describe(r);
  EXPECT_LT(r.cross_track_max, 0.4) << describe(r);
}

TEST(QuadrupedValidation, ClimbsALowStepAndNotAWall) {
  const TraverseResult low = step_run(0.06, 0.7);
  EXPECT_EQ(low.outcome, Outcome::Reached) << describe(low);
  const TraverseResult wall = step_run(0.35, 0.7);  // higher than the hips
  EXPECT_NE(wall.outcome, Outcome::Reached) << describe(wall);
}

// ---- the envelope tool -----------------------------------------------------------------------------

namespace {

struct Sweep {
  double limit = 0;  // the last value that succeeded before the first failure
  std::string first_failure;
};

/// Increases the value from `start` by `step` until `run` fails (or `stop` is passed).
Sweep sweep(double start, double step, double stop, const std::function<TraverseResult(double)>& run, bool verbose) {
  Sweep s;
  for (double v = start; v <= stop + 1e-9; v += step) {
    const TraverseResult r = run(v);
    if (verbose) std::fprintf(stderr, "  %.3f: %s\n", v, describe(r).c_str());
    if (r.outcome != Outcome::Reached) {
      s.first_failure = describe(r);
      return s;
    }
    s.limit = v;
  }
  s.first_failure = "none up to the sweep's end";
  return s;
}

int envelope(const char* out_file) {
  std::ostringstream md;
  char b[512];
  // flat ground: 100 seeds
  int reached = 0, n = 0;
  double ct_mean = 0, ct_max = 0, speed = 0, sim = 0, wall = 0, cot = 0;
  std::string failures;
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    const FlatRun r = flat_run(seed);
    ++n;
    if (r.result.outcome == Outcome::Reached) {
      ++reached;
    } else {
      failures += " seed " + std::to_string(seed) + ": " + describe(r.result) + ";";
    }
    ct_mean += r.result.cross_track_mean;
    ct_max = std::max(ct_max, r.result.cross_track_max);
    speed += r.result.speed_mean;
    cot += r.result.cot;
    sim += r.result.steps * quadruped().timestep;
    wall += r.wall;
    std::fprintf(stderr, "flat seed %d: %s\n", static_cast<int>(seed), describe(r.result).c_str());
  }
  md << "| test | result |\n|---|---|\n";
  std::snprintf(b, sizeof b, "| flat ground, 20 m straight path, %d seeds (friction 0.5-1.0, start up to 0.25 m and ~25 deg off the line) | %d/%d reached (%.0f %%) |\n",
                n, reached, n, 100.0 * reached / n);
  md << b;
  std::snprintf(b, sizeof b, "| cross-track error (flat) | mean %.3f m, largest %.3f m (the start offset included) |\n", ct_mean / n, ct_max);
  md << b;
  std::snprintf(b, sizeof b, "| speed (flat, cruise command %.2f m/s) | %.2f m/s mean; cost of transport %.2f |\n", quadruped().speed, speed / n, cot / n);
  md << b;
  std::snprintf(b, sizeof b, "| real-time factor (flat, 250 x 60 height field) | %.1fx (%.0f s simulated in %.0f s, one core) |\n", sim / wall, sim, wall);
  md << b;
  if (!failures.empty()) md << "\nFlat-ground failures:" << failures << "\n\n";
  for (double mu : {0.5, 1.0}) {
    const Sweep up = sweep(5, 2.5, 45, [mu](double a) { return ramp_run(deg(a), mu); }, true);
    const Sweep down = sweep(5, 2.5, 45, [mu](double a) { return ramp_run(-deg(a), mu); }, true);
    const Sweep side = sweep(5, 2.5, 45, [mu](double a) { return side_slope_run(deg(a), mu); }, true);
    const Sweep step = sweep(0.02, 0.02, 0.3, [mu](double h) { return step_run(h, mu); }, true);
    std::snprintf(b, sizeof b, "| steepest ramp climbed, friction %.1f (2.5 deg steps) | %.1f deg (next: %s) |\n", mu, up.limit, up.first_failure.c_str());
    md << b;
    std::snprintf(b, sizeof b, "| steepest ramp descended, friction %.1f | %.1f deg (next: %s) |\n", mu, down.limit, down.first_failure.c_str());
    md << b;
    std::snprintf(b, sizeof b, "| steepest side slope held along the contour, friction %.1f | %.1f deg (next: %s) |\n", mu, side.limit, side.first_failure.c_str());
    md << b;
    std::snprintf(b, sizeof b, "| highest step climbed, friction %.1f (2 cm steps) | %.2f m (next: %s) |\n", mu, step.limit, step.first_failure.c_str());
    md << b;
  }
  if (out_file) {
    std::ofstream f(out_file);
    f << md.str();
  } else {
    std::fputs(md.str().c_str(), stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--envelope") == 0) return envelope(i + 1 < argc ? argv[i + 1] : nullptr);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
