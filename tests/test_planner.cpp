#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "terrains.hpp"
#include "trg/builder.hpp"
#include "trg/manager.hpp"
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

// ---- the search graph patched from the graph's change journal --------------------------------

TEST(GraphJournal, NamesTheNodesAChangeTouchedAndSaysWhenItNoLongerReachesBack) {
  Graph g(0, 0, 10, 10, 1.0);
  const int a = g.add_node({1, 1, 0}), b = g.add_node({2, 1, 0}), c = g.add_node({3, 1, 0});
  g.add_edge(a, b, 1.0, 0.1);
  g.add_edge(b, c, 1.0, 0.1);
  const std::uint64_t r0 = g.revision();
  std::vector<int> out;
  ASSERT_TRUE(g.changed_since(r0, out));
  EXPECT_TRUE(out.empty());
  g.set_height(a, 0.5);
  ASSERT_TRUE(g.changed_since(r0, out));
  EXPECT_EQ(out, std::vector<int>{a});
  out.clear();
  const std::uint64_t r1 = g.revision();
  g.set_state(b, NodeState::Frontier);  // still usable: nothing for a search to redo
  ASSERT_TRUE(g.changed_since(r1, out));
  EXPECT_TRUE(out.empty());
  g.set_state(b, NodeState::Invalid);  // b and both its neighbours
  ASSERT_TRUE(g.changed_since(r1, out));
  std::sort(out.begin(), out.end());
  EXPECT_EQ(out, (std::vector<int>{a, b, c}));
  // many changes: the journal keeps the recent ones and refuses to answer for older revisions
  for (int k = 0; k < 20000; ++k) g.set_height(c, k * 1e-3);
  out.clear();
  EXPECT_FALSE(g.changed_since(r0, out));
  EXPECT_TRUE(g.changed_since(g.revision() - 10, out));
  EXPECT_EQ(out.size(), 10u);
  // a graph that replaces another in place starts a new history
  const std::uint64_t lineage = g.lineage();
  g.advance_revision_past(g.revision());
  EXPECT_NE(g.lineage(), lineage);
  EXPECT_FALSE(g.changed_since(g.revision() - 1, out));
}

// A planner that lives through a robot's updates (walls appear, nodes turn invalid, the graph
// grows) patches its search graph; a planner made fresh on the same graph gives exactly the
// same answers after every update, on many seeds.
TEST(Planner, PatchedSearchGraphGivesTheFreshPlannersPaths) {
  int patched_versions = 0, compared = 0, found = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(1.0, 19.0);
    ElevationMap truth = test::sine_hills(0.3, 7.0, 20.0, 0.1);
    ElevationMap prior = truth;
    // walls the prior does not have
    for (int w = 0; w < 4; ++w) {
      const double x0 = u(rng), y0 = u(rng), len = 3.0 + 2.0 * (seed % 3);
      const bool along_x = rng() & 1;
      for (int r = 0; r < truth.rows(); ++r)
        for (int c = 0; c < truth.cols(); ++c) {
          const Point2 p = truth.center_of({r, c});
          const bool on = along_x ? (std::abs(p.y - y0) < 0.15 && p.x > x0 && p.x < x0 + len)
                                  : (std::abs(p.x - x0) < 0.15 && p.y > y0 && p.y < y0 + len);
          if (on) truth.at(r, c) += 0.8f;
        }
    }
    // half the prior unknown, so that updates also grow the graph
    if (seed % 2 == 0) test::make_unknown(prior, 10.0, 0.0, 20.0, 20.0);
    Params params;
    params.seed = seed;
    GraphManager mgr(prior, params);
    ASSERT_EQ(mgr.build_from({3, 10}), BuildStatus::Ok);
    const Planner live(mgr.graph(), mgr.map(), params);
    for (int step = 0; step < 12; ++step) {
      const Point2 robot{u(rng), u(rng)};
      mgr.update(test::window_of(truth, robot, 2.5 + (step % 3)), robot);
      const Planner fresh(mgr.graph(), mgr.map(), params);
      for (int k = 0; k < 4; ++k) {
        const Point2 a{u(rng), u(rng)}, b{u(rng), u(rng)};
        const double gamma = (k % 2) ? 3.0 : 10.0;
        const PlanResult p = live.plan(a, b, gamma), f = fresh.plan(a, b, gamma);
        ASSERT_EQ(p.status, f.status) << "seed " << seed << " step " << step;
        EXPECT_EQ(p.path.node_ids, f.path.node_ids);
        EXPECT_EQ(p.path.segment_w, f.path.segment_w);
        EXPECT_EQ(p.cost, f.cost);
        EXPECT_EQ(p.expanded, f.expanded);
        ++compared;
        found += p.found();
      }
      patched_versions = std::max<int>(patched_versions, static_cast<int>(live.info().patches));
    }
  }
  EXPECT_GT(patched_versions, 5) << "the live planner should have patched, not rebuilt";
  EXPECT_EQ(compared, 6 * 12 * 4);
  EXPECT_GT(found, compared / 2);
}

