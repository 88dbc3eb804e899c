// The planning service under concurrent use: one thread updates the graph from moving local
// windows (a wall appears), two threads plan all the while. Run under ThreadSanitizer in CI.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include "service/service.hpp"
#include "service/workers.hpp"
#include "trg/builder.hpp"
#include "terrains.hpp"

using namespace trg;

namespace {
}  // namespace

TEST(PlanningService, ConcurrentPlansDuringUpdatesSeeConsistentGraphs) {
  const ElevationMap prior = test::sine_hills(0.2, 6.0, 16.0, 0.1);
  ElevationMap truth = prior;
  for (int r = 0; r < truth.rows(); ++r)
    for (int c = 0; c < truth.cols(); ++c) {
      const Point2 p = truth.center_of({r, c});
      if (std::abs(p.x - 9.0) < 0.2 && p.y > 4.0) truth.at(r, c) += 1.0f;  // the unseen wall
    }
  Params params;
  service::PlanningService svc(prior, params);
  ASSERT_EQ(svc.build_from({2, 8}), BuildStatus::Ok);
  const int nodes_at_start = svc.info().nodes;

  // Each thread does a fixed amount of work (no timing in the assertions): two planners, 40
  // requests each, while the updater runs 41 window updates with a short pause (5 Hz in life).
  std::atomic<int> plans{0}, found{0}, inconsistent{0};
  const auto planner_thread = [&](double goal_y) {
    for (int k = 0; k < 40; ++k) {
      const PlanResult r = svc.plan({2, 8}, {14, goal_y}, 3.0);
      ++plans;
      if (!r.found()) continue;
      ++found;
      // a path from one graph: its cost is the eq. 7 sum over its own segments
      double cost = 0;
      for (std::size_t i = 1; i < r.path.points.size(); ++i) {
        const Point3 a = r.path.points[i - 1], b = r.path.points[i];
        const double d = std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
        cost += d * (3.0 * r.path.segment_w[i - 1] + 1.0);
      }
      if (std::abs(cost - r.cost) > 1e-6) ++inconsistent;
    }
  };
  std::thread p1(planner_thread, 8.0), p2(planner_thread, 12.0);
  int updates = 0;
  for (double x = 2.0; x <= 12.0; x += 0.25, ++updates) {
    svc.update(test::window_of(truth, {x, 8.0}, 4.0), {x, 8.0});
    const service::GraphInfo gi = svc.info();
    EXPECT_GE(gi.nodes, nodes_at_start);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  p1.join();
  p2.join();
  EXPECT_EQ(updates, 41);
  EXPECT_EQ(plans.load(), 80);
  EXPECT_GT(found.load(), 0);
  EXPECT_EQ(inconsistent.load(), 0);
  // after the wall is seen, no path crosses it
  const PlanResult r = svc.plan({2, 8}, {14, 8}, 3.0);
  ASSERT_TRUE(r.found()) << r.message;
  for (std::size_t k = 1; k < r.path.points.size(); ++k) {
    const Point3 a = r.path.points[k - 1], b = r.path.points[k];
    if ((a.x - 9.0) * (b.x - 9.0) < 0) EXPECT_LT(std::max(a.y, b.y), 4.0);
  }
}

TEST(PlanningService, NavigateReplansWhenTheWallAppears) {
  const ElevationMap prior = test::flat(16.0, 0.1);
  const ElevationMap truth = test::wall(1.0, 8.0, 0.4, 16.0, 0.1, 4.0, 1e9);
  Params params;
  service::PlanningService svc(prior, params);
  ASSERT_EQ(svc.build_from({2, 8}), BuildStatus::Ok);
  svc.set_goal({14, 8});
  std::optional<ReplanReason> why;
  ASSERT_TRUE(svc.navigate({2, 8}, &why).plan.found());
  EXPECT_EQ(why, ReplanReason::NewGoal);
  svc.update(test::window_of(truth, {6, 8}, 8.0), {6, 8});
  const NavPlan np = svc.navigate({6, 8}, &why);
  EXPECT_EQ(why, ReplanReason::PathInvalidated);
  EXPECT_TRUE(np.plan.found());
}

// One Planner shared by several threads (the Python module and the service hand out one): every
// query gets its own search state, so the answers are exactly the ones a lone thread gets.
TEST(Planner, SharedByFourThreadsGivesTheSerialAnswers) {
  ElevationMap map = test::sine_hills(0.25, 5.0, 16.0, 0.1);
  test::add_noise(map, 0.01, 3);
  Params params;
  const BuildResult built = GraphBuilder(map, params).build({2, 2});
  ASSERT_EQ(built.status, BuildStatus::Ok);
  const Planner planner(built.graph, map, params);
  struct Query {
    Point2 start, goal;
    double gamma;
  };
  std::vector<Query> queries;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(1.0, 15.0);
  const double gammas[] = {0.0, 1.0, 3.0, 10.0};
  for (int k = 0; k < 48; ++k) queries.push_back({{u(rng), u(rng)}, {u(rng), u(rng)}, gammas[k % 4]});
  std::vector<PlanResult> serial;
  for (const Query& q : queries) serial.push_back(planner.plan(q.start, q.goal, q.gamma));
  int found = 0;
  for (const PlanResult& r : serial) found += r.found();
  ASSERT_GT(found, 20);

  std::vector<std::vector<PlanResult>> got(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      // each thread walks the queries from a different place, several times over
      for (int rep = 0; rep < 3; ++rep)
        for (std::size_t k = 0; k < queries.size(); ++k) {
          const Query& q = queries[(k + 12 * t) % queries.size()];
          got[t].push_back(planner.plan(q.start, q.goal, q.gamma));
        }
    });
  for (std::thread& th : threads) th.join();
  for (int t = 0; t < 4; ++t)
    for (std::size_t k = 0; k < got[t].size(); ++k) {
      const PlanResult& a = got[t][k];
      const PlanResult& b = serial[(k % queries.size() + 12 * t) % queries.size()];
      ASSERT_EQ(a.status, b.status);
      EXPECT_EQ(a.path.node_ids, b.path.node_ids);
      EXPECT_EQ(a.cost, b.cost);
      EXPECT_EQ(a.expanded, b.expanded);
    }
}

