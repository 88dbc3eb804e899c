#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "terrains.hpp"
#include "trg/builder.hpp"
#include "trg/planner.hpp"
#include "trg/risk.hpp"

using namespace trg;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

// Height of test::tilted_plane(theta, azimuth) at (x, y).
double plane_z(double theta, double azimuth, double x, double y) {
  return std::tan(theta) * (x * std::cos(azimuth) + y * std::sin(azimuth));
}

EdgeEval edge_on_plane(const RiskModel& rm, double theta, double azimuth, Point2 a, Point2 b) {
  return rm.evaluate_edge({a.x, a.y, plane_z(theta, azimuth, a.x, a.y)},
                          {b.x, b.y, plane_z(theta, azimuth, b.x, b.y)});
}
}  // namespace

TEST(Stability, FlatGroundIsStandableWithTheGroundHeight) {
  const ElevationMap m = test::flat(10.0, 0.05, 1.25);
  const RiskModel rm(m, Params{});
  const NodeEval n = rm.evaluate_node({5.02, 4.97});
  EXPECT_TRUE(n.stable);
  EXPECT_DOUBLE_EQ(n.known_fraction, 1.0);
  EXPECT_NEAR(n.z, 1.25, 1e-6);
}

TEST(Stability, AStepHigherThanHmaxUnderTheCircleIsNotStandable) {
  const Params p;
  const ElevationMap high = test::step(p.h_max + 0.02);
  const ElevationMap low = test::step(p.h_max - 0.02);
  const RiskModel rh(high, p), rl(low, p);
  EXPECT_FALSE(rh.evaluate_node({5.0, 5.0}).stable);  // circle straddles the step
  EXPECT_TRUE(rl.evaluate_node({5.0, 5.0}).stable);   // a step below h_max is fine
  EXPECT_TRUE(rh.evaluate_node({4.5, 5.0}).stable);   // 0.5 m away: the circle misses it
  EXPECT_TRUE(rh.evaluate_node({5.5, 5.0}).stable);
}

TEST(Stability, PlaneSteeperThanHmaxOverRrobotIsNotStandable) {
  const Params p;
  const double limit = std::atan(p.h_max / p.r_robot);
  const ElevationMap gentle = test::tilted_plane(limit - 2 * kDeg), too_steep = test::tilted_plane(limit + 2 * kDeg);
  const RiskModel ok(gentle, p), steep(too_steep, p);
  EXPECT_TRUE(ok.evaluate_node({5.0, 5.0}).stable);
  EXPECT_FALSE(steep.evaluate_node({5.0, 5.0}).stable);
}

TEST(Stability, UnknownAndOffMapTerrainCountsAgainstTheCircle) {
  ElevationMap m = test::flat();
  test::make_unknown(m, 0.0, 0.0, 5.0, 10.0);  // west half unknown
  const RiskModel rm(m, Params{});
  const NodeEval half = rm.evaluate_node({5.0, 5.0});
  EXPECT_NEAR(half.known_fraction, 0.5, 0.06);
  EXPECT_FALSE(half.stable);
  const NodeEval edge = rm.evaluate_node({9.95, 5.0});  // at the east border: most of it off the map
  EXPECT_LT(edge.known_fraction, 0.8);
  EXPECT_FALSE(edge.stable);
  EXPECT_TRUE(rm.evaluate_node({7.5, 5.0}).stable);
}

TEST(EdgeRisk, FlatPlaneHasZeroRiskInEveryDirection) {
  const ElevationMap map_rm = test::flat();
  const RiskModel rm(map_rm, Params{});
  for (int k = 0; k < 16; ++k) {
    const double phi = k * std::numbers::pi / 8;
    const EdgeEval e = rm.evaluate_edge({5, 5, 0}, {5 + 0.6 * std::cos(phi), 5 + 0.6 * std::sin(phi), 0});
    ASSERT_TRUE(e.feasible()) << to_string(e.reject);
    EXPECT_NEAR(e.w, 0.0, 1e-9);
    EXPECT_NEAR(e.d, 0.6, 1e-12);
  }
}

