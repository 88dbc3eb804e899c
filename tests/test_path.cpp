#include <gtest/gtest.h>

#include <cmath>

#include "trg/path.hpp"

using namespace trg;

TEST(PathMetrics, LengthAndNormalisedRiskFollowThePaperDefinitions) {
  Path p;
  p.points = {{0, 0, 0}, {3, 4, 0}, {3, 4, 2}};
  p.segment_w = {0.1, 0.3};
  p.node_ids = {-1, 5, -1};
  const PathMetrics m = path_metrics(p);
  EXPECT_DOUBLE_EQ(m.length, 7.0);
  EXPECT_DOUBLE_EQ(m.risk_sum, 0.4);
  EXPECT_DOUBLE_EQ(m.normalised_risk, 0.4 / 7.0);  // W = (1 / L_path) sum w
  EXPECT_DOUBLE_EQ(m.direct_distance, 5.0);
  EXPECT_EQ(m.nodes, 3);
  EXPECT_EQ(path_metrics(Path{}).normalised_risk, 0.0);
}

TEST(Smoothing, StraightLineStaysStraightAndEndsStayFixed) {
  const std::vector<Point3> line = {{0, 0, 0}, {1, 1, 0.5}, {4, 4, 2}};
  const auto s = smooth_moving_average(line, 0.1, 7);
  ASSERT_GT(s.size(), 50u);
  EXPECT_DOUBLE_EQ(s.front().x, 0.0);
  EXPECT_DOUBLE_EQ(s.back().x, 4.0);
  EXPECT_DOUBLE_EQ(s.back().z, 2.0);
  for (const Point3& p : s) {
    EXPECT_NEAR(p.x, p.y, 1e-9);
    EXPECT_NEAR(p.z, p.x / 2, 1e-9);
  }
  EXPECT_NEAR(polyline_length(s), polyline_length(line), 1e-9);
}

TEST(Smoothing, CornersAreRoundedAndThePathGetsShorter) {
  const std::vector<Point3> corner = {{0, 0, 0}, {2, 0, 0}, {2, 2, 0}};
  const auto s = smooth_moving_average(corner, 0.1, 9);
  EXPECT_LT(polyline_length(s), 4.0);
  EXPECT_GT(polyline_length(s), std::hypot(2.0, 2.0));
  // the corner point itself is pulled inwards
  double closest = 1e9;
  for (const Point3& p : s) closest = std::min(closest, std::hypot(p.x - 2, p.y));
  EXPECT_GT(closest, 0.05);
  // consecutive resampled points are about `step` apart
  for (std::size_t k = 1; k < s.size(); ++k)
    EXPECT_LE(std::hypot(s[k].x - s[k - 1].x, s[k].y - s[k - 1].y), 0.1 + 1e-9);
}

TEST(Smoothing, WindowOneOnlyResamples) {
  const std::vector<Point3> corner = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
  const auto s = smooth_moving_average(corner, 0.25, 1);
  EXPECT_NEAR(polyline_length(s), 2.0, 1e-9);
  EXPECT_EQ(s.size(), 9u);
  EXPECT_EQ(smooth_moving_average({{1, 2, 3}}, 0.1, 5).size(), 1u);
}
