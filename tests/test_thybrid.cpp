// T-Hybrid baseline (src/eval/thybrid.cpp): paths on flat ground, walls, the footprint check.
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
  EXPECT_LT(length2d(r.path), 1.3 * (2 * std::hypot(3.0, 3.3)));
}

TEST(THybrid, FootprintCheckRejectsASideSlopeButNotClimbingIt) {
  // 27 deg: between the roll (25) and pitch (30) limits; the plane rises towards the east
  const double theta = 27 * std::numbers::pi / 180;
  const ElevationMap m = test::tilted_plane(theta, 0.0);
  const Params p;
  EXPECT_EQ(thybrid_detail::check_pose(m, p, 5, 5, 0.0), "");                      // climbing
  EXPECT_EQ(thybrid_detail::check_pose(m, p, 5, 5, std::numbers::pi), "");         // descending
  EXPECT_EQ(thybrid_detail::check_pose(m, p, 5, 5, std::numbers::pi / 2), "roll");  // across
  EXPECT_EQ(thybrid_detail::check_pose(m, p, 5, 5, -std::numbers::pi / 2), "roll");
  // steeper than the pitch limit: an obstacle whatever the heading
  const ElevationMap steep = test::tilted_plane(35 * std::numbers::pi / 180, 0.0);
  EXPECT_EQ(thybrid_detail::check_pose(steep, p, 5, 5, 0.0), "obstacle");
  // flat ground far from anything: accepted at any heading
  const ElevationMap flat = test::flat(10.0);
  for (double yaw : {0.0, 0.7, 2.0}) EXPECT_EQ(thybrid_detail::check_pose(flat, p, 5, 5, yaw), "");
  // straddling a 1 m wall: rejected
  const ElevationMap w = test::wall(1.0, 5.0, 0.3);
  EXPECT_NE(thybrid_detail::check_pose(w, p, 5.2, 5, 0.0), "");
}

TEST(THybrid, PlansUpASlopeBetweenTheLimitsButNotStraightAcrossIt) {
  const double theta = 27 * std::numbers::pi / 180;
  const ElevationMap m = test::tilted_plane(theta, 0.0);
  auto method = make_thybrid(Params{});
  method->init(m, {2, 5});
  const MethodResult up = method->plan({2, 5}, {8, 5});
  ASSERT_TRUE(up.found) << up.note;
  EXPECT_LT(length2d(up.path), 1.08 * 6.0);
  // along the contour (north) the robot may face at most 66 deg off the fall line (roll limit);
  // it moves forwards only and turning from north-east to north-west passes through facing north,
  // so no pose sequence goes straight across
  const MethodResult across = method->plan({5, 2}, {5, 8});
  EXPECT_FALSE(across.found);
}

TEST(THybrid, SameInputSamePath) {
  const ElevationMap m = test::sine_hills(0.4, 4.0, 12.0);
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
