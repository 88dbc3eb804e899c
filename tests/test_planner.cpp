#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "terrains.hpp"
#include "trg/builder.hpp"
#include "trg/planner.hpp"

using namespace trg;

namespace {
struct World {
  ElevationMap map;
  Params params;
  BuildResult built;
  World(ElevationMap m, Point2 start, Params p = {}) : map(std::move(m)), params(p) {
    built = GraphBuilder(map, params).build(start);
  }
};

// Brute-force Dijkstra (O(n^2), no heap) from `src` over the whole graph with the eq. 7 cost.
std::vector<double> dijkstra(const Graph& g, int src, double Gamma) {
  const int n = g.node_count();
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<bool> done(n, false);
  dist[src] = 0.0;
  for (int it = 0; it < n; ++it) {
    int u = -1;
    for (int v = 0; v < n; ++v)
      if (!done[v] && (u < 0 || dist[v] < dist[u])) u = v;
    if (u < 0 || std::isinf(dist[u])) break;
    done[u] = true;
    g.for_each_edge(u, [&](int e, int v) {
      if (g.node(v).state == NodeState::Invalid) return;
      const double c = dist[u] + g.edge(e).d * (Gamma * g.edge(e).w + 1.0);
      if (c < dist[v]) dist[v] = c;
    });
  }
  return dist;
}

double path_cost(const PlanResult& r, double Gamma) {
  double c = 0;
  for (std::size_t k = 1; k < r.path.points.size(); ++k) {
    const Point3 a = r.path.points[k - 1], b = r.path.points[k];
    const double d = std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
    c += d * (Gamma * r.path.segment_w[k - 1] + 1.0);
  }
  return c;
}
}  // namespace

