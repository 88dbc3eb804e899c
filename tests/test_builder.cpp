#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <queue>

#include "terrains.hpp"
#include "trg/builder.hpp"

using namespace trg;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

BuildResult build(const ElevationMap& m, Point2 start, Params p = {}) {
  return GraphBuilder(m, p).build(start);
}

// Nodes reachable from `root` through edges (BFS).
std::vector<bool> reachable(const Graph& g, int root) {
  std::vector<bool> seen(g.node_count(), false);
  std::queue<int> q;
  q.push(root);
  seen[root] = true;
  while (!q.empty()) {
    const int u = q.front();
    q.pop();
    g.for_each_edge(u, [&](int, int v) {
      if (!seen[v]) {
        seen[v] = true;
        q.push(v);
      }
    });
  }
  return seen;
}
}  // namespace

TEST(Builder, FlatGroundIsCoveredWithZeroRiskEdges) {
  const Params p;
  const ElevationMap m = test::flat(10.0);
  const BuildResult r = build(m, {5.0, 5.0}, p);
  ASSERT_EQ(r.status, BuildStatus::Ok);
  const Graph& g = r.graph;
  // the standable area is [0.3, 9.7]^2 (the circle must be known): about 88 m^2, one node per
  // roughly 0.1-0.3 m^2 with r_robot = 0.3 merging
  EXPECT_GT(g.node_count(), 250);
  EXPECT_LT(g.node_count(), 1200);
  for (const Edge& e : g.edges()) {
    EXPECT_NEAR(e.w, 0.0, 1e-6);
    EXPECT_GT(e.d, p.r_robot);                 // merged samples never make short edges
    EXPECT_LE(e.d, p.r_exp + p.r_robot + 1e-9);  // r_exp, or a merge within r_robot of it
  }
  // nodes keep at least r_robot apart (case ii merges closer samples)
  for (int i = 0; i < g.node_count(); ++i)
    g.for_each_node_within({g.node(i).p.x, g.node(i).p.y}, p.r_robot - 1e-9, [&](int j, double) {
      EXPECT_EQ(i, j) << "nodes " << i << " and " << j << " are closer than r_robot";
    });
  // every node is valid (stable and reachable) and reachable from the root
  const auto seen = reachable(g, r.root);
  for (int i = 0; i < g.node_count(); ++i) {
    EXPECT_EQ(g.node(i).state, NodeState::Valid);
    EXPECT_TRUE(seen[i]);
  }
  // the wavefront reaches every part of the standable area: no 1 m x 1 m block is empty
  for (double x = 0.5; x < 9.0; x += 1.0)
    for (double y = 0.5; y < 9.0; y += 1.0)
      EXPECT_GE(g.nearest_node_within({x + 0.5, y + 0.5}, 0.75), 0) << "no node near " << x << "," << y;
}

TEST(Builder, SameSeedSameGraphOtherSeedOtherGraph) {
  const ElevationMap m = test::sine_hills(0.3, 6.0, 12.0);
  Params p;
  p.seed = 7;
  const BuildResult a = build(m, {6, 6}, p), b = build(m, {6, 6}, p);
  ASSERT_EQ(a.graph.node_count(), b.graph.node_count());
  ASSERT_EQ(a.graph.edge_count(), b.graph.edge_count());
  for (int i = 0; i < a.graph.node_count(); ++i) {
    EXPECT_EQ(a.graph.node(i).p.x, b.graph.node(i).p.x);
    EXPECT_EQ(a.graph.node(i).p.y, b.graph.node(i).p.y);
    EXPECT_EQ(a.graph.node(i).p.z, b.graph.node(i).p.z);
  }
  for (int e = 0; e < a.graph.edge_count(); ++e) {
    EXPECT_EQ(a.graph.edge(e).a, b.graph.edge(e).a);
    EXPECT_EQ(a.graph.edge(e).b, b.graph.edge(e).b);
    EXPECT_EQ(a.graph.edge(e).w, b.graph.edge(e).w);
  }
  p.seed = 8;
  const BuildResult c = build(m, {6, 6}, p);
  bool differs = c.graph.node_count() != a.graph.node_count();
  for (int i = 0; !differs && i < a.graph.node_count(); ++i) differs = a.graph.node(i).p.x != c.graph.node(i).p.x;
  EXPECT_TRUE(differs);
}

