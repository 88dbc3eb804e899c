// The deterministic traversal simulator (issue 4): eval::traverse() on formula terrains.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "eval/eval.hpp"
#include "terrains.hpp"

namespace trg {
namespace {

constexpr double kDeg = M_PI / 180.0;

/// A straight path from a to b, a point every 0.15 m (the smoothing step), z from the map.
std::vector<Point3> straight(const ElevationMap& map, Point2 a, Point2 b) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int n = static_cast<int>(std::ceil(len / 0.15));
  std::vector<Point3> out;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const Point2 p{a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)};
    const double h = map.height_at(p);
    out.push_back({p.x, p.y, std::isfinite(h) ? h : 0.0});
  }
  return out;
}

TEST(Traverse, FlatStraightPathSucceedsWithTNearZero) {
  const ElevationMap map = test::flat();
  const Params params;
  const auto path = straight(map, {2, 5}, {8, 5});
  const eval::TraverseResult r = eval::traverse(map, params, path);
  EXPECT_TRUE(r.success) << eval::to_string(r.failure);
  EXPECT_EQ(r.failure, eval::TraverseFailure::None);
  EXPECT_LT(r.T, 0.02);
  // it stops within 0.3 m of the end
  EXPECT_NEAR(r.travelled, polyline_length(path), 0.35);
  EXPECT_GT(r.steps, 0);
}

TEST(Traverse, CurvedFlatPathSucceeds) {
  const ElevationMap map = test::flat();
  const Params params;
  std::vector<Point3> path;
  for (int i = 0; i <= 60; ++i) {  // a quarter circle of radius 3 m
    const double a = M_PI / 2 * i / 60;
    path.push_back({2 + 3 * std::sin(a), 2 + 3 * (1 - std::cos(a)), 0});
  }
  const eval::TraverseResult r = eval::traverse(map, params, path);
  EXPECT_TRUE(r.success) << eval::to_string(r.failure);
  EXPECT_LT(r.T, 0.02);
}

// A 27 deg slope: steeper than max_roll (25 deg) across, gentler than max_pitch (30 deg) along.
TEST(Traverse, SideSlopeFailsOnRollButSameSlopeClimbedStraightUpSucceeds) {
  const eval::TraverseOptions o;
  const double theta = 27 * kDeg;
  ASSERT_GT(theta, o.max_roll);
  ASSERT_LT(theta, o.max_pitch);
  const ElevationMap map = test::tilted_plane(theta, 0.0);  // rises towards east (+x)
  const Params params;
  // along the contour (north): the slope is across the body
  const eval::TraverseResult side = eval::traverse(map, params, straight(map, {5, 2}, {5, 8}), o);
  EXPECT_FALSE(side.success);
  EXPECT_EQ(side.failure, eval::TraverseFailure::Roll);
  // straight up (east): the slope is along the body
  const auto up_path = straight(map, {2, 5}, {8, 5});
  const eval::TraverseResult up = eval::traverse(map, params, up_path, o);
  EXPECT_TRUE(up.success) << eval::to_string(up.failure);
  EXPECT_LT(up.T, 0.02);
  EXPECT_NEAR(up.travelled, polyline_length(up_path), 0.4);  // 3D: about 6 m / cos(27 deg)
  EXPECT_GT(up.travelled, 6.0);
}

TEST(Traverse, SteepSlopeClimbedStraightUpFailsOnPitch) {
  const ElevationMap map = test::tilted_plane(33 * kDeg, 0.0);
  const eval::TraverseResult r = eval::traverse(map, Params{}, straight(map, {2, 5}, {8, 5}));
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.failure, eval::TraverseFailure::Pitch);
}

TEST(Traverse, HighStepFailsLowStepSucceeds) {
  const Params params;  // h_max = 0.16
  const ElevationMap high = test::step(0.25, 5.0);
  const eval::TraverseResult r_high = eval::traverse(high, params, straight(high, {2, 5}, {8, 5}));
  EXPECT_FALSE(r_high.success);
  EXPECT_EQ(r_high.failure, eval::TraverseFailure::Step);
  const ElevationMap low = test::step(0.08, 5.0);
  const eval::TraverseResult r_low = eval::traverse(low, params, straight(low, {2, 5}, {8, 5}));
  EXPECT_TRUE(r_low.success) << eval::to_string(r_low.failure);
}

