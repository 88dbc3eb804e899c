// Closed-loop simulation (issue 3): sensor window, walls, the paper's Fig. 5 scenario (a wall
// the prior map does not know), exploration from nothing on a real terrain, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "sim/sim.hpp"
#include "terrains.hpp"
#include "trg/io.hpp"

namespace {

using trg::ElevationMap;
using trg::Point2;
using trg::sim::SimEvent;
using trg::sim::SimOptions;
using trg::sim::SimResult;
using trg::sim::Simulator;

double segment_distance(Point2 p, Point2 a, Point2 b) {
  const double vx = b.x - a.x, vy = b.y - a.y, len2 = vx * vx + vy * vy;
  const double u = len2 > 0 ? std::clamp(((p.x - a.x) * vx + (p.y - a.y) * vy) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(p.x - (a.x + u * vx), p.y - (a.y + u * vy));
}

/// Heights that identify their cell.
ElevationMap numbered(double size_x, double size_y, double res) {
  return trg::test::make_map(size_x, size_y, res, [](double x, double y) { return x + 100.0 * y; });
}

/// Checks that `w` lies on truth's grid and holds exactly truth's cells whose centres satisfy
/// `inside`, NaN elsewhere.
void expect_window(const ElevationMap& truth, const ElevationMap& w, const std::function<bool(Point2)>& inside) {
  ASSERT_FALSE(w.empty());
  EXPECT_EQ(w.resolution(), truth.resolution());
  const double fc = (w.x_min() - truth.x_min()) / truth.resolution();
  const double fr = (truth.y_max() - w.y_max()) / truth.resolution();
  EXPECT_NEAR(fc, std::round(fc), 1e-9);
  EXPECT_NEAR(fr, std::round(fr), 1e-9);
  EXPECT_GE(w.x_min(), truth.x_min() - 1e-9);
  EXPECT_LE(w.x_max(), truth.x_max() + 1e-9);
  EXPECT_GE(w.y_min(), truth.y_min() - 1e-9);
  EXPECT_LE(w.y_max(), truth.y_max() + 1e-9);
  const int dc = static_cast<int>(std::lround(fc)), dr = static_cast<int>(std::lround(fr));
  std::size_t expected_known = 0;
  for (int r = 0; r < truth.rows(); ++r)
    for (int c = 0; c < truth.cols(); ++c) {
      const bool in = inside(truth.center_of({r, c}));
      expected_known += in;
      const int wr = r - dr, wc = c - dc;
      if (!w.contains(trg::Cell{wr, wc})) {
        EXPECT_FALSE(in) << "cell " << r << "," << c << " is missing from the window";
        continue;
      }
      if (in)
        EXPECT_EQ(w.at(wr, wc), truth.at(r, c)) << "cell " << r << "," << c;
      else
        EXPECT_TRUE(std::isnan(w.at(wr, wc))) << "cell " << r << "," << c;
    }
  EXPECT_EQ(w.known_count(), expected_known);
}

// ---- sensor window ------------------------------------------------------------------------------

TEST(SensorWindow, SquareHoldsTheTrueCellsOnTheTruthGrid) {
  const ElevationMap truth = numbered(10.0, 8.0, 0.1);
  const Point2 robot{3.02, 4.01};
  const ElevationMap w = trg::sim::sensor_window(truth, robot, 1.0, false);
  // centres x in [2.02, 4.02] -> 2.05 .. 3.95; y in [3.01, 5.01] -> 3.05 .. 4.95
  EXPECT_EQ(w.cols(), 20);
  EXPECT_EQ(w.rows(), 20);
  EXPECT_NEAR(w.x_min(), 2.0, 1e-12);
  EXPECT_NEAR(w.y_max(), 5.0, 1e-12);
  expect_window(truth, w, [&](Point2 p) { return std::abs(p.x - robot.x) <= 1.0 && std::abs(p.y - robot.y) <= 1.0; });
}

TEST(SensorWindow, ClippedToTheMap) {
  const ElevationMap truth = numbered(10.0, 8.0, 0.1);
  const Point2 robot{0.3, 7.8};
  const ElevationMap w = trg::sim::sensor_window(truth, robot, 1.0, false);
  EXPECT_NEAR(w.x_min(), 0.0, 1e-12);
  EXPECT_NEAR(w.y_max(), 8.0, 1e-12);
  EXPECT_EQ(w.cols(), 13);  // centres 0.05 .. 1.25
  EXPECT_EQ(w.rows(), 12);  // centres 7.95 .. 6.85 (above 8 is off the map)
  expect_window(truth, w, [&](Point2 p) { return std::abs(p.x - robot.x) <= 1.0 && std::abs(p.y - robot.y) <= 1.0; });
  // the far corner
  const ElevationMap w2 = trg::sim::sensor_window(truth, {10.4, -0.2}, 0.75, false);
  expect_window(truth, w2, [&](Point2 p) { return std::abs(p.x - 10.4) <= 0.75 && std::abs(p.y + 0.2) <= 0.75; });
  EXPECT_NEAR(w2.x_max(), 10.0, 1e-9);
  EXPECT_NEAR(w2.y_min(), 0.0, 1e-9);
  // nothing of the window on the map
  EXPECT_TRUE(trg::sim::sensor_window(truth, {-5.0, -5.0}, 1.0, false).empty());
}

TEST(SensorWindow, CircularMasksTheCorners) {
  ElevationMap truth = numbered(10.0, 8.0, 0.05);
  const Point2 robot{5.0, 4.0};
  const double radius = 2.0;
  const ElevationMap w = trg::sim::sensor_window(truth, robot, radius, true);
  EXPECT_EQ(w.cols(), 80);
  EXPECT_EQ(w.rows(), 80);
  expect_window(truth, w, [&](Point2 p) { return std::hypot(p.x - robot.x, p.y - robot.y) <= radius; });
  EXPECT_TRUE(std::isnan(w.at(0, 0)));
  EXPECT_FALSE(std::isnan(w.at(40, 40)));
  // about pi r^2 known
  EXPECT_NEAR(static_cast<double>(w.known_count()) * 0.05 * 0.05, M_PI * radius * radius, 0.1);
  // unknown truth stays unknown, clipped circle at the border
  trg::test::make_unknown(truth, 4.5, 3.5, 5.5, 4.5);
  const ElevationMap w2 = trg::sim::sensor_window(truth, robot, radius, true);
  EXPECT_TRUE(std::isnan(w2.height_at(robot)));
  const ElevationMap w3 = trg::sim::sensor_window(truth, {9.5, 0.5}, radius, true);
  expect_window(truth, w3, [&](Point2 p) { return std::hypot(p.x - 9.5, p.y - 0.5) <= radius; });
}

TEST(SensorWindow, AHugeRadiusSeesTheWholeMap) {
  // issue 12: --sensor-radius 1.08e8 saw nothing (the window's cell indices overflowed int)
  const ElevationMap truth = numbered(10.0, 8.0, 0.05);
  for (const double radius : {20.0, 1.08e8, 1e300}) {
    for (const bool circular : {false, true}) {
      const ElevationMap w = trg::sim::sensor_window(truth, {5.0, 4.0}, radius, circular);
      ASSERT_EQ(w.rows(), truth.rows()) << radius;
      ASSERT_EQ(w.cols(), truth.cols()) << radius;
      EXPECT_EQ(w.x_min(), truth.x_min());
      EXPECT_EQ(w.y_max(), truth.y_max());
      EXPECT_EQ(w.heights(), truth.heights()) << radius << (circular ? " disc" : " square");
    }
  }
}

TEST(SensorWindow, RejectsABadRadius) {
  const ElevationMap truth = numbered(4.0, 4.0, 0.1);
  EXPECT_THROW(trg::sim::sensor_window(truth, {1, 1}, 0.0, false), std::invalid_argument);
  EXPECT_THROW(trg::sim::sensor_window(truth, {1, 1}, -1.0, true), std::invalid_argument);
  EXPECT_THROW(trg::sim::sensor_window(truth, {1, 1}, std::nan(""), true), std::invalid_argument);
}

// ---- walls --------------------------------------------------------------------------------------

TEST(AddWall, RaisesExactlyTheCellsNearTheSegment) {
  const ElevationMap before = trg::test::tilted_plane(0.1, 0.5, 10.0, 0.05);
  ElevationMap m = before;
  trg::test::make_unknown(m, 4.0, 4.0, 4.5, 4.5);  // on the wall: stays unknown
  const ElevationMap holes = m;
  const Point2 a{2.0, 3.0}, b{7.0, 6.0};
  const int raised = trg::sim::add_wall(m, a, b, 1.0, 0.3);
  int expected = 0, near_unknown = 0;
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const bool near = segment_distance(m.center_of({r, c}), a, b) <= 0.15;
      if (std::isnan(holes.at(r, c))) {
        EXPECT_TRUE(std::isnan(m.at(r, c)));
        near_unknown += near;
        continue;
      }
      expected += near;
      EXPECT_NEAR(m.at(r, c) - before.at(r, c), near ? 1.0 : 0.0, 1e-5) << r << "," << c;
    }
  EXPECT_EQ(raised, expected);
  EXPECT_GT(near_unknown, 0);
  // about length x thickness / res^2 cells
  EXPECT_NEAR(expected * 0.05 * 0.05, std::hypot(5.0, 3.0) * 0.3, 0.1);
  EXPECT_THROW(trg::sim::add_wall(m, a, b, 1.0, 0.0), std::invalid_argument);
}

// ---- pure pursuit -------------------------------------------------------------------------------

TEST(PurePursuit, SteersToThePointALookaheadAheadAndNeverBack) {
  // east 4 m, north 2 m, then back west 4 m, 1 m north of the first leg (a hairpin)
  std::vector<trg::Point3> path;
  for (int i = 0; i <= 40; ++i) path.push_back({0.1 * i, 0.0, 0.0});
  for (int i = 1; i <= 20; ++i) path.push_back({4.0, 0.1 * i, 0.0});
  for (int i = 1; i <= 40; ++i) path.push_back({4.0 - 0.1 * i, 2.0, 0.0});
  // (the closest point may be taken up to 0.1 m + along the path where the path is that close)
  trg::sim::PurePursuit pp(1.0);
  auto t = pp.target(path, {1.02, 0.0});
  ASSERT_TRUE(t);
  EXPECT_NEAR(t->x, 2.1, 0.1 + 1e-9);  // closest 1.02 -> first point >= 2.02 along the path
  EXPECT_NEAR(t->y, 0.0, 1e-9);
  EXPECT_FALSE(pp.at_end());
  t = pp.target(path, {3.98, 0.52});  // round the corner
  EXPECT_NEAR(t->x, 4.0, 1e-9);
  EXPECT_NEAR(t->y, 1.6, 0.15);
  // on the middle leg, 1 m from the last leg: stays on the path's order
  t = pp.target(path, {4.0, 1.0});
  EXPECT_NEAR(t->x, 4.0, 0.1 + 1e-9);
  EXPECT_NEAR(t->y, 2.0, 1e-9);
  // the search reaches lookahead + 3 m ahead at a time: two calls to get to the end
  pp.target(path, {0.4, 2.0});
  t = pp.target(path, {0.4, 2.0});
  EXPECT_NEAR(t->x, 0.0, 1e-9);
  EXPECT_TRUE(pp.at_end());
  // a new path starts from its beginning again
  pp.reset();
  t = pp.target(path, {0.0, 0.0});
  EXPECT_NEAR(t->x, 1.0, 0.1 + 1e-9);
  EXPECT_FALSE(pp.target({}, {0.0, 0.0}));

  // a path that first doubles back 0.2 m behind the robot (to join a node) is followed from
  // where it passes the robot again
  const std::vector<trg::Point3> back{{1.0, 0.0, 0}, {0.8, 0.03, 0}, {0.6, 0.05, 0}, {0.8, 0.06, 0}, {1.0, 0.06, 0},
                                      {1.5, 0.05, 0}, {2.0, 0.0, 0}, {2.5, 0.0, 0}, {3.0, 0.0, 0}};
  trg::sim::PurePursuit bp(1.0);
  t = bp.target(back, {1.0, 0.0});
  EXPECT_NEAR(t->x, 2.0, 1e-9);  // 1 m on from the second passage at (1.0, 0.06); from the start: 1.5

  // with max_cut the pursuit point is pulled back to the corner instead of cutting it
  trg::sim::PurePursuit tight(1.0, 0.05);
  t = tight.target(path, {3.5, 0.0});
  EXPECT_NEAR(t->x, 4.0, 1e-9);
  EXPECT_NEAR(t->y, 0.0, 1e-9);
  t = pp.target(path, {3.5, 0.0});  // without: 1 m ahead, round the corner
  EXPECT_NEAR(t->y, 0.5, 1e-9);
}

// ---- options ------------------------------------------------------------------------------------

std::string invalid_message(const SimOptions& o) {
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(SimOptions, BadValuesThrowNamingTheField) {
  SimOptions o;
  EXPECT_NO_THROW(o.validate());
  o.speed = -0.5;
  EXPECT_NE(invalid_message(o).find("speed"), std::string::npos) << invalid_message(o);
  o = {};
  o.sensor_radius = 0.0;
  EXPECT_NE(invalid_message(o).find("sensor_radius"), std::string::npos) << invalid_message(o);
  o = {};
  o.dt = std::nan("");
  EXPECT_NE(invalid_message(o).find("dt"), std::string::npos) << invalid_message(o);
  o = {};
  o.time_limit = 0;
  EXPECT_NE(invalid_message(o).find("time_limit"), std::string::npos) << invalid_message(o);
  // issue 12: --speed 1e9 "drove 4.5e10 m"; one step may not carry the robot past the lookahead
  o = {};
  o.speed = 1e9;
  EXPECT_NE(invalid_message(o).find("speed * dt <= lookahead"), std::string::npos) << invalid_message(o);
  o.speed = o.lookahead / o.dt;
  EXPECT_NO_THROW(o.validate());

  // the simulator checks them too, and the prior's geometry and the start and goal
  const ElevationMap truth = trg::test::flat(6.0, 0.05);
  trg::Params params;
  o = {};
  o.start = {1, 1};
  o.goal = {5, 5};
  o.speed = -1.0;
  EXPECT_THROW(Simulator(truth, truth, params, o), std::invalid_argument);
  o.speed = 0.5;
  EXPECT_THROW(Simulator(truth, trg::test::flat(5.0, 0.05), params, o), std::invalid_argument);
  o.goal = {5, 7};
  EXPECT_THROW(Simulator(truth, truth, params, o), std::invalid_argument);
}

// ---- closed loop --------------------------------------------------------------------------------

// The paper's Fig. 5: the prior map has no wall; the true terrain has a 1 m wall across the
// straight line from start to goal, with a gap at its north end, beyond the first sensor window.
struct WallScenario {
  const Point2 wall_a{15.0, 0.0}, wall_b{15.0, 9.0};
  ElevationMap prior = trg::test::make_map(30.0, 12.0, 0.05, [](double x, double y) {
    return 0.05 * std::sin(2 * M_PI * x / 7.0) * std::sin(2 * M_PI * y / 5.0);
  });
  ElevationMap truth = prior;
  SimOptions options;
  WallScenario() {
    trg::sim::add_wall(truth, wall_a, wall_b, 1.0, 0.3);
    options.start = {3.0, 6.0};
    options.goal = {27.0, 6.0};
    options.sensor_radius = 5.0;
    options.time_limit = 200.0;
  }
};

TEST(Simulator, Fig5WallUnknownToThePriorIsDetouredAfterReplanning) {
  WallScenario sc;
  trg::Params params;
  Simulator sim(sc.truth, sc.prior, params, sc.options);
  const SimResult r = sim.run();
  std::string log;
  for (const SimEvent& e : r.events) log += std::to_string(e.t) + " " + trg::sim::to_string(e.kind) + " " + e.detail + "\n";
  EXPECT_TRUE(r.reached) << trg::sim::to_string(r.outcome) << "\n" << log;
  EXPECT_EQ(r.outcome, trg::sim::SimOutcome::GoalReached);
  const auto invalidated = std::find_if(r.events.begin(), r.events.end(), [](const SimEvent& e) {
    return e.kind == trg::sim::SimEventKind::Replan && e.reason == trg::ReplanReason::PathInvalidated;
  });
  ASSERT_NE(invalidated, r.events.end()) << log;
  // the wall was seen from the robot's sensor window, not known from the start
  EXPECT_GT(invalidated->t, 1.0);
  EXPECT_GT(sc.wall_a.x - invalidated->where.x, 0.0);

  // never through the wall
  double closest = std::numeric_limits<double>::infinity();
  for (const auto& s : r.trajectory) closest = std::min(closest, segment_distance({s.pose.x, s.pose.y}, sc.wall_a, sc.wall_b));
  EXPECT_GT(closest, 0.15);
  // it went round the north end
  const double max_y = std::max_element(r.trajectory.begin(), r.trajectory.end(), [](const auto& a, const auto& b) {
                         return a.pose.y < b.pose.y;
                       })->pose.y;
  EXPECT_GT(max_y, sc.wall_b.y);
  EXPECT_GT(r.distance_driven, 24.0);

  // the nodes of the prior graph on the wall are invalid wherever the robot has seen it
  const trg::Graph& g = sim.manager().graph();
  int on_seen_wall = 0;
  for (int i = 0; i < g.node_count(); ++i) {
    const trg::Node& n = g.node(i);
    if (segment_distance({n.p.x, n.p.y}, sc.wall_a, sc.wall_b) > 0.3) continue;
    const Point2 foot{sc.wall_a.x, std::clamp(n.p.y, sc.wall_a.y, sc.wall_b.y)};
    if (!(sim.manager().map().height_at(foot) > 0.5)) continue;  // that part of the wall was never seen
    ++on_seen_wall;
    EXPECT_EQ(n.state, trg::NodeState::Invalid) << "node " << i << " at " << n.p.x << ", " << n.p.y;
  }
  EXPECT_GT(on_seen_wall, 5);
  // the samples are one per dt
  ASSERT_GE(r.trajectory.size(), 2u);
  EXPECT_NEAR(r.trajectory[1].t - r.trajectory[0].t, sc.options.dt, 1e-12);
  EXPECT_NEAR(r.duration, r.trajectory.back().t, 1e-12);
}

TEST(Simulator, ExploresFromNothingThroughFrontierSubGoals) {
  const ElevationMap truth = trg::io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  ElevationMap nothing(truth.rows(), truth.cols(), truth.resolution(), truth.x_min(), truth.y_max());
  SimOptions o;
  o.start = {10.0, 40.0};
  o.goal = {30.0, 40.0};
  o.time_limit = 200.0;
  trg::Params params;
  int frames = 0;
  Simulator sim(truth, nothing, params, o);
  const SimResult r = sim.run([&](const trg::sim::SimFrame&) { ++frames; }, 5.0);
  std::string log;
  for (const SimEvent& e : r.events) log += std::to_string(e.t) + " " + trg::sim::to_string(e.kind) + " " + e.detail + "\n";
  EXPECT_TRUE(r.reached) << trg::sim::to_string(r.outcome) << "\n" << log;
  int subgoals = 0;
  for (const SimEvent& e : r.events)
    if (e.kind == trg::sim::SimEventKind::Subgoal) {
      ++subgoals;
      EXPECT_GE(e.node, 0);
      EXPECT_TRUE(e.was_frontier) << "t = " << e.t << ": " << e.detail;
    }
  EXPECT_GE(subgoals, 1) << log;
  // the graph grew from nothing and the known terrain is no more than what the sensor swept
  EXPECT_GT(sim.manager().graph().node_count(), 100);
  EXPECT_LT(sim.manager().map().known_count(), truth.known_count() / 2);
  EXPECT_GE(frames, static_cast<int>(r.duration / 5.0));
  // rooted at the robot by the first sensor update, at t = 0
  EXPECT_GT(r.trajectory.front().nodes, 0);
  EXPECT_GT(r.trajectory.back().nodes, r.trajectory.front().nodes);
}

// The robot replans while it stands mid-edge on a slope where a node circle would fail eq. 1
// (here at about (5.2, 24.7), 0.3 m after the start): Navigator::replan plans from the robot's
// exact position, the planner answers StartNotStandable, and the robot never moves again.
// Disabled until the navigator plans from such positions (see the report of issue 3).
TEST(Simulator, ReplansFromANonStandablePointOfItsPath) {
  const ElevationMap truth = trg::io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  ElevationMap nothing(truth.rows(), truth.cols(), truth.resolution(), truth.x_min(), truth.y_max());
  SimOptions o;
  o.start = {5.0, 25.0};
  o.goal = {25.0, 25.0};
  o.time_limit = 200.0;
  Simulator sim(truth, nothing, trg::Params{}, o);
  const SimResult r = sim.run();
  std::string log;
  for (const SimEvent& e : r.events) log += std::to_string(e.t) + " " + trg::sim::to_string(e.kind) + " " + e.detail + "\n";
  EXPECT_TRUE(r.reached) << trg::sim::to_string(r.outcome) << "\n" << log;
}

TEST(Simulator, SameInputsGiveTheSameTrajectory) {
  WallScenario sc;
  sc.options.time_limit = 30.0;  // long enough to meet the wall and replan
  trg::Params params;
  Simulator a(sc.truth, sc.prior, params, sc.options);
  Simulator b(sc.truth, sc.prior, params, sc.options);
  const SimResult ra = a.run(), rb = b.run();
  ASSERT_EQ(ra.trajectory.size(), rb.trajectory.size());
  for (std::size_t i = 0; i < ra.trajectory.size(); ++i) {
    ASSERT_EQ(ra.trajectory[i].pose.x, rb.trajectory[i].pose.x) << i;
    ASSERT_EQ(ra.trajectory[i].pose.y, rb.trajectory[i].pose.y) << i;
    ASSERT_EQ(ra.trajectory[i].heading, rb.trajectory[i].heading) << i;
    ASSERT_EQ(ra.trajectory[i].nodes, rb.trajectory[i].nodes) << i;
    ASSERT_EQ(ra.trajectory[i].edges, rb.trajectory[i].edges) << i;
  }
  ASSERT_EQ(ra.events.size(), rb.events.size());
  for (std::size_t i = 0; i < ra.events.size(); ++i) {
    EXPECT_EQ(ra.events[i].t, rb.events[i].t);
    EXPECT_EQ(ra.events[i].kind, rb.events[i].kind);
    EXPECT_EQ(ra.events[i].detail, rb.events[i].detail);
  }
  EXPECT_EQ(ra.outcome, trg::sim::SimOutcome::TimeLimit);
  EXPECT_GE(ra.replans, 2);  // the new goal, then the wall
}

}  // namespace
