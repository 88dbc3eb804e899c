// Attack pass regression test: set_zones grew freed ground from every node of the freed box,
// and two small zones freed at opposite corners make that box the whole map: all the graph was
// expanded again (on olinda 0.36 s, more than the 0.30 s build, and 30 % more edges than a
// build without the zones). The growth is seeded by the nodes near the uncovered ground only.
#include <gtest/gtest.h>

#include "terrains.hpp"
#include "trg/manager.hpp"
#include "trg/zones.hpp"

using namespace trg;

namespace {

int valid_nodes(const Graph& g) {
  int n = 0;
  for (const Node& nd : g.nodes()) n += nd.state != NodeState::Invalid;
  return n;
}

}  // namespace

TEST(ZoneFreedGrowth, TwoCornerZonesGoneGrowTheirGroundNotTheWholeGraphAgain) {
  const ElevationMap m = test::flat(20.0, 0.1);
  const Params p;
  const Box corners[2] = {{0.5, 0.5, 1.5, 1.5}, {18.5, 18.5, 19.5, 19.5}};
  ZoneMask z(m);
  for (const Box& b : corners)
    for (int r = 0; r < m.rows(); ++r)
      for (int c = 0; c < m.cols(); ++c)
        if (b.contains(m.center_of({r, c}))) z.mark(r, c, ZoneKind::KeepOut);

  GraphManager fresh(m, p);
  ASSERT_EQ(fresh.build_from({10.0, 10.0}), BuildStatus::Ok);

  GraphManager mgr(m, p);
  mgr.set_zones(z);
  ASSERT_EQ(mgr.build_from({10.0, 10.0}), BuildStatus::Ok);
  const int nodes_before = valid_nodes(mgr.graph()), edges_before = mgr.graph().live_edge_count();
  const UpdateStats back = mgr.set_zones(ZoneMask{});
  // the corners' ground is covered again
  EXPECT_GT(back.nodes_added, 0);
  for (const Box& b : corners)
    for (double y = b.y0 + 0.1; y < b.y1; y += 0.2)
      for (double x = b.x0 + 0.1; x < b.x1; x += 0.2)
        EXPECT_GE(mgr.graph().nearest_node_within({x, y}, p.r_exp + p.r_robot), 0) << x << ", " << y;
  // and the rest of the graph is the one that was there: what grows is about the two squares
  // (2 m^2 of the 400 m^2), not a second wavefront over the whole map
  EXPECT_LT(valid_nodes(mgr.graph()) - nodes_before, nodes_before / 20) << "nodes " << nodes_before;
  EXPECT_LT(mgr.graph().live_edge_count() - edges_before, edges_before / 20) << "edges " << edges_before;
  EXPECT_LT(mgr.graph().live_edge_count(), fresh.graph().live_edge_count() * 21 / 20);
}
