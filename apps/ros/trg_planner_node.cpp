// trg_planner_node: the ROS 1 face of trg::ros_adapter::PlannerAdapter (issue 7). Everything
// here is message conversion; the logic (maps, graph management, replanning) is in
// src/ros_adapter/adapter.hpp, so that a ROS 2 node is a file like this one. Topics and
// parameters: docs/ros.md.
#include <ros/ros.h>

#include <geometry_msgs/PolygonStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <std_msgs/Empty.h>
#include <std_msgs/String.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "ros_adapter/adapter.hpp"
#include "trg/load_map.hpp"
#include "trg/params.hpp"
#include "trg/zones_io.hpp"

namespace {

using trg::ros_adapter::PlannerAdapter;
using trg::ros_adapter::Rigid;
using trg::ros_adapter::Update;

std::string strip_slash(const std::string& f) { return !f.empty() && f[0] == '/' ? f.substr(1) : f; }

/// Reads ~name into `field` when set; a value of the wrong type is an error (not a silent default).
template <class T>
void read_param(const ros::NodeHandle& pnh, const std::string& name, T& field) {
  if (!pnh.hasParam(name)) return;
  bool ok = false;
  if constexpr (std::is_same_v<T, bool>) {
    ok = pnh.getParam(name, field);
  } else if constexpr (std::is_integral_v<T>) {
    int v = 0;
    ok = pnh.getParam(name, v);
    if (ok) {
      if (std::is_unsigned_v<T> && v < 0) throw std::invalid_argument("parameter ~" + name + " must be >= 0");
      field = static_cast<T>(v);
    }
  } else if constexpr (std::is_same_v<T, double>) {
    ok = pnh.getParam(name, field);  // roscpp also takes an integer here
  } else {
    ok = pnh.getParam(name, field);
  }
  if (!ok) throw std::invalid_argument("parameter ~" + name + " has the wrong type");
}

class Node {
 public:
  Node(ros::NodeHandle& nh, ros::NodeHandle& pnh) : nh_(nh) {
    trg::Params params;
    trg::for_each_param(params, [&](const char* name, auto& field) { read_param(pnh, name, field); });
    read_param(pnh, "Gamma", params.safety_factor);  // the YAML files' other name for it
    trg::ros_adapter::AdapterOptions o;
    read_param(pnh, "frame_id", o.frame_id);
    o.frame_id = strip_slash(o.frame_id);
    read_param(pnh, "map_resolution", o.map_resolution);
    read_param(pnh, "min_points", o.min_points);
    read_param(pnh, "ground_quantile", o.ground_quantile);
    read_param(pnh, "fill_holes", o.fill_holes);
    std::string ground = "morphological";
    read_param(pnh, "ground", ground);
    o.ground_method = trg::io::parse_ground_method(ground);  // a PointCloudOptionError naming ~ground
    read_param(pnh, "ground_window", o.morphological.max_window);
    read_param(pnh, "ground_slope", o.morphological.slope);
    read_param(pnh, "ground_threshold", o.morphological.initial_distance);
    read_param(pnh, "ground_max_threshold", o.morphological.max_distance);
    read_param(pnh, "max_map_cells", o.max_map_cells);
    read_param(pnh, "map_is_local", o.map_is_local);
    read_param(pnh, "local_map_size", o.local_map_size);
    read_param(pnh, "replan_distance", o.replan_distance);
    std::vector<double> bounds;
    read_param(pnh, "map_bounds", bounds);
    if (bounds.size() == 4) {
      o.map_bounds = trg::Box{bounds[0], bounds[1], bounds[2], bounds[3]};
    } else if (!bounds.empty()) {
      throw std::invalid_argument("parameter ~map_bounds must be [x_min, y_min, x_max, y_max]");
    }
    double replan_period = 0.5, markers_period = 1.0;
    std::string goal_topic = "/move_base_simple/goal";
    read_param(pnh, "replan_period", replan_period);
    read_param(pnh, "markers_period", markers_period);
    read_param(pnh, "transform_timeout", transform_timeout_);
    read_param(pnh, "edge_width", edge_width_);
    read_param(pnh, "node_size", node_size_);
    read_param(pnh, "goal_topic", goal_topic);
    read_param(pnh, "publish_traversability", publish_traversability_);
    // zones (issue 16): files as the CLI's --keep-out / --allowed-area / --avoid FILE:FACTOR,
    // read with trg::io::load_zones onto every map; polygons on the topics add to them
    std::vector<std::string> keep_out, allowed, avoid;
    read_param(pnh, "keep_out", keep_out);
    read_param(pnh, "allowed_area", allowed);
    read_param(pnh, "avoid", avoid);
    read_param(pnh, "avoid_factor", avoid_factor_);
    for (const auto& f : keep_out) zone_files_.push_back({trg::ZoneKind::KeepOut, f, 0.0});
    for (const auto& f : allowed) zone_files_.push_back({trg::ZoneKind::Allowed, f, 0.0});
    for (const auto& a : avoid) zone_files_.push_back(trg::io::parse_avoid_spec(a));  // IoError naming the text
    if (!(std::isfinite(avoid_factor_) && avoid_factor_ > 0.0 && avoid_factor_ <= trg::io::kMaxAvoidFactor))
      throw std::invalid_argument("parameter ~avoid_factor must be in (0, 1e6], got " + std::to_string(avoid_factor_));
    if (!(replan_period > 0.0)) throw std::invalid_argument("parameter ~replan_period must be > 0 s");
    if (!(markers_period > 0.0)) throw std::invalid_argument("parameter ~markers_period must be > 0 s");
    // a map file instead of (or before) map clouds: the front door every trg tool loads maps through
    std::string map_file;
    std::vector<double> map_file_z_range;
    double map_file_resolution = 0.0;
    int map_file_band = 0;
    read_param(pnh, "map_file", map_file);
    read_param(pnh, "map_file_resolution", map_file_resolution);
    read_param(pnh, "map_file_z_range", map_file_z_range);
    read_param(pnh, "map_file_band", map_file_band);
    adapter_ = std::make_unique<PlannerAdapter>(params, o);  // validates params and options
    adapter_->set_zone_drawer([this](const trg::ElevationMap& m) { return draw_zones(m); });
    if (!map_file.empty()) {
      trg::io::MapLoadOptions lo;
      if (map_file_resolution != 0.0) lo.resolution = map_file_resolution;
      else if (trg::io::map_kind_of(map_file) == trg::io::MapKind::PointCloud) lo.resolution = o.map_resolution;
      if (map_file_z_range.size() == 2) lo.z_range = std::pair{map_file_z_range[0], map_file_z_range[1]};
      else if (!map_file_z_range.empty()) throw std::invalid_argument("parameter ~map_file_z_range must be [z_min, z_max]");
      if (map_file_band != 0) lo.band = map_file_band;
      lo.cloud = o.cloud_options();  // its resolution is lo.resolution's
      lo.max_cells = o.max_map_cells;
      trg::io::LoadedMap loaded = trg::io::load_map(map_file, lo);
      map_crs_ = loaded.crs;  // zone files are read in the map file's CRS
      for (const std::string& n : loaded.notes) ROS_INFO("trg_planner_node: map file '%s': %s", map_file.c_str(), n.c_str());
      pending_note_ = adapter_->set_map(std::move(loaded.map), "map file '" + map_file + "'").note;
    }
    frame_ = o.frame_id;
    markers_period_ = markers_period;

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_);

