// The ROS node's logic without ROS (src/ros_adapter): maps from point clouds, planning,
// replanning, statuses and marker data.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ros_adapter/adapter.hpp"
#include "trg/io.hpp"
#include "trg/standing.hpp"
#include "trg/zones_io.hpp"

using trg::Point2;
using trg::Point3;
using trg::ros_adapter::AdapterOptions;
using trg::ros_adapter::AdapterState;
using trg::ros_adapter::PlannerAdapter;

namespace {

/// data/olinda_50m.tif (0.05 m cells) as a point cloud at 0.1 m: the mean of each 2 x 2 block
/// at the block's centre, as a voxel-downsampled SLAM map would give.
const std::vector<Point3>& olinda_cloud() {
  static const std::vector<Point3> pts = [] {
    const trg::ElevationMap m = trg::io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
    std::vector<Point3> out;
    for (int r = 0; r + 1 < m.rows(); r += 2)
      for (int c = 0; c + 1 < m.cols(); c += 2) {
        double s = 0;
        int k = 0;
        for (int dr = 0; dr < 2; ++dr)
          for (int dc = 0; dc < 2; ++dc) {
            const float h = m.at(r + dr, c + dc);
            if (!std::isnan(h)) s += h, ++k;
          }
        if (k == 0) continue;
        const Point2 a = m.center_of({r, c}), b = m.center_of({r + 1, c + 1});
        out.push_back({(a.x + b.x) / 2, (a.y + b.y) / 2, s / k});
      }
    return out;
  }();
  return pts;
}

/// The olinda points within 5 m (a square) of c: what the robot senses there in local mode.
std::vector<Point3> olinda_window(Point2 c) {
  std::vector<Point3> w;
  for (const Point3& p : olinda_cloud())
    if (std::abs(p.x - c.x) <= 5 && std::abs(p.y - c.y) <= 5) w.push_back(p);
  return w;
}

double dist(const Point3& p, Point2 q) { return std::hypot(p.x - q.x, p.y - q.y); }

}  // namespace

TEST(RosAdapter, PrebuiltMapPathEndsAtTheGoal) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  EXPECT_EQ(a.path().state, AdapterState::WaitingForMap);
  EXPECT_EQ(a.path().status(), "waiting_for_map");
  auto u = a.set_map(olinda_cloud());
  EXPECT_TRUE(u.graph_changed);
  EXPECT_EQ(a.path().status(), "waiting_for_pose");
  EXPECT_EQ(a.manager()->graph().node_count(), 0);  // built when the pose comes
  EXPECT_NEAR(a.manager()->map().resolution(), 0.1, 1e-12);
  a.set_pose(5, 25, 0);
  EXPECT_GT(a.manager()->graph().node_count(), 1000);
  EXPECT_EQ(a.path().status(), "waiting_for_goal");
  u = a.set_goal(45, 5);
  EXPECT_TRUE(u.path_changed);
  const auto& p = a.path();
  ASSERT_TRUE(p.found) << p.status() << ": " << p.message;
  EXPECT_EQ(p.status(), "found");
  EXPECT_EQ(p.state, AdapterState::Planned);
  EXPECT_EQ(p.plan_status, trg::PlanStatus::Found);
  EXPECT_EQ(p.reason, "new goal");
  EXPECT_FALSE(p.to_subgoal);
  ASSERT_GE(p.raw.size(), 2u);
  EXPECT_LT(dist(p.raw.back(), {45, 5}), 1e-9);
  EXPECT_LT(dist(p.raw.front(), {5, 25}), 1e-9);
  ASSERT_GE(p.smoothed.size(), 2u);
  EXPECT_LT(dist(p.smoothed.back(), {45, 5}), a.params().goal_tolerance);
  EXPECT_GT(p.metrics.length, 44.7);
  EXPECT_GE(p.metrics.normalised_risk, 0.0);

  const nlohmann::json j = nlohmann::json::parse(a.metrics_json());
  EXPECT_EQ(j["status"], "found");
  EXPECT_EQ(j["frame_id"], "map");
  EXPECT_DOUBLE_EQ(j["length"].get<double>(), p.metrics.length);
  EXPECT_EQ(j["waypoints"].get<std::size_t>(), p.raw.size());

  // nothing changed: the periodic check keeps the path
  u = a.tick();
  EXPECT_FALSE(u.path_changed);
  EXPECT_EQ(a.path().replans, 1);
}

