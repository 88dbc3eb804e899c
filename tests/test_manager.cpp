#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <tuple>

#include "terrains.hpp"
#include "trg/manager.hpp"
#include "trg/navigator.hpp"

using namespace trg;

namespace {
// The square window of the true map around p, as a measurement aligned to its grid.

ElevationMap unknown_like(const ElevationMap& m) {
  return ElevationMap(m.rows(), m.cols(), m.resolution(), m.x_min(), m.y_max());
}

bool segment_crosses_x(const Point3& a, const Point3& b, double x) { return (a.x - x) * (b.x - x) < 0; }
}  // namespace

TEST(Manager, FromNothingTheGraphGrowsInsideTheWindowWithFrontiersAtItsEdge) {
  const ElevationMap truth = test::flat(20.0);
  GraphManager mgr(unknown_like(truth), Params{});
  EXPECT_EQ(mgr.graph().node_count(), 0);
  const UpdateStats st = mgr.update(test::window_of(truth, {5, 5}, 3.0), {5, 5});
  EXPECT_TRUE(st.rooted);
  EXPECT_GT(mgr.graph().node_count(), 60);
  const Box w = Box::around({5, 5}, 3.0);
  for (const Node& n : mgr.graph().nodes()) EXPECT_TRUE(w.contains({n.p.x, n.p.y}));
  const auto frontier = mgr.frontier_nodes();
  ASSERT_GT(frontier.size(), 10u);
  EXPECT_EQ(static_cast<int>(frontier.size()), st.frontier);
  for (int f : frontier) {
    const Point3 p = mgr.graph().node(f).p;
    const double from_robot = std::hypot(p.x - 5, p.y - 5);
    EXPECT_GT(from_robot, 1.5) << "a frontier node deep inside the window";
  }
  // the next window further east adds nodes there and moves the frontier
  int added = 0;  // the robot drives east, half a metre per update
  for (double x = 5.5; x <= 9.0; x += 0.5) added += mgr.update(test::window_of(truth, {x, 5}, 3.0), {x, 5}).nodes_added;
  EXPECT_GT(added, 30);
  double max_x = 0;
  for (const Node& n : mgr.graph().nodes()) max_x = std::max(max_x, n.p.x);
  EXPECT_GT(max_x, 10.5);
}

TEST(Manager, AWallSeenLaterInvalidatesNodesAndCutsEdges) {
  const ElevationMap prior = test::flat(12.0);
  const ElevationMap truth = test::wall(1.0, 6.0, 0.3, 12.0);
  GraphManager mgr(prior, Params{});
  ASSERT_EQ(mgr.build_from({2, 6}), BuildStatus::Ok);
  int crossing = 0;
  for (const Edge& e : mgr.graph().edges())
    crossing += e.alive && segment_crosses_x(mgr.graph().node(e.a).p, mgr.graph().node(e.b).p, 6.0);
  ASSERT_GT(crossing, 10);
  const UpdateStats st = mgr.update(test::window_of(truth, {5, 6}, 3.0), {5, 6});
  EXPECT_GT(st.invalidated, 5);
  EXPECT_GT(st.edges_removed, 10);
  const Graph& g = mgr.graph();
  for (const Edge& e : g.edges()) {
    if (!e.alive) continue;
    const Point3 a = g.node(e.a).p, b = g.node(e.b).p;
    const bool in_window = std::abs(a.y - 6) < 2.5 && std::abs(b.y - 6) < 2.5;
    if (in_window) EXPECT_FALSE(segment_crosses_x(a, b, 6.0)) << "an edge still crosses the seen wall";
  }
  for (int i = 0; i < g.node_count(); ++i) {
    const Point3 p = g.node(i).p;
    if (std::abs(p.x - 6) < 0.3 && std::abs(p.y - 6) < 2.5) EXPECT_EQ(g.node(i).state, NodeState::Invalid);
  }
}

