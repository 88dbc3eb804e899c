// Why the robot can or cannot stand at a point, and the nearest point where it can
// (trg/standing.hpp), on analytic terrains.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "terrains.hpp"
#include "trg/builder.hpp"
#include "trg/standing.hpp"

using namespace trg;
using trg::test::make_map;

namespace {
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
constexpr double kDeg = M_PI / 180.0;
}  // namespace

TEST(Standing, MaxSlopeIsAtanOfHmaxOverRRobot) {
  Params p;  // Table I: h_max 0.16, r_robot 0.3
  EXPECT_NEAR(max_slope_deg(p), std::atan(0.16 / 0.3) / kDeg, 1e-12);
  EXPECT_NEAR(max_slope_deg(p), 28.07, 0.01);
  p.h_max = 0.08;
  p.r_robot = 0.25;  // the rover's profile
  EXPECT_NEAR(max_slope_deg(p), 17.74, 0.01);
}

TEST(Standing, FlatGroundIsStandableAndItsOwnNearestPoint) {
  const ElevationMap m = trg::test::flat(10.0, 0.05);
  const RiskModel risk(m, Params{});
  const StandReport r = explain_stand(risk, {5.0, 5.0});
  EXPECT_TRUE(r.standable());
  EXPECT_NEAR(r.spread, 0.0, 1e-9);
  EXPECT_NEAR(r.slope_deg, 0.0, 1e-6);
  EXPECT_NEAR(r.z, 0.0, 1e-9);
  const auto n = nearest_standable(risk, {5.0, 5.0}, 1.0);
  ASSERT_TRUE(n);
  EXPECT_EQ(n->distance, 0.0);
  EXPECT_EQ(n->p.x, 5.0);
}

// a plane of 35 deg: the circle's heights span r tan(35) = 0.21 m either side, more than h_max;
// the plane fit gives the slope back. 20 deg: 0.11 m, standable.
TEST(Standing, ASteepPlaneIsRefusedNamingItsSlope) {
  const ElevationMap steep = trg::test::tilted_plane(35 * kDeg, 0.3);
  const RiskModel risk(steep, Params{});
  const StandReport r = explain_stand(risk, {5.0, 5.0});
  EXPECT_EQ(r.verdict, StandVerdict::TooRough);
  EXPECT_NEAR(r.slope_deg, 35.0, 0.3);
  EXPECT_NEAR(r.spread, 0.3 * std::tan(35 * kDeg), 0.05);
  const std::string why = describe(r);
  EXPECT_TRUE(contains(why, "varies by 0.2")) << why;
  EXPECT_TRUE(contains(why, "more than h_max = 0.16 m")) << why;
  EXPECT_TRUE(contains(why, "slope 35.0 deg, more than the 28.1 deg the robot climbs")) << why;
  EXPECT_LT(r.off_plane, 1e-4);

  const ElevationMap gentle = trg::test::tilted_plane(20 * kDeg, 0.3);
  const RiskModel risk2(gentle, Params{});
  const StandReport g = explain_stand(risk2, {5.0, 5.0});
  EXPECT_TRUE(g.standable()) << describe(g);
  EXPECT_NEAR(g.slope_deg, 20.0, 0.3);
}