TEST(RosAdapter, GoalBeforeMapAndPoseThenPlans) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  a.set_goal(45, 5);
  EXPECT_EQ(a.path().status(), "waiting_for_map");
  a.set_pose(5, 25, 0);
  EXPECT_EQ(a.path().status(), "waiting_for_map");
  a.set_map(olinda_cloud());  // pose known: builds and plans at once
  ASSERT_TRUE(a.path().found) << a.path().message;
  EXPECT_EQ(a.path().reason, "new map");
  EXPECT_LT(dist(a.path().raw.back(), {45, 5}), 1e-9);
}

TEST(RosAdapter, NewGoalReplans) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  a.set_map(olinda_cloud());
  a.set_pose(5, 25, 0);
  a.set_goal(45, 5);
  ASSERT_TRUE(a.path().found);
  const int before = a.path().replans;
  const auto u = a.set_goal(40, 45);
  EXPECT_TRUE(u.path_changed);
  ASSERT_TRUE(a.path().found) << a.path().message;
  EXPECT_EQ(a.path().reason, "new goal");
  EXPECT_EQ(a.path().replans, before + 1);
  EXPECT_LT(dist(a.path().raw.back(), {40, 45}), 1e-9);
}

TEST(RosAdapter, OffPathReplansFromThePose) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  a.set_map(olinda_cloud());
  a.set_pose(5, 25, 0);
  a.set_goal(45, 5);
  ASSERT_TRUE(a.path().found);
  // the robot went somewhere else (far from the path) and is still on the graph
  a.set_pose(25, 40, 0);
  ASSERT_GT(a.manager()->graph().node_count(), 0);
  const auto u = a.tick();
  EXPECT_TRUE(u.path_changed);
  ASSERT_TRUE(a.path().found) << a.path().message;
  EXPECT_EQ(a.path().reason, "off path");
  EXPECT_LT(dist(a.path().raw.front(), {25, 40}), a.params().r_exp + a.params().r_robot + 1e-9);
  EXPECT_LT(dist(a.path().raw.back(), {45, 5}), 1e-9);
}

TEST(RosAdapter, OffMapAndUnreachableGoalsGiveAClearStatus) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  a.set_map(olinda_cloud());
  a.set_pose(5, 25, 0);
  a.set_goal(80, 80);
  EXPECT_FALSE(a.path().found);
  EXPECT_EQ(a.path().status(), "goal_off_map");
  EXPECT_FALSE(a.path().message.empty());
  EXPECT_TRUE(a.path().raw.empty());
  EXPECT_EQ(nlohmann::json::parse(a.metrics_json())["status"], "goal_off_map");
  // a later tick does not report the same failure again
  EXPECT_FALSE(a.tick().path_changed);

  // a cloud with an unknown hole: a goal in the hole cannot be reached
  std::vector<Point3> holed;
  for (const Point3& p : olinda_cloud())
    if (std::hypot(p.x - 30, p.y - 30) > 2.0) holed.push_back(p);
  a.set_map(holed);
  a.set_goal(30, 30);
  EXPECT_FALSE(a.path().found);
  EXPECT_EQ(a.path().status(), "goal_unknown") << a.path().message;  // to_string(PlanStatus)
}

TEST(RosAdapter, BuildFailsWhereTheRobotCannotStand) {
  // a 10 m plane with a 1 m high block: the robot on top of the block's edge cannot stand
  std::vector<Point3> pts;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) {
      const double x = 0.05 + 0.1 * i, y = 0.05 + 0.1 * j;
      pts.push_back({x, y, x > 5.0 ? 1.0 : 0.0});
    }
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  a.set_map(pts);
  a.set_pose(5.0, 5.0, 0);
  EXPECT_EQ(a.path().status(), "build_failed");
  EXPECT_NE(a.path().message.find("cannot stand"), std::string::npos) << a.path().message;
  a.set_pose(2.0, 5.0, 0);  // moved to flat ground: built now
  EXPECT_GT(a.manager()->graph().node_count(), 10);
  a.set_goal(3.0, 8.0);
  EXPECT_TRUE(a.path().found) << a.path().message;
}

TEST(RosAdapter, MarkersHaveOneSegmentPerLiveEdgeWithRiskInUnitRange) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  EXPECT_TRUE(a.graph_markers().edges.empty());
  a.set_map(olinda_cloud());
  a.set_pose(5, 25, 0);
  const trg::Graph& g = a.manager()->graph();
  const auto m = a.graph_markers();
  EXPECT_EQ(static_cast<int>(m.edges.size()), g.live_edge_count());
  EXPECT_EQ(static_cast<int>(m.nodes.size()), g.node_count());
  ASSERT_GT(m.edges.size(), 1000u);
  double wmax = 0;
  for (const auto& e : m.edges) {
    EXPECT_GE(e.w, 0.0);
    EXPECT_LE(e.w, 1.0);
    wmax = std::max(wmax, e.w);
    EXPECT_GT(std::hypot(e.a.x - e.b.x, e.a.y - e.b.y), 0.0);
  }
  EXPECT_GT(wmax, 0.0);
  const auto white = trg::ros_adapter::risk_colour(0.0), red = trg::ros_adapter::risk_colour(1.0),
             clamped = trg::ros_adapter::risk_colour(7.0);
  EXPECT_EQ(white, (std::array<float, 3>{1, 1, 1}));
  EXPECT_EQ(red, (std::array<float, 3>{1, 0, 0}));
  EXPECT_EQ(clamped, red);
}