    path_pub_ = nh.advertise<nav_msgs::Path>("path", 1, true);
    smoothed_pub_ = nh.advertise<nav_msgs::Path>("path_smoothed", 1, true);
    markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("graph_markers", 1, true);
    metrics_pub_ = nh.advertise<std_msgs::String>("path_metrics", 1, true);
    grid_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("traversability", 1, true);
    cloud_sub_ = nh.subscribe("map_cloud", 1, &Node::on_cloud, this);
    odom_sub_ = nh.subscribe("odom", 1, &Node::on_odom, this);
    pose_sub_ = nh.subscribe("pose", 1, &Node::on_pose, this);
    goal_sub_ = nh.subscribe(goal_topic, 1, &Node::on_goal, this);
    keep_out_sub_ = nh.subscribe<geometry_msgs::PolygonStamped>(
        "keep_out", 10, [this](const geometry_msgs::PolygonStampedConstPtr& m) { on_polygon(*m, trg::ZoneKind::KeepOut); });
    allowed_sub_ = nh.subscribe<geometry_msgs::PolygonStamped>(
        "allowed_area", 10, [this](const geometry_msgs::PolygonStampedConstPtr& m) { on_polygon(*m, trg::ZoneKind::Allowed); });
    avoid_sub_ = nh.subscribe<geometry_msgs::PolygonStamped>(
        "avoid", 10, [this](const geometry_msgs::PolygonStampedConstPtr& m) { on_polygon(*m, trg::ZoneKind::Avoid); });
    clear_zones_sub_ = nh.subscribe<std_msgs::Empty>("clear_zones", 1, [this](const std_msgs::EmptyConstPtr&) { on_clear_zones(); });
    replan_timer_ = nh.createTimer(ros::Duration(replan_period), [this](const ros::TimerEvent&) {
      guarded("replanning", [&] { handle(adapter_->tick()); });
    });
    markers_timer_ = nh.createTimer(ros::Duration(markers_period), [this](const ros::TimerEvent&) {
      if (graph_dirty_) publish_markers();
    });
    ROS_INFO("trg_planner_node: frame '%s', %s maps at %.3f m, Gamma = %.2f, goal on '%s'", frame_.c_str(),
             o.map_is_local ? "local" : "prebuilt", o.map_resolution, params.safety_factor,
             nh.resolveName(goal_topic).c_str());
    for (const trg::io::ZoneFile& f : zone_files_) {
      if (f.kind == trg::ZoneKind::Avoid)
        ROS_INFO("trg_planner_node: zone file avoid '%s', factor %g", f.path.c_str(), f.factor);
      else
        ROS_INFO("trg_planner_node: zone file %s '%s'", trg::to_string(f.kind), f.path.c_str());
    }
    log_note(pending_note_);
    publish_path();  // the status "waiting_for_map" (or "waiting_for_pose") is there from the start
  }