// A sharp block 0.2 m high (above the 0.15 m body clearance), 0.15 m long along the path and
// 0.2 m wide, centred on the path. The feet run 2 r_robot = 0.6 m apart, i.e. 0.3 m either side of
// the path, so on this straight path (the controller does not deviate from it on flat ground)
// they stay 0.2 m clear of the block and never meet a step, roll or pitch: the only thing that
// can stop the robot is the block under its belly. The body samples run along the centre line
// every 0.12 m and the block is 0.15 m long, so one of them is always on it at some step.
TEST(Traverse, NarrowBumpBetweenTheFeetHitsTheBody) {
  const ElevationMap map = test::make_map(10, 10, 0.05, [](double x, double y) {
    return (std::abs(x - 5.0) <= 0.075 && std::abs(y - 5.0) <= 0.1) ? 0.2 : 0.0;
  });
  const Params params;
  const eval::TraverseResult r = eval::traverse(map, params, straight(map, {2, 5}, {8, 5}));
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.failure, eval::TraverseFailure::BodyContact);
  // the same block lower than the clearance passes under the body
  const ElevationMap low = test::make_map(10, 10, 0.05, [](double x, double y) {
    return (std::abs(x - 5.0) <= 0.075 && std::abs(y - 5.0) <= 0.1) ? 0.06 : 0.0;
  });
  const eval::TraverseResult r_low = eval::traverse(low, params, straight(low, {2, 5}, {8, 5}));
  EXPECT_TRUE(r_low.success) << eval::to_string(r_low.failure);
}

TEST(Traverse, UnknownTerrainFails) {
  ElevationMap map = test::flat();
  test::make_unknown(map, 5.0, 0.0, 5.5, 10.0);
  const eval::TraverseResult r = eval::traverse(map, Params{}, straight(map, {2, 5}, {8, 5}));
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.failure, eval::TraverseFailure::UnknownTerrain);
}

TEST(Traverse, OffMapFails) {
  const ElevationMap map = test::flat();
  const eval::TraverseResult r = eval::traverse(map, Params{}, straight(map, {2, 5}, {10.5, 5}));
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.failure, eval::TraverseFailure::OffMap);
}

TEST(Traverse, EmptyPathFails) {
  const eval::TraverseResult r = eval::traverse(test::flat(), Params{}, {});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.failure, eval::TraverseFailure::None);
}

TEST(Traverse, SameInputSameResult) {
  const ElevationMap map = test::sine_hills(0.3, 6.0);
  const Params params;
  std::vector<Point3> path;
  for (int i = 0; i <= 100; ++i) {
    const double t = i / 100.0;
    const Point2 p{3 + 14 * t, 4 + 10 * t + std::sin(6 * t)};
    path.push_back({p.x, p.y, map.height_at(p)});
  }
  const eval::TraverseResult a = eval::traverse(map, params, path);
  const eval::TraverseResult b = eval::traverse(map, params, path);
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.failure, b.failure);
  EXPECT_EQ(a.travelled, b.travelled);
  EXPECT_EQ(a.T, b.T);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_GT(a.steps, 10);
}

// The failures' names are what runs.csv (trav_failure) and report.md's failure table print.
TEST(Traverse, FailureNamesAreTheOnesTheBenchTablesPrint) {
  using F = eval::TraverseFailure;
  const std::vector<std::pair<F, std::string>> names = {
      {F::None, ""},   {F::EmptyPath, "empty path"}, {F::OffMap, "off map"}, {F::UnknownTerrain, "unknown terrain"},
      {F::Step, "step"}, {F::Roll, "roll"},         {F::Pitch, "pitch"},    {F::BodyContact, "body contact"},
      {F::Timeout, "timeout"}};
  for (const auto& [f, name] : names) EXPECT_EQ(eval::to_string(f), name);
  // and a path of one point is refused as empty
  const ElevationMap map = test::flat();
  EXPECT_EQ(eval::traverse(map, Params{}, {{5, 5, 0}}).failure, F::EmptyPath);
}

}  // namespace
}  // namespace trg