TEST(RosAdapter, LocalMeasurementsGrowTheGraphAndReachTheGoal) {
  // local mode: the robot sees 5 m around itself; the goal is beyond: a sub-goal first
  const auto window = olinda_window;
  AdapterOptions o;
  o.map_is_local = true;
  o.map_bounds = trg::Box{0, 0, 50, 50};
  PlannerAdapter a(trg::Params{}, o);
  EXPECT_TRUE(a.set_map(window({5, 25})).note.find("dropped") != std::string::npos);  // no pose yet
  EXPECT_FALSE(a.has_map());
  a.set_pose(5, 25, 0);
  a.set_goal(15, 25);
  const auto u = a.set_map(window({5, 25}));
  EXPECT_TRUE(u.graph_changed);
  ASSERT_TRUE(a.has_map());
  EXPECT_EQ(a.manager()->map().cols(), 500);
  EXPECT_GT(a.manager()->graph().node_count(), 10);
  ASSERT_TRUE(a.path().found) << a.path().status() << ": " << a.path().message;
  EXPECT_TRUE(a.path().to_subgoal);
  // drive along: move to the end of each path, sense, tick
  for (int k = 0; k < 20 && a.path().status() != "goal_reached"; ++k) {
    ASSERT_TRUE(a.path().found) << a.path().message;
    const Point3 end = a.path().raw.back();
    a.set_pose(end.x, end.y, 0);
    a.set_map(window({end.x, end.y}));
    a.tick();
  }
  EXPECT_EQ(a.path().status(), "goal_reached");
  EXPECT_EQ(a.path().state, AdapterState::GoalReached);
  EXPECT_EQ(a.path().plan_status, trg::PlanStatus::Found);
  EXPECT_FALSE(a.path().to_subgoal);
  EXPECT_LT(dist(a.path().raw.back(), {15, 25}), 1e-9);
}

TEST(RosAdapter, CloudBuffersOfFloatAndDoubleFields) {
  // PointCloud2-like layout: x, y as float32, z as float64, a padding byte, two points per row
  // in rows with 4 spare bytes; one NaN point skipped
  struct P {
    float x, y;
    double z;
    std::uint8_t pad[8];
  };
  const std::uint32_t step = sizeof(P), row = 2 * step + 4;
  std::vector<std::uint8_t> buf(2 * row, 0);
  const P pts[4] = {{1, 2, 3, {}}, {4, 5, 6, {}}, {NAN, 0, 0, {}}, {7, 8, 9, {}}};
  for (int i = 0; i < 4; ++i) std::memcpy(buf.data() + (i / 2) * row + (i % 2) * step, &pts[i], sizeof(P));
  trg::ros_adapter::CloudLayout l;
  l.width = 2;
  l.height = 2;
  l.point_step = step;
  l.row_step = row;
  l.offset[0] = offsetof(P, x);
  l.offset[1] = offsetof(P, y);
  l.offset[2] = offsetof(P, z);
  l.datatype[2] = 8;
  const std::vector<double> xyz = trg::ros_adapter::points_from_cloud(buf.data(), buf.size(), l);
  EXPECT_EQ(xyz, (std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9}));
  // a transform: 90 degrees about z and a shift
  trg::ros_adapter::Rigid tf;
  tf.t = {10, 0, 1};
  tf.qz = std::sin(M_PI / 4);
  tf.qw = std::cos(M_PI / 4);
  const std::vector<double> moved = trg::ros_adapter::points_from_cloud(buf.data(), buf.size(), l, &tf);
  ASSERT_EQ(moved.size(), 9u);
  EXPECT_NEAR(moved[0], 10 - 2, 1e-6);
  EXPECT_NEAR(moved[1], 1, 1e-6);
  EXPECT_NEAR(moved[2], 4, 1e-6);
  EXPECT_NEAR(trg::ros_adapter::yaw_of(tf.qx, tf.qy, tf.qz, tf.qw), M_PI / 2, 1e-12);
  // errors
  l.datatype[0] = 2;  // UINT8
  EXPECT_THROW(trg::ros_adapter::points_from_cloud(buf.data(), buf.size(), l), std::invalid_argument);
  l.datatype[0] = 7;
  EXPECT_THROW(trg::ros_adapter::points_from_cloud(buf.data(), row + 2 * step - 1, l), std::invalid_argument);
}