TEST(Builder, EveryEdgeSatisfiesTheFeasibilityConditionsAndStoresItsRisk) {
  ElevationMap m = test::sine_hills(0.5, 5.0, 12.0);
  test::add_noise(m, 0.02);
  const Params p;
  const BuildResult r = build(m, {6.2, 6.1}, p);
  const RiskModel rm(m, p);
  ASSERT_GT(r.graph.edge_count(), 100);
  for (const Edge& e : r.graph.edges()) {
    const EdgeEval ev = rm.evaluate_edge(r.graph.node(e.a).p, r.graph.node(e.b).p);
    ASSERT_TRUE(ev.feasible()) << to_string(ev.reject);
    EXPECT_NEAR(ev.w, e.w, 1e-12);
    EXPECT_NEAR(ev.d, e.d, 1e-12);
  }
  for (const Node& n : r.graph.nodes()) {
    const NodeEval ne = rm.evaluate_node({n.p.x, n.p.y});
    EXPECT_TRUE(ne.stable);
    EXPECT_DOUBLE_EQ(ne.z, n.p.z);
  }
}

TEST(Builder, StepHigherThanHmaxIsNeverCrossed) {
  const Params p;
  const ElevationMap m = test::step(p.h_max + 0.09);
  const BuildResult r = build(m, {2.0, 5.0}, p);
  ASSERT_GT(r.graph.node_count(), 100);
  for (const Node& n : r.graph.nodes()) EXPECT_LT(n.p.x, 5.0) << "a node on top of the step";
  // the paper's conditions alone (no step check) let the PCA plane tilt over the step and cross
  Params paper = p;
  paper.step_check = false;
  int crossed = 0;
  const BuildResult loose = build(m, {2.0, 5.0}, paper);
  for (const Node& n : loose.graph.nodes()) crossed += n.p.x > 5.0;
  EXPECT_GT(crossed, 0) << "documented in Params::step_check: expected the paper's conditions to cross";
  // a step below h_max is crossed
  const BuildResult low = build(test::step(p.h_max - 0.06), {2.0, 5.0}, p);
  int beyond = 0;
  for (const Node& n : low.graph.nodes()) beyond += n.p.x > 5.0;
  EXPECT_GT(beyond, 50);
}

TEST(Builder, SlopeSteeperThanTheEdgeLimitHasNoEdgesUpIt) {
  // flat ground (x < 4), a ramp steeper than atan(h_max / r_robot) (4 <= x < 6), a plateau
  const Params p;
  const double limit = std::atan(p.h_max / p.r_robot);
  const double t = std::tan(limit + 4 * kDeg);
  const ElevationMap m = test::make_map(10, 10, 0.05, [&](double x, double) {
    return x < 4 ? 0.0 : (x < 6 ? (x - 4) * t : 2 * t);
  });
  const BuildResult r = build(m, {2.0, 5.0}, p);
  ASSERT_GT(r.graph.node_count(), 50);
  // (nodes may creep onto the ramp along edges that cross it at a slant, as a robot would, but
  // no edge is steeper than the limit, and none runs straight up it)
  for (const Edge& e : r.graph.edges()) {
    const Point3 a = r.graph.node(e.a).p, b = r.graph.node(e.b).p;
    if (a.x > 4.1 && b.x > 4.1 && a.x < 5.9 && b.x < 5.9)
      EXPECT_GT(std::abs(a.y - b.y), 0.5 * std::abs(a.x - b.x)) << "an edge straight up the ramp";
  }
  for (const Edge& e : r.graph.edges()) {
    const Point3 a = r.graph.node(e.a).p, b = r.graph.node(e.b).p;
    EXPECT_LT(std::atan(std::abs(a.z - b.z) / std::hypot(a.x - b.x, a.y - b.y)), limit);
  }
  // the same ramp a little below the limit is climbed
  const double t2 = std::tan(limit - 6 * kDeg);
  const ElevationMap m2 = test::make_map(10, 10, 0.05, [&](double x, double) {
    return x < 4 ? 0.0 : (x < 6 ? (x - 4) * t2 : 2 * t2);
  });
  const BuildResult r2 = build(m2, {2.0, 5.0}, p);
  int plateau = 0;
  for (const Node& n : r2.graph.nodes()) plateau += n.p.x > 6.5;
  EXPECT_GT(plateau, 20);
}

