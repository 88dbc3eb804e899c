// Keep-out zones, allowed areas and avoid zones in the core (issue 16): the mask, the risk
// model's checks, the builder's detours, the manager's run-time changes and the planner's cost.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "terrains.hpp"
#include "trg/builder.hpp"
#include "trg/manager.hpp"
#include "trg/planner.hpp"
#include "trg/zones.hpp"

using namespace trg;

namespace {
/// Marks every cell whose centre lies in `b` with `kind`.
void mark_box(ZoneMask& z, const ElevationMap& m, const Box& b, ZoneKind kind, float factor = 0.0f) {
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c)
      if (b.contains(m.center_of({r, c}))) z.mark(r, c, kind, factor);
}

/// The box of the centres of the cells `b` marks (what the checks see).
Box marked_centres(const ElevationMap& m, const Box& b) {
  Box out{1e18, 1e18, -1e18, -1e18};
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const Point2 p = m.center_of({r, c});
      if (!b.contains(p)) continue;
      out = {std::min(out.x0, p.x), std::min(out.y0, p.y), std::max(out.x1, p.x), std::max(out.y1, p.y)};
    }
  return out;
}

double box_distance(const Box& b, double x, double y) {
  const double dx = std::max({b.x0 - x, 0.0, x - b.x1}), dy = std::max({b.y0 - y, 0.0, y - b.y1});
  return std::hypot(dx, dy);
}

/// The smallest |c - a| + |c - b| over the cell centres c of `cells` (a box of centres on a grid
/// of `res`): an ellipse with foci a, b holds none of them when this exceeds its major axis.
double min_focal_sum(const Box& cells, double res, Point2 a, Point2 b) {
  double best = 1e18;
  for (double x = cells.x0; x <= cells.x1 + 1e-9; x += res)
    for (double y = cells.y0; y <= cells.y1 + 1e-9; y += res)
      best = std::min(best, std::hypot(x - a.x, y - a.y) + std::hypot(x - b.x, y - b.y));
  return best;
}

/// Live edges as (a, b) -> (d, w, avoid).
std::map<std::pair<int, int>, std::tuple<double, double, float>> edge_set(const Graph& g) {
  std::map<std::pair<int, int>, std::tuple<double, double, float>> out;
  for (const Edge& e : g.edges())
    if (e.alive) out[{std::min(e.a, e.b), std::max(e.a, e.b)}] = {e.d, e.w, e.avoid};
  return out;
}

constexpr double kRes = 0.1;
ElevationMap plane() { return test::flat(20.0, kRes); }
}  // namespace

TEST(ZoneMask, MarksKindsAndSaysWhatIsForbidden) {
  const ElevationMap m = test::flat(4.0, 0.5);  // 8 x 8 cells
  ZoneMask z(m);
  EXPECT_TRUE(z.empty());
  EXPECT_TRUE(z.fits(m));
  EXPECT_FALSE(z.forbidden(3, 3));
  EXPECT_FALSE(z.forbidden(-1, 0));  // off the grid is not forbidden without allowed areas
  EXPECT_EQ(z.signature(), 0u);
  z.mark(2, 3, ZoneKind::KeepOut);
  z.mark(2, 3, ZoneKind::KeepOut);  // twice counts once
  EXPECT_FALSE(z.empty());
  EXPECT_EQ(z.keep_out_cells(), 1u);
  EXPECT_TRUE(z.forbidden(2, 3));
  EXPECT_TRUE(z.keep_out(2, 3));
  EXPECT_FALSE(z.forbidden(2, 4));
  const std::uint64_t sig_keep = z.signature();
  EXPECT_NE(sig_keep, 0u);

  // avoid: the largest factor of the zones covering a cell; never forbidden
  z.mark(5, 5, ZoneKind::Avoid, 2.0f);
  z.mark(5, 5, ZoneKind::Avoid, 0.5f);
  EXPECT_FLOAT_EQ(z.avoid(5, 5), 2.0f);
  EXPECT_FLOAT_EQ(z.avoid(5, 6), 0.0f);
  EXPECT_FLOAT_EQ(z.avoid(100, 100), 0.0f);
  EXPECT_FALSE(z.forbidden(5, 5));
  EXPECT_TRUE(z.has_avoid());
  EXPECT_EQ(z.avoid_cells(), 1u);
  EXPECT_NE(z.signature(), sig_keep);
  EXPECT_THROW(z.mark(1, 1, ZoneKind::Avoid, 0.0f), std::invalid_argument);
  EXPECT_THROW(z.mark(1, 1, ZoneKind::Avoid, std::nanf("")), std::invalid_argument);
  EXPECT_THROW(z.mark(8, 0, ZoneKind::KeepOut), std::invalid_argument);

  // one allowed cell makes every other cell, and every cell off the grid, forbidden
  ZoneMask a(m);
  a.mark(4, 4, ZoneKind::Allowed);
  EXPECT_TRUE(a.has_allowed());
  EXPECT_FALSE(a.forbidden(4, 4));
  EXPECT_TRUE(a.forbidden(4, 5));
  EXPECT_TRUE(a.forbidden(-1, 4));
  EXPECT_TRUE(a.forbidden(4, 8));
  // keep-out wins inside an allowed area
  a.mark(4, 4, ZoneKind::KeepOut);
  EXPECT_TRUE(a.forbidden(4, 4));

  // difference: the box of the cells that differ; none for equal masks
  ZoneMask b(m), c(m);
  EXPECT_TRUE(b.difference(c, m).empty());
  c.mark(2, 3, ZoneKind::KeepOut);
  ASSERT_EQ(b.difference(c, m).size(), 1u);
  const Box d = b.difference(c, m)[0];
  const Point2 centre = m.center_of({2, 3});
  EXPECT_DOUBLE_EQ(d.x0, centre.x - 0.25);
  EXPECT_DOUBLE_EQ(d.x1, centre.x + 0.25);
  EXPECT_DOUBLE_EQ(d.y0, centre.y - 0.25);
  EXPECT_DOUBLE_EQ(d.y1, centre.y + 0.25);
  EXPECT_TRUE(c.difference(ZoneMask{}, m).size() == 1u);  // against no zones at all
  // allowed areas appearing change the meaning of every cell: the whole map
  ASSERT_EQ(b.difference(a, m).size(), 1u);
  const Box whole = b.difference(a, m)[0];
  EXPECT_DOUBLE_EQ(whole.x0, m.x_min());
  EXPECT_DOUBLE_EQ(whole.y1, m.y_max());
  // the same zones give the same signature; another grid does not fit
  ZoneMask c2(m);
  c2.mark(2, 3, ZoneKind::KeepOut);
  EXPECT_EQ(c.signature(), c2.signature());
  EXPECT_FALSE(c.fits(test::flat(4.0, 0.25)));
  EXPECT_STREQ(to_string(ZoneKind::KeepOut), "keep_out");
  EXPECT_STREQ(to_string(ZoneKind::Allowed), "allowed");
  EXPECT_STREQ(to_string(ZoneKind::Avoid), "avoid");
}

