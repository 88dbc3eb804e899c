// The planning service under concurrent use: one thread updates the graph from moving local
// windows (a wall appears), two threads plan all the while. Run under ThreadSanitizer in CI.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "service/service.hpp"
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
