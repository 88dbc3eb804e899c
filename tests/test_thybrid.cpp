// T-Hybrid baseline (src/eval/thybrid.cpp): paths on flat ground, walls, the pose check (footprint
// on the 2D grid, pitch / roll on the cell's plane, roughness), the traversability cost.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "eval/eval.hpp"
#include "terrains.hpp"

using namespace trg;
using namespace trg::eval;

namespace trg::eval::thybrid_detail {
// defined in src/eval/thybrid.cpp (test hook, not part of eval.hpp)
std::string check_pose(const ElevationMap& map, const Params& params, double x, double y, double yaw);
}  // namespace trg::eval::thybrid_detail

namespace {
double length2d(const std::vector<Point3>& p) {
  double l = 0;
  for (std::size_t i = 1; i < p.size(); ++i) l += std::hypot(p[i].x - p[i - 1].x, p[i].y - p[i - 1].y);
  return l;
}
/// Number of cusps: consecutive moves in opposite directions (a switch between forward and reverse).
int cusps(const std::vector<Point3>& p) {
  int n = 0;
  for (std::size_t i = 2; i < p.size(); ++i) {
    const double ax = p[i - 1].x - p[i - 2].x, ay = p[i - 1].y - p[i - 2].y;
    const double bx = p[i].x - p[i - 1].x, by = p[i].y - p[i - 1].y;
    if (ax * bx + ay * by < 0) ++n;
  }
  return n;
}
}  // namespace

TEST(THybrid, NearlyStraightPathsOnAFlatPlane) {
  const ElevationMap m = test::flat(10.0);
  auto method = make_thybrid(Params{});
  EXPECT_EQ(method->name(), "T-Hybrid");
  EXPECT_GE(method->init(m, {1, 5}), 0.0);
  for (const auto& [s, g] : {std::pair<Point2, Point2>{{1, 5}, {9, 5}}, {{1, 1}, {9, 9}}}) {
    const MethodResult r = method->plan(s, g);
    ASSERT_TRUE(r.found) << r.note;
    EXPECT_LT(length2d(r.path), 1.08 * std::hypot(g.x - s.x, g.y - s.y));
    EXPECT_DOUBLE_EQ(r.path.front().x, s.x);
    EXPECT_DOUBLE_EQ(r.path.front().y, s.y);
    EXPECT_DOUBLE_EQ(r.path.back().x, g.x);
    EXPECT_DOUBLE_EQ(r.path.back().y, g.y);
    for (const Point3& p : r.path) EXPECT_NEAR(p.z, 0.0, 1e-9);
    EXPECT_GE(r.plan_ms, 0.0);
  }
}

TEST(THybrid, NoPathThroughAWallAcrossTheWholeMap) {
  const ElevationMap m = test::wall(1.0, 5.0, 0.3);
  auto method = make_thybrid(Params{});
  method->init(m, {2, 5});
  const MethodResult r = method->plan({2, 5}, {8, 5});
  EXPECT_FALSE(r.found);
  EXPECT_FALSE(r.note.empty());
  EXPECT_TRUE(r.path.empty());
}

TEST(THybrid, GoesRoundAWallThroughItsGap) {
  // wall from y = 0 to y = 6: the gap is y in (6, 10]
  const ElevationMap m = test::wall(1.0, 5.0, 0.3, 10.0, 0.05, -1e9, 6.0);
  const Params p;
  auto method = make_thybrid(p);
  method->init(m, {2, 3});
  const MethodResult r = method->plan({2, 3}, {8, 3});
  ASSERT_TRUE(r.found) << r.note;
  double max_y = 0;
  for (const Point3& q : r.path) {
    max_y = std::max(max_y, q.y);
    // the footprint (half-diagonal 0.42 m) never overlaps the wall: centres keep r_robot off it
    if (q.y < 6.0) {
      EXPECT_GT(std::abs(q.x - 5.0), 0.15 + p.r_robot - 1e-9) << q.x << ", " << q.y;
    }
    EXPECT_NEAR(q.z, 0.0, 1e-9);
  }
  EXPECT_GT(max_y, 6.0 + p.r_robot);
  // 1.8 m arcs only: it turns 90 deg twice within 3 m of the wall, with short reversals
  EXPECT_LT(length2d(r.path), 1.75 * (2 * std::hypot(3.0, 3.3)));
}