TEST(Manager, AnUpdateFarAwayLeavesTheRestOfTheGraphUnchanged) {
  ElevationMap prior = test::sine_hills(0.3, 6.0, 20.0);
  GraphManager mgr(prior, Params{});
  ASSERT_EQ(mgr.build_from({10, 10}), BuildStatus::Ok);
  using Key = std::tuple<int, int>;
  const auto snapshot = [&](const Box& outside_of) {
    std::map<int, std::tuple<double, double, double, NodeState>> nodes;
    std::map<Key, std::pair<double, double>> edges;
    const Graph& g = mgr.graph();
    for (int i = 0; i < g.node_count(); ++i) {
      const Point3 p = g.node(i).p;
      if (!outside_of.contains({p.x, p.y})) nodes[i] = {p.x, p.y, p.z, g.node(i).state};
    }
    for (const Edge& e : g.edges()) {
      if (!e.alive) continue;
      const Point3 a = g.node(e.a).p, b = g.node(e.b).p;
      if (!outside_of.contains({a.x, a.y}) && !outside_of.contains({b.x, b.y}))
        edges[{std::min(e.a, e.b), std::max(e.a, e.b)}] = {e.d, e.w};
    }
    return std::make_pair(nodes, edges);
  };
  const ElevationMap prior_window = test::window_of(prior, {3, 3}, 2.5);
  const Box window{prior_window.x_min(), prior_window.y_min(), prior_window.x_max(), prior_window.y_max()};
  // the window and the ring just outside it, where circles and ellipses reach into the window
  const double reach = Params{}.r_exp + Params{}.r_robot;
  const Box touched{window.x0 - reach, window.y0 - reach, window.x1 + reach, window.y1 + reach};
  const auto before = snapshot(touched);
  // the truth differs inside the window: a mound the prior did not have
  ElevationMap truth = prior;
  for (int r = 0; r < truth.rows(); ++r)
    for (int c = 0; c < truth.cols(); ++c) {
      const Point2 p = truth.center_of({r, c});
      truth.at(r, c) += static_cast<float>(0.5 * std::exp(-((p.x - 3) * (p.x - 3) + (p.y - 3) * (p.y - 3)) / 0.5));
    }
  const Box seen = mgr.integrate(test::window_of(truth, {3, 3}, 2.5));
  EXPECT_DOUBLE_EQ(seen.x1, window.x1);
  const UpdateStats st = mgr.update({3, 3}, seen);
  EXPECT_GT(st.local_nodes, 30);
  EXPECT_GT(st.invalidated + st.edges_removed, 0);
  const auto after = snapshot(touched);
  EXPECT_EQ(before.first.size(), after.first.size());
  for (const auto& [i, v] : before.first)
    EXPECT_TRUE(after.first.count(i) && after.first.at(i) == v)
        << "node " << i << " at " << std::get<0>(v) << "," << std::get<1>(v) << " state " << static_cast<int>(std::get<3>(v))
        << " -> " << (after.first.count(i) ? static_cast<int>(std::get<3>(after.first.at(i))) : -1);
  EXPECT_EQ(before.second.size(), after.second.size());
  for (const auto& [k, v] : before.second)
    EXPECT_TRUE(after.second.count(k) && after.second.at(k) == v) << "edge " << std::get<0>(k) << "-" << std::get<1>(k);
}

TEST(Navigator, PlansThroughSubGoalsOnFrontierNodesUntilTheGoalIsKnown) {
  const ElevationMap truth = test::sine_hills(0.2, 8.0, 24.0);
  const Params p;
  GraphManager mgr(unknown_like(truth), p);
  Navigator nav(mgr, p);
  Point2 robot{3, 12};
  const Point2 goal{21, 13};
  nav.set_goal(goal);
  int subgoals = 0;
  bool reached_plan = false;
  for (int it = 0; it < 40 && !reached_plan; ++it) {
    mgr.update(test::window_of(truth, robot, 4.0), robot);
    nav.step(robot);
    const NavPlan& cur = nav.current();
    ASSERT_TRUE(cur.plan.found()) << "iteration " << it << ": " << cur.plan.message;
    if (cur.to_subgoal) {
      ++subgoals;
      EXPECT_EQ(mgr.graph().node(cur.subgoal_node).state, NodeState::Frontier);
      EXPECT_LT(std::hypot(cur.target.x - goal.x, cur.target.y - goal.y), std::hypot(robot.x - goal.x, robot.y - goal.y))
          << "a sub-goal should bring the robot closer to the goal";
    } else {
      reached_plan = true;
      EXPECT_NEAR(cur.plan.path.points.back().x, goal.x, 1e-9);
    }
    // drive: teleport a few metres along the path
    const auto& pts = cur.plan.path.points;
    double walked = 0;
    for (std::size_t k = 1; k < pts.size() && walked < 2.5; ++k) {
      walked += std::hypot(pts[k].x - pts[k - 1].x, pts[k].y - pts[k - 1].y);
      robot = {pts[k].x, pts[k].y};
    }
  }
  EXPECT_TRUE(reached_plan);
  EXPECT_GE(subgoals, 2);
}

TEST(Navigator, ReplansWhenTheWallInvalidatesThePath) {
  const ElevationMap prior = test::flat(14.0);
  const ElevationMap truth = test::wall(1.0, 7.0, 0.3, 14.0, 0.05, 3.0, 1e9);  // gap at y < 3
  const Params p;
  GraphManager mgr(prior, p);
  ASSERT_EQ(mgr.build_from({2, 8}), BuildStatus::Ok);
  Navigator nav(mgr, p);
  nav.set_goal({12, 8});
  ASSERT_EQ(nav.step({2, 8}), ReplanReason::NewGoal);
  ASSERT_TRUE(nav.current().plan.found());
  EXPECT_EQ(nav.step({2, 8}), std::nullopt);  // nothing changed: the path stands
  // the robot comes close and sees the wall
  mgr.update(test::window_of(truth, {5, 7}, 7.0), {5, 8});  // a window that holds the whole wall
  EXPECT_EQ(nav.step({5, 8}), ReplanReason::PathInvalidated);
  const NavPlan& cur = nav.current();
  ASSERT_TRUE(cur.plan.found()) << cur.plan.message;
  for (std::size_t k = 1; k < cur.plan.path.points.size(); ++k) {
    const Point3 a = cur.plan.path.points[k - 1], b = cur.plan.path.points[k];
    if (segment_crosses_x(a, b, 7.0)) EXPECT_LT(std::max(a.y, b.y), 3.0) << "the new path crosses the seen wall";
  }
}