TEST(Planner, FlatGroundGivesANearlyStraightZeroRiskPath) {
  World w(test::flat(10.0), {1.0, 1.0});
  Planner pl(w.built.graph, w.map, w.params);
  const PlanResult r = pl.plan({1.0, 1.0}, {9.0, 8.5});
  ASSERT_TRUE(r.found()) << r.message;
  EXPECT_NEAR(r.metrics.normalised_risk, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(r.metrics.direct_distance, std::hypot(8.0, 7.5));
  EXPECT_LT(r.metrics.length, 1.06 * r.metrics.direct_distance);  // graph detours only a little
  EXPECT_GE(r.metrics.length, r.metrics.direct_distance - 1e-9);
  EXPECT_DOUBLE_EQ(r.path.points.front().x, 1.0);
  EXPECT_DOUBLE_EQ(r.path.points.back().y, 8.5);
  EXPECT_EQ(r.path.segment_w.size() + 1, r.path.points.size());
  // the path runs between the two points: no waypoint strays far from the straight line
  for (const Point3& p : r.path.points) {
    const double cross = std::abs((p.x - 1.0) * 7.5 - (p.y - 1.0) * 8.0) / std::hypot(8.0, 7.5);
    EXPECT_LT(cross, 0.8);
  }
  EXPECT_NEAR(r.cost, path_cost(r, w.params.safety_factor), 1e-9);
}

TEST(Planner, AStarCostEqualsBruteForceDijkstraOnRandomGraphs) {
  const ElevationMap m = test::flat(10.0);
  Params p;
  p.r_exp = 0.31;  // start and goal join nodes they sit on
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(0.5, 9.5), wd(0.0, 1.0);
  for (int trial = 0; trial < 30; ++trial) {
    Graph g(0, 0, 10, 10, p.r_exp);
    const int n = 20 + trial * 3;
    for (int i = 0; i < n; ++i) g.add_node({pos(rng), pos(rng), 0.0});
    for (int k = 0; k < 3 * n; ++k) {
      const int a = rng() % n, b = rng() % n;
      if (a == b || g.has_edge(a, b)) continue;
      const Point3 pa = g.node(a).p, pb = g.node(b).p;
      g.add_edge(a, b, std::hypot(pa.x - pb.x, pa.y - pb.y), wd(rng));
    }
    if (trial % 3 == 0) g.set_state(rng() % n, NodeState::Invalid);
    const double Gamma = (trial % 4) * 2.5;
    Planner pl(g, m, p);
    const int s = rng() % n, t = rng() % n;
    if (g.node(s).state == NodeState::Invalid || g.node(t).state == NodeState::Invalid) continue;
    const std::vector<double> dist = dijkstra(g, s, Gamma);
    const PlanResult r = pl.plan({g.node(s).p.x, g.node(s).p.y}, {g.node(t).p.x, g.node(t).p.y}, Gamma);
    if (std::isinf(dist[t])) {
      EXPECT_EQ(r.status, PlanStatus::NoPath) << "trial " << trial;
    } else {
      ASSERT_TRUE(r.found()) << "trial " << trial << ": " << r.message;
      EXPECT_NEAR(r.cost, dist[t], 1e-9) << "trial " << trial;
      EXPECT_NEAR(path_cost(r, Gamma), dist[t], 1e-9);
    }
  }
}

TEST(Planner, GammaZeroGivesTheShortestPathOnTheGraph) {
  World w(test::sine_hills(0.4, 5.0, 15.0), {2.0, 2.0});
  Planner pl(w.built.graph, w.map, w.params);
  const PlanResult r = pl.plan({2.0, 2.0}, {13.0, 12.5}, 0.0);
  ASSERT_TRUE(r.found()) << r.message;
  // the graph part of the path: from the first to the last waypoint that is a node
  std::size_t first = 0, last = r.path.node_ids.size() - 1;
  while (r.path.node_ids[first] < 0) ++first;
  while (r.path.node_ids[last] < 0) --last;
  const int s = r.path.node_ids[first], t = r.path.node_ids[last];
  const std::vector<double> dist = dijkstra(w.built.graph, s, 0.0);
  double graph_part = 0.0;
  for (std::size_t k = first; k < last; ++k) {
    const Point3 a = r.path.points[k], b = r.path.points[k + 1];
    graph_part += std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
  }
  EXPECT_NEAR(graph_part, dist[t], 1e-9);
}

TEST(Planner, LargerGammaNeverRaisesRiskAndNeverShortensThePath) {
  // For optimal paths P1 (Gamma1) < P2 (Gamma2) of cost L + Gamma R with R = sum d w:
  // R2 <= R1 and L2 >= L1. Checked on every pair, and W drops on average.
  World w(test::sine_hills(0.5, 6.0, 20.0), {10.0, 10.0});
  Planner pl(w.built.graph, w.map, w.params);
  const Point2 pairs[][2] = {{{2, 2}, {18, 18}}, {{2, 18}, {18, 2}}, {{10, 2}, {10, 18}}, {{2, 10}, {18, 11}},
                             {{4, 3}, {16, 15}}};
  double w_low = 0, w_high = 0;
  for (const auto& pr : pairs) {
    double prev_r = std::numeric_limits<double>::infinity(), prev_l = 0;
    for (double Gamma : {0.0, 1.0, 3.0, 10.0}) {
      const PlanResult r = pl.plan(pr[0], pr[1], Gamma);
      ASSERT_TRUE(r.found()) << r.message;
      double risk_len = 0;
      for (std::size_t k = 1; k < r.path.points.size(); ++k) {
        const Point3 a = r.path.points[k - 1], b = r.path.points[k];
        risk_len += std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z)) *
                    r.path.segment_w[k - 1];
      }
      EXPECT_LE(risk_len, prev_r + 1e-9) << "Gamma " << Gamma;
      EXPECT_GE(r.metrics.length, prev_l - 1e-9) << "Gamma " << Gamma;
      prev_r = risk_len;
      prev_l = r.metrics.length;
      if (Gamma == 0.0) w_low += r.metrics.normalised_risk;
      if (Gamma == 10.0) w_high += r.metrics.normalised_risk;
    }
  }
  EXPECT_LT(w_high, 0.9 * w_low);
}