TEST(THybrid, PoseCheckUsesTheAuthorsAttitudeLimits) {
  // the authors' limits (T-Hybrid-planner constants.h / terrain_analysis.cpp): climb 0.30 rad
  // (17.2 deg), descent 0.25 rad (14.3 deg), roll 0.18 rad (10.3 deg), a plane steeper than
  // 0.30 rad is a 2D obstacle. None of them is a traversal evaluator's limit.
  const auto plane = [](double deg, double azimuth) { return test::tilted_plane(deg * std::numbers::pi / 180, azimuth); };
  const Params p;
  const double pi = std::numbers::pi;
  // 12 deg rising to the east: climbing and descending pass, across it is a 12 deg roll
  const ElevationMap m12 = plane(12, 0.0);
  EXPECT_EQ(thybrid_detail::check_pose(m12, p, 5, 5, 0.0), "");       // climbing
  EXPECT_EQ(thybrid_detail::check_pose(m12, p, 5, 5, pi), "");        // descending
  EXPECT_EQ(thybrid_detail::check_pose(m12, p, 5, 5, pi / 2), "roll");  // across
  EXPECT_EQ(thybrid_detail::check_pose(m12, p, 5, 5, -pi / 2), "roll");
  // 45 deg off the fall line: pitch 8.5 deg, roll 8.5 deg on the plane: both within limits
  EXPECT_EQ(thybrid_detail::check_pose(m12, p, 5, 5, pi / 4), "");
  EXPECT_EQ(thybrid_detail::check_pose(m12, p, 5, 5, 3 * pi / 4), "");
  // 16 deg: between the descent (14.3) and the climb (17.2) limits: up passes, down does not
  const ElevationMap m16 = plane(16, 0.0);
  EXPECT_EQ(thybrid_detail::check_pose(m16, p, 5, 5, 0.0), "");
  EXPECT_EQ(thybrid_detail::check_pose(m16, p, 5, 5, pi), "pitch");
  EXPECT_EQ(thybrid_detail::check_pose(m16, p, 5, 5, pi / 2), "roll");
  // 30 deg off the downward fall line on 16 deg: pitch -13.9 deg, roll 8.1 deg: passes
  EXPECT_EQ(thybrid_detail::check_pose(m16, p, 5, 5, pi - pi / 6), "");
  // steeper than 0.30 rad: an obstacle of the 2D grid whatever the heading
  for (double yaw : {0.0, pi / 2, pi}) EXPECT_EQ(thybrid_detail::check_pose(plane(18, 0.0), p, 5, 5, yaw), "obstacle");
  // 16 deg rising to the north: facing north climbs, facing south descends too steeply, facing
  // east is a roll; 9 deg rising to the north passes at every heading
  const ElevationMap north16 = plane(16, pi / 2);
  EXPECT_EQ(thybrid_detail::check_pose(north16, p, 5, 5, pi / 2), "");
  EXPECT_EQ(thybrid_detail::check_pose(north16, p, 5, 5, -pi / 2), "pitch");
  EXPECT_EQ(thybrid_detail::check_pose(north16, p, 5, 5, 0.0), "roll");
  const ElevationMap north9 = plane(9, pi / 2);
  for (double yaw : {0.0, 0.8, pi / 2, 2.0, pi, -pi / 2}) EXPECT_EQ(thybrid_detail::check_pose(north9, p, 5, 5, yaw), "") << yaw;
  // the limits are the method's own: a robot profile changes only the lengths (footprint, h_max)
  Params rover = p;
  rover.r_robot = 0.25;
  rover.r_exp = 0.5;
  rover.h_max = 0.08;
  EXPECT_EQ(thybrid_detail::check_pose(m16, rover, 5, 5, 0.0), "");
  EXPECT_EQ(thybrid_detail::check_pose(m16, rover, 5, 5, pi), "pitch");
  EXPECT_EQ(thybrid_detail::check_pose(m12, rover, 5, 5, pi / 2), "roll");
  // flat ground far from anything: accepted at any heading
  const ElevationMap flat = test::flat(10.0);
  for (double yaw : {0.0, 0.7, 2.0}) EXPECT_EQ(thybrid_detail::check_pose(flat, p, 5, 5, yaw), "");
  // the footprint (0.6 m x 0.6 m) reaching over a 1 m wall: refused, though its centre is off it
  const ElevationMap w = test::wall(1.0, 5.0, 0.3);
  EXPECT_EQ(thybrid_detail::check_pose(w, p, 5.5, 5, 0.0), "obstacle");
  EXPECT_EQ(thybrid_detail::check_pose(w, p, 4.5, 5, 0.0), "obstacle");
  EXPECT_EQ(thybrid_detail::check_pose(w, p, 3.5, 5, 0.0), "");
  // close to the map's edge: the footprint would leave the map
  EXPECT_EQ(thybrid_detail::check_pose(flat, p, 0.2, 5, 0.0), "off map");
}

TEST(THybrid, PoseCheckRefusesRoughCellsAndCellsWithOutliers) {
  // a checkerboard of +-a around z = 0: the window plane is flat, every height is a from it
  const auto board = [](double a) {
    return test::make_map(10, 10, 0.05, [a](double x, double y) {
      return (static_cast<int>(std::floor(x / 0.05)) + static_cast<int>(std::floor(y / 0.05))) % 2 ? a : -a;
    });
  };
  const Params p;  // h_max = 0.16: rough from a mean distance of h_max / 2, obstacle above h_max
  EXPECT_EQ(thybrid_detail::check_pose(board(0.05), p, 5, 5, 0.0), "");
  EXPECT_EQ(thybrid_detail::check_pose(board(0.10), p, 5, 5, 0.0), "rough");
  EXPECT_EQ(thybrid_detail::check_pose(board(0.20), p, 5, 5, 0.0), "obstacle");
}