TEST(RosAdapter, BadOptionsAreRefused) {
  AdapterOptions o;
  o.map_resolution = 0;
  EXPECT_THROW(PlannerAdapter(trg::Params{}, o), std::invalid_argument);
  o = AdapterOptions{};
  o.replan_distance = 0.5;  // below r_exp + r_robot
  EXPECT_THROW(PlannerAdapter(trg::Params{}, o), std::invalid_argument);
  trg::Params p;
  p.r_exp = -1;
  EXPECT_THROW(PlannerAdapter(p, AdapterOptions{}), trg::ParamError);
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  EXPECT_THROW(a.set_map(std::vector<Point3>{}), std::exception);
  EXPECT_THROW(a.set_goal(NAN, 1), std::invalid_argument);
}

TEST(RosAdapter, AStrayFarPointCannotMakeAHugeMap) {
  AdapterOptions o;
  o.max_map_cells = 1e6;
  PlannerAdapter a(trg::Params{}, o);
  std::vector<Point3> cloud(olinda_cloud().begin(), olinda_cloud().begin() + 1000);
  cloud.push_back({5000.0, 5000.0, 0.0});  // 5 km away: 50000 x 50000 cells at 0.1 m
  try {
    a.set_map(cloud);
    ADD_FAILURE() << "a map of 2.5e9 cells was made";
  } catch (const trg::io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("more than the limit"), std::string::npos) << e.what();
  }
  AdapterOptions bad;
  bad.max_map_cells = 0;
  EXPECT_THROW(bad.validate(trg::Params{}), std::invalid_argument);
}