TEST(Builder, WallSplitsTheMapAndAGapLetsTheGraphThrough) {
  const Params p;
  const BuildResult closed = build(test::wall(1.0), {2.0, 5.0}, p);
  for (const Node& n : closed.graph.nodes()) EXPECT_LT(n.p.x, 5.0);
  // a 2 m gap at y in [0, 2]: the graph flows round the wall's end
  const BuildResult open = build(test::wall(1.0, 5.0, 0.3, 10.0, 0.05, 2.0, 1e9), {2.0, 5.0}, p);
  int east = 0;
  for (const Node& n : open.graph.nodes()) east += n.p.x > 6.0;
  EXPECT_GT(east, 100);
}

TEST(Builder, ReportsWhyItCannotStart) {
  ElevationMap m = test::step(0.5);
  test::make_unknown(m, 0, 0, 2, 10);
  const GraphBuilder b(m, Params{});
  EXPECT_EQ(b.build({-1.0, 5.0}).status, BuildStatus::StartOffMap);
  EXPECT_EQ(b.build({5.0, 50.0}).status, BuildStatus::StartOffMap);
  EXPECT_EQ(b.build({1.0, 5.0}).status, BuildStatus::StartUnknown);
  EXPECT_EQ(b.build({5.0, 5.0}).status, BuildStatus::StartNotStandable);
  EXPECT_EQ(b.build({std::nan(""), 5.0}).status, BuildStatus::StartOffMap);
  EXPECT_EQ(b.build({3.5, 5.0}).status, BuildStatus::Ok);
}

TEST(Builder, MaxNodesBoundsTheGraph) {
  Params p;
  p.max_nodes = 40;
  const BuildResult r = build(test::flat(10.0), {5, 5}, p);
  EXPECT_EQ(r.graph.node_count(), 40);
  EXPECT_TRUE(r.stats.truncated);
}

// Graph arrays past 8 MB grow on huge pages (moved into a new, advised buffer): every node,
// edge and adjacency list is intact across those moves, and edge slots are still reused.
TEST(Graph, ArraysKeepEveryNodeAndEdgeWhenTheyGrowOntoHugePages) {
  const int side = 400;  // 160,000 nodes (6.4 MB), about 320,000 edges (10 MB)
  Graph g(0.0, 0.0, side, side, 1.0);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) g.add_node({x + 0.5, y + 0.5, 0.001 * x});
  const auto id = [&](int x, int y) { return y * side + x; };
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      if (x + 1 < side) g.add_edge(id(x, y), id(x + 1, y), 1.0 + x, 0.5 * y, 0.0f);
      if (y + 1 < side) g.add_edge(id(x, y), id(x, y + 1), 2.0 + y, 0.25 * x, 0.5f);
    }
  ASSERT_EQ(g.node_count(), side * side);
  ASSERT_EQ(g.live_edge_count(), 2 * side * (side - 1));
  long checked = 0;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const Node& n = g.node(id(x, y));
      ASSERT_EQ(n.p.x, x + 0.5);
      ASSERT_EQ(n.p.z, 0.001 * x);
      ASSERT_EQ(n.degree, (x > 0) + (x + 1 < side) + (y > 0) + (y + 1 < side));
      g.for_each_edge(id(x, y), [&](int e, int other) {
        const Edge& ed = g.edge(e);
        const int ox = other % side, oy = other / side;
        const int lx = std::min(x, ox), ly = std::min(y, oy);
        if (oy == y) {
          EXPECT_EQ(ed.d, 1.0 + lx);
          EXPECT_EQ(ed.w, 0.5 * y);
        } else {
          EXPECT_EQ(ed.d, 2.0 + ly);
          EXPECT_EQ(ed.w, 0.25 * x);
          EXPECT_EQ(ed.avoid, 0.5f);
        }
        ++checked;
      });
    }
  EXPECT_EQ(checked, 2L * g.live_edge_count());
  const int e = g.find_edge(id(7, 9), id(8, 9));
  ASSERT_GE(e, 0);
  g.remove_edge(e);
  EXPECT_EQ(g.add_edge(id(7, 9), id(8, 9), 3.0, 0.0), e) << "the removed slot is reused";
}