TEST(ZoneMask, TiledStorageReadsAndSignsAsACellPerCellMask) {
  // a grid that is no multiple of the storage tiles, marks of every kind at tile corners and at
  // random: every accessor agrees with a dense reference, and the signature is FNV-1a over the
  // dense bytes (rows, cols, allowed flag, flags per cell, factors per cell), as graph files hold it
  ElevationMap m(150, 201, 0.1);
  std::mt19937_64 rng(7);
  for (int pass = 0; pass < 3; ++pass) {
    ZoneMask z(m);
    std::vector<std::uint8_t> flags(static_cast<std::size_t>(m.rows()) * m.cols(), 0);
    std::vector<float> factor(flags.size(), 0.0f);
    bool any_avoid = false, any_allowed = false;
    std::vector<std::pair<int, int>> cells = {{0, 0}, {63, 63}, {64, 64}, {149, 200}, {0, 200}, {149, 0}, {127, 128}};
    for (int k = 0; k < 300; ++k) cells.emplace_back(static_cast<int>(rng() % 150), static_cast<int>(rng() % 201));
    for (std::size_t k = 0; k < cells.size(); ++k) {
      const auto [r, c] = cells[k];
      const int kind = pass == 0 ? 0 : static_cast<int>((k + rng()) % 3);  // pass 0: keep-out only
      const std::size_t i = static_cast<std::size_t>(r) * m.cols() + c;
      if (kind == 0) z.mark(r, c, ZoneKind::KeepOut), flags[i] |= 1;
      if (kind == 1) z.mark(r, c, ZoneKind::Allowed), flags[i] |= 2, any_allowed = true;
      if (kind == 2) {
        const float f = 0.5f + static_cast<float>(rng() % 8);
        z.mark(r, c, ZoneKind::Avoid, f), flags[i] |= 4, any_avoid = true;
        factor[i] = std::max(factor[i], f);
      }
    }
    for (int r = -1; r <= m.rows(); ++r)
      for (int c = -1; c <= m.cols(); ++c) {
        const bool on = r >= 0 && c >= 0 && r < m.rows() && c < m.cols();
        const std::uint8_t f = on ? flags[static_cast<std::size_t>(r) * m.cols() + c] : 0;
        ASSERT_EQ(z.keep_out(r, c), (f & 1) != 0) << r << " " << c;
        ASSERT_EQ(z.allowed(r, c), (f & 2) != 0) << r << " " << c;
        ASSERT_EQ(z.forbidden(r, c), on ? ((f & 1) || (any_allowed && !(f & 2))) : any_allowed) << r << " " << c;
        ASSERT_EQ(z.avoid(r, c), on ? factor[static_cast<std::size_t>(r) * m.cols() + c] : 0.0f) << r << " " << c;
      }
    std::uint64_t h = 1469598103934665603ull;
    const auto mix = [&](const void* d, std::size_t n) {
      for (std::size_t k = 0; k < n; ++k) h = (h ^ static_cast<const unsigned char*>(d)[k]) * 1099511628211ull;
    };
    const int rows = m.rows(), cols = m.cols();
    const std::uint8_t allowed = any_allowed;
    mix(&rows, sizeof rows), mix(&cols, sizeof cols), mix(&allowed, 1), mix(flags.data(), flags.size());
    if (any_avoid) mix(factor.data(), factor.size() * sizeof(float));
    EXPECT_EQ(z.signature(), h) << "pass " << pass;
    // a copy is the same mask; one more mark changes the signature
    ZoneMask copy = z;
    EXPECT_EQ(copy.signature(), z.signature());
    copy.mark(100, 100, ZoneKind::KeepOut);
    if (!(flags[100 * m.cols() + 100] & 1)) EXPECT_NE(copy.signature(), z.signature());
  }
}