// a 0.5 m box: at its edge the ground varies by 0.5 m although the slope of a fitted plane is
// under the limit ("a step"); the nearest standable point is as near as the lattice allows
TEST(Standing, AStepIsRefusedAndTheNearestStandablePointIsTheNearestOnTheLattice) {
  const ElevationMap m = make_map(10.0, 10.0, 0.05, [](double x, double y) {
    return x >= 4.0 && x <= 6.0 && y >= 4.0 && y <= 6.0 ? 0.5 : 0.0;
  });
  const RiskModel risk(m, Params{});
  const Point2 p{4.02, 5.0};
  const StandReport r = explain_stand(risk, p);
  EXPECT_EQ(r.verdict, StandVerdict::TooRough);
  EXPECT_NEAR(r.spread, 0.5, 1e-6);
  EXPECT_TRUE(contains(describe(r), "varies by 0.50 m, more than h_max = 0.16 m")) << describe(r);
  // a step, not a slope: the heights lie far off the plane that fits them (a plane through half
  // the circle at 0 and half at 0.5 is 0.2 m or more off both)
  EXPECT_GT(r.off_plane, 0.15);
  EXPECT_TRUE(contains(describe(r), "a step or rough ground: heights up to")) << describe(r);
  EXPECT_FALSE(contains(describe(r), "the robot climbs")) << describe(r);
  const auto n = nearest_standable(risk, p, 2.0);
  ASSERT_TRUE(n);
  EXPECT_TRUE(explain_stand(risk, n->p).standable());
  EXPECT_NEAR(n->distance, std::hypot(n->p.x - p.x, n->p.y - p.y), 1e-9);
  // the circle (0.3 m) must clear the box's edge at x = 4: about 0.3 m away, on either side
  EXPECT_GT(n->distance, 0.25);
  EXPECT_LT(n->distance, 0.40);
  // no lattice point (step = the resolution, 0.05 m) nearer is standable
  const int k = static_cast<int>(std::ceil(n->distance / 0.05));
  for (int j = -k; j <= k; ++j)
    for (int i = -k; i <= k; ++i) {
      const double d = 0.05 * std::hypot(i, j);
      if (d < n->distance - 1e-9) EXPECT_FALSE(explain_stand(risk, {p.x + 0.05 * i, p.y + 0.05 * j}).standable()) << i << "," << j;
    }
  // none within a radius too small
  EXPECT_FALSE(nearest_standable(risk, p, 0.2));
}

TEST(Standing, OffTheMapAndOverTheEdgeSayByHowMuch) {
  const ElevationMap m = trg::test::flat(10.0, 0.05);
  const RiskModel risk(m, Params{});
  StandReport r = explain_stand(risk, {-0.4, 5.0});
  EXPECT_EQ(r.verdict, StandVerdict::OffMap);
  EXPECT_NEAR(r.point_off_map_by, 0.4, 1e-9);
  EXPECT_TRUE(contains(describe(r), "off the map by 0.40 m")) << describe(r);
  r = explain_stand(risk, {10.3, 10.4});  // off a corner
  EXPECT_NEAR(r.point_off_map_by, 0.5, 1e-9);
  r = explain_stand(risk, {0.1, 5.0});  // on the map, the 0.3 m circle reaches 0.2 m past x = 0
  EXPECT_EQ(r.verdict, StandVerdict::FootprintOffMap);
  EXPECT_NEAR(r.off_map_by, 0.2, 1e-9);
  EXPECT_TRUE(contains(describe(r), "reaches 0.20 m past the map's edge")) << describe(r);
  const auto n = nearest_standable(risk, {-0.4, 5.0}, 2.0);
  ASSERT_TRUE(n);
  EXPECT_TRUE(explain_stand(risk, n->p).standable());
  EXPECT_GE(n->p.x, 0.3 - 1e-9);
  EXPECT_NEAR(n->p.y, 5.0, 1e-9);
  EXPECT_LE(n->distance, 0.8 + 1e-9);
  EXPECT_EQ(explain_stand(risk, {std::nan(""), 1.0}).verdict, StandVerdict::OffMap);
  EXPECT_FALSE(nearest_standable(risk, {std::nan(""), 1.0}, 1.0));
}

