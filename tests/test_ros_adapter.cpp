// The ROS node's logic without ROS (src/ros_adapter): maps from point clouds, planning,
// replanning, statuses and marker data.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ros_adapter/adapter.hpp"
#include "trg/io.hpp"

using trg::Point2;
using trg::Point3;
using trg::ros_adapter::AdapterOptions;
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

double dist(const Point3& p, Point2 q) { return std::hypot(p.x - q.x, p.y - q.y); }

}  // namespace

TEST(RosAdapter, PrebuiltMapPathEndsAtTheGoal) {
  PlannerAdapter a(trg::Params{}, AdapterOptions{});
  EXPECT_EQ(a.path().status, "waiting for map");
  auto u = a.set_map(olinda_cloud());
  EXPECT_TRUE(u.graph_changed);
  EXPECT_EQ(a.path().status, "waiting for pose");
  EXPECT_EQ(a.manager()->graph().node_count(), 0);  // built when the pose comes
  EXPECT_NEAR(a.manager()->map().resolution(), 0.1, 1e-12);
  a.set_pose(5, 25, 0);
  EXPECT_GT(a.manager()->graph().node_count(), 1000);
  EXPECT_EQ(a.path().status, "waiting for goal");
  u = a.set_goal(45, 5);
  EXPECT_TRUE(u.path_changed);
  const auto& p = a.path();
  ASSERT_TRUE(p.found) << p.status << ": " << p.message;
  EXPECT_EQ(p.status, "found");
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
  EXPECT_EQ(a.path().status, "waiting for map");
  a.set_pose(5, 25, 0);
  EXPECT_EQ(a.path().status, "waiting for map");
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
  EXPECT_EQ(a.path().status, "goal_off_map");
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
  EXPECT_EQ(a.path().status, "goal_unknown") << a.path().message;  // to_string(PlanStatus)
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
  EXPECT_EQ(a.path().status, "build failed");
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
  const std::vector<Point3>& all = olinda_cloud();
  const auto window = [&](Point2 c) {
    std::vector<Point3> w;
    for (const Point3& p : all)
      if (std::abs(p.x - c.x) <= 5 && std::abs(p.y - c.y) <= 5) w.push_back(p);
    return w;
  };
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
  ASSERT_TRUE(a.path().found) << a.path().status << ": " << a.path().message;
  EXPECT_TRUE(a.path().to_subgoal);
  // drive along: move to the end of each path, sense, tick
  for (int k = 0; k < 20 && a.path().status != "goal reached"; ++k) {
    ASSERT_TRUE(a.path().found) << a.path().message;
    const Point3 end = a.path().raw.back();
    a.set_pose(end.x, end.y, 0);
    a.set_map(window({end.x, end.y}));
    a.tick();
  }
  EXPECT_EQ(a.path().status, "goal reached");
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