// The ground options reach the node's maps: a voxel-style cloud (one point per 0.1 m cell of a
// flat 10 x 10 m patch) with a tree crown over cells without ground gives, with the default
// morphological filter, unknown cells under the crown; with ground_method Quantile, the crown's
// height. Bad filter options are refused by their ROS parameter names.
TEST(RosAdapter, GroundOptionsReachTheMap) {
  std::vector<Point3> cloud;
  for (int r = 0; r < 100; ++r)
    for (int c = 0; c < 100; ++c) {
      const bool crown = r >= 40 && r < 50 && c >= 40 && c < 50;
      const Point3 p{(c + 0.5) * 0.1, (r + 0.5) * 0.1, crown ? 4.0 + 0.01 * ((r * 7 + c) % 10) : 0.0};
      cloud.push_back(p);
    }
  AdapterOptions o;
  PlannerAdapter a(trg::Params{}, o);
  a.set_map(cloud);
  EXPECT_TRUE(std::isnan(a.manager()->map().height_at({4.5, 4.5})));
  EXPECT_EQ(a.manager()->map().known_count(), 10000u - 100u);
  o.ground_method = trg::io::GroundMethod::Quantile;
  PlannerAdapter q(trg::Params{}, o);
  q.set_map(cloud);
  EXPECT_GT(q.manager()->map().height_at({4.5, 4.5}), 3.9);
  o = AdapterOptions{};
  o.min_points = 0;  // from the density
  PlannerAdapter d(trg::Params{}, o);
  d.set_map(cloud);
  EXPECT_EQ(d.manager()->map().known_count(), 10000u - 100u);

  const auto refused = [](AdapterOptions bad) {
    try {
      PlannerAdapter x(trg::Params{}, bad);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  o = AdapterOptions{};
  o.morphological.max_window = -1;
  EXPECT_EQ(refused(o).rfind("ground_window: ", 0), 0u) << refused(o);
  o = AdapterOptions{};
  o.morphological.slope = -1;
  EXPECT_EQ(refused(o).rfind("ground_slope: ", 0), 0u) << refused(o);
  o = AdapterOptions{};
  o.morphological.initial_distance = 0;
  EXPECT_EQ(refused(o).rfind("ground_threshold: ", 0), 0u) << refused(o);
  o = AdapterOptions{};
  o.morphological.max_distance = 0.01;
  EXPECT_EQ(refused(o).rfind("ground_max_threshold: ", 0), 0u) << refused(o);
  o = AdapterOptions{};
  o.min_points = -1;
  EXPECT_EQ(refused(o).rfind("min_points: ", 0), 0u) << refused(o);
  o = AdapterOptions{};
  o.ground_quantile = 2;
  EXPECT_EQ(refused(o).rfind("ground_quantile: ", 0), 0u) << refused(o);
}

// --- traversability as an OccupancyGrid (issue 15) ------------------------------------------------

TEST(RosAdapter, OccupancyGridFlipsTheRowsAndMapsRiskToPercent) {
  // 3 rows x 2 columns at 0.5 m, corner (x_min, y_max) = (10, 20): the map's row 0 is y in (19.5, 20]
  const trg::ElevationMap m(3, 2, 0.5, 10.0, 20.0);
  const float nan = std::nanf("");
  const std::vector<float> v = {0.0f, 0.5f,                            // map row 0 (highest y)
                                1.0f, trg::kNotStandable,              // map row 1
                                trg::kNotReached, nan};                // map row 2 (lowest y)
  const auto g = trg::ros_adapter::occupancy_grid(m, v);
  EXPECT_EQ(g.width, 2);
  EXPECT_EQ(g.height, 3);
  EXPECT_DOUBLE_EQ(g.resolution, 0.5);
  EXPECT_DOUBLE_EQ(g.origin_x, 10.0);
  EXPECT_DOUBLE_EQ(g.origin_y, 18.5);  // the lowest y: y_max - rows x resolution
  // grid row 0 = the map's last row (lowest y)
  EXPECT_EQ(g.data, (std::vector<std::int8_t>{-1, -1, 99, 100, 0, 50}));
  EXPECT_EQ(trg::ros_adapter::occupancy_value(0.004f), 0);
  EXPECT_EQ(trg::ros_adapter::occupancy_value(0.996f), 99);  // 100 is only "cannot stand"
  EXPECT_EQ(trg::ros_adapter::occupancy_value(0.25f), 25);
  EXPECT_THROW(trg::ros_adapter::occupancy_grid(m, std::vector<float>(5, 0.0f)), std::invalid_argument);
}

TEST(RosAdapter, TraversabilityGridIsTheRasterOfTheGraphBottomUp) {
  // 10 m x 6 m at 0.1 m: flat for x < 4, a 20 degree ramp up to x = 7, then a 1 m step at x = 8
  trg::ElevationMap m(60, 100, 0.1, 0.0, 6.0);
  const double t20 = std::tan(20.0 * M_PI / 180.0);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const double x = m.center_of({r, c}).x;
      const double ramp = std::clamp(x - 4.0, 0.0, 3.0) * t20;
      m.at(r, c) = static_cast<float>(x >= 8.0 ? ramp + 1.0 : ramp);
    }
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  EXPECT_FALSE(a.traversability_grid().has_value());  // no map yet
  a.set_map(m, "ramp");
  a.set_pose(1.0, 3.0, 0.0);
  ASSERT_GT(a.manager()->graph().node_count(), 50);
  const auto g = a.traversability_grid();
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(g->width, 100);
  EXPECT_EQ(g->height, 60);
  EXPECT_DOUBLE_EQ(g->origin_y, 0.0);
  // the whole grid is the core's raster, row-flipped
  const trg::RiskModel risk(a.manager()->map(), a.params(), &a.manager()->zones());
  const std::vector<float> t = trg::traversability(risk, a.manager()->graph());
  for (int r = 0; r < 60; ++r)
    for (int c = 0; c < 100; ++c)
      ASSERT_EQ(g->data[static_cast<std::size_t>(59 - r) * 100 + c],
                trg::ros_adapter::occupancy_value(t[static_cast<std::size_t>(r) * 100 + c]))
          << r << ", " << c;
  // grid cell (i, j) is at x = (j + 0.5) 0.1, y = (i + 0.5) 0.1
  const auto at = [&](double x, double y) {
    return static_cast<int>(g->data[static_cast<std::size_t>(y / 0.1) * 100 + static_cast<std::size_t>(x / 0.1)]);
  };
  const int flat = at(1.55, 3.05), ramp = at(5.55, 3.05), step = at(8.05, 3.05);
  EXPECT_GE(flat, 0);
  EXPECT_LE(flat, 5);
  EXPECT_GT(ramp, flat + 10) << "the 20 degree ramp is riskier than the flat";
  EXPECT_LE(ramp, 99);
  EXPECT_EQ(step, trg::ros_adapter::kGridNotStandable) << "the robot cannot stand on the 1 m step";
  EXPECT_EQ(at(9.55, 3.05), trg::ros_adapter::kGridUnknown) << "the plateau is standable but not reached";
}

// --- zones (issue 16) ---------------------------------------------------------------------------------

TEST(RosAdapter, PolygonsAsGeoJsonRings) {
  using trg::ros_adapter::polygon_geojson;
  const auto j = nlohmann::json::parse(polygon_geojson({{0, 0}, {2, 0}, {2, 1}, {0, 0}}));  // closed: not doubled
  EXPECT_EQ(j["type"], "Polygon");
  ASSERT_EQ(j["coordinates"][0].size(), 4u);
  EXPECT_EQ(j["coordinates"][0][0], j["coordinates"][0][3]);
  EXPECT_EQ(nlohmann::json::parse(polygon_geojson({{0, 0}, {2, 0}, {2, 1}}))["coordinates"][0].size(), 4u);
  EXPECT_THROW(polygon_geojson({{0, 0}, {1, 1}}), std::invalid_argument);
  EXPECT_THROW(polygon_geojson({{0, 0}, {1, 1}, {1, 1}, {0, 0}}), std::invalid_argument);
  EXPECT_THROW(polygon_geojson({{0, 0}, {1, std::nan("")}, {2, 0}}), std::invalid_argument);
}

namespace {

/// A keep-out square [x0, x1] x [y0, y1] drawn on the adapter's map as trg serve draws a posted zone.
trg::ZoneMask with_square(const PlannerAdapter& a, double x0, double y0, double x1, double y1, trg::ZoneKind kind,
                          double factor = 0.0) {
  const trg::ElevationMap& m = a.manager()->map();
  trg::ZoneMask z = a.manager()->zones().rows() > 0 ? a.manager()->zones() : trg::ZoneMask(m);
  trg::io::ZoneLoadOptions o;
  o.frame = trg::io::ZoneFrame::Map;
  trg::io::add_zone_geojson(z, m, trg::io::Crs{}, trg::ros_adapter::polygon_geojson({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}),
                            kind, factor, "square", o);
  return z;
}

/// Distance from p to the box [x0, x1] x [y0, y1] (0 inside).
double box_distance(Point2 p, double x0, double y0, double x1, double y1) {
  const double dx = std::max({x0 - p.x, 0.0, p.x - x1}), dy = std::max({y0 - p.y, 0.0, p.y - y1});
  return std::hypot(dx, dy);
}

/// The least distance from a polyline (sampled every 5 cm) to the box.
double path_box_distance(const std::vector<Point3>& pts, double x0, double y0, double x1, double y1) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k + 1 < pts.size(); ++k) {
    const double len = std::hypot(pts[k + 1].x - pts[k].x, pts[k + 1].y - pts[k].y);
    const int n = 1 + static_cast<int>(len / 0.05);
    for (int i = 0; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      d = std::min(d, box_distance({pts[k].x + t * (pts[k + 1].x - pts[k].x), pts[k].y + t * (pts[k + 1].y - pts[k].y)},
                                   x0, y0, x1, y1));
    }
  }
  return d;
}

}  // namespace