TEST(ZoneMask, ChangesFarApartAreSeparateRegions) {
  // two one-cell zones at opposite corners of a 300 x 300-cell grid: two regions of one cell
  // each, not the box between them; neighbouring tiles' changes are one region
  const ElevationMap m(300, 300, 0.1);
  ZoneMask none(m), two(m);
  two.mark(1, 1, ZoneKind::KeepOut);
  two.mark(298, 298, ZoneKind::KeepOut);
  const std::vector<Box> r = two.difference(none, m);
  ASSERT_EQ(r.size(), 2u);
  for (const Box& b : r) {
    EXPECT_NEAR(b.x1 - b.x0, 0.1, 1e-9);
    EXPECT_NEAR(b.y1 - b.y0, 0.1, 1e-9);
  }
  // freed when they go, the same two regions
  EXPECT_EQ(none.freed(two, m).size(), 2u);
  EXPECT_TRUE(two.freed(none, m).empty());  // adding frees nothing
  // cells on both sides of a tile border (63 | 64) are one region
  ZoneMask across(m);
  across.mark(10, 63, ZoneKind::KeepOut);
  across.mark(10, 64, ZoneKind::KeepOut);
  const std::vector<Box> one = across.difference(none, m);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_NEAR(one[0].x1 - one[0].x0, 0.2, 1e-9);
}

TEST(ZoneRisk, ANodeCircleOrEdgeEllipseMeetingAForbiddenCellFails) {
  const ElevationMap m = test::flat(10.0, kRes);
  const Params p;  // r_robot 0.3
  ZoneMask z(m);
  mark_box(z, m, {5.0, 5.0, 6.0, 6.0}, ZoneKind::KeepOut);
  const RiskModel plain(m, p), zoned(m, p, &z);
  // a circle 0.25 m from the zone meets it, 0.45 m away it does not
  // (cell centres: 5.05, 5.15, ...; a circle meets a cell whose centre it holds)
  EXPECT_TRUE(plain.evaluate_node({4.8, 5.5}).stable);
  const NodeEval near = zoned.evaluate_node({4.8, 5.5});
  EXPECT_FALSE(near.stable);
  EXPECT_TRUE(near.in_zone);
  const NodeEval clear = zoned.evaluate_node({4.7, 5.5});
  EXPECT_TRUE(clear.stable);
  EXPECT_FALSE(clear.in_zone);
  // an edge passing 0.2 m beside the zone: the ellipse reaches r_robot from its axis
  const Point3 a{4.8 - 0.6, 4.0, 0.0}, b{4.8, 4.0 + 0.5, 0.0};
  EXPECT_TRUE(plain.evaluate_edge({4.75, 3.0, 0}, {4.75, 8.0, 0}).reject != EdgeReject::InZone);
  EXPECT_EQ(zoned.evaluate_edge({4.8, 5.2, 0}, {4.8, 5.7, 0}).reject, EdgeReject::InZone);
  EXPECT_TRUE(zoned.evaluate_edge(a, b).feasible());
  EXPECT_STRNE(to_string(EdgeReject::InZone), "?");
  // Score still gives the risk of an edge in a zone
  const EdgeEval scored = zoned.evaluate_edge({5.2, 5.5, 0}, {5.7, 5.5, 0}, EdgeMode::Score);
  EXPECT_EQ(scored.reject, EdgeReject::InZone);
  EXPECT_NEAR(scored.w, 0.0, 1e-9);

  // an allowed area: inside it nodes stand, a circle reaching out of it does not
  ZoneMask al(m);
  mark_box(al, m, {2.0, 2.0, 8.0, 8.0}, ZoneKind::Allowed);
  const RiskModel in_area(m, p, &al);
  EXPECT_TRUE(in_area.evaluate_node({5.0, 5.0}).stable);
  EXPECT_TRUE(in_area.evaluate_node({7.6, 5.0}).stable);
  EXPECT_TRUE(in_area.evaluate_node({7.8, 5.0}).in_zone);
  EXPECT_TRUE(in_area.evaluate_node({1.0, 1.0}).in_zone);

  // avoid: the factor by the share of the segment inside the zone
  ZoneMask av(m);
  mark_box(av, m, {5.0, 0.0, 10.0, 10.0}, ZoneKind::Avoid, 2.0f);
  const RiskModel avoiding(m, p, &av);
  EXPECT_NEAR(avoiding.evaluate_edge({4.5, 5.0, 0}, {5.5, 5.0, 0}).avoid, 1.0, 0.06);  // half inside
  EXPECT_NEAR(avoiding.evaluate_edge({6.0, 5.0, 0}, {6.5, 5.0, 0}).avoid, 2.0, 1e-6);  // all inside
  EXPECT_DOUBLE_EQ(avoiding.evaluate_edge({1.0, 5.0, 0}, {1.5, 5.0, 0}).avoid, 0.0);
  EXPECT_TRUE(avoiding.evaluate_edge({6.0, 5.0, 0}, {6.5, 5.0, 0}).feasible());
  // zones on another grid are refused
  const ElevationMap other = test::flat(10.0, 0.05);
  ZoneMask wrong(other);
  wrong.mark(0, 0, ZoneKind::KeepOut);
  EXPECT_THROW(RiskModel(m, p, &wrong), ParamError);
}

