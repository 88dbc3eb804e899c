#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "eval/eval.hpp"
#include "terrains.hpp"

using namespace trg;
using namespace trg::eval;

TEST(Scenarios, StandableEndsAtTheRequestedDistanceFromASeed) {
  const ElevationMap m = test::sine_hills(0.5, 5.0, 30.0);
  const Params p;
  const RiskModel risk(m, p);
  const auto a = make_scenarios(m, p, "Medium", 20.0, 25, 7), b = make_scenarios(m, p, "Medium", 20.0, 25, 7);
  const auto c = make_scenarios(m, p, "Medium", 20.0, 25, 8);
  ASSERT_EQ(a.size(), 25u);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(std::hypot(a[k].goal.x - a[k].start.x, a[k].goal.y - a[k].start.y), 20.0, 1e-9);
    EXPECT_TRUE(risk.evaluate_node(a[k].start).stable);
    EXPECT_TRUE(risk.evaluate_node(a[k].goal).stable);
    EXPECT_EQ(a[k].start.x, b[k].start.x);
    EXPECT_EQ(a[k].goal.y, b[k].goal.y);
  }
  EXPECT_NE(a[0].start.x, c[0].start.x);
  const auto all = paper_scenarios(m, p, 4, 1);
  ASSERT_EQ(all.size(), 12u);
  EXPECT_EQ(all[0].sequence, "Short");
  EXPECT_EQ(all[11].sequence, "Long");
  EXPECT_EQ(all[11].id, 11);
}

TEST(Scenarios, ATerrainWithNowhereToStandIsAClearError) {
  const ElevationMap steep = test::tilted_plane(40 * std::numbers::pi / 180);
  EXPECT_THROW(make_scenarios(steep, Params{}, "Short", 5.0, 3, 1), std::runtime_error);
}

TEST(Methods, EveryMethodFindsTheStraightPathOnAFlatPlane) {
  const ElevationMap m = test::flat(12.0);
  const Params p;
  const RiskModel risk(m, p);
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(make_trg(p, 3.0));
  methods.push_back(make_grid_astar(p));
  for (auto& method : methods) {
    method->init(m, {2, 2});
    for (const auto& [s, g] : {std::pair<Point2, Point2>{{2, 2}, {10, 10}}, {{2, 6}, {10, 6}}}) {
      const MethodResult r = method->plan(s, g);
      ASSERT_TRUE(r.found) << method->name() << ": " << r.note;
      const RunMetrics rm = score_path(risk, r.path, p);
      const double direct = std::hypot(g.x - s.x, g.y - s.y);
      EXPECT_LT(rm.length, 1.08 * direct) << method->name();  // through sampled nodes (as the Python test)
      EXPECT_NEAR(rm.risk, 0.0, 1e-9) << method->name();
      EXPECT_EQ(rm.infeasible_pieces, 0) << method->name();
      EXPECT_DOUBLE_EQ(r.path.front().x, s.x);
      EXPECT_DOUBLE_EQ(r.path.back().y, g.y);
    }
  }
}

TEST(Methods, NoMethodGoesThroughAWall) {
  const ElevationMap m = test::wall(1.0, 6.0, 0.4, 12.0);
  const Params p;
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(make_trg(p, 1.0));
  methods.push_back(make_grid_astar(p));
  for (auto& method : methods) {
    method->init(m, {2, 6});
    EXPECT_FALSE(method->plan({2, 6}, {10, 6}).found) << method->name();
    EXPECT_TRUE(method->plan({2, 6}, {4, 9}).found) << method->name();
  }
}

TEST(Metrics, MatchHandComputedValuesOnATwoSegmentPath) {
  // 3 m straight uphill, then 3 m along the contour of a plane tilted by theta: ten r_exp pieces,
  // five of risk gamma sin(theta) and five of (1 - gamma) sin(theta)
  const double theta = 10 * std::numbers::pi / 180;
  const ElevationMap m = test::tilted_plane(theta, 0.0, 12.0);
  Params p;
  p.smoothing_window = 1;  // no smoothing: the pieces are the hand-computed ones
  const RiskModel risk(m, p);
  const double run = 3.0 * std::cos(theta), t = std::tan(theta);
  const std::vector<Point3> path = {{3, 4, 3 * t}, {3 + run, 4, (3 + run) * t}, {3 + run, 7, (3 + run) * t}};
  const RunMetrics rm = score_path(risk, path, p);
  EXPECT_NEAR(rm.length, 6.0, 1e-9);
  const double expected = (5 * p.gamma * std::sin(theta) + 5 * (1 - p.gamma) * std::sin(theta)) / 6.0;
  EXPECT_NEAR(rm.risk, expected, 2e-3);
  EXPECT_EQ(rm.infeasible_pieces, 0);
  // a path straight up a slope steeper than eq. 3 allows is scored, and flagged
  const double steep = 32 * std::numbers::pi / 180;
  const ElevationMap ms = test::tilted_plane(steep, 0.0, 12.0);
  const RiskModel rs(ms, p);
  const RunMetrics bad = score_path(rs, {{3, 6, 3 * std::tan(steep)}, {6, 6, 6 * std::tan(steep)}}, p);
  EXPECT_GT(bad.infeasible_pieces, 3);
  EXPECT_NEAR(bad.risk * bad.length, std::ceil(bad.length / p.r_exp) * p.gamma * std::sin(steep), 0.02);
}

TEST(Harness, RunsEveryMethodOnEveryScenario) {
  const ElevationMap m = test::sine_hills(0.4, 6.0, 30.0);
  const Params p;
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(make_trg(p, 1.0));
  methods.push_back(make_trg(p, 10.0));
  methods.push_back(make_grid_astar(p));
  const auto scenarios = paper_scenarios(m, p, 3, 5);
  std::vector<double> init_ms;
  int calls = 0;
  const auto records = run_all(m, p, methods, scenarios, &init_ms, [&](int done, int total) {
    ++calls;
    EXPECT_LE(done, total);
  });
  ASSERT_EQ(records.size(), 27u);
  EXPECT_EQ(calls, 27);
  ASSERT_EQ(init_ms.size(), 3u);
  double w1 = 0, w10 = 0;
  for (const RunRecord& r : records) {
    if (r.metrics.found) EXPECT_GE(r.metrics.length, 0.9 * r.scenario.distance) << r.method;
    if (r.method == "TRG (Gamma=1)") w1 += r.metrics.risk;
    if (r.method == "TRG (Gamma=10)") w10 += r.metrics.risk;
  }
  EXPECT_LT(w10, w1);
}