TEST(EdgeRisk, UphillCostsGammaSinThetaAndContourOneMinusGammaSinTheta) {
  const Params p;  // gamma = 0.2
  for (double deg : {3.0, 8.0, 15.0, 22.0, 26.0}) {
    const double theta = deg * kDeg;
    const ElevationMap map_rm = test::tilted_plane(theta);
  const RiskModel rm(map_rm, p);  // rises to the east
    const EdgeEval up = edge_on_plane(rm, theta, 0.0, {4.7, 5.0}, {5.3, 5.0});
    const EdgeEval down = edge_on_plane(rm, theta, 0.0, {5.3, 5.0}, {4.7, 5.0});
    const EdgeEval contour = edge_on_plane(rm, theta, 0.0, {5.0, 4.7}, {5.0, 5.3});
    ASSERT_TRUE(up.feasible()) << deg << " deg: " << to_string(up.reject);
    ASSERT_TRUE(contour.feasible()) << deg << " deg: " << to_string(contour.reject);
    EXPECT_NEAR(up.w, p.gamma * std::sin(theta), 1e-3) << deg << " deg";
    EXPECT_NEAR(down.w, up.w, 1e-9) << "risk does not depend on the direction of travel";
    EXPECT_NEAR(contour.w, (1 - p.gamma) * std::sin(theta), 1e-3) << deg << " deg";
    EXPECT_NEAR(up.r_lon, std::sin(theta), 1e-3);
    EXPECT_NEAR(up.r_lat, 0.0, 1e-3);
    EXPECT_NEAR(contour.r_lon, 0.0, 1e-3);
    EXPECT_NEAR(contour.r_lat, std::sin(theta), 1e-3);
    // with gamma = 0.2 a side slope costs four times more than climbing: the paper's point
    EXPECT_NEAR(contour.w / up.w, 4.0, 0.05);
  }
}

TEST(EdgeRisk, DiagonalMotionSplitsTheSlopeBetweenLonAndLat) {
  // On a plane tilted by theta, a motion at angle phi to the uphill direction has
  // R_lon = tan(t) cos(phi) / sqrt(1 + tan^2(t) cos^2(phi)) and R_lon^2 + R_lat^2 = sin^2(theta).
  const Params p;
  const double theta = 15 * kDeg, azimuth = 30 * kDeg;
  const ElevationMap map_rm = test::tilted_plane(theta, azimuth);
  const RiskModel rm(map_rm, p);
  for (double phi_deg : {0.0, 20.0, 45.0, 70.0, 90.0, 135.0}) {
    const double dir = azimuth + phi_deg * kDeg;
    const Point2 a{5.0, 5.0}, b{5.0 + 0.6 * std::cos(dir), 5.0 + 0.6 * std::sin(dir)};
    const EdgeEval e = edge_on_plane(rm, theta, azimuth, a, b);
    ASSERT_TRUE(e.feasible());
    const double tc = std::tan(theta) * std::abs(std::cos(phi_deg * kDeg));
    const double r_lon = tc / std::sqrt(1 + tc * tc);
    const double r_lat = std::sqrt(std::max(0.0, std::sin(theta) * std::sin(theta) - r_lon * r_lon));
    EXPECT_NEAR(e.r_lon, r_lon, 1e-3) << phi_deg;
    EXPECT_NEAR(e.r_lat, r_lat, 1e-3) << phi_deg;
    EXPECT_NEAR(e.w, p.gamma * r_lon + (1 - p.gamma) * r_lat, 1e-3) << phi_deg;
  }
}