TEST(ZoneBuild, AKeepOutSquareAcrossTheStraightRouteForcesADetourThatKeepsTheFootprintOut) {
  const ElevationMap m = plane();
  const Params p;
  const Box square{8.0, 6.0, 12.0, 14.0};
  ZoneMask z(m);
  mark_box(z, m, square, ZoneKind::KeepOut);
  const Box cells = marked_centres(m, square);
  const BuildResult b = GraphBuilder(m, p, &z).build({2.0, 10.0});
  ASSERT_EQ(b.status, BuildStatus::Ok);
  // no usable node's circle and no live edge's ellipse holds a cell centre of the square
  int nodes = 0, edges = 0;
  for (const Node& n : b.graph.nodes()) {
    if (n.state == NodeState::Invalid) continue;
    ++nodes;
    if (box_distance(cells, n.p.x, n.p.y) > p.r_robot + kRes) continue;  // far
    EXPECT_GT(0.5 * min_focal_sum(cells, kRes, {n.p.x, n.p.y}, {n.p.x, n.p.y}), p.r_robot) << n.p.x << ", " << n.p.y;
  }
  for (const Edge& e : b.graph.edges()) {
    if (!e.alive) continue;
    ++edges;
    const Point3 &pa = b.graph.node(e.a).p, &pb = b.graph.node(e.b).p;
    const double half = 0.5 * std::hypot(pb.x - pa.x, pb.y - pa.y);
    const double major = 2.0 * std::sqrt(half * half + p.r_robot * p.r_robot);
    if (box_distance(cells, 0.5 * (pa.x + pb.x), 0.5 * (pa.y + pb.y)) > half + p.r_robot) continue;  // far
    EXPECT_GT(min_focal_sum(cells, kRes, {pa.x, pa.y}, {pb.x, pb.y}), major - 1e-9);
  }
  EXPECT_GT(nodes, 500);
  EXPECT_GT(edges, 1500);

  Planner planner(b.graph, m, p);
  const PlanResult r = planner.plan({2.0, 10.0}, {18.0, 10.0});
  ASSERT_TRUE(r.found()) << r.message;
  for (const Point3& q : r.path.points) EXPECT_GT(0.5 * min_focal_sum(cells, kRes, {q.x, q.y}, {q.x, q.y}), p.r_robot);
  // round the square: through x in [8, 12] at y <= 6 - r_robot or y >= 14 + r_robot
  const double bound = 2.0 * std::hypot(6.0, 4.0 + p.r_robot) + 4.0;
  EXPECT_GT(r.metrics.length, bound - 0.05);
  EXPECT_LT(r.metrics.length, 1.15 * bound);
  // without the zone the path is straight
  const BuildResult open = GraphBuilder(m, p).build({2.0, 10.0});
  const PlanResult straight = Planner(open.graph, m, p).plan({2.0, 10.0}, {18.0, 10.0});
  ASSERT_TRUE(straight.found());
  EXPECT_LT(straight.metrics.length, 16.0 * 1.06);
}