// A graph change while nobody plans: the next plan of the shared planner uses the new graph.
TEST(Planner, SharedPlannerFollowsTheGraphsRevision) {
  const ElevationMap prior = test::flat(12.0, 0.1);
  const ElevationMap truth = test::wall(1.0, 6.0, 0.4, 12.0, 0.1, 3.0, 1e9);
  Params params;
  service::PlanningService svc(prior, params);
  ASSERT_EQ(svc.build_from({2, 6}), BuildStatus::Ok);
  const PlanResult before = svc.plan({2, 6}, {10, 6}, 3.0);
  ASSERT_TRUE(before.found());
  svc.update(test::window_of(truth, {6, 6}, 6.0), {6, 6});
  const PlanResult after = svc.plan({2, 6}, {10, 6}, 3.0);
  ASSERT_TRUE(after.found()) << after.message;
  EXPECT_GT(after.metrics.length, before.metrics.length + 0.5);  // round the wall now
  for (std::size_t k = 1; k < after.path.points.size(); ++k) {
    const Point3 a = after.path.points[k - 1], b = after.path.points[k];
    if ((a.x - 6.0) * (b.x - 6.0) < 0) EXPECT_LT(std::max(a.y, b.y), 3.0);
  }
}

// The service keeps landmarks in a thread of its own while a robot updates the graph and
// others plan: plans keep the optimal cost a plain planner finds on the same graph.
TEST(PlanningService, LandmarksKeptInTheBackgroundLeavePlansOptimal) {
  const ElevationMap prior = test::sine_hills(0.3, 6.0, 20.0, 0.1);
  ElevationMap truth = prior;
  for (int r = 0; r < truth.rows(); ++r)
    for (int c = 0; c < truth.cols(); ++c) {
      const Point2 p = truth.center_of({r, c});
      if (std::abs(p.x - 10.0) < 0.2 && p.y > 5.0) truth.at(r, c) += 1.0f;
    }
  Params params;
  service::PlanningService svc(prior, params);
  ASSERT_EQ(svc.build_from({2, 10}), BuildStatus::Ok);
  svc.keep_landmarks(6);
  for (int k = 0; k < 200 && svc.planner_info().landmarks == 0; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(svc.planner_info().landmarks, 6);
  std::atomic<bool> done{false};
  std::atomic<int> plans{0};
  std::thread planner_thread([&] {
    while (!done) {
      svc.plan({2, 10}, {18, 12}, 3.0);
      ++plans;
    }
  });
  for (double x = 3.0; x <= 17.0; x += 1.0) {
    svc.update(test::window_of(truth, {x, 10.0}, 3.0), {x, 10.0});
    // against a plain planner on the same graph, under the service's lock
    const PlanResult alt = svc.plan({2, 10}, {18, 12}, 3.0);
    const PlanResult plain = svc.with_manager([](const GraphManager& m) {
      return Planner(m.graph(), m.map(), Params{}).plan({2, 10}, {18, 12}, 3.0);
    });
    ASSERT_EQ(alt.status, plain.status);
    if (plain.found()) EXPECT_NEAR(alt.cost, plain.cost, 1e-9 * plain.cost) << "after the update at x = " << x;
  }
  done = true;
  planner_thread.join();
  EXPECT_GT(plans.load(), 0);
}

// The parallel build (evaluations ahead on a worker pool, the wavefront on one thread) gives
// the one-thread graph node for node and edge for edge, and the same counters, for 2 and 3
// workers, on terrain with cliffs, unknown cells and a node cap.
TEST(ParallelBuild, SameGraphNodeForNodeAsOneThread) {
  ElevationMap map = test::sine_hills(0.35, 5.0, 24.0, 0.05);
  test::add_noise(map, 0.02, 9);
  test::make_unknown(map, 14.0, 3.0, 17.0, 9.0);
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const Point2 p = map.center_of({r, c});
      if (std::abs(p.y - 12.0) < 0.1 && p.x > 4.0 && p.x < 20.0) map.at(r, c) += 0.6f;  // a cliff
    }
  for (const int cap : {5'000'000, 3000}) {
    Params params;
    params.seed = 17;
    params.max_nodes = cap;
    const GraphBuilder builder(map, params);
    const BuildResult one = builder.build({3, 3});
    ASSERT_EQ(one.status, BuildStatus::Ok);
    ASSERT_GT(one.graph.node_count(), 1000);
    for (const int workers : {2, 3}) {
      service::WorkerPool pool(workers);
      const Parallel par = pool.parallel();
      const BuildResult many = builder.build({3, 3}, {}, &par);
      ASSERT_EQ(many.graph.node_count(), one.graph.node_count()) << workers << " workers, cap " << cap;
      ASSERT_EQ(many.graph.edge_count(), one.graph.edge_count());
      for (int i = 0; i < one.graph.node_count(); ++i) {
        ASSERT_EQ(many.graph.node(i).p.x, one.graph.node(i).p.x) << "node " << i;
        ASSERT_EQ(many.graph.node(i).p.y, one.graph.node(i).p.y);
        ASSERT_EQ(many.graph.node(i).p.z, one.graph.node(i).p.z);
        ASSERT_EQ(many.graph.node(i).state, one.graph.node(i).state);
      }
      for (int e = 0; e < one.graph.edge_count(); ++e) {
        const Edge &a = many.graph.edge(e), &b = one.graph.edge(e);
        ASSERT_EQ(a.a, b.a) << "edge " << e;
        ASSERT_EQ(a.b, b.b);
        ASSERT_EQ(a.d, b.d);
        ASSERT_EQ(a.w, b.w);
      }
      EXPECT_EQ(many.stats.samples, one.stats.samples);
      EXPECT_EQ(many.stats.node_checks, one.stats.node_checks);
      EXPECT_EQ(many.stats.edge_checks, one.stats.edge_checks);
      EXPECT_EQ(many.stats.added, one.stats.added);
      EXPECT_EQ(many.stats.truncated, one.stats.truncated);
    }
  }
}

TEST(WorkerPool, RunsEveryIndexOnceAndPassesExceptionsOn) {
  service::WorkerPool pool(3);
  std::vector<std::atomic<int>> hits(1000);
  pool.run(1000, [&](int i, int worker) {
    EXPECT_GE(worker, 0);
    EXPECT_LT(worker, 3);
    ++hits[i];
  });
  for (auto& h : hits) EXPECT_EQ(h.load(), 1);
  EXPECT_THROW(pool.run(100, [](int i, int) {
                 if (i == 57) throw std::runtime_error("item 57");
               }),
               std::runtime_error);
  int after = 0;
  pool.run(10, [&](int, int) {});
  pool.run(1, [&](int, int) { ++after; });
  EXPECT_EQ(after, 1);
}