 private:
  template <class F>
  void guarded(const char* what, F&& f) {
    try {
      f();
    } catch (const std::exception& e) {
      ROS_ERROR("trg_planner_node: %s: %s", what, e.what());
    }
  }

  /// The transform from `from` into the planning frame (identity when it is the planning frame
  /// or empty); nullopt with a warning when tf2 has none.
  std::optional<Rigid> to_planning_frame(const std::string& from_raw) {
    std::string error;
    std::optional<Rigid> r = lookup(from_raw, &error);
    if (!r)
      ROS_WARN_THROTTLE(5.0, "trg_planner_node: dropping data in frame '%s': no transform to '%s': %s",
                        strip_slash(from_raw).c_str(), frame_.c_str(), error.c_str());
    return r;
  }
  /// The transform from `from` into the planning frame, or nullopt with tf2's reason.
  std::optional<Rigid> lookup(const std::string& from_raw, std::string* error) {
    const std::string from = strip_slash(from_raw);
    if (from.empty() || from == frame_) return Rigid{};
    try {
      const geometry_msgs::TransformStamped t =
          tf_buffer_->lookupTransform(frame_, from, ros::Time(0), ros::Duration(transform_timeout_));
      Rigid r;
      r.t = {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z};
      r.qx = t.transform.rotation.x;
      r.qy = t.transform.rotation.y;
      r.qz = t.transform.rotation.z;
      r.qw = t.transform.rotation.w;
      return r;
    } catch (const tf2::TransformException& e) {
      *error = e.what();
      return std::nullopt;
    }
  }