TEST(ZoneBuild, AnAllowedAreaThatLeavesNoWayGivesNoPathWithTheReason) {
  const ElevationMap m = plane();
  const Params p;
  // two allowed boxes with a 2 m gap between them
  ZoneMask z(m);
  mark_box(z, m, {1.0, 7.0, 9.0, 13.0}, ZoneKind::Allowed);
  mark_box(z, m, {11.0, 7.0, 19.0, 13.0}, ZoneKind::Allowed);
  // built at run time: the graph of the open plane, then the zones
  GraphManager mgr(m, p);
  ASSERT_EQ(mgr.build_from({2.0, 10.0}), BuildStatus::Ok);
  {
    const PlanResult before = Planner(mgr.graph(), m, p).plan({2.0, 10.0}, {18.0, 10.0});
    ASSERT_TRUE(before.found()) << before.message;
  }
  mgr.set_zones(z);
  for (const Node& n : mgr.graph().nodes())
    if (n.state != NodeState::Invalid) EXPECT_TRUE(n.p.x < 9.0 || n.p.x > 11.0) << n.p.x;
  const PlanResult r = Planner(mgr.graph(), m, p, &mgr.zones()).plan({2.0, 10.0}, {18.0, 10.0});
  EXPECT_EQ(r.status, PlanStatus::NoPath);
  EXPECT_NE(r.message.find("not connected"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("allowed area"), std::string::npos) << r.message;
  // built with the zones: the wavefront never leaves the start's area, so the goal is not on it
  const BuildResult b = GraphBuilder(m, p, &z).build({2.0, 10.0});
  ASSERT_EQ(b.status, BuildStatus::Ok);
  for (const Node& n : b.graph.nodes()) EXPECT_LT(n.p.x, 9.0);
  const PlanResult r2 = Planner(b.graph, m, p, &z).plan({2.0, 10.0}, {18.0, 10.0});
  EXPECT_EQ(r2.status, PlanStatus::GoalNotOnGraph);
  EXPECT_NE(r2.message.find("allowed area"), std::string::npos) << r2.message;
}

TEST(ZoneManager, SetZonesAddsAndRemovesAZoneAtRunTimeAsAFreshCheckWould) {
  const ElevationMap m = plane();
  const Params p;
  GraphManager mgr(m, p);
  ASSERT_EQ(mgr.build_from({2.0, 10.0}), BuildStatus::Ok);
  const Graph original = mgr.graph();
  const auto original_edges = edge_set(original);

  ZoneMask z(m);
  mark_box(z, m, {8.0, 6.0, 12.0, 14.0}, ZoneKind::KeepOut);
  const UpdateStats st = mgr.set_zones(z);
  EXPECT_GT(st.invalidated, 20);
  EXPECT_GT(st.edges_removed, 60);
  EXPECT_EQ(st.nodes_added, 0);
  // what a fresh check of the original graph against the zones gives
  const RiskModel risk(m, p, &z);
  std::vector<bool> stable(original.node_count());
  for (int i = 0; i < original.node_count(); ++i) {
    const Point3& q = original.node(i).p;
    stable[i] = original.node(i).state != NodeState::Invalid && risk.evaluate_node({q.x, q.y}).stable;
  }
  std::map<std::pair<int, int>, std::tuple<double, double, float>> expected;
  std::vector<int> degree(original.node_count(), 0);
  for (const auto& [ab, dw] : original_edges) {
    const auto [a, b] = ab;
    if (!stable[a] || !stable[b]) continue;
    const EdgeEval ev = risk.evaluate_edge(original.node(a).p, original.node(b).p);
    if (!ev.feasible()) continue;
    expected[ab] = {ev.d, ev.w, static_cast<float>(ev.avoid)};
    ++degree[a], ++degree[b];
  }
  EXPECT_EQ(edge_set(mgr.graph()), expected);
  int still = 0;
  for (int i = 0; i < original.node_count(); ++i) {
    const bool usable = stable[i] && degree[i] > 0;
    EXPECT_EQ(mgr.graph().node(i).state != NodeState::Invalid, usable) << "node " << i;
    still += usable;
  }
  EXPECT_GT(still, 500);
  EXPECT_EQ(mgr.graph().node_count(), original.node_count());
  EXPECT_EQ(mgr.zones().signature(), z.signature());

  // the same zones again change nothing
  const UpdateStats again = mgr.set_zones(z);
  EXPECT_EQ(again.local_nodes, 0);
  EXPECT_EQ(edge_set(mgr.graph()), expected);

  // the zone goes: every node it took comes back, and every edge of up to r_exp with its weight
  // (a re-check wires the feasible pairs within r_exp, as update() does; the longer edges of the
  // build's merges, up to r_exp + r_robot, are not made again)
  const UpdateStats back = mgr.set_zones(ZoneMask{});
  EXPECT_EQ(back.revalidated, st.invalidated);
  {
    const auto restored = edge_set(mgr.graph());
    int longer = 0;
    for (const auto& [ab, v] : original_edges) {
      const auto it = restored.find(ab);
      if (it != restored.end()) {
        EXPECT_EQ(it->second, v) << "edge " << ab.first << "-" << ab.second << " re-weighted";
      } else {
        EXPECT_GT(std::get<0>(v), p.r_exp - 1e-6) << "edge " << ab.first << "-" << ab.second << " not restored";
        EXPECT_FALSE(expected.count(ab)) << "an edge the zone did not take is gone";
        ++longer;
      }
    }
    EXPECT_LT(longer, static_cast<int>(original_edges.size() - expected.size()));
    for (const auto& [ab, v] : restored) EXPECT_TRUE(original_edges.count(ab)) << "edge " << ab.first << "-" << ab.second << " is new";
  }
  for (int i = 0; i < original.node_count(); ++i)
    EXPECT_EQ(mgr.graph().node(i).state, original.node(i).state) << "node " << i;
  EXPECT_EQ(mgr.zones().signature(), 0u);
  // zones on another grid are refused
  const ElevationMap finer = test::flat(20.0, 0.05);
  ZoneMask wrong(finer);
  wrong.mark(0, 0, ZoneKind::KeepOut);
  EXPECT_THROW(mgr.set_zones(wrong), std::invalid_argument);
}

TEST(ZoneManager, AZoneGoneAfterTheBuildGivesItsGroundBackGrown) {
  // built round a keep-out square, the graph has no nodes there to give back: set_zones grows
  // the graph into the freed ground from the nodes around it, as construction would
  const ElevationMap m = plane();
  const Params p;
  const Box square{8.0, 6.0, 12.0, 14.0};
  ZoneMask z(m);
  mark_box(z, m, square, ZoneKind::KeepOut);
  const auto inside = [&](const Graph& g) {
    int n = 0;
    for (const Node& nd : g.nodes())
      n += nd.state != NodeState::Invalid && square.contains({nd.p.x, nd.p.y});
    return n;
  };
  const auto run = [&] {
    GraphManager mgr(m, p);
    mgr.set_zones(z);
    EXPECT_EQ(mgr.build_from({2.0, 10.0}), BuildStatus::Ok);
    EXPECT_EQ(inside(mgr.graph()), 0);
    const PlanResult round = Planner(mgr.graph(), m, p, &mgr.zones()).plan({2.0, 10.0}, {18.0, 10.0});
    EXPECT_TRUE(round.found()) << round.message;
    EXPECT_GT(round.metrics.length, 17.0);  // round the square
    const int before = mgr.graph().node_count();
    const UpdateStats back = mgr.set_zones(ZoneMask{});
    EXPECT_GT(back.nodes_added, 20);
    EXPECT_EQ(mgr.graph().node_count(), before + back.nodes_added);
    EXPECT_GT(inside(mgr.graph()), 20);
    // every standable point of the square has a node within r_exp again
    for (double y = square.y0 + 0.2; y < square.y1; y += 0.5)
      for (double x = square.x0 + 0.2; x < square.x1; x += 0.5)
        EXPECT_GE(mgr.graph().nearest_node_within({x, y}, p.r_exp + p.r_robot), 0) << x << ", " << y;
    const PlanResult across = Planner(mgr.graph(), m, p, &mgr.zones()).plan({2.0, 10.0}, {18.0, 10.0});
    EXPECT_TRUE(across.found()) << across.message;
    EXPECT_LT(across.metrics.length, 16.6);  // straight across the plane again (16 m)
    // an avoid zone there frees nothing: no growth
    ZoneMask a(m);
    mark_box(a, m, square, ZoneKind::Avoid, 1.0f);
    EXPECT_EQ(mgr.set_zones(a).nodes_added, 0);
    EXPECT_EQ(mgr.set_zones(ZoneMask{}).nodes_added, 0);
    return edge_set(mgr.graph());
  };
  EXPECT_EQ(run(), run());  // deterministic for the seed
}

TEST(ZoneManager, TwoSmallZonesFarApartReCheckTwoSmallWindows) {
  // the attack pass: a 0.2 m zone at each corner re-checked every node between them (one box)
  const ElevationMap m = plane();
  const Params p;
  GraphManager mgr(m, p);
  ASSERT_EQ(mgr.build_from({10.0, 10.0}), BuildStatus::Ok);
  ZoneMask z(m);
  mark_box(z, m, {1.0, 1.0, 1.2, 1.2}, ZoneKind::KeepOut);
  mark_box(z, m, {18.8, 18.8, 19.0, 19.0}, ZoneKind::KeepOut);
  const UpdateStats st = mgr.set_zones(z);
  EXPECT_GT(st.invalidated, 0);
  EXPECT_LT(st.local_nodes, mgr.graph().node_count() / 10) << st.local_nodes << " of " << mgr.graph().node_count();
  const UpdateStats back = mgr.set_zones(ZoneMask{});
  EXPECT_EQ(back.revalidated, st.invalidated);
  EXPECT_LT(back.local_nodes, mgr.graph().node_count() / 10);
}

TEST(ZoneManager, ManySmallZonesOnAFineGridReCheckEachNodeOnce) {
  // the second attack pass: a one-cell zone in every other 64 x 64 tile of a 1 cm grid made one
  // region each, and their windows and rings overlapped many times (729 zones cost 2x a build on
  // olinda at 1 cm, counting 28,813 local nodes on a graph of 14,383); regions that near are
  // merged, so the windows are disjoint and no node is counted twice
  const ElevationMap m = test::flat(8.0, 0.01);  // 800 x 800 cells, 13 x 13 tiles
  const Params p;
  GraphManager mgr(m, p);
  ASSERT_EQ(mgr.build_from({4.0, 4.0}), BuildStatus::Ok);
  ZoneMask z(m);
  int zones = 0;
  for (int r = 0; r < m.rows(); r += 128)
    for (int c = 0; c < m.cols(); c += 128) z.mark(r, c, ZoneKind::KeepOut), ++zones;
  ASSERT_EQ(z.difference(ZoneMask{}, m).size(), static_cast<std::size_t>(zones));  // one region per zone
  const UpdateStats add = mgr.set_zones(z);
  EXPECT_GT(add.invalidated, 0);
  EXPECT_LE(add.local_nodes, mgr.graph().node_count());
  const UpdateStats clear = mgr.set_zones(ZoneMask{});
  EXPECT_LE(clear.local_nodes, mgr.graph().node_count());
  EXPECT_GT(clear.revalidated, 0);
}

TEST(ZoneBuild, TheSameZonesGiveTheSameGraph) {
  const ElevationMap m = plane();
  Params p;
  p.seed = 7;
  ZoneMask z(m);
  mark_box(z, m, {8.0, 6.0, 12.0, 14.0}, ZoneKind::KeepOut);
  mark_box(z, m, {14.0, 4.0, 16.0, 16.0}, ZoneKind::Avoid, 1.5f);
  const BuildResult a = GraphBuilder(m, p, &z).build({2.0, 10.0});
  const BuildResult b = GraphBuilder(m, p, &z).build({2.0, 10.0});
  ASSERT_EQ(a.graph.node_count(), b.graph.node_count());
  for (int i = 0; i < a.graph.node_count(); ++i) {
    EXPECT_EQ(a.graph.node(i).p.x, b.graph.node(i).p.x);
    EXPECT_EQ(a.graph.node(i).p.y, b.graph.node(i).p.y);
  }
  EXPECT_EQ(edge_set(a.graph), edge_set(b.graph));
  // avoid factors are on the edges through the avoid zone, and only there
  int avoid_edges = 0;
  for (const Edge& e : a.graph.edges()) {
    if (!e.alive) continue;
    const double mx = 0.5 * (a.graph.node(e.a).p.x + a.graph.node(e.b).p.x);
    const double my = 0.5 * (a.graph.node(e.a).p.y + a.graph.node(e.b).p.y);
    if (e.avoid > 0.0f) {
      ++avoid_edges;
      EXPECT_GT(mx, 14.0 - p.r_exp);
      EXPECT_LT(mx, 16.0 + p.r_exp);
      EXPECT_LE(e.avoid, 1.5f + 1e-6f);
    } else if (mx > 14.0 + p.r_exp && mx < 16.0 - p.r_exp && my > 4.0 + p.r_exp && my < 16.0 - p.r_exp) {
      ADD_FAILURE() << "an edge inside the avoid zone without its factor";
    }
  }
  EXPECT_GT(avoid_edges, 100);
}

namespace {
/// Length of a path's segments inside the avoid zones (each segment's length by its share
/// inside, the share being its avoid value over the zone's factor).
double length_inside(const PlanResult& r, double factor) {
  double in = 0.0;
  for (std::size_t k = 0; k < r.risk.segments.size(); ++k) {
    const Point3 &a = r.path.points[k], &b = r.path.points[k + 1];
    in += std::hypot(b.x - a.x, b.y - a.y) * r.risk.segments[k].avoid / factor;
  }
  return in;
}
}  // namespace

TEST(ZonePlanner, AnAvoidZoneTradesLengthForItsFactor) {
  const ElevationMap m = plane();
  const Params p;
  const Box strip{6.0, 7.0, 14.0, 13.0};  // across the straight route, 6 m wide
  const BuildResult open = GraphBuilder(m, p).build({2.0, 10.0});
  const PlanResult none = Planner(open.graph, m, p).plan({2.0, 10.0}, {18.0, 10.0});
  ASSERT_TRUE(none.found());
  double prev_length = 0.0, prev_inside = 1e9;
  std::vector<double> lengths, insides;
  for (const double factor : {1e-6, 0.05, 0.3, 1.0, 3.0}) {
    ZoneMask z(m);
    mark_box(z, m, strip, ZoneKind::Avoid, static_cast<float>(factor));
    const BuildResult b = GraphBuilder(m, p, &z).build({2.0, 10.0});
    ASSERT_EQ(b.graph.node_count(), open.graph.node_count());  // avoid zones do not change the graph's shape
    const Planner planner(b.graph, m, p, &z);
    const PlanResult r = planner.plan({2.0, 10.0}, {18.0, 10.0});
    ASSERT_TRUE(r.found()) << r.message;
    // the cost is eq. 7 times 1 + avoid per segment, avoid as the segment's own share inside
    double cost = 0.0;
    ASSERT_EQ(r.risk.segments.size() + 1, r.path.points.size());
    for (std::size_t k = 0; k < r.risk.segments.size(); ++k) {
      const Point3 &a = r.path.points[k], &c = r.path.points[k + 1];
      const double d = std::sqrt((a.x - c.x) * (a.x - c.x) + (a.y - c.y) * (a.y - c.y) + (a.z - c.z) * (a.z - c.z));
      cost += d * (p.safety_factor * r.path.segment_w[k] + 1.0) * (1.0 + r.risk.segments[k].avoid);
      EXPECT_EQ(r.risk.segments[k].zone == SegmentZone::Avoid, r.risk.segments[k].avoid > 0.0);
    }
    EXPECT_NEAR(r.cost, cost, 1e-6 * cost);
    const double inside = length_inside(r, factor);
    // a larger factor never lengthens the way inside nor shortens the path (cost = L + f L_in on flat ground)
    EXPECT_GE(r.metrics.length, prev_length - 1e-9) << "factor " << factor;
    EXPECT_LE(inside, prev_inside * (1.0 + 1e-5)) << "factor " << factor;  // (the mask's factor is a float)
    prev_length = r.metrics.length, prev_inside = inside;
    lengths.push_back(r.metrics.length);
    insides.push_back(inside);
  }
  // a factor near 0 is the path without the zone; a small one keeps the straight way through
  EXPECT_NEAR(lengths[0], none.metrics.length, 1e-9);
  EXPECT_GT(insides[1], 7.5);
  // factor 3: round the strip (at least 2 hypot(4, 3) + 8 m long), next to nothing inside
  EXPECT_GT(lengths[4], 2.0 * std::hypot(4.0, 3.0) + 8.0 - 0.05);
  EXPECT_LT(insides[4], 0.5);
  EXPECT_GT(lengths[4], lengths[1] + 1.5);
}

TEST(ZonePlanner, AStartOrGoalInAZoneGetsItsOwnStatus) {
  const ElevationMap m = plane();
  const Params p;
  ZoneMask z(m);
  mark_box(z, m, {8.0, 6.0, 12.0, 14.0}, ZoneKind::KeepOut);
  const BuildResult b = GraphBuilder(m, p, &z).build({2.0, 10.0});
  const Planner planner(b.graph, m, p, &z);
  const PlanResult in = planner.plan({10.0, 10.0}, {18.0, 10.0});
  EXPECT_EQ(in.status, PlanStatus::StartInZone);
  EXPECT_STREQ(to_string(in.status), "start_in_zone");
  EXPECT_NE(in.message.find("lies in a keep-out zone"), std::string::npos) << in.message;
  // a goal whose circle only touches the zone
  const PlanResult touch = planner.plan({2.0, 10.0}, {7.8, 10.0});
  EXPECT_EQ(touch.status, PlanStatus::GoalInZone);
  EXPECT_STREQ(to_string(touch.status), "goal_in_zone");
  EXPECT_NE(touch.message.find("circle"), std::string::npos) << touch.message;
  EXPECT_TRUE(planner.plan({2.0, 10.0}, {7.5, 10.0}).found());
  // outside an allowed area
  ZoneMask a(m);
  mark_box(a, m, {1.0, 1.0, 15.0, 19.0}, ZoneKind::Allowed);
  const BuildResult ba = GraphBuilder(m, p, &a).build({2.0, 10.0});
  const PlanResult out = Planner(ba.graph, m, p, &a).plan({2.0, 10.0}, {18.0, 10.0});
  EXPECT_EQ(out.status, PlanStatus::GoalInZone);
  EXPECT_NE(out.message.find("outside every allowed area"), std::string::npos) << out.message;
  EXPECT_STRNE(describe(PlanStatus::StartInZone), "?");
  // the same graph without the zones given to the planner: the start is simply not on the graph
  EXPECT_EQ(Planner(b.graph, m, p).plan({10.0, 10.0}, {18.0, 10.0}).status, PlanStatus::StartNotOnGraph);
}

TEST(ZonePlanner, EachSegmentCarriesItsRiskSlopeAndEachPointItsMargin) {
  const double theta = 10.0 * M_PI / 180.0;
  const ElevationMap m = test::tilted_plane(theta, 0.0, 10.0, kRes);
  const Params p;
  const BuildResult b = GraphBuilder(m, p).build({2.0, 2.0});
  const PlanResult r = Planner(b.graph, m, p).plan({2.0, 2.0}, {8.0, 8.0});
  ASSERT_TRUE(r.found()) << r.message;
  ASSERT_EQ(r.risk.segments.size() + 1, r.path.points.size());
  ASSERT_EQ(r.risk.node_margin.size(), r.path.points.size());
  for (std::size_t k = 0; k < r.risk.segments.size(); ++k) {
    const SegmentRisk& s = r.risk.segments[k];
    EXPECT_NEAR(s.w, r.path.segment_w[k], 1e-9);  // the same eq. 4 as the graph's edge
    EXPECT_NEAR(s.w, p.gamma * s.r_lon + (1.0 - p.gamma) * s.r_lat, 1e-12);
    // on the plane rising east by theta, a segment heading alpha climbs atan(tan(theta) cos(alpha)):
    // R_lon is its sine; the ground's slope is theta wherever the segment heads
    const Point3 &pa = r.path.points[k], &pb = r.path.points[k + 1];
    const double dxy = std::hypot(pb.x - pa.x, pb.y - pa.y);
    const double beta = std::atan(std::tan(theta) * std::abs(pb.x - pa.x) / dxy);
    EXPECT_NEAR(s.r_lon, std::sin(beta), 0.005);
    EXPECT_NEAR(s.slope_deg, 10.0, 0.2);
    EXPECT_NEAR(s.r_lon * s.r_lon + s.r_lat * s.r_lat, std::sin(theta) * std::sin(theta), 0.01);
    EXPECT_EQ(s.zone, SegmentZone::None);
  }
  // the margin: h_max minus the circle's largest deviation from its median, r_robot tan(theta)
  for (const double margin : r.risk.node_margin) EXPECT_NEAR(margin, p.h_max - p.r_robot * std::tan(theta), 0.02);
  EXPECT_STREQ(to_string(SegmentZone::Avoid), "avoid");
}

TEST(ZonePlanner, LandmarksKeepTheOptimalCostWithAvoidZones) {
  // ALT bounds are computed on the same arc costs (times 1 + avoid), so they stay lower bounds
  const ElevationMap m = test::sine_hills(0.3, 8.0, 20.0, kRes);
  const Params p;
  ZoneMask z(m);
  mark_box(z, m, {6.0, 4.0, 12.0, 16.0}, ZoneKind::Avoid, 2.0f);
  mark_box(z, m, {13.0, 8.0, 15.0, 12.0}, ZoneKind::Avoid, 0.5f);
  const BuildResult b = GraphBuilder(m, p, &z).build({2.0, 10.0});
  ASSERT_EQ(b.status, BuildStatus::Ok);
  const Planner plain(b.graph, m, p, &z);
  const Planner alt(b.graph, m, p, &z);
  alt.prepare_landmarks(8);
  ASSERT_GT(alt.info().landmarks, 0);
  int found = 0;
  for (const auto& [s, g] : std::vector<std::pair<Point2, Point2>>{
           {{2, 10}, {18, 10}}, {{2, 3}, {18, 17}}, {{4, 17}, {17, 2}}, {{9, 2}, {9, 18}}, {{2, 10}, {10, 10}}})
    for (const double gamma : {0.0, 1.0, 3.0, 10.0}) {
      const PlanResult a = plain.plan(s, g, gamma), c = alt.plan(s, g, gamma);
      ASSERT_EQ(a.status, c.status);
      if (!a.found()) continue;
      ++found;
      EXPECT_NEAR(a.cost, c.cost, 1e-9 * a.cost) << "gamma " << gamma;
      EXPECT_LE(c.expanded, a.expanded);
    }
  EXPECT_GT(found, 15);
}