TEST(RosAdapter, KeepOutSquareAcrossTheRouteForcesADetourAndClearingFreesItsGround) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  a.set_map(olinda_cloud());
  a.set_pose(5, 25, 0);
  a.set_goal(45, 5);
  ASSERT_TRUE(a.path().found);
  const double straight = a.path().metrics.length;
  EXPECT_LT(straight, 53.0);  // 44.7 m as the crow flies
  // a 6 m square on the middle of the route
  const Point3 mid = a.path().raw[a.path().raw.size() / 2];
  const double x0 = mid.x - 3, y0 = mid.y - 3, x1 = mid.x + 3, y1 = mid.y + 3;
  ASSERT_EQ(path_box_distance(a.path().raw, x0, y0, x1, y1), 0.0);

  const auto u = a.set_zones(with_square(a, x0, y0, x1, y1, trg::ZoneKind::KeepOut));
  EXPECT_TRUE(u.path_changed);
  EXPECT_TRUE(u.graph_changed);
  EXPECT_NE(u.note.find("keep-out"), std::string::npos) << u.note;
  const auto& p = a.path();
  ASSERT_TRUE(p.found) << p.status() << ": " << p.message;
  EXPECT_EQ(p.reason, "zones changed");
  EXPECT_LT(dist(p.raw.back(), {45, 5}), 1e-9);
  // the robot's footprint stays off the square all along the path (sampled every 5 cm)
  EXPECT_GT(path_box_distance(p.raw, x0, y0, x1, y1), a.params().r_robot - 1e-9);
  const nlohmann::json j = nlohmann::json::parse(a.metrics_json());
  EXPECT_GT(j["zones"]["keep_out_cells"].get<int>(), 3000);  // 60 x 60 cells and the touched ring
  ASSERT_EQ(j["segments"].size(), p.raw.size() - 1);
  ASSERT_EQ(j["node_margin"].size(), p.raw.size());
  for (const auto& s : j["segments"]) {
    EXPECT_EQ(s["zone"], "none");
    EXPECT_NEAR(s["w"].get<double>(), 0.2 * s["r_lon"].get<double>() + 0.8 * s["r_lat"].get<double>(), 1e-9);
    EXPECT_GE(s["slope_deg"].get<double>(), 0.0);
    EXPECT_LT(s["slope_deg"].get<double>(), 90.0);
  }
  for (const auto& m : j["node_margin"]) {
    if (m.is_null()) continue;
    EXPECT_LE(m.get<double>(), a.params().h_max + 1e-9);
  }

  // the traversability grid says "cannot stand" (100) inside the keep-out square
  const auto grid = a.traversability_grid();
  ASSERT_TRUE(grid.has_value());
  const auto cell = [&](double x, double y) {
    return grid->data[static_cast<std::size_t>((y - grid->origin_y) / grid->resolution) * grid->width +
                      static_cast<std::size_t>((x - grid->origin_x) / grid->resolution)];
  };
  EXPECT_EQ(cell(mid.x, mid.y), trg::ros_adapter::kGridNotStandable);
  EXPECT_EQ(cell(x0 + 0.5, y1 - 0.5), trg::ros_adapter::kGridNotStandable);
  // a goal inside the square is refused by name while the zone is in force
  a.set_goal(mid.x, mid.y);
  EXPECT_FALSE(a.path().found);
  EXPECT_EQ(a.path().status(), "goal_in_zone") << a.path().message;
  // no zones: the ground under the square is usable again (set_zones re-wires the edges there,
  // so the graph, and the path to (45, 5), need not be the first one)
  a.set_zones(trg::ZoneMask());
  ASSERT_TRUE(a.path().found) << a.path().status() << ": " << a.path().message;
  EXPECT_EQ(a.path().reason, "zones changed");
  EXPECT_LT(dist(a.path().raw.back(), {mid.x, mid.y}), 1e-9);
  EXPECT_EQ(nlohmann::json::parse(a.metrics_json())["zones"]["keep_out_cells"], 0);
}