// ALT lower bounds: the same optimal cost as plain A* on random queries, with fewer expansions,
// also after graph changes that the landmarks were not made for (walls, regrowth, new nodes).
TEST(Planner, LandmarksKeepTheOptimalCostAndExpandFewerNodesAlsoAfterChanges) {
  ElevationMap truth = test::sine_hills(0.35, 6.0, 30.0, 0.1);
  test::add_noise(truth, 0.01, 5);
  ElevationMap prior = truth;
  test::make_unknown(prior, 22.0, 0.0, 30.0, 30.0);  // the east part is seen later
  for (int r = 0; r < truth.rows(); ++r)                // walls the prior lacks
    for (int c = 0; c < truth.cols(); ++c) {
      const Point2 p = truth.center_of({r, c});
      if ((std::abs(p.x - 12.0) < 0.15 && p.y > 6.0 && p.y < 24.0) || (std::abs(p.y - 15.0) < 0.15 && p.x > 16.0 && p.x < 27.0))
        truth.at(r, c) += 1.0f;
    }
  Params params;
  GraphManager mgr(prior, params);
  ASSERT_EQ(mgr.build_from({3, 15}), BuildStatus::Ok);
  const Planner with_alt(mgr.graph(), mgr.map(), params);
  with_alt.prepare_landmarks(8);
  ASSERT_EQ(with_alt.info().landmarks, 8);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(1.0, 29.0);
  const double gammas[] = {0.0, 1.0, 3.0, 10.0};
  long plain_expanded = 0, alt_expanded = 0;
  int found = 0;
  const auto compare = [&](const char* when, int queries) {
    const Planner plain(mgr.graph(), mgr.map(), params);
    for (int k = 0; k < queries; ++k) {
      const Point2 a{u(rng), u(rng)}, b{u(rng), u(rng)};
      const double gamma = gammas[k % 4];
      const PlanResult p = plain.plan(a, b, gamma), x = with_alt.plan(a, b, gamma);
      ASSERT_EQ(p.status, x.status) << when << " query " << k;
      if (!p.found()) continue;
      ++found;
      EXPECT_NEAR(x.cost, p.cost, 1e-9 * p.cost) << when << " query " << k << " Gamma " << gamma;
      plain_expanded += p.expanded;
      alt_expanded += x.expanded;
    }
  };
  compare("before any change", 120);
  const long plain_before = plain_expanded, alt_before = alt_expanded;
  EXPECT_LT(alt_before, plain_before * 0.7) << "landmarks should save expansions";
  // the robot drives east along the walls: invalidations, new nodes in the unknown part
  for (double x = 4.0; x <= 27.0; x += 3.0) {
    mgr.update(test::window_of(truth, {x, 15.0}, 4.0), {x, 15.0});
    compare("after an update", 12);
  }
  const PlannerInfo info = with_alt.info();
  EXPECT_EQ(info.landmarks, 8);
  EXPECT_GT(info.changed_regions, 0);
  EXPECT_GT(found, 80);
  std::printf("[ ALT ] expansions before changes: plain %ld, ALT %ld (%.1fx fewer); after: plain %ld, ALT %ld\n", plain_before,
              alt_before, static_cast<double>(plain_before) / alt_before, plain_expanded - plain_before, alt_expanded - alt_before);
}

// The landmark table is indexed by the search graph's slots; making the search graph whole
// (compact(), or a large change) numbers the slots anew, and the table follows its nodes: the
// same bounds, so the same expansions, before and after, and still the optimal cost after
// changes made before the compaction (their slots were appended: no row, the changed regions'
// bound instead).
TEST(Planner, LandmarksFollowTheSlotsWhenTheSearchGraphIsMadeWhole) {
  ElevationMap truth = test::sine_hills(0.35, 6.0, 30.0, 0.1);
  test::add_noise(truth, 0.01, 7);
  ElevationMap prior = truth;
  test::make_unknown(prior, 20.0, 0.0, 30.0, 30.0);
  Params params;
  GraphManager mgr(prior, params);
  ASSERT_EQ(mgr.build_from({3, 15}), BuildStatus::Ok);
  const Planner alt(mgr.graph(), mgr.map(), params);
  alt.prepare_landmarks(8);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(1.0, 19.0);
  std::vector<std::pair<Point2, Point2>> queries;
  for (int k = 0; k < 40; ++k) queries.push_back({{u(rng), u(rng)}, {u(rng), u(rng)}});
  const auto run = [&] {
    std::vector<PlanResult> out;
    for (const auto& [a, b] : queries) out.push_back(alt.plan(a, b));
    return out;
  };
  const std::vector<PlanResult> before = run();
  const PlannerInfo info_before = alt.info();
  alt.compact();
  const PlannerInfo info_after = alt.info();
  EXPECT_EQ(info_after.landmarks, 8) << "the landmarks were dropped by the compaction";
  EXPECT_EQ(info_after.patches, 0u);
  EXPECT_EQ(info_after.slots, info_before.slots);
  const std::vector<PlanResult> after = run();
  int found = 0;
  for (std::size_t k = 0; k < queries.size(); ++k) {
    ASSERT_EQ(before[k].status, after[k].status) << "query " << k;
    if (!before[k].found()) continue;
    ++found;
    EXPECT_EQ(before[k].cost, after[k].cost) << "query " << k;
    EXPECT_EQ(before[k].expanded, after[k].expanded) << "query " << k << ": other bounds after the compaction";
    EXPECT_EQ(before[k].path.node_ids, after[k].path.node_ids) << "query " << k;
  }
  EXPECT_GT(found, 20);
  // changes (new nodes in the east, slots appended), then a compaction: optimal still
  for (double x = 16.0; x <= 26.0; x += 2.5) mgr.update(test::window_of(truth, {x, 15.0}, 4.0), {x, 15.0});
  ASSERT_GT(alt.info().appended_slots, 0);
  alt.compact();
  EXPECT_EQ(alt.info().landmarks, 8);
  EXPECT_GT(alt.info().changed_regions, 0);
  const Planner plain(mgr.graph(), mgr.map(), params);
  std::uniform_real_distribution<double> w(1.0, 29.0);
  int compared = 0;
  for (int k = 0; k < 60; ++k) {
    const Point2 a{w(rng), w(rng)}, b{w(rng), w(rng)};
    const PlanResult p = plain.plan(a, b), x = alt.plan(a, b);
    ASSERT_EQ(p.status, x.status) << "query " << k;
    if (!p.found()) continue;
    ++compared;
    EXPECT_NEAR(x.cost, p.cost, 1e-9 * p.cost) << "query " << k;
  }
  EXPECT_GT(compared, 30);
}