TEST(Planner, SideSlopeIsAvoidedWhenClimbingIsCheaper) {
  // A ridge running north-south. Going north along its flank is a side slope; the planner with
  // a high Gamma should prefer the flat valley floor even if it is a little longer.
  const ElevationMap m = test::make_map(12, 12, 0.05, [](double x, double) {
    return x < 6 ? 0.0 : std::min(0.5 * (x - 6), 1.5);  // 26.6 deg flank east of x = 6
  });
  World w(m, {6.6, 1.0});
  Planner pl(w.built.graph, w.map, w.params);
  const PlanResult safe = pl.plan({6.6, 1.0}, {6.6, 11.0}, 10.0);
  const PlanResult fast = pl.plan({6.6, 1.0}, {6.6, 11.0}, 0.0);
  ASSERT_TRUE(safe.found() && fast.found());
  EXPECT_LT(safe.metrics.normalised_risk, fast.metrics.normalised_risk);
  double mean_x = 0;
  for (const Point3& p : safe.path.points) mean_x += p.x;
  mean_x /= safe.path.points.size();
  EXPECT_LT(mean_x, 6.0) << "the safe path should run on the flat ground west of the flank";
}

TEST(Planner, ReportsTypedReasonsInsteadOfAPath) {
  ElevationMap m = test::wall(1.0, 5.0, 0.3, 10.0);
  test::make_unknown(m, 0.0, 0.0, 1.5, 1.5);
  World w(m, {2.0, 5.0});
  Planner pl(w.built.graph, w.map, w.params);
  const auto status = [&](Point2 s, Point2 g) { return pl.plan(s, g).status; };
  EXPECT_EQ(status({-1, 5}, {3, 5}), PlanStatus::StartOffMap);
  EXPECT_EQ(status({2, 5}, {3, 11}), PlanStatus::GoalOffMap);
  EXPECT_EQ(status({0.5, 0.5}, {3, 5}), PlanStatus::StartUnknown);
  EXPECT_EQ(status({2, 5}, {0.5, 0.5}), PlanStatus::GoalUnknown);
  EXPECT_EQ(status({5.0, 5}, {3, 5}), PlanStatus::StartNotStandable);  // on the wall
  EXPECT_EQ(status({2, 5}, {5.1, 5}), PlanStatus::GoalNotStandable);
  EXPECT_EQ(status({2, 5}, {8, 5}), PlanStatus::GoalNotOnGraph);  // behind the wall: never reached
  EXPECT_EQ(status({8, 5}, {2, 5}), PlanStatus::StartNotOnGraph);
  EXPECT_EQ(status({std::nan(""), 5}, {2, 5}), PlanStatus::InvalidRequest);
  EXPECT_EQ(pl.plan({2, 5}, {3, 5}, -1.0).status, PlanStatus::InvalidRequest);
  const PlanResult r = pl.plan({2, 5}, {8, 5});
  EXPECT_TRUE(r.path.empty());
  EXPECT_NE(r.message.find("goal"), std::string::npos);
}

TEST(Planner, NoPathBetweenTwoSeparateComponents) {
  // two graphs glued into one: build from each side of a wall, merge by hand
  const ElevationMap m = test::wall(1.0);
  const Params p;
  Graph g(0, 0, 10, 10, p.r_exp);
  for (Point2 s : {Point2{2, 5}, Point2{8, 5}}) {
    const BuildResult b = GraphBuilder(m, p).build(s);
    const int base = g.node_count();
    for (const Node& n : b.graph.nodes()) g.add_node(n.p);
    for (const Edge& e : b.graph.edges()) g.add_edge(base + e.a, base + e.b, e.d, e.w);
  }
  Planner pl(g, m, p);
  EXPECT_EQ(pl.plan({2, 5}, {8, 5}).status, PlanStatus::NoPath);
  EXPECT_TRUE(pl.plan({8, 5}, {8, 8}).found());
}