TEST(RosAdapter, AvoidZoneIsNamedOnTheSegmentsThatCrossIt) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  a.set_map(olinda_cloud());
  a.set_pose(5, 25, 0);
  a.set_goal(45, 5);
  ASSERT_TRUE(a.path().found);
  // an avoid band over the whole width round the start: the path must cross it
  a.set_zones(with_square(a, 0.5, 20, 49.5, 30, trg::ZoneKind::Avoid, 2.0));
  ASSERT_TRUE(a.path().found) << a.path().message;
  const nlohmann::json j = nlohmann::json::parse(a.metrics_json());
  int avoid = 0;
  for (const auto& s : j["segments"])
    if (s["zone"] == "avoid") {
      ++avoid;
      EXPECT_GT(s["avoid"].get<double>(), 0.0);
    }
  EXPECT_GT(avoid, 0);
  EXPECT_GT(j["zones"]["avoid_cells"].get<int>(), 0);
}

TEST(RosAdapter, ZonesAreDrawnOnEveryNewMapAndAZoneThatCannotBeRefusesTheMap) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  EXPECT_THROW(a.set_zones(trg::ZoneMask()), std::invalid_argument);  // no map yet
  int drawn = 0;
  a.set_zone_drawer([&](const trg::ElevationMap& m) {
    ++drawn;
    trg::ZoneMask z(m);
    trg::io::ZoneLoadOptions o;
    o.frame = trg::io::ZoneFrame::Map;
    trg::io::add_zone_geojson(z, m, trg::io::Crs{}, trg::ros_adapter::polygon_geojson({{20, 0.5}, {30, 0.5}, {30, 49.5}, {20, 49.5}}),
                              trg::ZoneKind::KeepOut, 0.0, "wall", o);
    return z;
  });
  a.set_map(olinda_cloud());
  EXPECT_EQ(drawn, 1);
  EXPECT_GT(a.manager()->zones().keep_out_cells(), 10000u);
  a.set_pose(5, 25, 0);
  a.set_goal(45, 5);  // beyond a keep-out wall across the whole map
  EXPECT_FALSE(a.path().found);
  EXPECT_EQ(a.path().status(), "goal_not_on_graph") << a.path().message;
  EXPECT_NE(a.path().message.find("keep-out"), std::string::npos) << a.path().message;
  a.set_map(olinda_cloud());  // a new map: drawn again
  EXPECT_EQ(drawn, 2);
  EXPECT_GT(a.manager()->zones().keep_out_cells(), 10000u);
  // a zone that cannot be drawn on the next map: the map is refused, the old one kept
  const trg::GraphManager* before = a.manager();
  a.set_zone_drawer([](const trg::ElevationMap&) -> trg::ZoneMask { throw trg::io::IoError("zone 'x': wholly off the map"); });
  EXPECT_THROW(a.set_map(olinda_cloud()), trg::io::IoError);
  EXPECT_EQ(a.manager(), before);
  EXPECT_GT(a.manager()->zones().keep_out_cells(), 10000u);
  // a mask on another grid is refused by name
  EXPECT_THROW(a.set_zones(trg::ZoneMask(trg::ElevationMap(10, 10, 0.1))), std::invalid_argument);
}