TEST(EdgeFeasibility, MotionSteeperThanAtanHmaxOverRrobotIsRefusedButAlongTheContourIsNot) {
  const Params p;
  const double limit = std::atan(p.h_max / p.r_robot);
  const double theta = limit + 1.5 * kDeg;
  const ElevationMap map_rm = test::tilted_plane(theta);
  const RiskModel rm(map_rm, p);
  const EdgeEval up = edge_on_plane(rm, theta, 0.0, {4.7, 5.0}, {5.3, 5.0});
  EXPECT_EQ(up.reject, EdgeReject::TooSteep);
  const EdgeEval contour = edge_on_plane(rm, theta, 0.0, {5.0, 4.7}, {5.0, 5.3});
  EXPECT_TRUE(contour.feasible());  // eq. 3 is about the motion, not the plane
  const double below = limit - 1.5 * kDeg;
  const ElevationMap map_rm2 = test::tilted_plane(below);
  const RiskModel rm2(map_rm2, p);
  EXPECT_TRUE(edge_on_plane(rm2, below, 0.0, {4.7, 5.0}, {5.3, 5.0}).feasible());
}

TEST(EdgeFeasibility, RoughTerrainInTheEllipseIsRefused) {
  const Params p;
  // a smooth mound 0.3 m high (no step between neighbouring cells) in the middle of the motion
  const auto mound = [](double height) {
    return test::make_map(10, 10, 0.05, [=](double x, double y) {
      return height * std::exp(-((x - 5) * (x - 5) + (y - 5) * (y - 5)) / (2 * 0.1 * 0.1));
    });
  };
  const ElevationMap m = mound(0.3);
  const RiskModel rm(m, p);
  EXPECT_EQ(rm.evaluate_edge({4.7, 5.0, 0}, {5.3, 5.0, 0}).reject, EdgeReject::TooRough);
  // the same mound outside the ellipse (semi-minor axis r_robot) does not matter
  EXPECT_TRUE(rm.evaluate_edge({4.7, 5.5, 0}, {5.3, 5.5, 0}).feasible());
  // a mound well below h_max is fine
  const ElevationMap low = mound(0.08);
  const RiskModel rl(low, p);
  EXPECT_TRUE(rl.evaluate_edge({4.7, 5.0, 0}, {5.3, 5.0, 0}).feasible());
}

TEST(EdgeFeasibility, UnknownTerrainInTheEllipseIsRefused) {
  Params p;
  ElevationMap m = test::flat(10.0, 0.05);
  test::make_unknown(m, 0.0, 0.0, 10.0, 5.0);  // south half unknown
  const RiskModel rm(m, p);
  EXPECT_EQ(rm.evaluate_edge({4.7, 5.0, 0}, {5.3, 5.0, 0}).reject, EdgeReject::TooUnknown);
  EXPECT_TRUE(rm.evaluate_edge({4.7, 6.0, 0}, {5.3, 6.0, 0}).feasible());
  // with hardly anything known, condition (i) applies: more than three points
  ElevationMap sparse = test::flat(10.0, 0.05);
  test::make_unknown(sparse, 0.0, 0.0, 10.0, 10.0);
  sparse.at(100, 100) = 0.0f;
  p.min_known_fraction = 1e-6;
  const RiskModel rs(sparse, p);
  EXPECT_EQ(rs.evaluate_edge({4.7, 5.0, 0}, {5.3, 5.0, 0}).reject, EdgeReject::TooFewPoints);
}

TEST(RiskModel, RefusesRrobotBelowTheMapResolution) {
  Params p;
  p.r_robot = 0.05;
  p.r_exp = 0.2;
  const ElevationMap m = test::flat(10.0, 0.1);
  try {
    RiskModel rm(m, p);
    FAIL() << "expected ParamError";
  } catch (const ParamError& e) {
    EXPECT_NE(std::string(e.what()).find("r_robot"), std::string::npos);
  }
}