TEST(Standing, UnknownGroundSaysHowMuchIsKnown) {
  // the west half unknown: at x = 5 half the circle is known
  const ElevationMap m = make_map(10.0, 10.0, 0.05, [](double x, double) {
    return x < 5.0 ? std::numeric_limits<double>::quiet_NaN() : 0.0;
  });
  const RiskModel risk(m, Params{});
  const StandReport r = explain_stand(risk, {5.0, 5.0});
  EXPECT_EQ(r.verdict, StandVerdict::TooUnknown);
  EXPECT_NEAR(r.known_fraction, 0.5, 0.06);
  EXPECT_TRUE(contains(describe(r), "less than min_known_fraction = 80 %")) << describe(r);
  const auto n = nearest_standable(risk, {2.0, 5.0}, 5.0);
  ASSERT_TRUE(n);
  EXPECT_TRUE(explain_stand(risk, n->p).standable());
  EXPECT_GT(n->p.x, 5.0);
  EXPECT_LT(n->p.x, 5.3);
}

// nothing standable anywhere: none, and the search stays bounded on a big radius (1e6 lattice
// points at most)
TEST(Standing, NoStandablePointGivesNone) {
  const ElevationMap m = trg::test::tilted_plane(60 * kDeg, 0.0, 20.0, 0.05);
  const RiskModel risk(m, Params{});
  EXPECT_FALSE(nearest_standable(risk, {10.0, 10.0}, 1e6));
}

// the traversability raster: per cell the best edge risk of the valid nodes covering it (brute
// force over the nodes for a sample of cells), -1 where the robot cannot stand, -2 where it could
// but the graph does not reach (the top of a box it cannot climb), NaN unknown
TEST(Standing, TraversabilityRasterHoldsTheBestRiskOrWhyNot) {
  ElevationMap m = make_map(10.0, 10.0, 0.05, [](double x, double y) {
    if (x >= 4.0 && x <= 7.0 && y >= 4.0 && y <= 7.0) return 0.5;  // a box, its top 3 m x 3 m
    return 0.02 * x + 0.01 * std::sin(3.0 * y);                    // gentle ground
  });
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) m.at(r, c) = std::numeric_limits<float>::quiet_NaN();  // north-west corner unknown
  const Params params;
  const BuildResult built = GraphBuilder(m, params).build({2.0, 2.0});
  ASSERT_EQ(built.status, BuildStatus::Ok);
  const Graph& g = built.graph;
  const RiskModel risk(m, params);
  const std::vector<float> t = traversability(risk, g);
  ASSERT_EQ(t.size(), static_cast<std::size_t>(m.rows()) * m.cols());
  const auto at = [&](double x, double y) {
    const Cell c = m.cell_of({x, y});
    return t[static_cast<std::size_t>(c.row) * m.cols() + c.col];
  };
  EXPECT_TRUE(std::isnan(at(0.2, 9.8)));
  EXPECT_EQ(at(4.0, 5.5), kNotStandable);  // the box's west edge
  EXPECT_EQ(at(5.5, 5.5), kNotReached);    // its top: standable, no edge climbs there
  int checked = 0;
  for (double x = 0.5; x < 10.0; x += 1.3)
    for (double y = 0.5; y < 10.0; y += 1.1) {
      const Cell c = m.cell_of({x, y});
      const Point2 centre = m.center_of(c);
      float best = std::numeric_limits<float>::infinity();
      for (int n = 0; n < g.node_count(); ++n) {
        const Node& node = g.node(n);
        if (node.state != NodeState::Valid || std::hypot(node.p.x - centre.x, node.p.y - centre.y) > params.r_robot) continue;
        float w = std::numeric_limits<float>::infinity();
        bool any = false;
        g.for_each_edge(n, [&](int e, int) {
          w = std::min(w, static_cast<float>(g.edge(e).w));
          any = true;
        });
        best = std::min(best, any ? w : 0.0f);
      }
      const float v = at(x, y);
      if (std::isinf(best)) {
        EXPECT_TRUE(v == kNotStandable || v == kNotReached || std::isnan(v)) << x << "," << y << ": " << v;
      } else {
        EXPECT_FLOAT_EQ(v, best) << x << "," << y;
        EXPECT_GE(v, 0.0f);
        ++checked;
      }
    }
  EXPECT_GT(checked, 30);
}