TEST(RosAdapter, MapAsACloudBufferComesBackAsTheSameMap) {
  // what trg_publish_cloud publishes: one point per known cell; read back as the node reads it
  const trg::ElevationMap m = trg::io::load_raster(std::string(TRG_DATA_DIR) + "/olinda_50m.tif");
  trg::ElevationMap holed = m;
  holed.at(10, 20) = std::nanf("");
  for (const bool f64 : {false, true}) {
    trg::ros_adapter::CloudLayout l;
    const std::vector<std::uint8_t> buf = trg::ros_adapter::cloud_of_map(holed, f64, &l);
    EXPECT_EQ(l.width, holed.known_count());
    EXPECT_EQ(l.point_step, f64 ? 24u : 12u);
    EXPECT_EQ(buf.size(), static_cast<std::size_t>(l.row_step));
    const std::vector<double> xyz = trg::ros_adapter::points_from_cloud(buf.data(), buf.size(), l);
    ASSERT_EQ(xyz.size(), 3 * holed.known_count());
    // the first point is cell (0, 0) at its centre
    const double tol = f64 ? 1e-9 : 1e-5;  // float32 holds about 7 digits
    EXPECT_NEAR(xyz[0], m.center_of({0, 0}).x, tol);
    EXPECT_NEAR(xyz[1], m.center_of({0, 0}).y, tol);
    EXPECT_NEAR(xyz[2], m.at(0, 0), tol);
    trg::io::PointCloudOptions o;
    o.resolution = m.resolution();
    o.ground_method = trg::io::GroundMethod::Quantile;
    const trg::ElevationMap back = trg::io::elevation_from_points(xyz.data(), xyz.size() / 3, o);
    ASSERT_EQ(back.rows(), m.rows());
    ASSERT_EQ(back.cols(), m.cols());
    EXPECT_NEAR(back.x_min(), m.x_min(), 1e-4);
    EXPECT_NEAR(back.y_max(), m.y_max(), 1e-4);
    EXPECT_TRUE(std::isnan(back.at(10, 20)));
    double worst = 0;
    for (int r = 0; r < m.rows(); ++r)
      for (int c = 0; c < m.cols(); ++c)
        if (!(r == 10 && c == 20)) worst = std::max(worst, std::abs(static_cast<double>(back.at(r, c)) - m.at(r, c)));
    EXPECT_LT(worst, 1e-5);
  }
}

TEST(RosAdapter, LocalModeDrawsTheZonesOnTheKnownMapAndDrivesRoundThem) {
  // local mode: the zones are drawn once on the known map, before any ground is seen there
  const auto window = olinda_window;
  AdapterOptions o;
  o.map_is_local = true;
  o.map_bounds = trg::Box{0, 0, 50, 50};
  PlannerAdapter a(trg::Params{}, o);
  const double x0 = 9, y0 = 23, x1 = 11, y1 = 27;  // on the straight line (5, 25) -> (15, 25)
  int drawn = 0;
  a.set_zone_drawer([&](const trg::ElevationMap& m) {
    ++drawn;
    trg::ZoneMask z(m);
    trg::io::ZoneLoadOptions lo;
    lo.frame = trg::io::ZoneFrame::Map;
    trg::io::add_zone_geojson(z, m, trg::io::Crs{}, trg::ros_adapter::polygon_geojson({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}),
                              trg::ZoneKind::KeepOut, 0.0, "square", lo);
    return z;
  });
  a.set_pose(5, 25, 0);
  a.set_goal(15, 25);
  a.set_map(window({5, 25}));
  EXPECT_EQ(drawn, 1);
  ASSERT_TRUE(a.has_map());
  EXPECT_GE(a.manager()->zones().keep_out_cells(), 800u);  // 20 x 40 cells, and those touched
  for (int k = 0; k < 30 && a.path().status() != "goal_reached"; ++k) {
    ASSERT_TRUE(a.path().found) << a.path().status() << ": " << a.path().message;
    EXPECT_GT(path_box_distance(a.path().raw, x0, y0, x1, y1), a.params().r_robot - 1e-9) << "step " << k;
    const Point3 end = a.path().raw.back();
    a.set_pose(end.x, end.y, 0);
    a.set_map(window({end.x, end.y}));
    a.tick();
  }
  EXPECT_EQ(drawn, 1);  // the known map is made once
  EXPECT_EQ(a.path().status(), "goal_reached");
  EXPECT_LT(dist(a.path().raw.back(), {15, 25}), 1e-9);
}
