// PRM* (OMPL) baseline: paths on simple terrains, walls, determinism, refused starts.
// Skipped when the build has no OMPL (make_prm_star returns nullptr).
#include <gtest/gtest.h>

#include <cmath>

#include "eval/eval.hpp"
#include "terrains.hpp"

using namespace trg;
using namespace trg::eval;

namespace {

std::unique_ptr<Method> prm_or_null(int samples, std::uint64_t seed) { return make_prm_star(Params{}, samples, seed); }

#define REQUIRE_PRM(var, samples, seed)                                   \
  auto var = prm_or_null(samples, seed);                                  \
  if (!var) GTEST_SKIP() << "this build has no OMPL: PRM* not available"

double length_2d(const std::vector<Point3>& path) {
  double len = 0;
  for (std::size_t k = 1; k < path.size(); ++k) len += std::hypot(path[k].x - path[k - 1].x, path[k].y - path[k - 1].y);
  return len;
}

}  // namespace

TEST(PrmStar, FindsANearlyStraightStandablePathOnAFlatPlane) {
  REQUIRE_PRM(prm, 400, 42);
  EXPECT_EQ(prm->name(), "PRM*");
  const ElevationMap m = test::flat(10.0);
  const RiskModel risk(m, Params{});
  EXPECT_GE(prm->init(m, {1, 1}), 0.0);
  const MethodResult r = prm->plan({1, 1}, {9, 9});
  ASSERT_TRUE(r.found) << r.note;
  ASSERT_GE(r.path.size(), 2u);
  EXPECT_DOUBLE_EQ(r.path.front().x, 1.0);
  EXPECT_DOUBLE_EQ(r.path.front().y, 1.0);
  EXPECT_DOUBLE_EQ(r.path.back().x, 9.0);
  EXPECT_DOUBLE_EQ(r.path.back().y, 9.0);
  const double direct = std::hypot(8.0, 8.0);
  EXPECT_LT(length_2d(r.path), 1.15 * direct);
  for (const Point3& p : r.path) {
    EXPECT_TRUE(risk.evaluate_node({p.x, p.y}).stable) << p.x << ", " << p.y;
    EXPECT_NEAR(p.z, 0.0, 1e-9);
  }
  EXPECT_GE(r.plan_ms, 0.0);
}

TEST(PrmStar, AWallAcrossTheMapSeparatesItsSides) {
  REQUIRE_PRM(prm, 400, 42);
  const ElevationMap m = test::wall(1.0);  // 1 m high at x = 5, the whole map height
  prm->init(m, {2, 5});
  const MethodResult across = prm->plan({2, 5}, {8, 5});
  EXPECT_FALSE(across.found);
  EXPECT_FALSE(across.note.empty());
  EXPECT_TRUE(across.path.empty());
  // the roadmap itself is fine on either side
  const MethodResult same_side = prm->plan({2, 2}, {2, 8});
  EXPECT_TRUE(same_side.found) << same_side.note;
  for (const Point3& p : same_side.path) EXPECT_LT(p.x, 5.0);
}

// OMPL's process-wide seed (ompl::RNG::setSeed) only counts before the first RNG exists, so
// PRM* seeds its milestone sampler from `seed` itself: two planners made one after the other in
// one process, with the same seed, give the same path; another seed gives another roadmap.
TEST(PrmStar, TheSameSeedGivesTheSamePathInOneProcess) {
  REQUIRE_PRM(a, 400, 7);
  auto b = prm_or_null(400, 7);
  auto c = prm_or_null(400, 8);
  const ElevationMap m = test::sine_hills(0.3, 6.0, 10.0);
  a->init(m, {1, 1});
  b->init(m, {1, 1});
  c->init(m, {1, 1});
  const MethodResult ra = a->plan({1, 1}, {9, 9}), rb = b->plan({1, 1}, {9, 9}), rc = c->plan({1, 1}, {9, 9});
  ASSERT_TRUE(ra.found) << ra.note;
  ASSERT_TRUE(rb.found) << rb.note;
  ASSERT_EQ(ra.path.size(), rb.path.size());
  for (std::size_t k = 0; k < ra.path.size(); ++k) {
    EXPECT_EQ(ra.path[k].x, rb.path[k].x) << k;
    EXPECT_EQ(ra.path[k].y, rb.path[k].y) << k;
    EXPECT_EQ(ra.path[k].z, rb.path[k].z) << k;
  }
  // a second query on the reused roadmaps agrees too
  const MethodResult qa = a->plan({9, 1}, {1, 9}), qb = b->plan({9, 1}, {1, 9});
  ASSERT_EQ(qa.found, qb.found);
  ASSERT_EQ(qa.path.size(), qb.path.size());
  for (std::size_t k = 0; k < qa.path.size(); ++k) EXPECT_EQ(qa.path[k].x, qb.path[k].x) << k;
  // another seed: another roadmap (the inner waypoints are other milestones)
  ASSERT_TRUE(rc.found) << rc.note;
  bool differs = rc.path.size() != ra.path.size();
  for (std::size_t k = 1; !differs && k + 1 < ra.path.size(); ++k) differs = rc.path[k].x != ra.path[k].x;
  EXPECT_TRUE(differs);
}

TEST(PrmStar, AStartOnTheWallIsRefusedWithANote) {
  REQUIRE_PRM(prm, 200, 42);
  const ElevationMap m = test::wall(1.0);
  prm->init(m, {2, 5});
  const MethodResult r = prm->plan({5, 5}, {8, 5});
  EXPECT_FALSE(r.found);
  EXPECT_NE(r.note.find("start"), std::string::npos) << r.note;
  const MethodResult off = prm->plan({2, 5}, {20, 5});
  EXPECT_FALSE(off.found);
  EXPECT_NE(off.note.find("goal"), std::string::npos) << off.note;
}

TEST(PrmStar, PlanBeforeInitAndBadSampleCounts) {
  REQUIRE_PRM(prm, 10, 1);
  const MethodResult r = prm->plan({1, 1}, {2, 2});
  EXPECT_FALSE(r.found);
  EXPECT_FALSE(r.note.empty());
  EXPECT_THROW(make_prm_star(Params{}, 0, 1), std::invalid_argument);
}