TEST(Planner, StartEqualsGoal) {
  World w(test::flat(), {5, 5});
  Planner pl(w.built.graph, w.map, w.params);
  const PlanResult r = pl.plan({5, 5}, {5, 5});
  ASSERT_TRUE(r.found());
  EXPECT_NEAR(r.metrics.length, 0.0, 1e-9);
  EXPECT_GE(r.path.points.size(), 2u);
}

// Off the graph's nodes (the server's graph grows from the map centre, not from the start): no
// out-and-back to the nearest node, the answer is the place itself with nothing to travel.
TEST(Planner, StartEqualsGoalAwayFromAnyNodeIsAZeroLengthPath) {
  World w(test::sine_hills(0.2, 6.0, 10.0, 0.05), {5, 5});
  Planner pl(w.built.graph, w.map, w.params);
  const Point2 p{3.13, 6.71};
  const PlanResult r = pl.plan(p, p, 3.0);
  ASSERT_TRUE(r.found()) << r.message;
  EXPECT_EQ(r.metrics.length, 0.0);
  EXPECT_EQ(r.metrics.normalised_risk, 0.0);
  EXPECT_EQ(r.cost, 0.0);
  ASSERT_EQ(r.path.points.size(), 2u);
  EXPECT_EQ(r.path.points[0].x, p.x);
  EXPECT_EQ(r.path.points[1].y, p.y);
  // still a real request: an unstandable or off-map place is refused as for any goal
  EXPECT_EQ(pl.plan({30, 5}, {30, 5}).status, PlanStatus::StartOffMap);
}

TEST(Planner, SeesNodesAddedAfterItWasMade) {
  World w(test::flat(), {5, 5});
  Graph g = w.built.graph;
  Planner pl(g, w.map, w.params);
  ASSERT_TRUE(pl.plan({5, 5}, {6, 6}).found());
  // invalidate every node: the planner must notice
  for (int i = 0; i < g.node_count(); ++i) g.set_state(i, NodeState::Invalid);
  EXPECT_EQ(pl.plan({5, 5}, {6, 6}).status, PlanStatus::StartNotOnGraph);
}

TEST(Planner, WorksInAProjectedFrameFarFromTheOrigin) {
  // the same sine hills, once at (0, 0) and once at UTM-like coordinates: same graph shape
  const ElevationMap local = test::sine_hills(0.4, 5.0, 12.0);
  ElevationMap utm(local.rows(), local.cols(), local.resolution(), 500000.0, 4100000.0 + local.rows() * local.resolution(),
                   local.heights());
  const Params p;
  const BuildResult a = GraphBuilder(local, p).build({2, 2});
  const BuildResult b = GraphBuilder(utm, p).build({500002, 4100002});
  ASSERT_EQ(a.status, BuildStatus::Ok);
  ASSERT_EQ(b.status, BuildStatus::Ok);
  EXPECT_NEAR(b.graph.node_count(), a.graph.node_count(), 0.05 * a.graph.node_count());
  Planner pa(a.graph, local, p), pb(b.graph, utm, p);
  const PlanResult ra = pa.plan({2, 2}, {10, 9}), rb = pb.plan({500002, 4100002}, {500010, 4100009});
  ASSERT_TRUE(ra.found() && rb.found()) << rb.message;
  EXPECT_NEAR(rb.metrics.length, ra.metrics.length, 0.05 * ra.metrics.length);
  EXPECT_NEAR(rb.metrics.normalised_risk, ra.metrics.normalised_risk, 0.3 * ra.metrics.normalised_risk + 0.01);
  EXPECT_NEAR(rb.path.points.back().x, 500010.0, 1e-6);
}