// The landmarks' bound for a Gamma below theirs is scaled by the least ratio of an edge's two
// costs, (1 + Gamma w) / (1 + Gamma_L w): with w <= 1 (eq. 4) that is (1 + Gamma) / (1 +
// Gamma_L), but a graph from a file or a caller may hold larger weights, and then that scale
// overestimates (attack pass: a short route of w = 5 against a long one of w = 0, Gamma 0: cost
// 15 with landmarks, 10 without).
TEST(Planner, LandmarksStayLowerBoundsOnGraphsWithRiskWeightsAboveOne) {
  const ElevationMap map = test::flat(12.0, 0.05);
  Graph g(map.x_min(), map.y_min(), map.x_max(), map.y_max(), 0.6);
  const auto chain = [&](int from, Point2 a, Point2 b, double w, int to) {
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    const int steps = static_cast<int>(std::round(len / 0.5));
    int prev = from;
    for (int k = 1; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      const int n = (k == steps && to >= 0) ? to : g.add_node({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), 0.0});
      g.add_edge(prev, n, len / steps, w);
      prev = n;
    }
    return prev;
  };
  const int s = g.add_node({1.0, 3.0, 0.0}), t = g.add_node({11.0, 3.0, 0.0});
  chain(s, {1.0, 3.0}, {11.0, 3.0}, 5.0, t);  // short and risky: w = 5
  const int c1 = chain(s, {1.0, 3.0}, {1.0, 5.5}, 0.0, -1);
  const int c2 = chain(c1, {1.0, 5.5}, {11.0, 5.5}, 0.0, -1);
  chain(c2, {11.0, 5.5}, {11.0, 3.0}, 0.0, t);  // long and flat
  const Graph graph = Graph::from_data(g.data());  // as a graph file gives it
  const Params params;                              // safety_factor 3: the landmarks' Gamma
  const Planner plain(graph, map, params), alt(graph, map, params);
  alt.prepare_landmarks(8);
  ASSERT_EQ(alt.info().landmarks, 8);
  for (const double gamma : {0.0, 0.1, 0.5, 3.0, 10.0}) {
    const PlanResult p = plain.plan({1.0, 3.0}, {11.0, 3.0}, gamma), x = alt.plan({1.0, 3.0}, {11.0, 3.0}, gamma);
    ASSERT_TRUE(p.found());
    ASSERT_TRUE(x.found());
    EXPECT_NEAR(x.cost, p.cost, 1e-9 * p.cost) << "Gamma " << gamma;
  }
}

// prepare_landmarks takes this planner's snapshots only (attack pass: a table from another
// planner's newer snapshot was installed on a planner whose search graph had not seen that
// revision, and its changes were never counted as changed regions: 10 of 20 seeds planned
// paths costlier than the optimum, reported as found).
TEST(Planner, LandmarksRefuseAnotherPlannersSnapshot) {
  ElevationMap map = test::sine_hills(0.3, 6.0, 20.0, 0.1);
  Params params;
  GraphManager mgr(map, params);
  ASSERT_EQ(mgr.build_from({3, 10}), BuildStatus::Ok);
  const Planner a(mgr.graph(), mgr.map(), params), b(mgr.graph(), mgr.map(), params);
  EXPECT_THROW(a.prepare_landmarks(b.snapshot(), 4), std::invalid_argument);
  EXPECT_THROW(a.prepare_landmarks(Planner::Snapshot{}, 4), std::invalid_argument);
  EXPECT_EQ(a.info().landmarks, 0);
  a.prepare_landmarks(a.snapshot(), 4);
  EXPECT_EQ(a.info().landmarks, 4);
}