  /// A pose in the planning frame: x, y, yaw.
  std::optional<std::array<double, 3>> planar(const std::string& frame, const geometry_msgs::Pose& p) {
    const std::optional<Rigid> tf = to_planning_frame(frame);
    if (!tf) return std::nullopt;
    Rigid pose;
    pose.t = {p.position.x, p.position.y, p.position.z};
    pose.qx = p.orientation.x;
    pose.qy = p.orientation.y;
    pose.qz = p.orientation.z;
    pose.qw = p.orientation.w;
    if (pose.qx == 0 && pose.qy == 0 && pose.qz == 0 && pose.qw == 0) pose.qw = 1;  // unset orientation
    const Rigid m = tf->compose(pose);
    return std::array<double, 3>{m.t.x, m.t.y, trg::ros_adapter::yaw_of(m.qx, m.qy, m.qz, m.qw)};
  }

  void on_cloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
    guarded("map cloud", [&] {
      trg::ros_adapter::CloudLayout l;
      l.width = msg->width;
      l.height = msg->height;
      l.point_step = msg->point_step;
      l.row_step = msg->row_step;
      l.big_endian = msg->is_bigendian;
      const char* names[3] = {"x", "y", "z"};
      for (int k = 0; k < 3; ++k) {
        bool found = false;
        for (const sensor_msgs::PointField& f : msg->fields)
          if (f.name == names[k]) {
            l.offset[k] = f.offset;
            l.datatype[k] = f.datatype;
            found = true;
          }
        if (!found) throw std::invalid_argument(std::string("point cloud has no field '") + names[k] + "'");
      }
      const std::optional<Rigid> tf = to_planning_frame(msg->header.frame_id);
      if (!tf) return;
      const bool identity = strip_slash(msg->header.frame_id).empty() || strip_slash(msg->header.frame_id) == frame_;
      const std::vector<double> xyz = trg::ros_adapter::points_from_cloud(msg->data.data(), msg->data.size(), l,
                                                                         identity ? nullptr : &*tf);
      handle(adapter_->set_map(xyz.data(), xyz.size() / 3));
    });
  }

  void on_pose_in(const std::string& frame, const geometry_msgs::Pose& p) {
    guarded("pose", [&] {
      if (const auto q = planar(frame, p)) handle(adapter_->set_pose((*q)[0], (*q)[1], (*q)[2]));
    });
  }
  void on_odom(const nav_msgs::OdometryConstPtr& msg) { on_pose_in(msg->header.frame_id, msg->pose.pose); }
  void on_pose(const geometry_msgs::PoseStampedConstPtr& msg) { on_pose_in(msg->header.frame_id, msg->pose); }

  void on_goal(const geometry_msgs::PoseStampedConstPtr& msg) {
    guarded("goal", [&] {
      const auto q = planar(msg->header.frame_id, msg->pose);
      if (!q) return;
      ROS_INFO("trg_planner_node: goal (%.2f, %.2f)", (*q)[0], (*q)[1]);
      handle(adapter_->set_goal((*q)[0], (*q)[1]));
    });
  }

  /// One ROS_INFO per line of a note (a new map, a graph built, a plan).
  static void log_note(const std::string& note) {
    std::istringstream in(note);
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) ROS_INFO("trg_planner_node: %s", line.c_str());
  }

  /// The zones on a map's grid: the zone files (trg::io::load_zones, as the CLI reads them) and
  /// every polygon received so far, rasterised as trg serve rasterises posted zones
  /// (trg::io::add_zone_geojson in map coordinates). Throws IoError naming the zone.
  trg::ZoneMask draw_zones(const trg::ElevationMap& map) const {
    trg::ZoneMask mask = trg::io::load_zones(map, map_crs_, zone_files_);
    for (const PolygonZone& z : polygons_) add_polygon(mask, map, z);
    return mask;
  }

  struct PolygonZone {
    trg::ZoneKind kind;
    double factor;
    std::string geojson, what;
  };
  static void add_polygon(trg::ZoneMask& mask, const trg::ElevationMap& map, const PolygonZone& z) {
    trg::io::ZoneLoadOptions lo;
    lo.frame = trg::io::ZoneFrame::Map;
    trg::io::add_zone_geojson(mask, map, trg::io::Crs{}, z.geojson, z.kind, z.factor, z.what, lo);
  }

  /// clear_zones: every polygon received at run time goes; the zone files stay. The zones in
  /// force are drawn again from the files alone and applied (the graph grows back where they
  /// freed ground, and the plan is made again).
  void on_clear_zones() {
    guarded("clear_zones", [&] {
      // nothing received to clear: no reload, no replan (a publisher in a loop costs nothing)
      if (polygons_.empty()) {
        ROS_INFO_THROTTLE(10.0, "trg_planner_node: clear_zones: no run-time zone polygon to clear");
        return;
      }
      // the zone files drawn first: if that fails (a file gone since), nothing is cleared
      const trg::GraphManager* m = adapter_->manager();
      std::optional<trg::ZoneMask> files;
      if (m) files = trg::io::load_zones(m->map(), map_crs_, zone_files_);
      const std::size_t n = polygons_.size();
      polygons_.clear();
      polygon_vertices_ = 0;
      ROS_INFO("trg_planner_node: %zu run-time zone polygon(s) cleared; the zone files stay", n);
      if (files) handle(adapter_->set_zones(std::move(*files)));
    });
  }

  /// A zone polygon at run time: transformed into the planning frame (tf2), drawn onto the
  /// zones in force and applied; refused with a warning naming the frames when there is no
  /// transform, with an error when it cannot be drawn (invalid, wholly off the map).
  void on_polygon(const geometry_msgs::PolygonStamped& msg, trg::ZoneKind kind) {
    guarded("zone polygon", [&] {
      std::string error;
      const std::optional<Rigid> tf = lookup(msg.header.frame_id, &error);
      if (!tf) {
        ROS_WARN("trg_planner_node: %s polygon refused: it is in frame '%s', the map is in '%s', and there is no "
                 "transform between them (%s)", trg::to_string(kind), strip_slash(msg.header.frame_id).c_str(),
                 frame_.c_str(), error.c_str());
        return;
      }
      // bounded: every polygon is drawn again on each new map
      if (polygons_.size() >= kMaxPolygons || polygon_vertices_ + msg.polygon.points.size() > kMaxPolygonVertices)
        throw std::invalid_argument(std::string(trg::to_string(kind)) + " polygon of " +
                                    std::to_string(msg.polygon.points.size()) + " vertices refused: at most " +
                                    std::to_string(kMaxPolygons) + " polygons and " + std::to_string(kMaxPolygonVertices) +
                                    " vertices in all (publish on clear_zones to clear them)");
      std::vector<trg::Point2> ring;
      ring.reserve(msg.polygon.points.size());
      for (const geometry_msgs::Point32& p : msg.polygon.points) {
        const trg::Point3 q = tf->apply({p.x, p.y, p.z});
        ring.push_back({q.x, q.y});
      }
      PolygonZone z{kind, kind == trg::ZoneKind::Avoid ? avoid_factor_ : 0.0, trg::ros_adapter::polygon_geojson(ring),
                    "polygon " + std::to_string(polygons_.size() + 1) + " (" + std::to_string(ring.size()) + " vertices)"};
      const trg::GraphManager* m = adapter_->manager();
      if (m) {  // drawn onto the zones in force (zones only add marks), all or nothing
        trg::ZoneMask mask = m->zones().rows() > 0 ? m->zones() : trg::ZoneMask(m->map());
        add_polygon(mask, m->map(), z);
        polygons_.push_back(z);
        polygon_vertices_ += ring.size();
        ROS_INFO("trg_planner_node: %s %s added", trg::to_string(kind), z.what.c_str());
        handle(adapter_->set_zones(std::move(mask)));
      } else {  // checked now on a small grid round it (an invalid polygon would refuse every map)
        double x0 = ring[0].x, x1 = ring[0].x, y0 = ring[0].y, y1 = ring[0].y;
        for (const trg::Point2& q : ring) {
          x0 = std::min(x0, q.x), x1 = std::max(x1, q.x), y0 = std::min(y0, q.y), y1 = std::max(y1, q.y);
        }
        const double res = std::max({x1 - x0, y1 - y0, 1e-3}) / 30.0;
        const trg::ElevationMap probe(32, 32, res, x0 - res, y1 + res);
        trg::ZoneMask scratch(probe);
        add_polygon(scratch, probe, z);
        polygons_.push_back(z);
        polygon_vertices_ += ring.size();
        ROS_INFO("trg_planner_node: %s %s kept for the first map", trg::to_string(kind), z.what.c_str());
      }
    });
  }

  void handle(const Update& u) {
    log_note(u.note);
    if (u.graph_changed) {
      graph_dirty_ = true;
      if ((ros::Time::now() - last_markers_).toSec() >= markers_period_) publish_markers();
    }
    if (u.path_changed) publish_path();
  }

  nav_msgs::Path to_path(const std::vector<trg::Point3>& pts, const ros::Time& now) const {
    nav_msgs::Path m;
    m.header.frame_id = frame_;
    m.header.stamp = now;
    m.poses.reserve(pts.size());
    double yaw = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (i + 1 < pts.size()) {
        const double dx = pts[i + 1].x - pts[i].x, dy = pts[i + 1].y - pts[i].y;
        if (dx != 0.0 || dy != 0.0) yaw = std::atan2(dy, dx);
      }
      geometry_msgs::PoseStamped p;
      p.header = m.header;
      p.pose.position.x = pts[i].x;
      p.pose.position.y = pts[i].y;
      p.pose.position.z = pts[i].z;
      p.pose.orientation.z = std::sin(yaw / 2.0);
      p.pose.orientation.w = std::cos(yaw / 2.0);
      m.poses.push_back(p);
    }
    return m;
  }

  void publish_path() {
    const ros::Time now = ros::Time::now();
    const trg::ros_adapter::PathOutput& p = adapter_->path();
    path_pub_.publish(to_path(p.raw, now));
    smoothed_pub_.publish(to_path(p.smoothed, now));
    std_msgs::String s;
    s.data = adapter_->metrics_json();
    metrics_pub_.publish(s);
  }

  void publish_markers() {
    graph_dirty_ = false;
    last_markers_ = ros::Time::now();
    const trg::ros_adapter::GraphMarkers g = adapter_->graph_markers();
    visualization_msgs::MarkerArray arr;
    visualization_msgs::Marker edges;
    edges.header.frame_id = frame_;
    edges.header.stamp = last_markers_;
    edges.ns = "trg_edges";
    edges.id = 0;
    edges.type = visualization_msgs::Marker::LINE_LIST;
    edges.action = g.edges.empty() ? visualization_msgs::Marker::DELETE : visualization_msgs::Marker::ADD;
    edges.pose.orientation.w = 1.0;
    edges.scale.x = edge_width_;
    edges.color.r = edges.color.g = edges.color.b = edges.color.a = 1.0;
    edges.points.reserve(2 * g.edges.size());
    edges.colors.reserve(2 * g.edges.size());
    for (const auto& e : g.edges) {
      const auto c = trg::ros_adapter::risk_colour(e.w);
      std_msgs::ColorRGBA col;
      col.r = c[0];
      col.g = c[1];
      col.b = c[2];
      col.a = 1.0;
      for (const trg::Point3* q : {&e.a, &e.b}) {
        geometry_msgs::Point pt;
        pt.x = q->x;
        pt.y = q->y;
        pt.z = q->z;
        edges.points.push_back(pt);
        edges.colors.push_back(col);
      }
    }
    visualization_msgs::Marker nodes = edges;
    nodes.ns = "trg_nodes";
    nodes.type = visualization_msgs::Marker::POINTS;
    nodes.action = g.nodes.empty() ? visualization_msgs::Marker::DELETE : visualization_msgs::Marker::ADD;
    nodes.scale.x = nodes.scale.y = node_size_;
    nodes.points.clear();
    nodes.colors.clear();
    nodes.points.reserve(g.nodes.size());
    nodes.colors.reserve(g.nodes.size());
    for (const auto& n : g.nodes) {
      const auto c = trg::ros_adapter::state_colour(n.state);
      std_msgs::ColorRGBA col;
      col.r = c[0];
      col.g = c[1];
      col.b = c[2];
      col.a = 1.0;
      geometry_msgs::Point pt;
      pt.x = n.p.x;
      pt.y = n.p.y;
      pt.z = n.p.z;
      nodes.points.push_back(pt);
      nodes.colors.push_back(col);
    }
    arr.markers.push_back(std::move(edges));
    arr.markers.push_back(std::move(nodes));
    markers_pub_.publish(arr);
    if (publish_traversability_) publish_grid();
  }

  /// The traversability raster (issue 15) as nav_msgs/OccupancyGrid: 0-99 the best risk w x 100
  /// there, 100 not standable, -1 unknown or not reached (docs/ros.md).
  void publish_grid() {
    const std::optional<trg::ros_adapter::OccupancyGridData> g = adapter_->traversability_grid();
    if (!g) return;
    nav_msgs::OccupancyGrid msg;
    msg.header.frame_id = frame_;
    msg.header.stamp = last_markers_;
    msg.info.map_load_time = last_markers_;
    msg.info.resolution = static_cast<float>(g->resolution);
    msg.info.width = static_cast<std::uint32_t>(g->width);
    msg.info.height = static_cast<std::uint32_t>(g->height);
    msg.info.origin.position.x = g->origin_x;
    msg.info.origin.position.y = g->origin_y;
    msg.info.origin.orientation.w = 1.0;
    msg.data = g->data;
    grid_pub_.publish(msg);
  }

  ros::NodeHandle& nh_;
  std::unique_ptr<PlannerAdapter> adapter_;
  std::string pending_note_;
  std::string frame_;
  double transform_timeout_ = 0.1;
  double markers_period_ = 1.0;
  double edge_width_ = 0.03;
  double node_size_ = 0.08;
  bool publish_traversability_ = true;
  double avoid_factor_ = 1.0;
  trg::io::Crs map_crs_;
  std::vector<trg::io::ZoneFile> zone_files_;
  std::vector<PolygonZone> polygons_;
  std::size_t polygon_vertices_ = 0;
  static constexpr std::size_t kMaxPolygons = 1000, kMaxPolygonVertices = 100000;
  bool graph_dirty_ = false;
  ros::Time last_markers_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  ros::Publisher path_pub_, smoothed_pub_, markers_pub_, metrics_pub_, grid_pub_;
  ros::Subscriber cloud_sub_, odom_sub_, pose_sub_, goal_sub_, keep_out_sub_, allowed_sub_, avoid_sub_, clear_zones_sub_;
  ros::Timer replan_timer_, markers_timer_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "trg_planner");
  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<Node> node;
  try {
    node = std::make_unique<Node>(nh, pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("trg_planner_node: %s", e.what());
    return 1;
  }
  ros::spin();
  return 0;
}