TEST(EdgeFeasibility, StepCheckRefusesAStepThePcaPlaneWouldHide) {
  Params p;
  const ElevationMap m = test::step(p.h_max + 0.05);  // 0.21 m at x = 5
  const RiskModel rm(m, p);
  const EdgeEval e = rm.evaluate_edge({4.7, 5.0, 0.0}, {5.3, 5.0, 0.21});
  EXPECT_EQ(e.reject, EdgeReject::StepTooHigh);
  p.step_check = false;  // the paper's condition (ii) alone: residuals about 0.1 m < h_max
  const RiskModel paper(m, p);
  EXPECT_TRUE(paper.evaluate_edge({4.7, 5.0, 0.0}, {5.3, 5.0, 0.21}).feasible());
  // a step below h_max passes either way
  const ElevationMap low = test::step(p.h_max - 0.04);
  p.step_check = true;
  const RiskModel rl(low, p);
  EXPECT_TRUE(rl.evaluate_edge({4.7, 5.0, 0.0}, {5.3, 5.0, 0.12}).feasible());
}

TEST(EdgeRisk, ScoreModeRatesAMotionThatBreaksTheConditions) {
  // for comparing other planners' paths: the risk of a motion the TRG would refuse
  const Params p;
  const double theta = std::atan(p.h_max / p.r_robot) + 3 * kDeg;
  const ElevationMap m = test::tilted_plane(theta);
  const RiskModel rm(m, p);
  const EdgeEval check = edge_on_plane(rm, theta, 0.0, {4.7, 5.0}, {5.3, 5.0});
  EXPECT_EQ(check.reject, EdgeReject::TooSteep);
  const EdgeEval score = rm.evaluate_edge({4.7, 5.0, plane_z(theta, 0, 4.7, 5.0)}, {5.3, 5.0, plane_z(theta, 0, 5.3, 5.0)},
                                          EdgeMode::Score);
  EXPECT_EQ(score.reject, EdgeReject::TooSteep);
  EXPECT_NEAR(score.w, p.gamma * std::sin(theta), 1e-3);
}

// The map's edge is not known ground: a node circle or edge ellipse must lie wholly on the map
// (Params::footprint_on_map, the default); off, off-map cells count as unknown as before.
TEST(MapEdge, FootprintsMustLieWhollyOnTheMap) {
  const ElevationMap m = test::flat(10.0, 0.05);
  Params p;
  const RiskModel risk(m, p);
  const NodeEval inside = risk.evaluate_node({5.0, 5.0}), edge = risk.evaluate_node({0.2, 5.0});
  EXPECT_TRUE(inside.stable);
  EXPECT_FALSE(inside.off_map);
  EXPECT_TRUE(edge.off_map);
  EXPECT_FALSE(edge.stable) << "a circle 0.1 m past the edge";
  EXPECT_TRUE(risk.evaluate_node({0.31, 5.0}).stable);  // just inside
  EXPECT_EQ(risk.evaluate_edge({0.25, 2.0, 0.0}, {0.25, 2.5, 0.0}).reject, EdgeReject::OffMap);  // semi-minor 0.3 past x = 0
  EXPECT_EQ(risk.evaluate_edge({1.0, 0.1, 0.0}, {1.0, 0.5, 0.0}).reject, EdgeReject::OffMap);  // 0.16 past the focus, past y = 0
  EXPECT_TRUE(risk.evaluate_edge({1.0, 2.0, 0.0}, {1.0, 2.5, 0.0}).feasible());
  Params old = p;
  old.footprint_on_map = false;  // off-map cells are unknown: 0.2 m in, 85 % of the circle is known
  const RiskModel loose(m, old);
  EXPECT_TRUE(loose.evaluate_node({0.25, 5.0}).stable);
  // built graphs keep every circle and ellipse on the map; the planner says why it refuses
  const BuildResult b = GraphBuilder(m, p).build({5, 5});
  ASSERT_EQ(b.status, BuildStatus::Ok);
  for (const Node& n : b.graph.nodes()) {
    EXPECT_GE(n.p.x - p.r_robot, -1e-9);
    EXPECT_LE(n.p.y + p.r_robot, 10.0 + 1e-9);
  }
  const Planner pl(b.graph, m, p);
  const PlanResult r = pl.plan({5, 5}, {9.9, 5});
  EXPECT_EQ(r.status, PlanStatus::GoalOffMap);
  EXPECT_NE(r.message.find("map's edge"), std::string::npos) << r.message;
}