TEST(THybrid, PlansUpASlopeStraightButCrossesItOnlyWithAReversal) {
  // 16 deg: climbable straight up (limit 17.2 deg), not straight down (14.3 deg), not across (roll 10.3 deg)
  const double theta = 16 * std::numbers::pi / 180;
  const ElevationMap m = test::tilted_plane(theta, 0.0);
  auto method = make_thybrid(Params{});
  method->init(m, {2, 5});
  const MethodResult up = method->plan({2, 5}, {8, 5});
  ASSERT_TRUE(up.found) << up.note;
  EXPECT_LT(length2d(up.path), 1.08 * 6.0);
  EXPECT_EQ(cusps(up.path), 0);
  // along the contour (north) the robot may face at most about 40 deg off the upward fall line
  // (roll limit) and turning from there to a heading with a northward component downhill passes
  // through facing along the contour, so it needs a reversal; it first climbs east of the line
  const MethodResult across = method->plan({5, 2}, {5, 8});
  ASSERT_TRUE(across.found) << across.note;
  EXPECT_GE(cusps(across.path), 1);
  double max_x = 0;
  for (const Point3& q : across.path) max_x = std::max(max_x, q.x);
  EXPECT_GT(max_x, 6.5);
  EXPECT_GT(length2d(across.path), 1.3 * 6.0);
}

TEST(THybrid, GoesRoundAHillItCouldClimb) {
  // a 0.5 m Gaussian hill (sigma 1.3 m, slopes up to 13 deg, under the descent limit of 14.3)
  // in the middle of flat ground: every pose on the straight line over it, facing the goal,
  // passes the check, but the traversability cost (pitch, roll) makes the search go round it
  const ElevationMap m = test::make_map(10, 10, 0.05, [](double x, double y) {
    return 0.5 * std::exp(-((x - 5) * (x - 5) + (y - 5) * (y - 5)) / (2 * 1.3 * 1.3));
  });
  const Params p;
  for (double x = 1.5; x <= 8.5; x += 0.25) EXPECT_EQ(thybrid_detail::check_pose(m, p, x, 5, 0.0), "") << x;
  auto method = make_thybrid(p);
  method->init(m, {1, 5});
  const MethodResult r = method->plan({1, 5}, {9, 5});
  ASSERT_TRUE(r.found) << r.note;
  double max_dev = 0;
  for (const Point3& q : r.path) max_dev = std::max(max_dev, std::abs(q.y - 5));
  EXPECT_GT(max_dev, 2.0);
  EXPECT_LT(length2d(r.path), 1.5 * 8.0);
}

TEST(THybrid, SameInputSamePath) {
  const ElevationMap m = test::sine_hills(0.15, 4.0, 12.0);  // slopes up to 13 deg
  std::vector<Point3> paths[2];
  for (auto& path : paths) {
    auto method = make_thybrid(Params{});
    method->init(m, {1.5, 1.5});
    const MethodResult r = method->plan({1.5, 1.5}, {10.5, 9.5});
    ASSERT_TRUE(r.found) << r.note;
    path = r.path;
    // a second plan on the same instance gives the same path too
    const MethodResult again = method->plan({1.5, 1.5}, {10.5, 9.5});
    ASSERT_EQ(again.path.size(), r.path.size());
    for (std::size_t i = 0; i < r.path.size(); ++i) EXPECT_EQ(again.path[i].x, r.path[i].x);
  }
  ASSERT_EQ(paths[0].size(), paths[1].size());
  for (std::size_t i = 0; i < paths[0].size(); ++i) {
    EXPECT_EQ(paths[0][i].x, paths[1][i].x);
    EXPECT_EQ(paths[0][i].y, paths[1][i].y);
    EXPECT_EQ(paths[0][i].z, paths[1][i].z);
  }
}

TEST(THybrid, StartOrGoalOnAnObstacleIsAClearNo) {
  const ElevationMap m = test::wall(1.0, 5.0, 0.3);
  auto method = make_thybrid(Params{});
  method->init(m, {2, 5});
  const MethodResult r = method->plan({2, 5}, {5, 5});
  EXPECT_FALSE(r.found);
  EXPECT_NE(r.note.find("goal"), std::string::npos) << r.note;
  const MethodResult s = method->plan({5, 5}, {2, 5});
  EXPECT_FALSE(s.found);
  EXPECT_NE(s.note.find("start"), std::string::npos) << s.note;
}