TEST(Navigator, GoalToleranceAndNoGoal) {
  const ElevationMap m = test::flat(6.0);
  Params p;
  p.goal_tolerance = 0.4;
  GraphManager mgr(m, p);
  Navigator nav(mgr, p);
  EXPECT_EQ(nav.step({1, 1}), std::nullopt);
  EXPECT_FALSE(nav.goal_reached({1, 1}));
  nav.set_goal({3, 3});
  EXPECT_TRUE(nav.goal_reached({3.2, 3.2}));
  EXPECT_FALSE(nav.goal_reached({3.3, 3.3}));
}

TEST(Manager, WithTheWholeMapKnownNothingIsAFrontier) {
  // a full prior: the graph already covers what can be covered; nodes at the map border or
  // facing the wall must not become frontiers (they would lure the robot as sub-goals)
  const ElevationMap m = test::wall(1.0, 6.0, 0.3, 12.0, 0.05, 4.0, 1e9);
  GraphManager mgr(m, Params{});
  ASSERT_EQ(mgr.build_from({2, 6}), BuildStatus::Ok);
  for (const Point2 robot : {Point2{2, 2}, Point2{5, 6}, Point2{10, 10}}) {
    const UpdateStats st = mgr.update(test::window_of(m, robot, 4.0), robot);
    EXPECT_EQ(st.frontier, 0) << "robot at " << robot.x << "," << robot.y;
    EXPECT_EQ(st.invalidated, 0);
  }
  EXPECT_TRUE(mgr.frontier_nodes().empty());
}

TEST(Manager, APlannerMadeBeforeTheGraphIsReplacedPlansOnTheNewGraph) {
  // Planners cache a compact copy of graph() keyed by its revision; a graph that replaces the
  // old one in place (build_from again, adopt) must not be mistaken for the cached one, even
  // when both happen to have the same revision count.
  const ElevationMap m = test::flat(10.0, 0.05);
  Params p;
  GraphManager mgr(m, p);
  ASSERT_EQ(mgr.build_from({2, 2}), BuildStatus::Ok);
  Planner planner(mgr.graph(), mgr.map(), p);
  ASSERT_TRUE(planner.plan({2, 2}, {8, 8}).found());
  const std::uint64_t before = mgr.graph().revision();
  Graph other = GraphBuilder(m, p).build({5, 5}).graph;  // another graph
  mgr.adopt(other);
  EXPECT_GT(mgr.graph().revision(), before);
  const PlanResult r = planner.plan({5, 5}, {9, 1});
  ASSERT_TRUE(r.found()) << r.message;
  for (int id : r.path.node_ids) ASSERT_LT(id, mgr.graph().node_count());
  ASSERT_EQ(mgr.build_from({2, 2}), BuildStatus::Ok);  // the same build again: same revision count
  EXPECT_TRUE(planner.plan({2, 2}, {8, 8}).found());
}

// An edge with both ends just outside the window whose ellipse reaches into it sees the wall
// the window has just measured: it is re-checked and removed (the paper re-checks edges between
// local nodes only, which left such an edge across the wall).
TEST(Manager, AnEdgeReachingIntoTheWindowIsRecheckedToo) {
  const ElevationMap prior = test::flat(12.0, 0.05);
  const ElevationMap truth = test::wall(1.0, 6.0, 0.3, 12.0, 0.05);
  Params params;
  GraphManager mgr(prior, params);
  ASSERT_EQ(mgr.build_from({2, 6}), BuildStatus::Ok);
  // a window whose top edge is at y = 6, across the wall: edges crossing x = 6 just above it
  // have both ends outside the window but their ellipses inside it
  const ElevationMap local = test::window_of(truth, {6, 4}, 2.0);
  mgr.update(local, {6, 4});
  // every live edge is feasible on the terrain as the manager knows it now
  const Graph& g = mgr.graph();
  const RiskModel known(mgr.map(), params);
  int near_window = 0;
  for (const Edge& e : g.edges()) {
    if (!e.alive) continue;
    const Point3 a = g.node(e.a).p, b = g.node(e.b).p;
    if (std::max(a.y, b.y) < local.y_max() || std::min(a.y, b.y) > local.y_max() + 1.0) continue;
    ++near_window;
    EXPECT_TRUE(known.evaluate_edge(a, b).feasible())
        << "edge (" << a.x << ", " << a.y << ") - (" << b.x << ", " << b.y << ") crosses what the window saw";
  }
  EXPECT_GT(near_window, 20);
}
