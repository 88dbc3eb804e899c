#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "trg/io.hpp"
#include "trg/trg.hpp"

using namespace trg;

namespace {
const ElevationMap& olinda() {
  static const ElevationMap m = io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  return m;
}

std::string slurp(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Pair {
  Point2 s, g;
};
// fixed pairs at the paper's Short, Medium and Long distances (10, 20, 30 m)
const Pair kPairs[] = {{{5, 5}, {45, 45}},   {{10, 25}, {20, 25}}, {{25, 10}, {25, 30}},
                       {{8, 40}, {38, 40}},  {{40, 8}, {19, 29}},  {{15, 15}, {22, 22}},
                       {{30, 45}, {30, 15}}, {{5, 30}, {35, 30}}};
}  // namespace

TEST(RealTerrain, OlindaPlansSucceedAndEveryPathEdgeIsFeasible) {
  const ElevationMap& m = olinda();
  const Params p;
  const RiskModel rm(m, p);
  for (const Pair& pr : kPairs) {
    const BuildResult b = GraphBuilder(m, p).build(pr.s);
    ASSERT_EQ(b.status, BuildStatus::Ok);
    EXPECT_GT(b.graph.node_count(), 5000);
    Planner pl(b.graph, m, p);
    const PlanResult r = pl.plan(pr.s, pr.g);
    ASSERT_TRUE(r.found()) << pr.s.x << "," << pr.s.y << " -> " << pr.g.x << "," << pr.g.y << ": " << r.message;
    EXPECT_GE(r.metrics.length, r.metrics.direct_distance);
    EXPECT_LT(r.metrics.length, 1.6 * r.metrics.direct_distance);
    for (std::size_t k = 1; k < r.path.points.size(); ++k) {
      const EdgeEval e = rm.evaluate_edge(r.path.points[k - 1], r.path.points[k]);
      ASSERT_TRUE(e.feasible()) << "segment " << k << ": " << to_string(e.reject);
      EXPECT_NEAR(e.w, r.path.segment_w[k - 1], 1e-9);
    }
    for (const Point3& q : r.path.points) EXPECT_TRUE(rm.evaluate_node({q.x, q.y}).stable);
  }
}

TEST(RealTerrain, SafetyFactorTradesLengthForRiskOnOlinda) {
  const ElevationMap& m = olinda();
  const Params p;
  double l1 = 0, l10 = 0, w1 = 0, w10 = 0;
  for (const Pair& pr : kPairs) {
    const BuildResult b = GraphBuilder(m, p).build(pr.s);
    Planner pl(b.graph, m, p);
    const PlanResult a = pl.plan(pr.s, pr.g, 1.0), c = pl.plan(pr.s, pr.g, 10.0);
    ASSERT_TRUE(a.found() && c.found());
    l1 += a.metrics.length;
    l10 += c.metrics.length;
    w1 += a.metrics.normalised_risk;
    w10 += c.metrics.normalised_risk;
  }
  EXPECT_LT(w10, w1);  // conservative paths are safer ...
  EXPECT_GT(l10, l1);  // ... and longer, as in the paper's Table II
}

TEST(RealTerrain, SameSeedGivesByteIdenticalOutput) {
  const ElevationMap& m = olinda();
  const Params p;
  std::vector<std::string> outputs;
  for (int run = 0; run < 2; ++run) {
    const BuildResult b = GraphBuilder(m, p).build({5, 5});
    Planner pl(b.graph, m, p);
    const PlanResult r = pl.plan({5, 5}, {45, 45});
    ASSERT_TRUE(r.found());
    const std::string dir = ::testing::TempDir();
    const std::string pj = dir + "/trg_det_plan" + std::to_string(run) + ".json";
    const std::string gj = dir + "/trg_det_graph" + std::to_string(run) + ".json";
    io::write_plan_json(pj, r, p.safety_factor);
    io::write_graph_json(gj, b.graph);
    outputs.push_back(slurp(pj) + slurp(gj));
  }
  ASSERT_GT(outputs[0].size(), 100000u);
  EXPECT_EQ(outputs[0], outputs[1]);
}

TEST(RealTerrain, GridmapCourseStepsAreNeverClimbedBeyondHmax) {
  // the ANYbotics test course has steps, stairs and boxes: no edge may run over a step of h_max
  // or more, and none may be steeper than eq. 3 allows
  const ElevationMap m = io::load_raster(std::string(TRG_DATA_DIR) + "/gridmap_course_10m.tif");
  const Params p;
  const BuildResult b = GraphBuilder(m, p).build({2.5, 8.5});
  ASSERT_EQ(b.status, BuildStatus::Ok) << to_string(b.status);
  EXPECT_GT(b.graph.node_count(), 40);
  const double limit = std::atan(p.h_max / p.r_robot);
  for (const Edge& e : b.graph.edges()) {
    const Point3 a = b.graph.node(e.a).p, c = b.graph.node(e.b).p;
    EXPECT_LT(std::atan(std::abs(a.z - c.z) / std::hypot(a.x - c.x, a.y - c.y)), limit);
    const int steps = static_cast<int>(std::ceil(std::hypot(a.x - c.x, a.y - c.y) / (0.5 * m.resolution())));
    float prev = m.height_at({a.x, a.y});
    for (int k = 1; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      const float h = m.height_at({a.x + t * (c.x - a.x), a.y + t * (c.y - a.y)});
      EXPECT_LT(std::abs(h - prev), p.h_max) << "edge " << e.a << "-" << e.b << " crosses a step";
      prev = h;
    }
  }
}

TEST(RealTerrain, LuxembourgUnknownBorderIsNeverEntered) {
  const ElevationMap m = io::load_raster(std::string(TRG_DATA_DIR) + "/luxembourg_50m.tif");
  ASSERT_LT(m.known_count(), static_cast<std::size_t>(m.rows()) * m.cols());
  const Params p;
  const RiskModel rm(m, p);
  const BuildResult b = GraphBuilder(m, p).build({25, 25});
  ASSERT_EQ(b.status, BuildStatus::Ok) << to_string(b.status);
  for (const Node& n : b.graph.nodes()) {
    EXPECT_TRUE(m.known({n.p.x, n.p.y}));
    EXPECT_GE(rm.evaluate_node({n.p.x, n.p.y}).known_fraction, p.min_known_fraction);
  }
}
